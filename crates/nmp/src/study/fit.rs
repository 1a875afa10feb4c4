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
//! # One structure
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
//! # Plausible models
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
//!
//! # Integrators, order and delay from the data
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
//!   seed). An information criterion does not serve on real data: the nonlinear distortion of
//!   a measured rig is not noise, and the BIC of `dsmc`'s SML estimator on the FdiTools record
//!   falls with every added pole up to the largest order tried. A fixed margin (1.3 times the
//!   best score, as earlier) chose the load side's rigid body without the viscous pole, 8.3 %.
//!
//! # Weights: the total error level
//!
//! The spread of the mean over periods misses the periodic nonlinear distortion, which repeats
//! every period. [`Weighting::Total`] (the default) takes each line's error level as the larger
//! of that spread and the scatter of a pilot fit's residuals over neighbouring lines
//! ([`residual_scatter`]: second differences over ±[`SCATTER_HALF_WIDTH`] lines, which a smooth
//! misfit hardly enters); the pilot is the structure of 4 poles and 2 zeros with a fitted
//! delay, weighted by the spread. Compared on held-out lines (`cargo run --release -p nmp
//! --example fit_weights`: the median relative error of each weighting's chosen model on
//! held-out lines, 4-fold):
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
//! # The model's uncertainty
//!
//! [`uncertainty_of`]: per line the model's relative error and the measurement's own noise give
//! a bound on `|P/P_model - 1|`; `W(f)`, the 90th percentile of those bounds near each point of
//! a log-spaced grid, is in the record (`uncertainty[]`) and in the plant file
//! (`[uncertainty]`), where `nmp robust --perturb fit` draws plants from it
//! ([`crate::robust`] says how).
//!
//! # Choices measured
//!
//! On `../shared/data/fditools-multisine/multisine_a.csv` (`iq` to `theta_load`, 240 lines):
//! `dsmc`'s SML estimator (polynomial coefficients, no stability constraint) reached a median
//! relative error of 6-8 %, but put unstable real poles near 2 Hz and 250 Hz into every
//! candidate, which a model for feedforward cannot have; its vector fitting keeps the poles
//! stable and is the start here. The refinement is a dense Levenberg-Marquardt written here
//! (`levenberg_marquardt`): the crate `levenberg-marquardt` 0.15 builds on nalgebra 0.34 (ours
//! is 0.35, so a second nalgebra and conversions at the seam) for a problem of at most a few
//! dozen parameters and a few hundred residuals.

use super::frf::{Frf, IdentError};
use crate::lti::{Continuous, Zpk};
use crate::stats::{median, quantile};
use dsmc::FrequencyResponse;
use dsmc::system_identification::frequency_response::levy::{
    SanathananKoernerOptions, sanathanan_koerner_weighted,
};
use dsmc::system_identification::frequency_response::vector_fitting::{
    VectorFittingOptions, identify_weighted,
};
use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;
use rayon::prelude::*;
use serde::Serialize;
use std::f64::consts::TAU;

/// The measured response a model is fitted to.
#[derive(Debug, Clone, PartialEq)]
pub struct FitData {
    /// Frequencies \[Hz\], increasing.
    pub hz: Vec<f64>,
    /// The response at each.
    pub response: Vec<Complex64>,
    /// Its noise relative to `|G|` (the standard deviation of the mean), or `None` where not
    /// measured (every line weighted alike).
    pub std_relative: Option<Vec<f64>>,
}

impl FitData {
    /// The lines of a measured FRF, with their noise.
    pub fn from_frf(frf: &Frf) -> Self {
        Self {
            hz: frf.lines.iter().map(|l| l.hz).collect(),
            response: frf.lines.iter().map(|l| l.response()).collect(),
            std_relative: Some(frf.lines.iter().map(|l| l.std_mean_relative).collect()),
        }
    }

    fn check(&self) -> Result<(), IdentError> {
        let bad = |m: String| Err(IdentError::Data(m));
        if self.hz.len() != self.response.len()
            || self
                .std_relative
                .as_ref()
                .is_some_and(|s| s.len() != self.hz.len())
        {
            return bad("the frequencies, responses and noise are not of one length".into());
        }
        if self.hz.len() < 4 {
            return bad(format!(
                "{} lines are too few to fit a model",
                self.hz.len()
            ));
        }
        if let Some(i) = (0..self.hz.len()).find(|&i| {
            !(self.hz[i].is_finite()
                && self.hz[i] > 0.0
                && self.response[i].re.is_finite()
                && self.response[i].im.is_finite())
                || self.response[i].norm() == 0.0
        }) {
            return bad(format!(
                "line {} ({} Hz): a frequency must be positive and a response finite and nonzero",
                i + 1,
                self.hz[i]
            ));
        }
        if self.hz.windows(2).any(|w| w[1] <= w[0]) {
            return bad("the frequencies must increase".into());
        }
        if let Some(s) = &self.std_relative
            && let Some(i) = s.iter().position(|v| !(v.is_finite() && *v >= 0.0))
        {
            return bad(format!(
                "line {}: the noise {} is not a number >= 0",
                i + 1,
                s[i]
            ));
        }
        Ok(())
    }

    fn subset(&self, keep: impl Fn(usize) -> bool) -> Self {
        let idx: Vec<usize> = (0..self.hz.len()).filter(|&i| keep(i)).collect();
        Self {
            hz: idx.iter().map(|&i| self.hz[i]).collect(),
            response: idx.iter().map(|&i| self.response[i]).collect(),
            std_relative: self
                .std_relative
                .as_ref()
                .map(|s| idx.iter().map(|&i| s[i]).collect()),
        }
    }
}

/// How many poles, or `Auto`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Order {
    /// Chosen on held-out lines.
    Auto,
    /// This many poles besides the integrators.
    Poles(usize),
}

/// How many integrators (poles at the origin), or decided from the data.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Integrators {
    /// From the low-frequency slope and phase ([`estimate_integrators`]); with `q` of them
    /// found, `q - 1` integrators and a free real pole (the viscous rigid body) are a candidate
    /// beside `q`.
    Auto,
    /// This many.
    Count(usize),
}

/// The input delay: none, given, or fitted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DelayChoice {
    /// Given \[s\] (0: none).
    Fixed(f64),
    /// Fitted where the data show one (the default): every structure is a candidate with a
    /// fitted delay and without one, and the held-out lines decide (a delay is one parameter
    /// more, so it is kept only where it earns its place).
    Auto,
    /// Always fitted (`τ ≥ 0`).
    Fitted,
    /// Fitted as a whole number of samples of this period \[s\] (0 to
    /// [`MAX_DELAY_SAMPLES`]), so that the feedforward designs advance the input by it exactly.
    WholeSamples(f64),
}

/// The largest delay [`DelayChoice::WholeSamples`] tries, in samples.
pub const MAX_DELAY_SAMPLES: usize = 6;

/// How the lines are weighted against each other (the module docs compare them).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Weighting {
    /// By the total error level: the spread over periods and the nonlinear distortion, from
    /// the scatter of a pilot fit's residuals over neighbouring lines (the default).
    #[default]
    Total,
    /// By the spread over periods alone.
    Spread,
    /// Every line alike.
    Uniform,
}

impl Weighting {
    /// `total`, `spread` or `uniform`.
    pub fn parse(s: &str) -> Result<Self, IdentError> {
        match s.trim() {
            "total" => Ok(Weighting::Total),
            "spread" => Ok(Weighting::Spread),
            "uniform" => Ok(Weighting::Uniform),
            other => Err(IdentError::InvalidArgument(format!(
                "`weights` must be total, spread or uniform, got '{other}'"
            ))),
        }
    }
}

/// Settings of [`fit`].
#[derive(Debug, Clone, PartialEq)]
pub struct FitOptions {
    /// Integrators (poles at the origin, fixed), or decided from the data.
    pub integrators: Integrators,
    /// Poles besides the integrators.
    pub order: Order,
    /// Zeros (`None`: every count from 0 to the number of poles is tried, the model strictly
    /// proper).
    pub zeros: Option<usize>,
    /// The delay.
    pub delay: DelayChoice,
    /// The largest number of poles `auto` tries.
    pub max_poles: usize,
    /// The band \[Hz\] every root other than the integrators must lie in (`None`: from
    /// 1/[`BAND_BELOW`] of the lowest line to [`BAND_ABOVE`] times the highest).
    pub band: Option<(f64, f64)>,
    /// How the lines are weighted.
    pub weighting: Weighting,
}

/// The default band reaches this factor below the lowest measured line.
pub const BAND_BELOW: f64 = 20.0;
/// The default band reaches this factor above the highest measured line.
pub const BAND_ABOVE: f64 = 4.0;
/// Two roots closer than this, relative to the larger modulus, are a near-cancelling pair
/// (pole and zero) or a split of one pole (two poles): an implausible structure.
pub const MIN_ROOT_SEPARATION: f64 = 0.05;
/// The held-out lines are every `FOLDS`-th line, each of the `FOLDS` offsets in turn.
pub const FOLDS: usize = 4;
/// A real pole below this fraction of the lowest line acts as an integrator on every line
/// (it changes the response there by less than this, relative) and is counted as one.
pub const AT_THE_ORIGIN: f64 = 1e-3;

