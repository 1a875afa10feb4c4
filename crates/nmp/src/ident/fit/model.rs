//! What a fit returns: the [`Fit`] with its [`FittedModel`], error figures and the structures
//! tried.

use super::integrators::IntegratorEstimate;
use super::options::Weighting;
use super::uncertainty::UncertaintyPoint;
use crate::ident::data::FitData;
use crate::ident::error::IdentError;
use crate::lti::{Continuous, Zpk};
use crate::stats::quantile;
use num_complex::Complex64;
use serde::Serialize;
use std::f64::consts::TAU;

/// A lightly damped pole or zero pair.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Mode {
    /// Natural frequency \[Hz\].
    pub hz: f64,
    /// Damping ratio (negative: in the right half plane).
    pub zeta: f64,
}

/// The fitted model, as the contract's `model` object.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FittedModel {
    /// Zeros `[re, im]` \[rad/s\].
    pub zeros: Vec<[f64; 2]>,
    /// Poles `[re, im]` \[rad/s\], the integrators included.
    pub poles: Vec<[f64; 2]>,
    /// Gain `K` of the ZPK form.
    pub gain: f64,
    /// Input delay \[s\].
    pub delay: f64,
    /// Every root, a conjugate pair once, with its frequency, damping and whether it lies in
    /// the band.
    pub roots: Vec<Root>,
}

/// Relative error figures over the lines used.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FitErrors {
    /// Median of `|G_model/G - 1|`.
    pub median_relative_error: f64,
    /// 90th percentile.
    pub p90_relative_error: f64,
    /// Largest.
    pub max_relative_error: f64,
}

impl FitErrors {
    /// The figures of the relative errors `rel`.
    pub fn of(rel: &[f64]) -> Self {
        let mut s = rel.to_vec();
        s.sort_by(|a, b| a.total_cmp(b));
        FitErrors {
            median_relative_error: quantile(&s, 0.5),
            p90_relative_error: quantile(&s, 0.9),
            max_relative_error: *s.last().unwrap_or(&f64::NAN),
        }
    }
}

/// One structure tried by `auto`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Candidate {
    /// Poles besides the integrators.
    pub poles: usize,
    /// Zeros.
    pub zeros: usize,
    /// Integrators.
    pub integrators: usize,
    /// Whether it has an input delay (fitted or given).
    pub delay: bool,
    /// Free parameters.
    pub parameters: usize,
    /// Median relative error on held-out lines ([`FOLDS`](super::options::FOLDS)-fold),
    /// `None` where the fit failed or the structure is implausible.
    pub validation_median: Option<f64>,
    /// Median relative error on the lines it was fitted to.
    pub in_sample_median: Option<f64>,
    /// Fitted, with every root in the band and none too close to another.
    pub plausible: bool,
    /// Why it is not (`None` where it is).
    pub rejected: Option<String>,
    /// The bootstrap standard error of the difference of its held-out median and the best's
    /// (the one-standard-error rule), `None` where it is not scored.
    pub standard_error: Option<f64>,
    /// Whether its held-out median is within one standard error of the best's.
    pub within_one_standard_error: bool,
    /// Its roots beyond the highest measured line, as text (empty where there are none): what
    /// the physical tie-break reads.
    pub beyond_the_lines: Vec<String>,
    /// Whether it is the structure chosen.
    pub chosen: bool,
    /// Where it is within one standard error of the best: why it was chosen or passed over
    /// (`None` elsewhere).
    pub tie_break: Option<String>,
}

/// The structure whose fit gave the lines' weights ([`Weighting::Total`]), and the rounds of
/// weights, search and choice it took to settle on it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WeightsFrom {
    /// Integrators.
    pub integrators: usize,
    /// Poles besides the integrators.
    pub poles: usize,
    /// Zeros.
    pub zeros: usize,
    /// Whether it has an input delay (fitted or given).
    pub delay: bool,
    /// Whether it is the structure chosen (the rounds settled); where they did not within
    /// [`MAX_WEIGHT_ROUNDS`](super::options::MAX_WEIGHT_ROUNDS), the last round's choice is kept.
    pub settled: bool,
    /// The rounds taken (1: the weights' structure was chosen at once).
    pub rounds: usize,
    /// Each round: the structure the weights came from and the one chosen with them.
    pub history: Vec<WeightRound>,
}

