//! A continuous-time model fitted to a measured frequency response (Section 2.6.2 fits the
//! stage's model to its FRF, Fig. 2.17): stable poles, free zeros (an unstable zero is allowed
//! and reported: it is what the feedforward methods are for), `q` integrators as asked and an
//! optional input delay,
//!
//! ```text
//! G(s) = K e^{-s τ} Π (s - z_i) / (s^q Π (s - p_j)),   Re p_j < 0.
//! ```
//!
//! Per structure (the number of poles `n` besides the integrators, of zeros `m`, a delay):
//!
//! 1. the start: the poles by vector fitting (`dsmc`'s relaxed-free VF, which reflects unstable
//!    poles into the left half plane) of the rational part `R = G s^q e^{sτ}` weighted by the
//!    noise, then the numerator of degree `m` by linear least squares with those poles;
//! 2. the refinement: Levenberg-Marquardt on the relative complex error `G_model/G - 1` of every
//!    line over its measured noise `σ_k` (the standard deviation of the mean FRF relative to
//!    `|G|`, [`super::frf::FrfLine::std_mean_relative`]), floored at a quarter of its median so
//!    that no single quiet line dominates: this is the maximum-likelihood fit of output noise.
//!    Poles are parameterized to stay stable (a real pole `-e^a`, a pair `s² + 2ζω s + ω²` with
//!    `ω = e^b`, `ζ = e^c`), zeros are free (a pair's `ζ` may be negative), the delay is
//!    `τ = d²/ω₀ ≥ 0`.
//!
//! The order, where asked for (`auto`), is chosen on held-out lines: every structure up to
//! [`FitOptions::max_poles`] poles is fitted on the even lines and scored by its median relative
//! error on the odd ones; of the structures within [`VALIDATION_MARGIN`] of the best score, the
//! one with the fewest parameters is refitted on every line. An information criterion does not
//! serve on real data: the nonlinear distortion of a measured rig is not noise, and the BIC of
//! `dsmc`'s SML estimator on the FdiTools record falls with every added pole up to the largest
//! order tried.
//!
//! Choices, measured on `../shared/data/fditools-multisine/multisine_a.csv` (`iq` to
//! `theta_load`, 240 lines): `dsmc`'s SML estimator (polynomial coefficients, no stability
//! constraint) reached a median relative error of 6-8 %, but put unstable real poles near 2 Hz
//! and 250 Hz into every candidate, which a model for feedforward cannot have; its vector
//! fitting keeps the poles stable and is the start here. The refinement is a dense
//! Levenberg-Marquardt written here (`levenberg_marquardt`): the crate `levenberg-marquardt`
//! 0.15 builds on nalgebra 0.34 (ours is 0.35, so a second nalgebra and conversions at the
//! seam) for a problem of at most a few dozen parameters and a few hundred residuals.

use super::frf::{Frf, IdentError};
use crate::lti::{Continuous, Zpk};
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