impl FitOptions {
    /// Refuses settings no fit takes, before any data is read: more than 4 integrators, a
    /// given delay that is negative or not finite, a delay in whole samples of a period that
    /// is not positive, a band that is not `0 < from < to`.
    pub fn check(&self) -> Result<(), IdentError> {
        if !(1..=24).contains(&self.max_poles) {
            return Err(IdentError::InvalidArgument(format!(
                "`max_order` {}: the structure search needs at least 1 pole and takes at most 24",
                self.max_poles
            )));
        }
        if let Integrators::Count(q) = self.integrators
            && q > 4
        {
            return Err(IdentError::InvalidArgument(format!(
                "{q} integrators: at most 4"
            )));
        }
        if let DelayChoice::Fixed(t) = self.delay {
            if t < 0.0 {
                return Err(IdentError::InvalidArgument(format!(
                    "a negative delay ({t} s) has no meaning: the model's input delay is a number of seconds >= 0 (0: none), or fitted"
                )));
            }
            if !t.is_finite() {
                return Err(IdentError::InvalidArgument(format!(
                    "the delay must be a finite number of seconds >= 0, got {t}"
                )));
            }
        }
        if let DelayChoice::WholeSamples(t) = self.delay
            && !(t.is_finite() && t > 0.0)
        {
            return Err(IdentError::InvalidArgument(format!(
                "the sampling period of a delay in whole samples must be positive, got {t}"
            )));
        }
        if let Some((a, b)) = self.band
            && !(a.is_finite() && b.is_finite() && a > 0.0 && b > a)
        {
            return Err(IdentError::InvalidArgument(format!(
                "`band` {a}:{b}: needs 0 < FROM_HZ < TO_HZ"
            )));
        }
        Ok(())
    }
}

impl Default for FitOptions {
    fn default() -> Self {
        Self {
            integrators: Integrators::Auto,
            order: Order::Auto,
            zeros: None,
            delay: DelayChoice::Auto,
            max_poles: 6,
            band: None,
            weighting: Weighting::Total,
        }
    }
}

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
    /// Median relative error on held-out lines ([`FOLDS`]-fold), `None` where the fit failed
    /// or the structure is implausible.
    pub validation_median: Option<f64>,
    /// Median relative error on the lines it was fitted to.
    pub in_sample_median: Option<f64>,
    /// Fitted, with every root in the band and none too close to another.
    pub plausible: bool,
    /// Why it is not (`None` where it is).
    pub rejected: Option<String>,
}

/// The result of [`fit`].
#[derive(Debug, Clone, PartialEq)]
pub struct Fit {
    /// The model.
    pub model: FittedModel,
    /// Its errors over every line.
    pub fit: FitErrors,
    /// The median relative error of the lines when held out ([`FOLDS`]-fold), `None` where a
    /// fold's refit failed.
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
    /// The model's uncertainty `W(f)` ([`uncertainty_of`]).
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
}

/// The factors of one structure, in the frequency normalized by `ω₀`.
#[derive(Debug, Clone, PartialEq)]
struct Shape {
    real_poles: usize,
    pole_pairs: usize,
    real_zeros: usize,
    zero_pairs: usize,
    integrators: usize,
    free_delay: bool,
}

impl Shape {
    /// `G(jω)` at the normalized `s̃ = jω/ω₀` for the parameters `θ`: `[K, real poles a
    /// (p = -e^a), pole pairs (b, c) (ω = e^b, ζ = e^c), real zeros z, zero pairs (b, ζ),
    /// delay d (τ ω₀ = d²)]`.
    fn eval(&self, th: &[f64], s: Complex64) -> Complex64 {
        self.factors(th).eval(s.im)
    }

    /// The factors of `θ`, each parameter's transform taken once (the fit evaluates them on
    /// every line).
    fn factors(&self, th: &[f64]) -> Factors {
        let mut i = 1;
        let mut f = Factors {
            gain: th[0],
            real_poles: Vec::with_capacity(self.real_poles),
            pairs: Vec::with_capacity(self.pole_pairs + self.zero_pairs),
            real_zeros: Vec::with_capacity(self.real_zeros),
            zero_pairs: self.zero_pairs,
            integrators: self.integrators as i32,
            delay: 0.0,
        };
        for _ in 0..self.real_poles {
            f.real_poles.push(th[i].exp());
            i += 1;
        }
        for _ in 0..self.pole_pairs {
            let (w, z) = (th[i].exp(), th[i + 1].exp());
            f.pairs.push((w * w, 2.0 * z * w));
            i += 2;
        }
        for _ in 0..self.real_zeros {
            f.real_zeros.push(th[i]);
            i += 1;
        }
        for _ in 0..self.zero_pairs {
            let (w, z) = (th[i].exp(), th[i + 1]);
            f.pairs.push((w * w, 2.0 * z * w));
            i += 2;
        }
        if self.free_delay {
            f.delay = th[i] * th[i];
        }
        f
    }
}

/// A structure's factors for given parameters: `K Π(s - z) Π(s² + b s + a)_zeros / (s^q Π(s +
/// p) Π(s² + b s + a)_poles) e^{-s d}` in the normalized frequency.
struct Factors {
    gain: f64,
    real_poles: Vec<f64>,
    /// `(a, b)` of the pole pairs, then of the zero pairs.
    pairs: Vec<(f64, f64)>,
    real_zeros: Vec<f64>,
    zero_pairs: usize,
    integrators: i32,
    delay: f64,
}

impl Factors {
    /// The response at `s = jx`: numerator and denominator multiplied out apart, one division.
    fn eval(&self, x: f64) -> Complex64 {
        let s = Complex64::new(0.0, x);
        let mut num = Complex64::new(self.gain, 0.0);
        let mut den = Complex64::new(1.0, 0.0);
        for p in &self.real_poles {
            den *= Complex64::new(*p, x);
        }
        let poles = self.pairs.len() - self.zero_pairs;
        for (k, (a, b)) in self.pairs.iter().enumerate() {
            let f = Complex64::new(a - x * x, b * x);
            if k < poles {
                den *= f;
            } else {
                num *= f;
            }
        }
        for z in &self.real_zeros {
            num *= Complex64::new(-z, x);
        }
        if self.integrators > 0 {
            den *= s.powi(self.integrators);
        }
        let g = num / den;
        if self.delay != 0.0 {
            let (sin, cos) = (x * self.delay).sin_cos();
            g * Complex64::new(cos, -sin)
        } else {
            g
        }
    }
}

fn errors_of(rel: &[f64]) -> FitErrors {
    let mut s = rel.to_vec();
    s.sort_by(|a, b| a.total_cmp(b));
    FitErrors {
        median_relative_error: quantile(&s, 0.5),
        p90_relative_error: quantile(&s, 0.9),
        max_relative_error: *s.last().unwrap_or(&f64::NAN),
    }
}

/// A dense Levenberg-Marquardt on `r(θ)` with a forward-difference Jacobian; returns the best
/// parameters found and their cost `Σ r²`.
fn levenberg_marquardt(
    mut th: Vec<f64>,
    r: &dyn Fn(&[f64]) -> Option<Vec<f64>>,
    max_iter: usize,
) -> Option<(Vec<f64>, f64)> {
    let cost = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>();
    let mut res = r(&th)?;
    let mut c = cost(&res);
    let mut mu = 1e-3;
    for _ in 0..max_iter {
        let n = th.len();
        let mut jac = DMatrix::<f64>::zeros(res.len(), n);
        for j in 0..n {
            let h = 1e-7 * th[j].abs().max(1e-3);
            let mut t2 = th.clone();
            t2[j] += h;
            let r2 = r(&t2)?;
            for (i, (a, b)) in r2.iter().zip(&res).enumerate() {
                jac[(i, j)] = (a - b) / h;
            }
        }
        let jt = jac.transpose();
        let jtj = &jt * &jac;
        let g = &jt * DVector::from_column_slice(&res);
        let mut improved = false;
        for _ in 0..30 {
            let mut a = jtj.clone();
            for k in 0..n {
                a[(k, k)] += mu * jtj[(k, k)].max(1e-12);
            }
            let Some(step) = a.cholesky().map(|ch| ch.solve(&(-&g))) else {
                mu *= 10.0;
                continue;
            };
            let t2: Vec<f64> = th.iter().zip(step.iter()).map(|(a, b)| a + b).collect();
            if let Some(r2) = r(&t2) {
                let c2 = cost(&r2);
                if c2.is_finite() && c2 < c {
                    let rel = step.norm() / (DVector::from_column_slice(&th).norm() + 1e-12);
                    th = t2;
                    res = r2;
                    let dc = (c - c2) / c.max(1e-300);
                    c = c2;
                    mu = (mu * 0.3).max(1e-12);
                    improved = true;
                    if rel < 1e-10 || dc < 1e-10 {
                        return Some((th, c));
                    }
                    break;
                }
            }
            mu *= 10.0;
        }
        if !improved {
            break;
        }
    }
    Some((th, c))
}

/// One structure fitted to `data`: `n` poles, `m` zeros, the delay started at `tau0`.
struct Fitted {
    shape: Shape,
    theta: Vec<f64>,
    w0: f64,
    delay: f64,
}