/// One round of weights, search and choice.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WeightRound {
    /// The structure whose fit, weighted by the spread, gave the weights (`the pilot`: the
    /// first round's, 4 poles and 2 zeros with a fitted delay).
    pub weights_from: String,
    /// The structure chosen with them.
    pub chosen: String,
    /// Its held-out median.
    pub validation_median: Option<f64>,
}

/// The result of `fit`.
#[derive(Debug, Clone, PartialEq)]
pub struct Fit {
    /// The model.
    pub model: FittedModel,
    /// Its errors over every line.
    pub fit: FitErrors,
    /// The median relative error of the lines when held out
    /// ([`FOLDS`](super::options::FOLDS)-fold), `None` where a fold's refit failed.
    pub holdout_median_relative_error: Option<f64>,
    /// The relative error at each line, in the data's order.
    pub relative_errors: Vec<f64>,
    /// The noise of each line relative to `|G|` that weighted it (the total error level, or the
    /// spread over periods: [`Weighting`]).
    pub noise: Vec<f64>,
    /// The band \[Hz\] the roots were held to.
    pub band: (f64, f64),
    /// What the lowest lines say about the integrators.
    pub integrator_estimate: IntegratorEstimate,
    /// How the lines were weighted.
    pub weighting: Weighting,
    /// The structure the weights came from ([`Weighting::Total`]; `None` otherwise).
    pub weights_from: Option<WeightsFrom>,
    /// The model's uncertainty `W(f)` ([`uncertainty_of`](super::uncertainty::uncertainty_of)).
    pub uncertainty: Vec<UncertaintyPoint>,
    /// Complex pole pairs, by frequency.
    pub resonances: Vec<Mode>,
    /// Complex zero pairs, by frequency.
    pub antiresonances: Vec<Mode>,
    /// Zeros in the right half plane `[re, im]` \[rad/s\].
    pub unstable_zeros: Vec<[f64; 2]>,
    /// Poles less zeros.
    pub relative_degree: usize,
    /// Integrators.
    pub integrators: usize,
    /// The structures tried (empty where the structure was given).
    pub candidates: Vec<Candidate>,
    /// How the structure was chosen.
    pub criterion: String,
    /// What the data do not determine: poles and zeros outside the measured band.
    pub notes: Vec<String>,
}

impl Fit {
    /// The model as a ZPK transfer function (without the delay).
    pub fn zpk(&self) -> Result<Zpk<Continuous>, IdentError> {
        let c = |v: &[[f64; 2]]| v.iter().map(|z| Complex64::new(z[0], z[1])).collect();
        Zpk::new(c(&self.model.zeros), c(&self.model.poles), self.model.gain)
            .map_err(|e| IdentError::Internal(format!("the fitted model: {e}")))
    }

    /// The model's response at `hz` (with its delay).
    pub fn response(&self, hz: f64) -> Complex64 {
        let s = Complex64::new(0.0, TAU * hz);
        let mut g = Complex64::new(self.model.gain, 0.0) * (-s * self.model.delay).exp();
        for z in &self.model.zeros {
            g *= s - Complex64::new(z[0], z[1]);
        }
        for p in &self.model.poles {
            g /= s - Complex64::new(p[0], p[1]);
        }
        g
    }

    /// The model's relative error `|G_model/G - 1|` at each line of `data`.
    pub fn relative_errors_on(&self, data: &FitData) -> Vec<f64> {
        data.hz
            .iter()
            .zip(&data.response)
            .map(|(&f, g)| (self.response(f) / g - 1.0).norm())
            .collect()
    }
}

/// A root of the model as the record lists it (a conjugate pair once).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Root {
    /// `integrator`, `real_pole`, `complex_pole`, `real_zero` or `complex_zero`.
    pub kind: &'static str,
    /// Natural frequency `|z|/2π` \[Hz\] (0 for an integrator).
    pub hz: f64,
    /// Damping `-Re z/|z|`: 1 for a stable real root, -1 for an unstable one, negative for a
    /// pair in the right half plane (0 for an integrator).
    pub zeta: f64,
    /// The root `[re, im]` \[rad/s\] (the one with `im >= 0` of a pair).
    pub s: [f64; 2],
    /// Inside the fit's band (`band`); an integrator always is.
    pub in_band: bool,
    /// Between the lowest and the highest measured line.
    pub measured: bool,
}
