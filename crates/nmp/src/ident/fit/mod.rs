//! The fit of a model to measured lines (the docs of `ident` say how: the structures tried,
//! the rules of a plausible model among them the unstable zeros a delay explains, the
//! one-standard-error rule with its physical tie-break, and the weights taken from the
//! structure chosen with them, in rounds until it stays).

mod bootstrap;
mod integrators;
mod lm;
mod model;
mod options;
mod plant_file;
mod plausible;
mod search;
mod shape;
mod start;
mod structure;
mod uncertainty;
mod weights;

pub use bootstrap::BOOTSTRAP_RESAMPLES;
pub use integrators::{IntegratorEstimate, estimate_integrators};
pub use model::{Candidate, Fit, FitErrors, FittedModel, Mode, Root, WeightRound, WeightsFrom};
pub use options::{
    AT_THE_ORIGIN, BAND_ABOVE, BAND_BELOW, DelayChoice, FOLDS, FitOptions, Integrators,
    MAX_DELAY_SAMPLES, MAX_WEIGHT_ROUNDS, MIN_ROOT_SEPARATION, Order, Weighting,
};
pub use search::fit;
pub use uncertainty::{UNCERTAINTY_QUANTILE, UncertaintyPoint, uncertainty_of};
pub use weights::{SCATTER_HALF_WIDTH, residual_scatter};