impl Fitted {
    fn response(&self, hz: f64) -> Complex64 {
        let s = Complex64::new(0.0, TAU * hz / self.w0);
        let g = self.shape.eval(&self.theta, s);
        if self.shape.free_delay {
            g
        } else {
            g * Complex64::new(0.0, -TAU * hz * self.delay).exp()
        }
    }

    fn relative_errors(&self, data: &FitData) -> Vec<f64> {
        data.hz
            .iter()
            .zip(&data.response)
            .map(|(&f, g)| (self.response(f) / g - 1.0).norm())
            .collect()
    }

    fn delay_s(&self) -> f64 {
        if self.shape.free_delay {
            let d = *self.theta.last().unwrap_or(&0.0);
            d * d / self.w0
        } else {
            self.delay
        }
    }

    /// Poles and zeros in rad/s, and the gain of the ZPK form.
    fn zpk(&self) -> (Vec<Complex64>, Vec<Complex64>, f64) {
        let sh = &self.shape;
        let th = &self.theta;
        let w0 = self.w0;
        let mut poles = Vec::new();
        let mut zeros = Vec::new();
        let mut i = 1;
        let pair = |w: f64, z: f64| -> [Complex64; 2] {
            let re = -z * w;
            let disc = z * z - 1.0;
            if disc < 0.0 {
                let im = w * (-disc).sqrt();
                [Complex64::new(re, im), Complex64::new(re, -im)]
            } else {
                let d = w * disc.sqrt();
                [Complex64::new(re + d, 0.0), Complex64::new(re - d, 0.0)]
            }
        };
        for _ in 0..sh.real_poles {
            poles.push(Complex64::new(-th[i].exp() * w0, 0.0));
            i += 1;
        }
        for _ in 0..sh.pole_pairs {
            poles.extend(pair(th[i].exp() * w0, th[i + 1].exp()));
            i += 2;
        }
        for _ in 0..sh.real_zeros {
            zeros.push(Complex64::new(th[i] * w0, 0.0));
            i += 1;
        }
        for _ in 0..sh.zero_pairs {
            zeros.extend(pair(th[i].exp() * w0, th[i + 1]));
            i += 2;
        }
        poles.extend(std::iter::repeat_n(
            Complex64::new(0.0, 0.0),
            sh.integrators,
        ));
        // G = K' Π(s̃ - z̃)/(s̃^q Π(s̃ - p̃)) with s̃ = s/ω₀: K = K' ω₀^(n + q - m)
        let excess = poles.len() as i32 - zeros.len() as i32;
        (zeros, poles, th[0] * w0.powi(excess))
    }
}

/// The starts of one structure (`sn`: the lines' `jω/ω₀`): the poles by vector fitting and by Sanathanan-Koerner
/// iterations (unstable ones reflected) of the rational part, each with the numerator by least
/// squares.
#[allow(clippy::too_many_arguments)]
fn starts(
    data: &FitData,
    sn: &[Complex64],
    weights: &[f64],
    n: usize,
    m: usize,
    q: usize,
    tau0: f64,
    free_delay: bool,
    w0: f64,
) -> Vec<(Shape, Vec<f64>)> {
    // rational part in the normalized variable: R = G s̃^q e^{sτ}
    let r: Vec<Complex64> = data
        .response
        .iter()
        .zip(sn)
        .map(|(g, s)| g * s.powi(q as i32) * (s * (tau0 * w0)).exp())
        .collect();
    let w: Vec<f64> = weights.iter().zip(&r).map(|(w, r)| w / r.norm()).collect();
    let samples: Vec<FrequencyResponse<f64>> = sn
        .iter()
        .zip(&r)
        .map(|(s, r)| FrequencyResponse {
            omega: s.im,
            value: nalgebra::Complex::new(r.re, r.im),
        })
        .collect();
    let stable = |p: &Complex64| Complex64::new(-p.re.abs().max(1e-6 * p.norm().max(1e-6)), p.im);
    let mut pole_sets: Vec<Vec<Complex64>> = Vec::new();
    if n == 0 {
        pole_sets.push(Vec::new());
    } else {
        if let Ok(vf) = identify_weighted(
            &samples,
            &w,
            n,
            &VectorFittingOptions {
                max_iter: 30,
                fit_d: true,
                ..VectorFittingOptions::default()
            },
        ) {
            pole_sets.push(
                vf.poles
                    .iter()
                    .map(|p| stable(&Complex64::new(p.re, p.im)))
                    .collect(),
            );
        }
        if let Ok(sk) = sanathanan_koerner_weighted(
            &samples,
            &w,
            n,
            m.min(n),
            &SanathananKoernerOptions::default(),
        ) && let Ok(roots) =
            crate::poly::Poly::from_descending(&sk.transfer_function.denominator.0).roots()
            && roots.len() == n
        {
            pole_sets.push(roots.iter().map(stable).collect());
        }
    }
    pole_sets
        .into_iter()
        .filter_map(|poles| numerator_start(sn, &r, &w, &poles, n, m, q, tau0, free_delay, w0))
        .collect()
}

/// The parameters of a start with the poles `poles` (normalized) and the numerator of degree `m`
/// by weighted least squares.
#[allow(clippy::too_many_arguments)]
fn numerator_start(
    sn: &[Complex64],
    r: &[Complex64],
    w: &[f64],
    poles: &[Complex64],
    n: usize,
    m: usize,
    q: usize,
    tau0: f64,
    free_delay: bool,
    w0: f64,
) -> Option<(Shape, Vec<f64>)> {
    let rows = 2 * r.len();
    let mut a = DMatrix::<f64>::zeros(rows, m + 1);
    let mut b = DVector::<f64>::zeros(rows);
    for (k, (s, rk)) in sn.iter().zip(r).enumerate() {
        let den: Complex64 = poles.iter().map(|p| s - p).product();
        for j in 0..=m {
            let v = s.powi(j as i32) / den * w[k];
            a[(2 * k, j)] = v.re;
            a[(2 * k + 1, j)] = v.im;
        }
        b[2 * k] = rk.re * w[k];
        b[2 * k + 1] = rk.im * w[k];
    }
    let coeffs = a.svd(true, true).solve(&b, 1e-14).ok()?;
    if coeffs[m] == 0.0 || !coeffs.iter().all(|c| c.is_finite()) {
        return None;
    }
    let num = crate::poly::Poly::new(coeffs.iter().copied().collect());
    let zeros = if m == 0 {
        Vec::new()
    } else {
        num.roots().ok()?
    };
    let split = |v: &[Complex64]| -> (Vec<f64>, Vec<(f64, f64)>) {
        let mut reals = Vec::new();
        let mut pairs = Vec::new();
        for z in v {
            if z.im.abs() <= 1e-9 * z.norm().max(1e-300) {
                reals.push(z.re);
            } else if z.im > 0.0 {
                let w = z.norm();
                pairs.push((w, -z.re / w));
            }
        }
        (reals, pairs)
    };
    let (rp, pp) = split(poles);
    let (rz, zp) = split(&zeros);
    if rp.len() + 2 * pp.len() != n || rz.len() + 2 * zp.len() != m {
        return None;
    }
    let shape = Shape {
        real_poles: rp.len(),
        pole_pairs: pp.len(),
        real_zeros: rz.len(),
        zero_pairs: zp.len(),
        integrators: q,
        free_delay,
    };
    let mut th = vec![coeffs[m]];
    th.extend(rp.iter().map(|p| (-p).max(1e-9).ln()));
    for (w, z) in &pp {
        th.push(w.ln());
        th.push(z.max(1e-6).ln());
    }
    th.extend(rz.iter().copied());
    for (w, z) in &zp {
        th.push(w.ln());
        th.push(*z);
    }
    if free_delay {
        th.push((tau0 * w0).max(0.0).sqrt());
    }
    Some((shape, th))
}

/// How a structure's delay is found.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Tau {
    /// Given \[s\].
    Fixed(f64),
    /// A free parameter `τ ≥ 0`.
    Free,
    /// The best whole number of samples of this period.
    Whole(f64),
}

/// One structure: integrators, poles besides them, zeros, the delay.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Structure {
    q: usize,
    n: usize,
    m: usize,
    tau: Tau,
}

impl Structure {
    fn parameters(&self) -> usize {
        1 + self.n + self.m + usize::from(self.tau == Tau::Free)
    }
}

/// The weighted relative residuals `(G_model/G - 1) w_k` of `th` on the lines `sn` (normalized)
/// against `target`, the inverse measured responses with the fixed delay taken out, weighted:
/// `target_k = w_k e^{-jω_k τ} / G_k` (see [`targets`]).
fn residuals(
    shape: &Shape,
    th: &[f64],
    sn: &[Complex64],
    target: &[Complex64],
    w: &[f64],
) -> Option<Vec<f64>> {
    let f = shape.factors(th);
    let mut out = Vec::with_capacity(2 * sn.len());
    for k in 0..sn.len() {
        let e = f.eval(sn[k].im) * target[k] - w[k];
        if !(e.re.is_finite() && e.im.is_finite()) {
            return None;
        }
        out.push(e.re);
        out.push(e.im);
    }
    Some(out)
}

/// The lines' targets of [`residuals`]: `w_k e^{-j 2π f_k τ} / G_k`, so that `(G_model
/// e^{-jωτ}/G_k - 1) w_k = G_model target_k - w_k`.
fn targets(data: &FitData, weights: &[f64], tau: f64) -> Vec<Complex64> {
    data.hz
        .iter()
        .zip(&data.response)
        .zip(weights)
        .map(|((&f, g), w)| *w * Complex64::new(0.0, -TAU * f * tau).exp() / g)
        .collect()
}