/// Structures within this factor of the best held-out median error count as equally good.
pub const VALIDATION_MARGIN: f64 = 1.3;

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

    /// The weight of each line: `1/σ_k`, `σ_k` floored at a quarter of the median (1 where not
    /// measured).
    fn weights(&self) -> Vec<f64> {
        match &self.std_relative {
            None => vec![1.0; self.hz.len()],
            Some(s) => {
                let mut sorted = s.clone();
                sorted.sort_by(|a, b| a.total_cmp(b));
                let floor = (0.25 * sorted[sorted.len() / 2]).max(1e-6);
                s.iter().map(|v| 1.0 / v.max(floor)).collect()
            }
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

/// The input delay: none, given, or fitted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DelayChoice {
    /// Given \[s\] (0: none).
    Fixed(f64),
    /// Fitted (`τ ≥ 0`).
    Auto,
    /// Fitted as a whole number of samples of this period \[s\] (0 to
    /// [`MAX_DELAY_SAMPLES`]), so that the feedforward designs advance the input by it exactly.
    WholeSamples(f64),
}

/// The largest delay [`DelayChoice::WholeSamples`] tries, in samples.
pub const MAX_DELAY_SAMPLES: usize = 6;

/// Settings of [`fit`].
#[derive(Debug, Clone, PartialEq)]
pub struct FitOptions {
    /// Integrators `q` (poles at the origin, fixed).
    pub integrators: usize,
    /// Poles besides the integrators.
    pub order: Order,
    /// Zeros (`None`: every count from 0 to the number of poles is tried, the model strictly
    /// proper).
    pub zeros: Option<usize>,
    /// The delay.
    pub delay: DelayChoice,
    /// The largest number of poles `auto` tries.
    pub max_poles: usize,
}

impl FitOptions {
    /// Refuses settings no fit takes, before any data is read: more than 4 integrators, a
    /// given delay that is negative or not finite, a delay in whole samples of a period that
    /// is not positive.
    pub fn check(&self) -> Result<(), IdentError> {
        let q = self.integrators;
        if q > 4 {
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
        Ok(())
    }
}

impl Default for FitOptions {
    fn default() -> Self {
        Self {
            integrators: 0,
            order: Order::Auto,
            zeros: None,
            delay: DelayChoice::Fixed(0.0),
            max_poles: 8,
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
    /// Free parameters.
    pub parameters: usize,
    /// Median relative error on the held-out (odd) lines, `None` where the fit failed.
    pub validation_median: Option<f64>,
}

/// The result of [`fit`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Fit {
    /// The model.
    pub model: FittedModel,
    /// Its errors over every line.
    pub fit: FitErrors,
    /// The relative error at each line, in the data's order.
    pub relative_errors: Vec<f64>,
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
    /// The structures tried (empty where the order was given).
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
        let mut i = 1;
        let mut g = Complex64::new(th[0], 0.0);
        for _ in 0..self.real_poles {
            g /= s + th[i].exp();
            i += 1;
        }
        for _ in 0..self.pole_pairs {
            let (w, z) = (th[i].exp(), th[i + 1].exp());
            g /= s * s + s * (2.0 * z * w) + w * w;
            i += 2;
        }
        for _ in 0..self.real_zeros {
            g *= s - th[i];
            i += 1;
        }
        for _ in 0..self.zero_pairs {
            let (w, z) = (th[i].exp(), th[i + 1]);
            g *= s * s + s * (2.0 * z * w) + w * w;
            i += 2;
        }
        for _ in 0..self.integrators {
            g /= s;
        }
        if self.free_delay {
            let d = th[i];
            g *= (-s * d * d).exp();
        }
        g
    }
}

/// Sorted copy and its `q`-quantile (nearest rank).
fn quantile(sorted: &[f64], q: f64) -> f64 {
    let i = ((sorted.len() as f64 - 1.0) * q).round() as usize;
    sorted[i.min(sorted.len() - 1)]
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
                    if rel < 1e-10 || dc < 1e-12 {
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

/// Fits one structure; the best of the delay starts.
#[allow(clippy::too_many_arguments)]
fn fit_structure(
    data: &FitData,
    n: usize,
    m: usize,
    q: usize,
    delay: DelayChoice,
    w0: f64,
) -> Option<Fitted> {
    let weights = data.weights();
    let f_max = *data.hz.last()?;
    let delay_starts: Vec<f64> = match delay {
        DelayChoice::Fixed(t) => vec![t],
        DelayChoice::Auto => [0.0, 0.3, 1.0, 2.0]
            .iter()
            .map(|k| k / (TAU * f_max))
            .collect(),
        DelayChoice::WholeSamples(ts) => (0..=MAX_DELAY_SAMPLES).map(|k| k as f64 * ts).collect(),
    };
    let free = delay == DelayChoice::Auto;
    let sn: Vec<Complex64> = data
        .hz
        .iter()
        .map(|f| Complex64::new(0.0, TAU * f / w0))
        .collect();
    let mut best: Option<(f64, Fitted)> = None;
    for (tau0, (shape, th0)) in delay_starts.iter().flat_map(|&t| {
        starts(data, &sn, &weights, n, m, q, t, free, w0)
            .into_iter()
            .map(move |s| (t, s))
    }) {
        let fixed_delay = if free { 0.0 } else { tau0 };
        let resid = |th: &[f64]| -> Option<Vec<f64>> {
            let mut out = Vec::with_capacity(2 * sn.len());
            for (k, s) in sn.iter().enumerate() {
                let mut g = shape.eval(th, *s);
                if !free {
                    g *= Complex64::new(0.0, -TAU * data.hz[k] * fixed_delay).exp();
                }
                let e = (g / data.response[k] - 1.0) * weights[k];
                if !(e.re.is_finite() && e.im.is_finite()) {
                    return None;
                }
                out.push(e.re);
                out.push(e.im);
            }
            Some(out)
        };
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

/// Fits a model to `data`: see the module documentation. Refused with the reason where the data
/// cannot be fitted (too few lines, bad values) or the settings are out of range; a fit that
/// fails numerically for the structure asked is an internal error.
pub fn fit(data: &FitData, opts: &FitOptions) -> Result<Fit, IdentError> {
    opts.check()?;
    data.check()?;
    let q = opts.integrators;
    let f_lo = data.hz[0];
    let f_hi = *data.hz.last().unwrap_or(&f_lo);
    let w0 = TAU * (f_lo * f_hi).sqrt();
    let lines = data.hz.len();
    let structures: Vec<(usize, usize)> = match opts.order {
        Order::Poles(n) => {
            if n > 24 {
                return Err(IdentError::InvalidArgument(format!(
                    "{n} poles: at most 24"
                )));
            }
            match opts.zeros {
                Some(m) => vec![(n, m)],
                None => (0..=n).filter(|&m| m < n + q).map(|m| (n, m)).collect(),
            }
        }
        Order::Auto => (1..=opts.max_poles.max(1))
            .flat_map(|n| {
                let zs: Vec<usize> = match opts.zeros {
                    Some(m) => vec![m],
                    None => (0..=n).filter(|&m| m < n + q).collect(),
                };
                zs.into_iter().map(move |m| (n, m))
            })
            .collect(),
    };
    let params = |n: usize, m: usize| 1 + n + m + usize::from(opts.delay == DelayChoice::Auto);
    if let [(n, m)] = structures[..]
        && 2 * lines <= params(n, m) + 1
    {
        return Err(IdentError::Data(format!(
            "{lines} lines are too few for {n} poles and {m} zeros ({} parameters)",
            params(n, m)
        )));
    }
    let structures: Vec<(usize, usize)> = structures
        .into_iter()
        .filter(|&(n, m)| 2 * (lines / 2) > params(n, m) + 1)
        .collect();
    let (chosen, candidates, criterion) = if structures.len() == 1 {
        (
            structures[0],
            Vec::new(),
            "the structure asked for".to_string(),
        )
    } else if structures.is_empty() {
        return Err(IdentError::Data(format!(
            "{lines} lines are too few for any structure asked"
        )));
    } else {
        let train = data.subset(|i| i % 2 == 0);
        let valid = data.subset(|i| i % 2 == 1);
        let scored: Vec<Candidate> = structures
            .par_iter()
            .map(|&(n, m)| {
                let v = fit_structure(&train, n, m, q, opts.delay, w0).map(|f| {
                    let mut e = f.relative_errors(&valid);
                    e.sort_by(|a, b| a.total_cmp(b));
                    quantile(&e, 0.5)
                });
                Candidate {
                    poles: n,
                    zeros: m,
                    parameters: params(n, m),
                    validation_median: v.filter(|x| x.is_finite()),
                }
            })
            .collect();
        let best = scored
            .iter()
            .filter_map(|c| c.validation_median)
            .fold(f64::INFINITY, f64::min);
        if !best.is_finite() {
            return Err(IdentError::Internal(
                "no structure could be fitted (every vector fitting or refinement failed)".into(),
            ));
        }
        let pick = scored
            .iter()
            .filter(|c| {
                c.validation_median
                    .is_some_and(|v| v <= VALIDATION_MARGIN * best)
            })
            .min_by(|a, b| {
                a.parameters.cmp(&b.parameters).then(
                    a.validation_median
                        .partial_cmp(&b.validation_median)
                        .unwrap_or(std::cmp::Ordering::Equal),
                )
            })
            .map(|c| (c.poles, c.zeros))
            .unwrap_or((1, 0));
        (
            pick,
            scored,
            format!(
                "fewest parameters within {VALIDATION_MARGIN} of the best median relative error ({best:.4}) on the held-out odd lines, fitted on the even ones"
            ),
        )
    };
    let (n, m) = chosen;
    let f = fit_structure(data, n, m, q, opts.delay, w0).ok_or_else(|| {
        IdentError::Internal(format!(
            "the fit of {n} poles and {m} zeros failed (vector fitting or refinement)"
        ))
    })?;
    let rel = f.relative_errors(data);
    let (zeros, mut poles, gain) = f.zpk();
    // a real pole driven to the origin (its logarithm to -∞) is an integrator more than asked
    let mut notes = Vec::new();
    let tiny = 1e-9 * TAU * f_lo;
    let extra = poles.iter().filter(|p| p.norm() < tiny).count() - q;
    if extra > 0 {
        for p in poles.iter_mut().filter(|p| p.norm() < tiny) {
            *p = Complex64::new(0.0, 0.0);
        }
        notes.push(format!(
            "{extra} real pole(s) went to the origin: the data ask for {} integrator(s), not {q}",
            q + extra
        ));
    }
    for (what, v) in [("pole", &poles), ("zero", &zeros)] {
        for z in v.iter().filter(|z| z.im >= 0.0 && z.norm() > 0.0) {
            let hz = z.norm() / TAU;
            if hz < f_lo / 2.0 || hz > 2.0 * f_hi {
                notes.push(format!(
                    "the {what} {:.4}{:+.4}j rad/s ({hz:.4} Hz) lies outside the measured band {f_lo}-{f_hi} Hz: the data hardly determine it",
                    z.re, z.im
                ));
            }
        }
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
        },
        fit: errors_of(&rel),
        relative_errors: rel,
        candidates,
        criterion,
        notes,
    })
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
    /// Integrators (poles at the origin, fixed).
    pub integrators: usize,
    /// Poles besides the integrators, or `auto` (chosen on held-out lines).
    pub order: String,
    /// Zeros (`None`: every count up to the poles is tried).
    pub zeros: Option<usize>,
    /// The largest number of poles `auto` tries.
    pub max_order: usize,
    /// Input delay: `auto` (fitted, >= 0), `samples` (fitted as whole samples of `ts`) or
    /// seconds (0: none).
    pub delay: String,
    /// Sampling period \[s\] of `delay = samples` (and at which the CLI's report shows the
    /// discrete zeros).
    pub ts: f64,
}

impl Default for FitRequest {
    fn default() -> Self {
        let opts = FitOptions::default();
        FitRequest {
            frf: None,
            data: super::frf::FrfRequest::default(),
            integrators: opts.integrators,
            order: "auto".into(),
            zeros: opts.zeros,
            max_order: opts.max_poles,
            delay: "0".into(),
            ts: super::request::DEFAULT_TS,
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
    /// The model's name: the FRF file's stem, or `INPUT to OUTPUT`.
    pub name: String,
    /// The input's name (`u` from an FRF file).
    pub input: String,
    /// The output's name (`y` from an FRF file).
    pub output: String,
}

/// The record of `nmp fit --json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FitReport {
    /// The model.
    pub model: FittedModel,
    /// Its errors over every line.
    pub fit: FitErrors,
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

impl FitReport {
    /// The record of `f` fitted to `lines` lines.
    pub fn new(f: &Fit, lines: usize) -> Self {
        FitReport {
            model: f.model.clone(),
            fit: f.fit,
            resonances: f.resonances.clone(),
            antiresonances: f.antiresonances.clone(),
            relative_degree: f.relative_degree,
            integrators: f.integrators,
            unstable_zeros: f.unstable_zeros.clone(),
            lines,
            criterion: f.criterion.clone(),
            candidates: f.candidates.clone(),
            notes: f.notes.clone(),
        }
    }
}

impl FitRequest {
    /// The settings of the fit, refused before any data is read: the order, the delay, the
    /// sampling period, then [`FitOptions::check`].
    pub fn validate(&self) -> Result<FitOptions, IdentError> {
        let bad = |m: String| IdentError::InvalidArgument(m);
        let order = match self.order.as_str() {
            "auto" => Order::Auto,
            s => Order::Poles(s.parse().map_err(|_| {
                bad(if s.parse::<f64>().is_ok_and(|v| v < 0.0) {
                    format!(
                        "`order` {s}: a negative number of poles; give a count of poles or 'auto'"
                    )
                } else {
                    format!("`order` must be a number of poles or 'auto', got '{s}'")
                })
            })?),
        };
        let delay = match self.delay.as_str() {
            "auto" => DelayChoice::Auto,
            "samples" => DelayChoice::WholeSamples(self.ts),
            s => DelayChoice::Fixed(s.parse().map_err(|_| {
                bad(format!(
                    "`delay` must be seconds, 'auto' or 'samples', got '{s}'"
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
            integrators: self.integrators,
            order,
            zeros: self.zeros,
            delay,
            max_poles: self.max_order,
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
        let f = fit(&data, &opts)?;
        Ok(FitStudy {
            report: FitReport::new(&f, data.hz.len()),
            fit: f,
            data,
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
            integrators: 5,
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
