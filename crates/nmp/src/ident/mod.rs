//! Identification from measured data: the frequency response of a periodic measurement and a
//! continuous-time model fitted to it, with the model's uncertainty. The studies `nmp frf` and
//! `nmp fit` (`nmp::study::frf`, `nmp::study::fit`) turn a request into these calls and a
//! record; what they compute lives here. It uses only the modules below it: [`lti`](crate::lti)
//! (the fitted model as a ZPK), [`poly`](crate::poly) (the roots of the starts' polynomials)
//! and [`stats`](crate::stats) (medians and quantiles).
//!
//! # Where things live
//!
//! - `record.rs`: [`Record`], a CSV file's named columns of finite numbers (each at most
//!   [`MAX_VALUE`] in magnitude);
//! - `frf.rs`: the frequency response, [`frf()`] with its [`FrfOptions`] and result ([`Frf`],
//!   [`FrfLine`]), the period's detection ([`detect_period`]) and the excited lines' thresholds
//!   ([`EXCITED_SNR`], [`EXCITED_GAP_DB`], [`EXCITED_FLOOR`]);
//! - `data.rs`: [`FitData`], the lines a model is fitted to, from an [`Frf`] or from the files
//!   `nmp frf` writes;
//! - `fit/`: the fit, [`fit()`]: its settings and the constants of its rules (`options.rs`:
//!   [`FitOptions`]), its phases (`search.rs`), one structure fitted (`structure.rs`) from its
//!   starts (`start.rs`) by Levenberg-Marquardt (`lm.rs`) on its factors (`shape.rs`), the
//!   integrators from the lowest lines (`integrators.rs`: [`estimate_integrators`]), the
//!   weights (`weights.rs`: [`residual_scatter`]), the rules of a plausible model
//!   (`plausible.rs`), the bootstrap of the one-standard-error rule (`bootstrap.rs`), the
//!   uncertainty (`uncertainty.rs`: [`uncertainty_of`]), the result (`model.rs`: [`Fit`],
//!   [`FittedModel`]) and its plant file (`plant_file.rs`: [`Fit::plant_toml`]);
//! - `error.rs`: [`IdentError`], the errors of all of it.
//!
//! # The frequency response of periodic data
//!
//! The nonparametric frequency response of periodic data (Section 2.6.2 identifies the stage
//! from an FRF, Fig. 2.17): a record of whole periods of a periodic excitation, the first
//! periods left out (the transient from rest), each remaining period transformed (`rustfft`),
//! and at every excited line the mean of the input and output spectra over the periods, their
//! ratio `Ĝ = Ȳ/Ū`, and the spread of the per-period ratios `Y_m/U_m` (the noise).
//!
//! The excited lines are found from the input, or named by the user. The candidates are the
//! lines (DC left out) whose mean input power `|Ū_k|²` is at least [`EXCITED_SNR`] times its own
//! variance over the periods. Sorted by amplitude, an excitation stands apart from what the
//! loop and the nonlinearities put on the other lines: where the largest drop between
//! consecutive amplitudes is at least [`EXCITED_GAP_DB`], the lines above it are the excited
//! ones; without such a gap, those within [`EXCITED_FLOOR`] of the largest.
//!
//! Why not `dsmc::...::excited_lines` for this step: it keeps every line with a floor of 1e-12
//! and a signal-to-noise ratio of 100, which on the measured current of the FdiTools rig
//! (`../shared/data/fditools-multisine/`) is 1186 lines of the 1250 (the current loop puts
//! power on every line), and a floor of -30 dB still 539; the multisine's 240 lines lie within
//! 1.6 dB of each other and 14.8 dB above the next line, which the gap finds. The transforms
//! are `rustfft`'s.
//!
//! # A model fitted to the frequency response
//!
//! A continuous-time model fitted to a measured frequency response (Section 2.6.2 fits the
//! stage's model to its FRF, Fig. 2.17): stable poles, free zeros (an unstable zero is allowed
//! and reported: it is what the feedforward methods are for), `q` integrators and an optional
//! input delay,
//!
//! ```text
//! G(s) = K e^{-s τ} Π (s - z_i) / (s^q Π (s - p_j)),   Re p_j < 0.
//! ```
//!
//! Every design after it trusts this model, so with no option the fit must give a model a user
//! can trust without knowing the options: plausible by construction, chosen on held-out lines,
//! with its uncertainty.
//!
//! ## One structure
//!
//! Per structure (`q` integrators, `n` poles besides them, `m` zeros, a delay or none):
//!
//! 1. the start: the poles by vector fitting (`dsmc`'s relaxed-free VF, which reflects unstable
//!    poles into the left half plane) and by Sanathanan-Koerner iterations of the rational part
//!    `R = G s^q e^{sτ}`, then the numerator of degree `m` by linear least squares with those
//!    poles, for each of four delay starts (`τ` turning the top line's phase by 0, 0.3, 1 and
//!    2 rad);
//! 2. the refinement: Levenberg-Marquardt on the relative complex error `G_model/G - 1` of every
//!    line weighted by `1/σ_k` (below), `σ_k` floored at a quarter of its median so that no
//!    single quiet line dominates. Poles are parameterized to stay stable (a real pole `-e^a`, a
//!    pair `s² + 2ζω s + ω²` with `ω = e^b`, `ζ = e^c`), zeros are free (a pair's `ζ` may be
//!    negative), the delay is `τ = d²/ω₀ ≥ 0`. Each residual evaluation takes the parameters'
//!    transforms once and multiplies numerator and denominator apart (one complex division per
//!    line): 6 s of CPU for the default fit of the rig's 240 lines, 16 s before.
//!
//! ## Plausible models
//!
//! A structure whose fit breaks one of these rules is not chosen (the record's
//! `candidates[].rejected` says which rule; where none is left, the fit is refused with the
//! reasons):
//!
//! - every root but the integrators lies in the band ([`FitOptions::band`], default from
//!   1/[`BAND_BELOW`] of the lowest line to [`BAND_ABOVE`] times the highest: 0.55-1000 Hz on
//!   the rig's 11-250 Hz): a root far outside the lines is what the fit spends a degree of
//!   freedom on instead of a delay or a rigid body;
//! - no pole and zero, and no two poles, within [`MIN_ROOT_SEPARATION`] (5 %) of each other in
//!   the complex plane relative to the larger modulus: a near-cancelling pair fits noise;
//! - a real pole below [`AT_THE_ORIGIN`] of the lowest line acts as an integrator on every line
//!   and is counted as one; with [`Integrators::Auto`] a model with more integrators than the
//!   lowest lines show is rejected, and below the lowest line it may hold only the rigid body's
//!   own roots (the viscous body's real pole), no zero and no pair. This is the rule that
//!   removes the artefact of the earlier fits of the rig: a third pole at the origin with a
//!   zero at +14 rad/s (2.3 Hz, five times below the lowest line), which the data do not ask
//!   for and which PPTC inverted as an unstable zero (2.45 s of preactuation for a 50 ms move).
//! - where the delay is the fit's to choose ([`DelayChoice::Auto`], [`DelayChoice::Fitted`]),
//!   no unstable zero above the highest line whose phase on the lines a delay explains: an
//!   unstable zero is its stable mirror times an all-pass, whose phase a delay `τ` (least
//!   squares over the lines) reproduces within the fit's own median relative error (the
//!   median of `|e^{j(φ + ωτ)} - 1|`). With `--delay 0` the load side fitted such a pair at
//!   397 Hz (damping -0.55, a delay's phase of 1.0 ms) beside a real zero at 435 Hz; an
//!   inversion-based design would invert it. Where the delay is given (seconds, or whole
//!   samples), such zeros in the chosen model are kept and a note says what they imitate.
//!
//! ## Integrators, order and delay from the data
//!
//! - [`Integrators::Auto`] ([`estimate_integrators`]): the slope of `log|G|` over the lowest
//!   lines (up to 1.8 times the lowest frequency, at least 4) rounded, checked against their
//!   phase modulo 180° (the gain's sign is free). With `q` found, `q - 1` integrators and a free
//!   real pole (the viscous rigid body `1/(s (s + b))`) are candidates beside `q`.
//! - [`DelayChoice::Auto`]: every structure is tried with a fitted delay and without one; the
//!   delay counts as a parameter, so the rule below keeps it only where the held-out lines show
//!   that the phase asks for it. [`DelayChoice::Fitted`] always fits one.
//! - [`Order::Auto`]: every plausible structure up to [`FitOptions::max_poles`] poles (default
//!   6), each count of zeros that keeps the model strictly proper, is scored on held-out lines,
//!   [`FOLDS`]-fold: the lines are split into 4 folds (every 4th line), each fold predicted by
//!   the structure refitted on the other three (from its fit on every line). The median of the
//!   held-out errors is the score (`candidates[].validation_median`, and the chosen model's
//!   `fit.holdout_median_relative_error`). The structure chosen is the one with the fewest
//!   parameters whose score is within one standard error of the best score (the "one standard
//!   error" rule of cross-validation), the standard error of the difference of the two medians
//!   taken by a paired bootstrap over the lines ([`BOOTSTRAP_RESAMPLES`] resamples, fixed
//!   seed). Within that rule the structures without a root above the highest line come first
//!   (the physical tie-break, `candidates[].tie_break` says why each one within it was chosen
//!   or passed over): a delay (the hold, the computation) is expected beyond the lines, a pole
//!   or zero there is not what the lines measure; where every structure within one standard
//!   error of the difference has such a root, the physical structures within the standard
//!   error of the best's median itself (the textbook rule, by the same bootstrap) are ties too.
//!   On synthetic lines of the motor side's structure with a 300 µs delay and 2 % noise
//!   (`a_delay_is_chosen_over_a_pole_pair_beyond_the_lines`), a damped pair at 742 Hz
//!   imitating the delay held out 0.01644 against the true structure's 0.01700, 1.7 standard
//!   errors of the difference but within the standard error of the best's median: the delay
//!   is chosen. A chosen
//!   structure that keeps a root beyond the lines has a note naming the nearest structure
//!   without one and how far it is. An information criterion does not serve on real data: the nonlinear distortion of
//!   a measured rig is not noise, and the BIC of `dsmc`'s SML estimator on the FdiTools record
//!   falls with every added pole up to the largest order tried. A fixed margin (1.3 times the
//!   best score, as earlier) chose the load side's rigid body without the viscous pole, 8.3 %.
//!
//! ## Weights: the total error level
//!
//! The spread of the mean over periods misses the periodic nonlinear distortion, which repeats
//! every period. [`Weighting::Total`] (the default) takes each line's error level as the larger
//! of that spread and the scatter of a pilot fit's residuals over neighbouring lines
//! ([`residual_scatter`]: second differences over ±[`SCATTER_HALF_WIDTH`] lines, which a smooth
//! misfit hardly enters). The weights come from the structure chosen with them, in rounds
//! (at most [`MAX_WEIGHT_ROUNDS`]): the first round's from a pilot, 4 poles and 2 zeros with a
//! fitted delay and the integrators the lowest lines show, weighted by the spread; each round
//! after it from the model the round before chose; the rounds end where the structure chosen
//! is the one the weights came from (the record's `weights_from`, with each round in
//! `history`; `settled` false, and a note, where they circle or run out). On the rig's motor
//! side the pilot has 2 integrators where the structure chosen has 1: its weights chose a
//! damped pair at 953 Hz (held out 0.0364), the weights of that structure chose 1
//! integrator, 3 poles, 3 zeros and a delay, whose own weights choose it again (3 rounds, held
//! out 0.0368, a real zero at 877 Hz kept with its note: the delay structure without it holds
//! out 0.0395, 1.8 standard errors above). The load side settles in 2 rounds on the same
//! structure as before, held out 0.0672 (0.0683 with the pilot's weights). Compared on
//! held-out lines (`cargo run --release -p nmp --example fit_weights`: the median relative
//! error of each weighting's chosen model on held-out lines, 4-fold; measured before the
//! rounds):
//!
//! | case | total | spread | uniform |
//! |---|---|---|---|
//! | rig, `iq` to `theta_load` | **0.0684** | 0.0827 | 0.0731 |
//! | rig, `iq` to `theta_motor` | 0.0366 | 0.0401 | **0.0350** |
//! | rigid body + 76 Hz + 100 µs, distortion at the ends | **0.0555** | 0.0593 | 0.0593 |
//! | viscous body + 54/76 Hz, distortion at the ends | **0.0556** | 0.0587 | 0.0587 |
//!
//! The total level wins on three cases of four; on the motor side uniform weights win by 4 %,
//! with a model that pairs a real pole at 67 Hz with a zero at 74 Hz and a 400 µs delay, which
//! the total weighting's does not need. (The synthetic cases state a spread of 1 % and add an
//! unstated distortion of 2-17 %, growing towards the band's ends as the rig's scatter does.)
//!
//! ## The model's uncertainty
//!
//! [`uncertainty_of`]: per line the model's relative error and the measurement's own noise give
//! a bound on `|P/P_model - 1|`; `W(f)`, the 90th percentile of those bounds near each point of
//! a log-spaced grid, is in the record (`uncertainty[]`) and in the plant file
//! (`[uncertainty]`), where `nmp robust --perturb fit` draws plants from it
//! (`nmp::robust` and `nmp::plants::perturb` say how).
//!
//! ## Choices measured
//!
//! On `../shared/data/fditools-multisine/multisine_a.csv` (`iq` to `theta_load`, 240 lines):
//! `dsmc`'s SML estimator (polynomial coefficients, no stability constraint) reached a median
//! relative error of 6-8 %, but put unstable real poles near 2 Hz and 250 Hz into every
//! candidate, which a model for feedforward cannot have; its vector fitting keeps the poles
//! stable and is the start here. The refinement is a dense Levenberg-Marquardt written here
//! (`levenberg_marquardt`): the crate `levenberg-marquardt` 0.15 builds on nalgebra 0.34 (ours
//! is 0.35, so a second nalgebra and conversions at the seam) for a problem of at most a few
//! dozen parameters and a few hundred residuals.

mod data;
mod error;
mod fit;
mod frf;
mod record;

pub use data::FitData;
pub use error::IdentError;
pub use fit::{
    AT_THE_ORIGIN, BAND_ABOVE, BAND_BELOW, BOOTSTRAP_RESAMPLES, Candidate, DelayChoice, FOLDS, Fit,
    FitErrors, FitOptions, FittedModel, IntegratorEstimate, Integrators, MAX_DELAY_SAMPLES,
    MAX_WEIGHT_ROUNDS, MIN_ROOT_SEPARATION, Mode, Order, Root, SCATTER_HALF_WIDTH,
    UNCERTAINTY_QUANTILE, UncertaintyPoint, WeightRound, Weighting, WeightsFrom,
    estimate_integrators, fit, residual_scatter, uncertainty_of,
};
pub use frf::{
    EXCITED_FLOOR, EXCITED_GAP_DB, EXCITED_SNR, Frf, FrfLine, FrfOptions, detect_period, frf,
};
pub use record::{MAX_VALUE, Record};