/// Fits one structure to `data` weighted by `weights`: the best of every start (poles by
/// vector fitting and by Sanathanan-Koerner, each delay start) after Levenberg-Marquardt.
fn fit_structure(data: &FitData, weights: &[f64], st: Structure, w0: f64) -> Option<Fitted> {
    let f_max = *data.hz.last()?;
    let delay_starts: Vec<f64> = match st.tau {
        Tau::Fixed(t) => vec![t],
        Tau::Free => [0.0, 0.3, 1.0, 2.0]
            .iter()
            .map(|k| k / (TAU * f_max))
            .collect(),
        Tau::Whole(ts) => (0..=MAX_DELAY_SAMPLES).map(|k| k as f64 * ts).collect(),
    };
    let free = st.tau == Tau::Free;
    let sn = normalized(&data.hz, w0);
    let mut best: Option<(f64, Fitted)> = None;
    for (tau0, (shape, th0)) in delay_starts.iter().flat_map(|&t| {
        starts(data, &sn, weights, st.n, st.m, st.q, t, free, w0)
            .into_iter()
            .map(move |s| (t, s))
    }) {
        let fixed_delay = if free { 0.0 } else { tau0 };
        let target = targets(data, weights, fixed_delay);
        let resid = |th: &[f64]| residuals(&shape, th, &sn, &target, weights);
        let Some((th, cost)) = levenberg_marquardt(th0, &resid, 200) else {
            continue;
        };
        if best.as_ref().is_none_or(|b| cost < b.0) {
            best = Some((
                cost,
                Fitted {
                    shape,
                    theta: th,
                    w0,
                    delay: fixed_delay,
                },
            ));
        }
    }
    best.map(|b| b.1)
}

fn normalized(hz: &[f64], w0: f64) -> Vec<Complex64> {
    hz.iter()
        .map(|f| Complex64::new(0.0, TAU * f / w0))
        .collect()
}

impl Fitted {
    /// The same structure refitted to `data` from this fit's parameters (the held-out folds).
    fn refit(&self, data: &FitData, weights: &[f64]) -> Option<Fitted> {
        let sn = normalized(&data.hz, self.w0);
        let target = targets(data, weights, self.delay);
        let resid = |th: &[f64]| residuals(&self.shape, th, &sn, &target, weights);
        let (theta, _) = levenberg_marquardt(self.theta.clone(), &resid, 100)?;
        Some(Fitted {
            shape: self.shape.clone(),
            theta,
            w0: self.w0,
            delay: self.delay,
        })
    }

    /// The relative error of each line when it is held out: the lines split into [`FOLDS`]
    /// folds (every `FOLDS`-th line), each fold predicted by the structure refitted on the
    /// others.
    fn holdout_errors(&self, data: &FitData, weights: &[f64]) -> Option<Vec<f64>> {
        let mut out = vec![f64::NAN; data.hz.len()];
        for j in 0..FOLDS {
            let train = data.subset(|i| i % FOLDS != j);
            let tw: Vec<f64> = (0..weights.len())
                .filter(|i| i % FOLDS != j)
                .map(|i| weights[i])
                .collect();
            let f = self.refit(&train, &tw)?;
            for i in (j..data.hz.len()).step_by(FOLDS) {
                out[i] = (f.response(data.hz[i]) / data.response[i] - 1.0).norm();
            }
        }
        out.iter().all(|e| e.is_finite()).then_some(out)
    }
}

/// The integrators the low-frequency lines show ([`Integrators::Auto`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct IntegratorEstimate {
    /// The slope of `log |G|` against `log f` over the lowest lines (`-q` for `q` integrators).
    pub slope: f64,
    /// Their mean phase \[°\], in (-180, 180].
    pub phase_deg: f64,
    /// The lines used (from the lowest up to 1.8 times its frequency, at least 4).
    pub lines: usize,
    /// The count decided: the slope rounded, checked against the phase (`q` integrators turn the
    /// phase by `-90 q`°, up to the sign of the gain).
    pub integrators: usize,
}

/// Decides the integrators from the lowest lines: the slope of `log |G|` rounded (clamped to
/// 0..=4), then moved by one where the phase, taken modulo 180° (the gain's sign is free),
/// disagrees by more than 45° and the neighbour count agrees with it.
pub fn estimate_integrators(data: &FitData) -> IntegratorEstimate {
    let f0 = data.hz[0];
    let k = data
        .hz
        .iter()
        .take_while(|&&f| f <= 1.8 * f0)
        .count()
        .max(4)
        .min(data.hz.len());
    let x: Vec<f64> = data.hz[..k].iter().map(|f| f.ln()).collect();
    let y: Vec<f64> = data.response[..k].iter().map(|g| g.norm().ln()).collect();
    let (mx, my) = (
        x.iter().sum::<f64>() / k as f64,
        y.iter().sum::<f64>() / k as f64,
    );
    let sxy: f64 = x.iter().zip(&y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    let slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    // the mean direction of the lowest lines' responses
    let mean: Complex64 = data.response[..k].iter().map(|g| g / g.norm()).sum();
    let phase_deg = mean.arg().to_degrees();
    // the distance of the phase from -90 q modulo 180
    let off = |q: usize| {
        let d = (phase_deg + 90.0 * q as f64).rem_euclid(180.0);
        d.min(180.0 - d)
    };
    let mut q = (-slope).round().clamp(0.0, 4.0) as usize;
    if off(q) > 45.0 {
        let near = [q.wrapping_sub(1), q + 1]
            .into_iter()
            .filter(|&c| c <= 4 && (c as f64 + slope).abs() < 1.0 && off(c) <= 45.0)
            .min_by(|&a, &b| off(a).total_cmp(&off(b)));
        if let Some(c) = near {
            q = c;
        }
    }
    IntegratorEstimate {
        slope,
        phase_deg,
        lines: k,
        integrators: q,
    }
}

impl FitData {
    /// The noise of each line relative to `|G|`: the spread over periods where measured (see
    /// [`FitData::weights`] for its floor), 0 otherwise.
    fn spread(&self) -> Vec<f64> {
        self.std_relative
            .clone()
            .unwrap_or_else(|| vec![0.0; self.hz.len()])
    }
}

/// Half-width, in lines, of the window over which a line's residual scatter is measured.
pub const SCATTER_HALF_WIDTH: usize = 8;

/// The residual scatter of each line: from the second differences `d_k = e_{k-1} - 2 e_k +
/// e_{k+1}` of the complex relative residuals `e` of a model (which cancel a residual that is
/// smooth over three lines, so a model's own misfit hardly counts), `σ_k² = median |d_j|² /
/// (6 ln 2)` over the lines within [`SCATTER_HALF_WIDTH`] of `k`: for independent residuals of
/// variance `σ²`, `|d|²` is exponential with mean `6σ²` and median `6σ² ln 2`.
pub fn residual_scatter(e: &[Complex64]) -> Vec<f64> {
    let n = e.len();
    if n < 3 {
        return vec![0.0; n];
    }
    let d2: Vec<f64> = (0..n)
        .map(|k| {
            let k = k.clamp(1, n - 2);
            (e[k - 1] - 2.0 * e[k] + e[k + 1]).norm_sqr()
        })
        .collect();
    (0..n)
        .map(|k| {
            let lo = k.saturating_sub(SCATTER_HALF_WIDTH);
            let hi = (k + SCATTER_HALF_WIDTH + 1).min(n);
            let mut w: Vec<f64> = d2[lo..hi].to_vec();
            w.sort_by(|a, b| a.total_cmp(b));
            (w[w.len() / 2] / (6.0 * std::f64::consts::LN_2)).sqrt()
        })
        .collect()
}

/// The weight of each line, `1/σ_k` with `σ_k` floored at a quarter of its median (and
/// `1e-6`), so that no quiet line dominates.
fn weights_of(sigma: &[f64]) -> Vec<f64> {
    let mut sorted = sigma.to_vec();
    sorted.sort_by(|a, b| a.total_cmp(b));
    let floor = (0.25 * sorted[sorted.len() / 2]).max(1e-6);
    sigma.iter().map(|v| 1.0 / v.max(floor)).collect()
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

/// The roots of a model, poles first, each by frequency.
fn roots_of(
    zeros: &[Complex64],
    poles: &[Complex64],
    band: (f64, f64),
    measured: (f64, f64),
) -> Vec<Root> {
    let mut out = Vec::new();
    for (is_pole, v) in [(true, poles), (false, zeros)] {
        let mut these: Vec<Root> = v
            .iter()
            .filter(|z| z.im >= 0.0)
            .map(|z| {
                let hz = z.norm() / TAU;
                let real = z.im == 0.0;
                let kind = match (is_pole, real, z.norm() == 0.0) {
                    (true, _, true) => "integrator",
                    (true, true, _) => "real_pole",
                    (true, false, _) => "complex_pole",
                    (false, true, _) => "real_zero",
                    (false, false, _) => "complex_zero",
                };
                Root {
                    kind,
                    hz,
                    zeta: if hz == 0.0 { 0.0 } else { -z.re / z.norm() },
                    s: [z.re, z.im],
                    in_band: hz == 0.0 || (band.0..=band.1).contains(&hz),
                    measured: (measured.0..=measured.1).contains(&hz),
                }
            })
            .collect();
        these.sort_by(|a, b| a.hz.total_cmp(&b.hz));
        out.extend(these);
    }
    out
}

/// Why a model is implausible, or `None`: a root other than an integrator outside `band`
/// \[Hz\], a pole and a zero (or two poles) within [`MIN_ROOT_SEPARATION`] of each other
/// relative to the larger modulus.
fn implausible(zeros: &[Complex64], poles: &[Complex64], band: (f64, f64)) -> Option<String> {
    let free: Vec<Complex64> = poles.iter().copied().filter(|p| p.norm() > 0.0).collect();
    for (what, v) in [("pole", &free), ("zero", &zeros.to_vec())] {
        if let Some(z) = v
            .iter()
            .find(|z| !(band.0..=band.1).contains(&(z.norm() / TAU)))
        {
            return Some(format!(
                "a {what} at {} lies outside the band {}-{} Hz",
                root_text(*z),
                sig(band.0),
                sig(band.1)
            ));
        }
    }
    let close =
        |a: Complex64, b: Complex64| (a - b).norm() < MIN_ROOT_SEPARATION * a.norm().max(b.norm());
    for (i, p) in free.iter().enumerate() {
        if let Some(z) = zeros.iter().find(|z| close(*p, **z)) {
            return Some(format!(
                "the pole at {} and the zero at {} are within {:.0} % of each other",
                root_text(*p),
                root_text(*z),
                100.0 * MIN_ROOT_SEPARATION
            ));
        }
        if let Some(o) = free[i + 1..]
            .iter()
            .find(|o| close(*p, **o) && (o.im != -p.im || p.im == 0.0))
        {
            return Some(format!(
                "the poles at {} and {} are within {:.0} % of each other",
                root_text(*p),
                root_text(*o),
                100.0 * MIN_ROOT_SEPARATION
            ));
        }
    }
    None
}

/// Why the roots below the lowest line `f_lo` \[Hz\] are more than a rigid body's, or `None`:
/// any zero or complex pole there, or more real poles than `viscous` (the real poles that stand
/// for the integrators the model has fewer of than the lowest lines show).
fn below_the_lines(
    zeros: &[Complex64],
    poles: &[Complex64],
    f_lo: f64,
    viscous: usize,
) -> Option<String> {
    let below = |z: &&Complex64| z.norm() > 0.0 && z.norm() / TAU < f_lo;
    if let Some(z) = zeros.iter().find(below) {
        return Some(format!(
            "a zero at {} lies below the lowest line ({} Hz), where the data show only the rigid body",
            root_text(*z),
            sig(f_lo)
        ));
    }
    if let Some(p) = poles.iter().filter(below).find(|p| p.im != 0.0) {
        return Some(format!(
            "a complex pole at {} lies below the lowest line ({} Hz), where the data show only the rigid body",
            root_text(*p),
            sig(f_lo)
        ));
    }
    let real = poles.iter().filter(below).count();
    (real > viscous).then(|| {
        format!(
            "{real} real pole(s) lie below the lowest line ({} Hz), where the rigid body has {viscous}",
            sig(f_lo)
        )
    })
}

/// A number to four significant digits.
fn sig(x: f64) -> String {
    format!("{}", format!("{x:.4e}").parse::<f64>().unwrap_or(x))
}

/// A root as `f Hz (re±im j rad/s)`.
fn root_text(z: Complex64) -> String {
    let hz = z.norm() / TAU;
    if z.im == 0.0 {
        format!("{} Hz ({} rad/s)", sig(hz), sig(z.re))
    } else {
        format!("{} Hz ({}±{}j rad/s)", sig(hz), sig(z.re), sig(z.im.abs()))
    }
}

/// One structure's outcome in the search.
struct Scored {
    st: Structure,
    fitted: Option<Fitted>,
    in_sample: Option<f64>,
    holdout: Option<f64>,
    holdout_errors: Option<Vec<f64>>,
    rejected: Option<String>,
}

/// Fits a model to `data`: see the module documentation. Refused with the reason where the data
/// cannot be fitted (too few lines, bad values) or the settings are out of range; a fit that
/// fails numerically for the structure asked is an internal error.
pub fn fit(data: &FitData, opts: &FitOptions) -> Result<Fit, IdentError> {
    opts.check()?;
    data.check()?;
    let f_lo = data.hz[0];
    let f_hi = *data.hz.last().unwrap_or(&f_lo);
    let band = opts.band.unwrap_or((f_lo / BAND_BELOW, f_hi * BAND_ABOVE));
    let measured_band = (f_lo, f_hi);
    let w0 = TAU * (f_lo * f_hi).sqrt();
    let lines = data.hz.len();
    let estimate = estimate_integrators(data);
    let qs: Vec<usize> = match opts.integrators {
        Integrators::Count(q) => vec![q],
        Integrators::Auto => {
            let q = estimate.integrators;
            if q >= 1 { vec![q, q - 1] } else { vec![0] }
        }
    };
    let taus: Vec<Tau> = match opts.delay {
        DelayChoice::Fixed(t) => vec![Tau::Fixed(t)],
        DelayChoice::Fitted => vec![Tau::Free],
        DelayChoice::Auto => vec![Tau::Fixed(0.0), Tau::Free],
        DelayChoice::WholeSamples(ts) => vec![Tau::Whole(ts)],
    };
    let ns: Vec<usize> = match opts.order {
        Order::Poles(n) if n > 24 => {
            return Err(IdentError::InvalidArgument(format!(
                "{n} poles: at most 24"
            )));
        }
        Order::Poles(n) => vec![n],
        Order::Auto => (1..=opts.max_poles).collect(),
    };
    let mut structures = Vec::new();
    for &q in &qs {
        for &n in &ns {
            // the viscous rigid body: one integrator fewer takes a real pole among its poles
            if q + 1 < qs[0] + 1 && n == 0 {
                continue;
            }
            let zs: Vec<usize> = match opts.zeros {
                Some(m) => vec![m],
                None => (0..=n).filter(|&m| m < n + q).collect(),
            };
            for m in zs {
                for &tau in &taus {
                    structures.push(Structure { q, n, m, tau });
                }
            }
        }
    }
    if let [st] = structures[..]
        && 2 * lines <= st.parameters() + 1
    {
        return Err(IdentError::Data(format!(
            "{lines} lines are too few for {} poles and {} zeros ({} parameters)",
            st.n,
            st.m,
            st.parameters()
        )));
    }
    // every fold's training lines must outnumber the parameters
    let train_lines = lines - lines.div_ceil(FOLDS);
    structures.retain(|st| 2 * train_lines > st.parameters() + 1);
    if structures.is_empty() {
        return Err(IdentError::Data(format!(
            "{lines} lines are too few for any structure asked"
        )));
    }
    // the weights: the spread over periods, then (Total) the scatter of a pilot fit's residuals
    let spread = data.spread();
    let spread_weights = match (&data.std_relative, opts.weighting) {
        (None, _) | (_, Weighting::Uniform) => vec![1.0; lines],
        (Some(_), _) => weights_of(&spread),
    };
    let (weights, sigma) = if opts.weighting == Weighting::Total {
        let pilot = [(4, 2), (2, 0), (1, 0)].iter().find_map(|&(n, m)| {
            fit_structure(
                data,
                &spread_weights,
                Structure {
                    q: qs[0],
                    n,
                    m,
                    tau: Tau::Free,
                },
                w0,
            )
        });
        match pilot {
            Some(p) => {
                let e: Vec<Complex64> = data
                    .hz
                    .iter()
                    .zip(&data.response)
                    .map(|(&f, g)| p.response(f) / g - 1.0)
                    .collect();
                let sigma: Vec<f64> = residual_scatter(&e)
                    .iter()
                    .zip(&spread)
                    .map(|(a, b)| a.max(*b))
                    .collect();
                (weights_of(&sigma), sigma)
            }
            None => (spread_weights, spread.clone()),
        }
    } else {
        (spread_weights, spread.clone())
    };
    let search = structures.len() > 1;
    let scored: Vec<Scored> = structures
        .par_iter()
        .map(|&st| {
            let Some(mut f) = fit_structure(data, &weights, st, w0) else {
                return Scored {
                    st,
                    fitted: None,
                    in_sample: None,
                    holdout: None,
                    holdout_errors: None,
                    rejected: Some("the fit failed (vector fitting or refinement)".into()),
                };
            };
            f.integrators_at_origin(f_lo);
            let (zeros, poles, _) = f.zpk();
            let mut rejected = implausible(&zeros, &poles, band);
            // a pole gone to the origin under `auto`: more integrators than the lowest lines show
            if opts.integrators == Integrators::Auto
                && rejected.is_none()
                && f.shape.integrators > qs[0]
            {
                rejected = Some(format!(
                    "a real pole went to the origin: {} integrators where the lowest lines show {}",
                    f.shape.integrators, qs[0]
                ));
            }
            // below the lowest line the data show only the rigid body: its integrators, and
            // the viscous body's one real pole where it has one integrator fewer
            if opts.integrators == Integrators::Auto && rejected.is_none() {
                rejected =
                    below_the_lines(&zeros, &poles, f_lo, qs[0] - f.shape.integrators.min(qs[0]));
            }
            let in_sample = Some(median(&f.relative_errors(data)));
            // the held-out error of a rejected candidate is not needed where there is a choice
            let holdout_errors = if rejected.is_some() && search {
                None
            } else {
                f.holdout_errors(data, &weights)
            };
            Scored {
                st,
                fitted: Some(f),
                in_sample,
                holdout: holdout_errors.as_deref().map(median),
                holdout_errors,
                rejected,
            }
        })
        .collect();
    let candidates: Vec<Candidate> = scored
        .iter()
        .map(|s| Candidate {
            poles: s.st.n,
            zeros: s.st.m,
            integrators: s.st.q,
            delay: s.st.tau != Tau::Fixed(0.0),
            parameters: s.st.parameters(),
            validation_median: s.holdout,
            in_sample_median: s.in_sample,
            plausible: s.fitted.is_some() && s.rejected.is_none(),
            rejected: s.rejected.clone(),
        })
        .collect();
    let (chosen, criterion) = if !search {
        let s = &scored[0];
        if s.fitted.is_none() {
            return Err(IdentError::Internal(format!(
                "the fit of {} poles and {} zeros failed (vector fitting or refinement)",
                s.st.n, s.st.m
            )));
        }
        (0, "the structure asked for".to_string())
    } else {
        let ok: Vec<usize> = (0..scored.len())
            .filter(|&i| scored[i].rejected.is_none() && scored[i].holdout.is_some())
            .collect();
        if ok.is_empty() {
            let why: Vec<String> = scored
                .iter()
                .filter_map(|s| {
                    s.rejected.as_ref().map(|r| {
                        format!(
                            "{} integrator(s), {} poles, {} zeros: {r}",
                            s.st.q, s.st.n, s.st.m
                        )
                    })
                })
                .take(6)
                .collect();
            return Err(IdentError::Data(format!(
                "no plausible model among the {} structures tried (every root but the integrators within {}-{} Hz, no two within {:.0} %); for example {}",
                scored.len(),
                sig(band.0),
                sig(band.1),
                100.0 * MIN_ROOT_SEPARATION,
                why.join("; ")
            )));
        }
        // every structure in `ok` has its held-out errors and their median
        let score = |i: usize| scored[i].holdout.unwrap_or(f64::INFINITY);
        let best = ok
            .iter()
            .copied()
            .min_by(|&a, &b| score(a).total_cmp(&score(b)))
            .unwrap_or(ok[0]);
        let best_errors = scored[best].holdout_errors.as_deref().unwrap_or(&[]);
        let pick = ok
            .iter()
            .copied()
            .filter(|&i| {
                let e = scored[i].holdout_errors.as_deref().unwrap_or(&[]);
                score(i) - score(best) <= standard_error_of_difference(e, best_errors)
            })
            .min_by(|&a, &b| {
                scored[a]
                    .st
                    .parameters()
                    .cmp(&scored[b].st.parameters())
                    .then(score(a).total_cmp(&score(b)))
            })
            .unwrap_or(best);
        (
            pick,
            format!(
                "the plausible structure with the fewest parameters whose median relative error on held-out lines ({FOLDS}-fold: every {FOLDS}th line held out in turn) is within one standard error of the best's ({})",
                sig(scored[best].holdout.unwrap_or(f64::NAN))
            ),
        )
    };
    let s = &scored[chosen];
    let f = s
        .fitted
        .as_ref()
        .ok_or_else(|| IdentError::Internal("the chosen structure has no fit".into()))?;
    let rel = f.relative_errors(data);
    let (zeros, poles, gain) = f.zpk();
    let q = poles.iter().filter(|p| p.norm() == 0.0).count();
    let mut notes = Vec::new();
    if q > s.st.q {
        notes.push(format!(
            "{} real pole(s) fell below {AT_THE_ORIGIN} of the lowest line, where they act as integrators: counted as {q} integrator(s)",
            q - s.st.q
        ));
    }
    if let Some(r) = &s.rejected {
        notes.push(format!("not a plausible model: {r}"));
    }
    let roots = roots_of(&zeros, &poles, band, measured_band);
    for r in roots
        .iter()
        .filter(|r| r.kind != "integrator" && !r.measured)
    {
        notes.push(format!(
            "the {} at {} lies outside the measured lines ({}-{} Hz): the data determine it less well",
            r.kind.replace('_', " "),
            root_text(Complex64::new(r.s[0], r.s[1])),
            sig(f_lo),
            sig(f_hi)
        ));
    }
    let mode = |v: &[Complex64]| -> Vec<Mode> {
        let mut out: Vec<Mode> = v
            .iter()
            .filter(|z| z.im > 0.0)
            .map(|z| Mode {
                hz: z.norm() / TAU,
                zeta: -z.re / z.norm(),
            })
            .collect();
        out.sort_by(|a, b| a.hz.total_cmp(&b.hz));
        out
    };
    let pairs = |v: &[Complex64]| v.iter().map(|z| [z.re, z.im]).collect::<Vec<_>>();
    let holdout = match s.holdout {
        Some(h) => Some(h),
        None => f.holdout_errors(data, &weights).map(|e| median(&e)),
    };
    let uncertainty = uncertainty_of(&data.hz, &rel, &spread);
    Ok(Fit {
        resonances: mode(&poles),
        antiresonances: mode(&zeros),
        unstable_zeros: pairs(
            &zeros
                .iter()
                .copied()
                .filter(|z| z.re > 0.0)
                .collect::<Vec<_>>(),
        ),
        relative_degree: poles.len() - zeros.len().min(poles.len()),
        integrators: q,
        model: FittedModel {
            zeros: pairs(&zeros),
            poles: pairs(&poles),
            gain,
            delay: f.delay_s(),
            roots,
        },
        fit: errors_of(&rel),
        holdout_median_relative_error: holdout,
        relative_errors: rel,
        noise: sigma,
        band,
        integrator_estimate: estimate,
        weighting: opts.weighting,
        uncertainty,
        candidates: if search { candidates } else { Vec::new() },
        criterion,
        notes,
    })
}

/// One point of the model's uncertainty bound `W(f)` ([`uncertainty_of`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct UncertaintyPoint {
    /// Frequency \[Hz\].
    pub hz: f64,
    /// The bound on `|P/P_model - 1|` there.
    pub relative: f64,
}

/// The quantile of the per-line bounds that `W(f)` states.
pub const UNCERTAINTY_QUANTILE: f64 = 0.9;

/// `sqrt(ln 10)`: the 90th percentile of the magnitude of a complex Gaussian of unit RMS (its
/// magnitude is Rayleigh, `P(|n| > x) = exp(-x²)`).
const RAYLEIGH_90: f64 = 1.517_427_129_385_146_6;

/// The model's multiplicative uncertainty `W(f)`: a bound on the relative error
/// `|P/P_model - 1|` between the plant and the model over the measured band.
///
/// Per line `k` the plant's response is known up to the measurement's own noise: the measured
/// `G_k = P(jω_k)(1 + n_k)` with `n_k` of RMS `σ_k` (the spread of the mean over periods), so
/// `|P/P_model - 1| ≤ |e_k| + |n_k|` to first order, `e_k = P_model/G_k - 1`. The line's bound
/// is `b_k = |e_k| + 1.52 σ_k` (`1.52 σ` is the 90th percentile of `|n_k|`); the nonlinear
/// distortion is in `e_k`, as it is in what the plant does that the model does not. `W` is
/// given on a grid log-spaced over the measured lines (a point per fifth of an octave, at least
/// 4): at each point, the [`UNCERTAINTY_QUANTILE`] of the bounds of the lines within one grid
/// step of it; between points it is read linearly in `log f`, beyond the ends it is the end's
/// value.
pub fn uncertainty_of(hz: &[f64], rel: &[f64], sigma: &[f64]) -> Vec<UncertaintyPoint> {
    let (lo, hi) = (hz[0], hz[hz.len() - 1]);
    let octaves = (hi / lo).log2();
    let points = ((5.0 * octaves).ceil() as usize + 1).max(4);
    let step = (hi / lo).ln() / (points - 1) as f64;
    let b: Vec<f64> = rel
        .iter()
        .zip(sigma)
        .map(|(e, s)| e + RAYLEIGH_90 * s)
        .collect();
    (0..points)
        .map(|j| {
            let f = lo * (step * j as f64).exp();
            let mut near: Vec<f64> = hz
                .iter()
                .zip(&b)
                .filter(|(h, _)| (h.ln() - f.ln()).abs() <= step * (1.0 + 1e-9))
                .map(|(_, v)| *v)
                .collect();
            if near.is_empty() {
                // the nearest line
                let k = (0..hz.len())
                    .min_by(|&a, &c| {
                        (hz[a].ln() - f.ln())
                            .abs()
                            .total_cmp(&(hz[c].ln() - f.ln()).abs())
                    })
                    .unwrap_or(0);
                near.push(b[k]);
            }
            near.sort_by(|a, c| a.total_cmp(c));
            UncertaintyPoint {
                hz: f,
                relative: quantile(&near, UNCERTAINTY_QUANTILE),
            }
        })
        .collect()
}

impl Fitted {
    /// Counts as integrators the real poles below [`AT_THE_ORIGIN`] of the lowest line
    /// `f_lo` \[Hz\], where they act as integrators on every line.
    fn integrators_at_origin(&mut self, f_lo: f64) {
        let limit = AT_THE_ORIGIN * TAU * f_lo / self.w0;
        let mut k = 0;
        while k < self.shape.real_poles {
            if self.theta[1 + k].exp() < limit {
                self.theta.remove(1 + k);
                self.shape.real_poles -= 1;
                self.shape.integrators += 1;
            } else {
                k += 1;
            }
        }
    }
}

/// Resamples of the bootstrap that compares two structures' held-out errors (the module docs).
pub const BOOTSTRAP_RESAMPLES: usize = 200;

/// The bootstrap standard error of `median(a) - median(b)` for errors paired by line
/// ([`BOOTSTRAP_RESAMPLES`] resamples of the lines, from a fixed seed: the same data give the
/// same choice).
fn standard_error_of_difference(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    if n == 0 {
        return 0.0;
    }
    let mut state = 0x2545_f491_4f6c_dd1d_u64;
    let mut next = || {
        state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) % n as u64) as usize
    };
    let (mut ra, mut rb) = (vec![0.0; n], vec![0.0; n]);
    let d: Vec<f64> = (0..BOOTSTRAP_RESAMPLES)
        .map(|_| {
            for k in 0..n {
                let i = next();
                ra[k] = a[i];
                rb[k] = b[i];
            }
            median(&ra) - median(&rb)
        })
        .collect();
    let mean = d.iter().sum::<f64>() / d.len() as f64;
    (d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (d.len() - 1) as f64).sqrt()
}

impl FitData {
    /// A measured FRF from a file: the CSV of `nmp frf --out` (columns `hz`, `re`, `im`, and the
    /// noise as `std_mean_relative` or else `std_relative`, optional), or its JSON (`nmp frf
    /// --json`: `lines[]` with the same keys). The noise only weights the lines against each
    /// other, so either column serves.
    pub fn from_path(path: &std::path::Path) -> Result<Self, IdentError> {
        let shown = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| IdentError::Data(format!("cannot read '{shown}': {e}")))?;
        let json = path
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| e.eq_ignore_ascii_case("json"));
        let data = if json {
            Self::from_json_str(&text, &shown)?
        } else {
            Self::from_csv_str(&text, &shown)?
        };
        data.check()?;
        Ok(data)
    }

    /// The CSV form of [`FitData::from_path`].
    pub fn from_csv_str(text: &str, source: &str) -> Result<Self, IdentError> {
        let rec = super::frf::Record::from_csv_str(text, source)?;
        let noise = rec
            .column("std_mean_relative")
            .or_else(|_| rec.column("std_relative"))
            .ok()
            .map(<[f64]>::to_vec);
        Ok(Self {
            hz: rec.column("hz")?.to_vec(),
            response: rec
                .column("re")?
                .iter()
                .zip(rec.column("im")?)
                .map(|(&re, &im)| Complex64::new(re, im))
                .collect(),
            std_relative: noise,
        })
    }

    /// The JSON form of [`FitData::from_path`].
    pub fn from_json_str(text: &str, source: &str) -> Result<Self, IdentError> {
        let v: serde_json::Value = serde_json::from_str(text)
            .map_err(|e| IdentError::Data(format!("{source}: not JSON: {e}")))?;
        let lines = v["lines"].as_array().ok_or_else(|| {
            IdentError::Data(format!("{source}: no 'lines' array (the JSON of nmp frf)"))
        })?;
        let num = |l: &serde_json::Value, k: &str, i: usize| {
            l[k].as_f64().ok_or_else(|| {
                IdentError::Data(format!("{source}: lines[{i}] has no number '{k}'"))
            })
        };
        let mut data = Self {
            hz: Vec::new(),
            response: Vec::new(),
            std_relative: Some(Vec::new()),
        };
        for (i, l) in lines.iter().enumerate() {
            data.hz.push(num(l, "hz", i)?);
            data.response
                .push(Complex64::new(num(l, "re", i)?, num(l, "im", i)?));
            let s = l["std_mean_relative"]
                .as_f64()
                .or_else(|| l["std_relative"].as_f64());
            match (&mut data.std_relative, s) {
                (Some(v), Some(s)) => v.push(s),
                (opt, _) => *opt = None,
            }
        }
        Ok(data)
    }
}

impl Fit {
    /// The model as a plant file ([`crate::plants`]'s ZPK form), with the units named.
    pub fn plant_toml(&self, name: &str, description: &str, input: &str, output: &str) -> String {
        let roots = |v: &[[f64; 2]]| -> String {
            v.iter()
                .map(|z| {
                    if z[1] == 0.0 {
                        format!("{:e}", z[0])
                    } else {
                        format!("[{:e}, {:e}]", z[0], z[1])
                    }
                })
                .collect::<Vec<_>>()
                .join(", ")
        };
        let q = |s: &str| s.replace('\\', "\\\\").replace('"', "\\\"");
        let mut t = format!(
            "# fitted by nmp fit: median relative error {:.4}, 90th percentile {:.4}\nname = \"{}\"\ndescription = \"{}\"\nzeros = [{}]\npoles = [{}]\ngain = {:e}\n",
            self.fit.median_relative_error,
            self.fit.p90_relative_error,
            q(name),
            q(description),
            roots(&self.model.zeros),
            roots(&self.model.poles),
            self.model.gain
        );
        if self.model.delay > 0.0 {
            t.push_str(&format!("delay = {:e}\n", self.model.delay));
        }
        t.push_str(&format!(
            "\n[units]\ninput = \"{}\"\noutput = \"{}\"\n",
            q(input),
            q(output)
        ));
        if !self.uncertainty.is_empty() {
            let list = |v: Vec<f64>| {
                v.iter()
                    .map(|x| format!("{x:e}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            t.push_str(&format!(
                "\n# the model's uncertainty: the {}th percentile of |P/P_model - 1| over the measured lines\n[uncertainty]\nhz = [{}]\nrelative = [{}]\n",
                (100.0 * UNCERTAINTY_QUANTILE).round(),
                list(self.uncertainty.iter().map(|p| p.hz).collect()),
                list(self.uncertainty.iter().map(|p| p.relative).collect())
            ));
        }
        t
    }
}

/// `nmp fit` / `nmp.fit`: a model fitted to a measured FRF ([`fit`]), from a file of `nmp frf
/// --out` / `--json` (`frf`) or from a measurement ([`super::frf::FrfRequest`]'s keys).
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
#[serde(default)]
pub struct FitRequest {
    /// A measured FRF: the CSV of `nmp frf --out` or the JSON of `nmp frf --json` (instead of
    /// `data`).
    pub frf: Option<std::path::PathBuf>,
    /// The measurement the FRF is computed from.
    #[serde(flatten)]
    pub data: super::frf::FrfRequest,
    /// Integrators (poles at the origin): `auto` (from the low-frequency slope and phase) or a
    /// count.
    pub integrators: String,
    /// Poles besides the integrators, or `auto` (chosen on held-out lines).
    pub order: String,
    /// Zeros (`None`: every count up to the poles is tried).
    pub zeros: Option<usize>,
    /// The largest number of poles `auto` tries.
    pub max_order: usize,
    /// Input delay: `auto` (fitted where the held-out lines ask for one), `fitted` (always
    /// fitted, >= 0), `samples` (fitted as whole samples of `ts`) or seconds (0: none).
    pub delay: String,
    /// Sampling period \[s\] of `delay = samples` (and at which the CLI's report shows the
    /// discrete zeros).
    pub ts: f64,
    /// The band `[from_hz, to_hz]` every root but the integrators must lie in (`None`: from
    /// 1/20 of the lowest line to 4 times the highest).
    pub band: Option<[f64; 2]>,
    /// How the lines are weighted: `total` (the spread over periods and the nonlinear
    /// distortion), `spread` or `uniform`.
    pub weights: String,
    /// A second measurement with the same columns (or a second FRF file, where `frf` is given)
    /// on which the chosen model is validated.
    pub validate: Option<std::path::PathBuf>,
}

impl Default for FitRequest {
    fn default() -> Self {
        let opts = FitOptions::default();
        FitRequest {
            frf: None,
            data: super::frf::FrfRequest::default(),
            integrators: "auto".into(),
            order: "auto".into(),
            zeros: opts.zeros,
            max_order: opts.max_poles,
            delay: "auto".into(),
            ts: super::request::DEFAULT_TS,
            band: None,
            weights: "total".into(),
            validate: None,
        }
    }
}

/// The result of a [`FitRequest`].
#[derive(Debug, Clone)]
pub struct FitStudy {
    /// The record (the `fit` contract).
    pub report: FitReport,
    /// The fit.
    pub fit: Fit,
    /// The lines fitted.
    pub data: FitData,
    /// The lines of the validation measurement, where one was given.
    pub validation: Option<FitData>,
    /// The model's name: the FRF file's stem, or `INPUT to OUTPUT`.
    pub name: String,
    /// The input's name (`u` from an FRF file).
    pub input: String,
    /// The output's name (`y` from an FRF file).
    pub output: String,
}

/// The fit's errors in the record: over every line, and held out.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FitSummary {
    /// Over every line.
    #[serde(flatten)]
    pub errors: FitErrors,
    /// The median relative error of the lines when held out ([`FOLDS`]-fold).
    pub holdout_median_relative_error: Option<f64>,
}

/// A band of frequencies.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Band {
    /// From \[Hz\].
    pub from_hz: f64,
    /// To \[Hz\].
    pub to_hz: f64,
}

/// The record of `nmp fit --json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FitReport {
    /// The model.
    pub model: FittedModel,
    /// Its errors over every line, and held out.
    pub fit: FitSummary,
    /// The chosen model's errors on the validation measurement's lines (`validate`).
    pub validation: Option<FitErrors>,
    /// The model's uncertainty `W(f)`: a bound on `|P/P_model - 1|` ([`uncertainty_of`]).
    pub uncertainty: Vec<UncertaintyPoint>,
    /// The quantile `W` states.
    pub uncertainty_quantile: f64,
    /// The band the roots were held to.
    pub band: Band,
    /// The measured lines' band.
    pub measured_band: Band,
    /// What the lowest lines say about the integrators.
    pub integrator_estimate: IntegratorEstimate,
    /// How the lines were weighted (`total`, `spread`, `uniform`).
    pub weights: &'static str,
    /// Complex pole pairs, by frequency.
    pub resonances: Vec<Mode>,
    /// Complex zero pairs, by frequency.
    pub antiresonances: Vec<Mode>,
    /// Poles less zeros.
    pub relative_degree: usize,
    /// Integrators.
    pub integrators: usize,
    /// Zeros in the right half plane `[re, im]` \[rad/s\].
    pub unstable_zeros: Vec<[f64; 2]>,
    /// The lines fitted.
    pub lines: usize,
    /// How the structure was chosen.
    pub criterion: String,
    /// The structures tried.
    pub candidates: Vec<Candidate>,
    /// What the data do not determine.
    pub notes: Vec<String>,
}

impl Weighting {
    /// Its name in the request.
    pub fn name(self) -> &'static str {
        match self {
            Weighting::Total => "total",
            Weighting::Spread => "spread",
            Weighting::Uniform => "uniform",
        }
    }
}

impl FitReport {
    /// The record of `f` fitted to `data`, validated on `validation` where given.
    pub fn new(f: &Fit, data: &FitData, validation: Option<&FitData>) -> Self {
        FitReport {
            model: f.model.clone(),
            fit: FitSummary {
                errors: f.fit,
                holdout_median_relative_error: f.holdout_median_relative_error,
            },
            validation: validation.map(|v| errors_of(&f.relative_errors_on(v))),
            uncertainty: f.uncertainty.clone(),
            uncertainty_quantile: UNCERTAINTY_QUANTILE,
            band: Band {
                from_hz: f.band.0,
                to_hz: f.band.1,
            },
            measured_band: Band {
                from_hz: data.hz[0],
                to_hz: data.hz[data.hz.len() - 1],
            },
            integrator_estimate: f.integrator_estimate,
            weights: f.weighting.name(),
            resonances: f.resonances.clone(),
            antiresonances: f.antiresonances.clone(),
            relative_degree: f.relative_degree,
            integrators: f.integrators,
            unstable_zeros: f.unstable_zeros.clone(),
            lines: data.hz.len(),
            criterion: f.criterion.clone(),
            candidates: f.candidates.clone(),
            notes: f.notes.clone(),
        }
    }
}

impl Fit {
    /// The model's relative error `|G_model/G - 1|` at each line of `data`.
    pub fn relative_errors_on(&self, data: &FitData) -> Vec<f64> {
        data.hz
            .iter()
            .zip(&data.response)
            .map(|(&f, g)| (self.response(f) / g - 1.0).norm())
            .collect()
    }
}

impl FitRequest {
    /// The settings of the fit, refused before any data is read: the integrators, the order,
    /// the delay, the sampling period, the weights, then [`FitOptions::check`].
    pub fn validate(&self) -> Result<FitOptions, IdentError> {
        let bad = |m: String| IdentError::InvalidArgument(m);
        let count = |key: &str, s: &str, what: &str| -> Result<Option<usize>, IdentError> {
            match s {
                "auto" => Ok(None),
                s => s.parse().map(Some).map_err(|_| {
                    bad(if s.parse::<f64>().is_ok_and(|v| v < 0.0) {
                        format!(
                            "`{key}` {s}: a negative number of {what}; give a count of {what} or 'auto'"
                        )
                    } else {
                        format!("`{key}` must be a number of {what} or 'auto', got '{s}'")
                    })
                }),
            }
        };
        let order = count("order", &self.order, "poles")?.map_or(Order::Auto, Order::Poles);
        let integrators = count("integrators", &self.integrators, "integrators")?
            .map_or(Integrators::Auto, Integrators::Count);
        let delay = match self.delay.as_str() {
            "auto" => DelayChoice::Auto,
            "fitted" => DelayChoice::Fitted,
            "samples" => DelayChoice::WholeSamples(self.ts),
            s => DelayChoice::Fixed(s.parse().map_err(|_| {
                bad(format!(
                    "`delay` must be seconds, 'auto', 'fitted' or 'samples', got '{s}'"
                ))
            })?),
        };
        if !(self.ts.is_finite() && self.ts > 0.0) {
            return Err(bad(format!(
                "`ts` must be a positive number of seconds, got {}",
                self.ts
            )));
        }
        if self.frf.is_some() && self.data.data.is_some() {
            return Err(bad(
                "give a measured FRF (`frf`) or a measurement (`data`), not both".into(),
            ));
        }
        let opts = FitOptions {
            integrators,
            order,
            zeros: self.zeros,
            delay,
            max_poles: self.max_order,
            band: self.band.map(|[a, b]| (a, b)),
            weighting: Weighting::parse(&self.weights)?,
        };
        opts.check()?;
        Ok(opts)
    }

    /// Checks the settings, reads the data and fits.
    pub fn run(&self) -> Result<FitStudy, IdentError> {
        let opts = self.validate()?;
        let (data, name, input, output) = match &self.frf {
            Some(p) => (
                FitData::from_path(p)?,
                p.file_stem()
                    .map_or("model".into(), |s| s.to_string_lossy().into_owned()),
                "u".to_string(),
                "y".to_string(),
            ),
            None => {
                let m = self.data.run()?;
                let name = format!("{} to {}", m.input, m.output);
                (FitData::from_frf(&m.frf), name, m.input, m.output)
            }
        };
        // the validation measurement is read (and refused) before the fit's time is spent
        let validation = match (&self.validate, &self.frf) {
            (None, _) => None,
            (Some(v), Some(_)) => Some(FitData::from_path(v)?),
            (Some(v), None) => {
                let req = super::frf::FrfRequest {
                    data: Some(v.clone()),
                    ..self.data.clone()
                };
                Some(FitData::from_frf(&req.run()?.frf))
            }
        };
        let f = fit(&data, &opts)?;
        let report = FitReport::new(&f, &data, validation.as_ref());
        if let (Some(v), Some(path)) = (&report.validation, &self.validate)
            && !(v.median_relative_error.is_finite() && v.max_relative_error.is_finite())
        {
            return Err(IdentError::Data(format!(
                "{}: the model's errors on the validation measurement (`validate`) are not finite (median {}, largest {}): its response is zero or not a number at some line",
                path.display(),
                v.median_relative_error,
                v.max_relative_error
            )));
        }
        Ok(FitStudy {
            report,
            fit: f,
            data,
            validation,
            name,
            input,
            output,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A given delay below zero is refused as one, before any data is looked at.
    #[test]
    fn a_negative_delay_is_refused_by_the_settings() {
        let opts = |delay| FitOptions {
            delay,
            ..FitOptions::default()
        };
        assert!(opts(DelayChoice::Fixed(0.0)).check().is_ok());
        assert!(opts(DelayChoice::Auto).check().is_ok());
        let e = opts(DelayChoice::Fixed(-1.0))
            .check()
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("a negative delay (-1 s)"), "{e}");
        let e = opts(DelayChoice::Fixed(f64::NAN))
            .check()
            .unwrap_err()
            .to_string();
        assert!(e.contains("finite"), "{e}");
        assert!(opts(DelayChoice::WholeSamples(-4e-4)).check().is_err());
        let too_many = FitOptions {
            integrators: Integrators::Count(5),
            ..FitOptions::default()
        };
        assert!(too_many.check().is_err());
    }

    /// A fit request refuses its settings before it reads any data, in the CLI's words, and
    /// one read from nothing is its default.
    #[test]
    fn a_fit_request_refuses_its_settings_first() {
        let r: FitRequest = serde_json::from_str("{}").unwrap();
        assert_eq!(r, FitRequest::default());
        let refusal = |r: FitRequest| r.run().unwrap_err().to_string();
        let e = refusal(FitRequest {
            order: "-2".into(),
            ..Default::default()
        });
        assert!(e.contains("a negative number of poles"), "{e}");
        let e = refusal(FitRequest {
            delay: "soon".into(),
            ..Default::default()
        });
        assert!(e.contains("`delay` must be seconds"), "{e}");
        let e = refusal(FitRequest {
            ts: 0.0,
            ..Default::default()
        });
        assert!(e.contains("`ts` must be a positive"), "{e}");
        // the settings pass; then the data is asked for
        assert!(refusal(FitRequest::default()).contains("`data`"));
    }
}
