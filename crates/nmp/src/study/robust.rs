//! How the methods hold up on a plant that is not the model: model mismatch, sensor
//! quantization and measurement noise (`nmp robust`).
//!
//! In simulation PPTC is exact; on the dissertation's stage it tracks to 41.1 µm against
//! 0.00491 µm simulated, and CPMI to 72.3 µm against 20.0 (Table 2.2, experiment row). What
//! separates the rows is the error of the model the feedforward is designed on, and the sensor.
//! [`robust`] designs every method on the nominal model ([`Problem::for_method`], as
//! [`compare`](super::compare) does) and runs each design in the 2-DOF loop of Fig. 2.4 on
//! `samples` perturbed plants ([`SimOptions::true_plant`]), with the feedback controller of
//! the nominal design, optionally measured by a quantizing, noisy [`Sensor`]. Per method it
//! gives the distribution of the largest tracking error on the samples: median, 90th and 99th
//! percentiles and maximum, the fraction of unstable loops and the RMS of the feedback input.
//! [`sensitivity`] is the deterministic counterpart: the largest error against one parameter's
//! mismatch on a grid.
//!
//! # The perturbation
//!
//! Relative uncertainties of the ZPK form `k ∏(s - z_i) / ∏(s - p_i)` ([`Perturbation`]):
//!
//! - the gain `k` (the high-frequency gain: for a stage, the inverse of the mass), times
//!   `1 + δ_k`;
//! - every pole and zero, each on its own draw (a conjugate pair shares one): its natural
//!   frequency `ω_n = |p|` times `1 + δ_ω`, and for a complex pair its damping
//!   `ζ = -Re p / |p|` times `1 + δ_ζ` (kept below 1 in magnitude, so that a pair stays a
//!   pair: `|ζ| ≤` [`MAX_DAMPING`]). A real root has no damping to perturb; an unstable zero
//!   stays unstable (its sign is kept), a pole at the origin stays there;
//! - an extra input delay (`delay = lo:hi`, seconds, on top of the plant's own), drawn
//!   uniformly on `[lo, hi]` in either distribution: a delay is known by its bounds, not by a
//!   spread.
//!
//! - `fit`: the spreads measured with the model, from the plant file's `[uncertainty]` table
//!   (what `nmp fit` writes: `W(f)`, the 90th percentile of `|P/P_model - 1|` over the measured
//!   lines; [`FitSpread`]). Each root group alone is given the spread that moves the response
//!   at its own frequency by `W` there at the same percentile. To first order, a pair
//!   `s² + 2ζω s + ω²` whose `ω` moves by the fraction `δ` changes the response at `ω` by
//!   `|δ|/|ζ|`, and by `|δ_ζ|` where its damping moves by the fraction `δ_ζ`; a real root at
//!   `a` changes it by `|δ|/√2` at `a`. So, with `W_r = W(f_r)` and `z₉₀ = 1.645` (the 90th
//!   percentile of `|N(0, 1)|`), the draws are normal (truncated at 3σ) with `σ_ω = |ζ| W_r /
//!   z₉₀` and `σ_ζ = W_r / z₉₀` for a pair, `σ_ω = √2 W_r / z₉₀` for a real root, and `σ_k =
//!   min_f W / z₉₀` for the gain (which moves every frequency alike), each at most 0.3 (a
//!   factor `1 + δ` stays positive). The study reports these spreads and, at the points of
//!   `W`, the median and 90th percentile of its draws' `|P_i/P - 1|`, so that the draws can be
//!   held against the measured bound. It may be combined with `delay=LO:HI`, not with `gain`,
//!   `wn` or `zeta`.
//!
//! The relative deviations are drawn uniformly on `[-a, a]` for the stated `a`
//! ([`Distribution::Uniform`], the default: a tolerance band, every plant inside it equally
//! likely, nothing outside) or normally with standard deviation `a`, truncated at `±3a` by
//! redrawing ([`Distribution::Normal`]: model errors that are mostly small, with tails; the
//! truncation keeps a frequency or gain from changing sign). `a < 1` for uniform draws and
//! `a < 1/3` for normal ones keep every factor positive.
//!
//! # Seeds and threads
//!
//! Sample `i`'s draws are the counter-based draws of stream `i` of the seed
//! ([`crate::stats::random`]): the gain at counter 0, the delay at 1, pole group `g`'s `δ_ω` and
//! `δ_ζ` at `2 + 2g` and `3 + 2g`, the zero groups after the poles (groups ordered by natural
//! frequency, a conjugate pair counted once). Its sensor noise is the same stream's noise at
//! each sample time, identical for every method. The samples run in parallel (rayon) and are
//! reduced in sample order, so a seed gives the same figures, bit for bit, on any number of
//! threads.
//!
//! # Unstable loops
//!
//! Each perturbed plant's loop is checked first by the eigenvalues of the sampled closed loop
//! with the feedback controller ([`crate::control::stabilizes`], the check the controller
//! designs pass): an unstable loop is not simulated, and it counts for every method (the
//! feedforward is outside the loop: it cannot stabilize or destabilize it). A run whose error
//! is not finite counts as unstable for its method too. Unstable samples are excluded from the
//! percentiles and the RMS, and reported as [`MethodRobustness::unstable_fraction`], never
//! dropped silently: with a fraction above `1 - q` the `q`-percentile describes only the
//! stable plants.
//!
//! # The figures
//!
//! The error of a run is [`Metrics::max_error_samples`](crate::sim::Metrics): the largest
//! `|r - y|` on the samples of its window, `y` as measured where a sensor is given (the error
//! a stage reports). Percentiles interpolate linearly between order statistics (the `q`
//! quantile of `n` sorted values at position `q (n - 1)`). With a zero perturbation every
//! sample's error is [`compare`](super::compare)'s `max_error_samples` exactly.

use super::Skipped;
use crate::control::{PidDesign, stabilizes};
use crate::ff::{Feedforward, FfError, Method, Problem, design};
use crate::lti::Zpk;
use crate::plants::Plant;
use crate::sim::{RunFigures, SimOptions, simulate_figures};
pub use crate::stats::quantile;
use crate::stats::random;
use num_complex::Complex64;
use rayon::prelude::*;
use serde::Serialize;

/// The largest damping magnitude a perturbed complex pair takes (it stays complex).
pub const MAX_DAMPING: f64 = 0.999;

/// How the relative deviations are drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Distribution {
    /// Uniform on `[-a, a]` (the default).
    #[default]
    Uniform,
    /// Normal with standard deviation `a`, truncated at `±3a`.
    Normal,
}

impl Distribution {
    /// `uniform` or `normal`.
    pub fn parse(s: &str) -> Result<Self, FfError> {
        match s.trim() {
            "uniform" => Ok(Distribution::Uniform),
            "normal" => Ok(Distribution::Normal),
            other => Err(FfError::InvalidArgument(format!(
                "unknown distribution '{other}': uniform or normal"
            ))),
        }
    }

    /// The largest width `a` this distribution takes (every factor `1 + δ` stays positive).
    fn max_width(self) -> f64 {
        match self {
            Distribution::Uniform => 1.0,
            Distribution::Normal => 1.0 / 3.0,
        }
    }

    /// The deviation of width `a` at `counter` of stream `sample`.
    fn draw(self, a: f64, seed: u64, sample: u64, counter: u64) -> f64 {
        if a == 0.0 {
            return 0.0;
        }
        match self {
            Distribution::Uniform => a * (2.0 * random::uniform(seed, sample, counter) - 1.0),
            Distribution::Normal => {
                // redraw beyond 3 sigma, from seeds derived per attempt (at most a handful: a
                // draw lands beyond 3 sigma with probability 0.27 %)
                let mut attempt = 0u64;
                loop {
                    let s = seed.wrapping_add(attempt.wrapping_mul(0x9e37_79b9_7f4a_7c15));
                    let z = random::normal(s, sample, counter);
                    if z.abs() <= 3.0 {
                        return a * z;
                    }
                    attempt += 1;
                }
            }
        }
    }
}

/// Relative uncertainties of the ZPK form and an extra delay (the module docs say how each
/// is applied).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Perturbation {
    /// Relative width of the gain's deviation.
    pub gain: f64,
    /// Relative width of every pole's and zero's natural frequency.
    pub wn: f64,
    /// Relative width of every complex pair's damping.
    pub zeta: f64,
    /// Smallest extra input delay \[s\].
    pub delay_min: f64,
    /// Largest extra input delay \[s\].
    pub delay_max: f64,
    /// The spreads measured with the model (`fit`: [`FitSpread`]).
    pub fit: bool,
}

/// A relative value: `5%` or `0.05`.
fn relative(v: &str) -> Option<f64> {
    let v = v.trim();
    let x = match v.strip_suffix('%') {
        Some(p) => p.trim().parse::<f64>().ok()? / 100.0,
        None => v.parse::<f64>().ok()?,
    };
    x.is_finite().then_some(x)
}

impl Perturbation {
    /// Parses `gain=5%,wn=3%,zeta=30%,delay=0:200e-6` (any subset; relative values as a
    /// percentage or a fraction; the delay as `lo:hi` or one value, in seconds), or `fit` (with
    /// `delay=` if wanted). A bad token is an error naming it.
    pub fn parse(spec: &str) -> Result<Self, FfError> {
        let mut p = Perturbation::default();
        let bad = |token: &str, why: &str| {
            FfError::InvalidArgument(format!("perturbation '{spec}': bad token '{token}': {why}"))
        };
        for token in spec.split(',').map(str::trim).filter(|t| !t.is_empty()) {
            if token == "fit" {
                p.fit = true;
                continue;
            }
            let (key, value) = token.split_once('=').ok_or_else(|| {
                bad(
                    token,
                    "expected fit or KEY=VALUE with KEY gain, wn, zeta or delay",
                )
            })?;
            match key.trim() {
                k @ ("gain" | "wn" | "zeta") => {
                    let a = relative(value).filter(|a| *a >= 0.0).ok_or_else(|| {
                        bad(token, "expected a relative width >= 0 such as 5% or 0.05")
                    })?;
                    match k {
                        "gain" => p.gain = a,
                        "wn" => p.wn = a,
                        _ => p.zeta = a,
                    }
                }
                "delay" => {
                    let num = |s: &str| s.trim().parse::<f64>().ok().filter(|x| x.is_finite());
                    let (lo, hi) = match value.split_once(':') {
                        Some((a, b)) => (num(a), num(b)),
                        None => (num(value), num(value)),
                    };
                    match (lo, hi) {
                        (Some(lo), Some(hi)) if lo >= 0.0 && hi >= lo => {
                            p.delay_min = lo;
                            p.delay_max = hi;
                        }
                        _ => {
                            return Err(bad(
                                token,
                                "expected delay=LO:HI (or one value) in seconds with 0 <= LO <= HI",
                            ));
                        }
                    }
                }
                other => {
                    return Err(bad(
                        token,
                        &format!("unknown key '{other}': gain, wn, zeta or delay"),
                    ));
                }
            }
        }
        Ok(p)
    }

    /// Refuses widths the distribution cannot take, and `fit` beside `gain`, `wn` or `zeta`.
    pub fn check(&self, distribution: Distribution) -> Result<(), FfError> {
        if self.fit && (self.gain != 0.0 || self.wn != 0.0 || self.zeta != 0.0) {
            return Err(FfError::InvalidArgument(
                "perturbation fit draws every spread from the plant's measured uncertainty: give it alone (or with delay=LO:HI), not beside gain, wn or zeta".into(),
            ));
        }
        let max = distribution.max_width();
        for (name, a) in [("gain", self.gain), ("wn", self.wn), ("zeta", self.zeta)] {
            if !(a.is_finite() && a >= 0.0 && a < max) {
                return Err(FfError::InvalidArgument(format!(
                    "perturbation {name} = {a}: a {} width must lie in [0, {max:.4}) so that every factor 1 + δ stays positive",
                    match distribution {
                        Distribution::Uniform => "uniform",
                        Distribution::Normal => "normal (3 σ)",
                    }
                )));
            }
        }
        if !(self.delay_min.is_finite()
            && self.delay_max.is_finite()
            && self.delay_min >= 0.0
            && self.delay_max >= self.delay_min)
        {
            return Err(FfError::InvalidArgument(format!(
                "perturbation delay {}:{}: needs 0 <= lo <= hi seconds",
                self.delay_min, self.delay_max
            )));
        }
        Ok(())
    }
}

/// The roots of a ZPK list grouped as a study perturbs them: each real root alone, each
/// conjugate pair together (indices into the list), ordered by natural frequency.
fn root_groups(roots: &[Complex64]) -> Vec<Vec<usize>> {
    let mut groups: Vec<Vec<usize>> = Vec::new();
    let mut used = vec![false; roots.len()];
    for (i, z) in roots.iter().enumerate() {
        if used[i] {
            continue;
        }
        used[i] = true;
        if is_real(*z) {
            groups.push(vec![i]);
            continue;
        }
        // its conjugate: the unused root nearest to conj(z)
        let partner = (0..roots.len()).filter(|&j| !used[j]).min_by(|&a, &b| {
            (roots[a] - z.conj())
                .norm()
                .total_cmp(&(roots[b] - z.conj()).norm())
        });
        match partner {
            Some(j) => {
                used[j] = true;
                groups.push(vec![i, j]);
            }
            None => groups.push(vec![i]),
        }
    }
    groups.sort_by(|a, b| roots[a[0]].norm().total_cmp(&roots[b[0]].norm()));
    groups
}

fn is_real(z: Complex64) -> bool {
    z.im.abs() <= 1e-12 * z.norm()
}

/// The deviations of one perturbed plant, relative (the delay in seconds).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Deviation {
    /// Of the gain.
    pub gain: f64,
    /// Of each pole group's natural frequency and damping (groups by natural frequency).
    pub poles: Vec<(f64, f64)>,
    /// Of each zero group's natural frequency and damping.
    pub zeros: Vec<(f64, f64)>,
    /// The extra input delay \[s\].
    pub delay: f64,
}

impl Deviation {
    /// No deviation for `plant`.
    pub fn zero(plant: &Plant) -> Self {
        Deviation {
            gain: 0.0,
            poles: vec![(0.0, 0.0); root_groups(plant.zpk().poles()).len()],
            zeros: vec![(0.0, 0.0); root_groups(plant.zpk().zeros()).len()],
            delay: 0.0,
        }
    }

    /// Sample `sample`'s deviation of `plant` under `perturbation` (the module docs give the
    /// counters).
    pub fn draw(
        plant: &Plant,
        perturbation: &Perturbation,
        distribution: Distribution,
        seed: u64,
        sample: u64,
    ) -> Self {
        let d = |a: f64, counter: u64| distribution.draw(a, seed, sample, counter);
        let np = root_groups(plant.zpk().poles()).len();
        let nz = root_groups(plant.zpk().zeros()).len();
        // the measured spreads, per group (a plant without them is refused by the study)
        let spread = perturbation
            .fit
            .then(|| FitSpread::of(plant).ok())
            .flatten();
        let widths = |g: usize| match &spread {
            Some(s) => (s.roots[g].wn_sigma, s.roots[g].zeta_sigma),
            None => (perturbation.wn, perturbation.zeta),
        };
        let dist = if spread.is_some() {
            Distribution::Normal
        } else {
            distribution
        };
        let pair = |g: usize| {
            let (aw, az) = widths(g);
            (
                dist.draw(aw, seed, sample, 2 + 2 * g as u64),
                dist.draw(az, seed, sample, 3 + 2 * g as u64),
            )
        };
        let span = perturbation.delay_max - perturbation.delay_min;
        Deviation {
            gain: match &spread {
                Some(s) => dist.draw(s.gain_sigma, seed, sample, 0),
                None => d(perturbation.gain, 0),
            },
            poles: (0..np).map(pair).collect(),
            zeros: (np..np + nz).map(pair).collect(),
            delay: if span > 0.0 {
                perturbation.delay_min + span * random::uniform(seed, sample, 1)
            } else {
                perturbation.delay_min
            },
        }
    }

    /// The perturbed plant: the ZPK form of `plant` with each deviation applied, behind the
    /// plant's delay plus the extra one. With every deviation zero it is `plant`'s model bit
    /// for bit (the roots are scaled by exactly 1).
    pub fn apply(&self, plant: &Plant) -> Result<Plant, crate::Error> {
        let zpk = plant.zpk();
        let poles = perturb_roots(zpk.poles(), &self.poles)?;
        let zeros = perturb_roots(zpk.zeros(), &self.zeros)?;
        let perturbed = Zpk::new(zeros, poles, zpk.gain() * (1.0 + self.gain))?;
        Ok(Plant::from_zpk(
            plant.name(),
            format!("{} (perturbed)", plant.description()),
            plant.units().clone(),
            perturbed,
        )?
        .with_delay(plant.delay() + self.delay)?)
    }
}

/// `roots` with each group's `(δ_ω, δ_ζ)` applied.
fn perturb_roots(roots: &[Complex64], dev: &[(f64, f64)]) -> Result<Vec<Complex64>, FfError> {
    let groups = root_groups(roots);
    if groups.len() != dev.len() {
        return Err(FfError::InvalidArgument(format!(
            "a deviation of {} root groups for a model with {}",
            dev.len(),
            groups.len()
        )));
    }
    let mut out = roots.to_vec();
    for (g, &(dw, dz)) in groups.iter().zip(dev) {
        for &i in g {
            out[i] = perturb_root(roots[i], dw, dz);
        }
    }
    Ok(out)
}

/// One root with its natural frequency times `1 + dw` and, for a complex root, its damping
/// times `1 + dz` (at most [`MAX_DAMPING`] in magnitude); conjugate roots give conjugate
/// results.
fn perturb_root(z: Complex64, dw: f64, dz: f64) -> Complex64 {
    if dz == 0.0 || is_real(z) {
        return z * (1.0 + dw);
    }
    let wn = z.norm() * (1.0 + dw);
    let zeta = (-z.re / z.norm() * (1.0 + dz)).clamp(-MAX_DAMPING, MAX_DAMPING);
    Complex64::new(-zeta * wn, z.im.signum() * wn * (1.0 - zeta * zeta).sqrt())
}

/// The draws [`FitSpread::draws`] is measured on: the study's first ones, at most this many.
pub const MAX_SPREAD_DRAWS: usize = 2000;

/// The 90th percentile of `|N(0, 1)|`.
const NORMAL_90: f64 = 1.644_853_626_951_472_2;

/// The largest spread [`FitSpread`] gives a parameter (a normal draw truncated at 3σ keeps
/// every factor `1 + δ` positive below 1/3).
pub const MAX_FIT_SIGMA: f64 = 0.3;

/// The spread `--perturb fit` draws one root group with (the module docs derive it).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RootSpread {
    /// `pole` or `zero`.
    pub kind: &'static str,
    /// Its natural frequency \[Hz\].
    pub hz: f64,
    /// Its damping `-Re z/|z|` (1 for a stable real root).
    pub zeta: f64,
    /// The measured uncertainty `W` at its frequency.
    pub w: f64,
    /// The relative standard deviation of its natural frequency.
    pub wn_sigma: f64,
    /// The relative standard deviation of its damping (0 for a real root).
    pub zeta_sigma: f64,
}

/// The draws' deviation from the model at one point of `W`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DrawSpread {
    /// Frequency \[Hz\].
    pub hz: f64,
    /// The measured bound there.
    pub w: f64,
    /// The median over the draws of `|P_i/P - 1|`.
    pub median: f64,
    /// Its 90th percentile (what `W` bounds).
    pub p90: f64,
}

/// The spreads of `--perturb fit`, from a plant's measured uncertainty (the module docs).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FitSpread {
    /// The relative standard deviation of the gain.
    pub gain_sigma: f64,
    /// Per root group (poles, then zeros, each by natural frequency, as the draws count them).
    pub roots: Vec<RootSpread>,
    /// The draws against `W` (filled in by [`robust`], over its first [`MAX_SPREAD_DRAWS`]
    /// draws at most).
    pub draws: Vec<DrawSpread>,
}

impl FitSpread {
    /// The spreads of `plant`'s roots; refused where it carries no uncertainty.
    pub fn of(plant: &Plant) -> Result<Self, FfError> {
        let w = plant.uncertainty().ok_or_else(|| {
            FfError::InvalidArgument(format!(
                "perturbation fit: the plant {} carries no measured uncertainty (the [uncertainty] table that nmp fit writes into its plant file)",
                plant.name()
            ))
        })?;
        let cap = |x: f64| x.min(MAX_FIT_SIGMA);
        let mut roots = Vec::new();
        for (kind, list) in [("pole", plant.zpk().poles()), ("zero", plant.zpk().zeros())] {
            for g in root_groups(list) {
                let z = list[g[0]];
                let wn = z.norm();
                let hz = wn / std::f64::consts::TAU;
                let wr = w.at(hz);
                let (zeta, wn_sigma, zeta_sigma) = if wn == 0.0 {
                    (0.0, 0.0, 0.0)
                } else if is_real(z) {
                    (
                        -z.re.signum(),
                        cap(std::f64::consts::SQRT_2 * wr / NORMAL_90),
                        0.0,
                    )
                } else {
                    let zeta = -z.re / wn;
                    (zeta, cap(zeta.abs() * wr / NORMAL_90), cap(wr / NORMAL_90))
                };
                roots.push(RootSpread {
                    kind,
                    hz,
                    zeta,
                    w: wr,
                    wn_sigma,
                    zeta_sigma,
                });
            }
        }
        let w_min = w.relative().iter().copied().fold(f64::INFINITY, f64::min);
        Ok(FitSpread {
            gain_sigma: cap(w_min / NORMAL_90),
            roots,
            draws: Vec::new(),
        })
    }

    /// The draws' `|P_i/P - 1|` at the points of `plant`'s uncertainty, `plants` the draws.
    fn with_draws(mut self, plant: &Plant, plants: &[Plant]) -> Self {
        let Some(w) = plant.uncertainty() else {
            return self;
        };
        let tau = std::f64::consts::TAU;
        let response = |p: &Plant, hz: f64| {
            p.zpk().freq_response(tau * hz) * Complex64::new(0.0, -tau * hz * p.delay()).exp()
        };
        self.draws = w
            .hz()
            .iter()
            .zip(w.relative())
            .map(|(&hz, &wr)| {
                let g = response(plant, hz);
                let mut d: Vec<f64> = plants
                    .iter()
                    .map(|p| (response(p, hz) / g - 1.0).norm())
                    .filter(|x| x.is_finite())
                    .collect();
                d.sort_by(f64::total_cmp);
                DrawSpread {
                    hz,
                    w: wr,
                    median: quantile(&d, 0.5),
                    p90: quantile(&d, 0.9),
                }
            })
            .collect();
        self
    }
}

/// The methods `nmp robust` compares by default (the table: the baselines, CPMI and
/// the PPTC family).
pub const DEFAULT_METHODS: [Method; 8] = [
    Method::FbOnly,
    Method::Zpetc,
    Method::Zmetc,
    Method::Npzi,
    Method::Cpmi,
    Method::Pptc,
    Method::Fpptc,
    Method::Mintime,
];

/// The settings of [`robust`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RobustSettings {
    /// The uncertainties.
    pub perturbation: Perturbation,
    /// How they are drawn.
    pub distribution: Distribution,
    /// Perturbed plants.
    pub samples: usize,
    /// The seed.
    pub seed: u64,
    /// The encoder step \[output unit\]; 0: none.
    pub quantization: f64,
    /// RMS of the white measurement noise \[output unit\]; 0: none.
    pub noise_rms: f64,
    /// The time budget of the runs \[s\] (`f64::INFINITY`: none): the first runs are timed
    /// and a study estimated to take longer is refused before it goes on ([`Estimate`],
    /// [`FfError::TooLong`]). Not part of the study's record.
    #[serde(skip)]
    pub max_seconds: f64,
}

/// The default [`RobustSettings::max_seconds`]: ten minutes.
pub const DEFAULT_MAX_SECONDS: f64 = 600.0;

/// The most perturbed plants a study takes ([`RobustSettings::samples`]): each keeps its
/// figures until the percentiles are taken (about 40 bytes a method), so that the memory, not
/// only the time, stays bounded when the time budget is raised. A study of more is refused
/// once its first runs are timed, with their estimate ([`FfError::TooLong`]).
pub const MAX_SAMPLES: usize = 1_000_000;

/// The most values a sensitivity sweep takes ([`SweepGrid`]): each is a plant built before
/// the runs, and a curve of more points than this shows nothing more.
pub const MAX_SWEEP_VALUES: usize = 100_000;

/// The wall-clock time the first runs of a study are timed for before the estimate
/// ([`Estimate`]): long enough to time runs of a few milliseconds, short enough that a run
/// beyond the budget is refused within about a second.
pub const ESTIMATE_SECONDS: f64 = 0.25;

impl RobustSettings {
    /// Refuses settings [`robust`] cannot run: a perturbation the distribution cannot take, no
    /// samples, and what [`RobustSettings::check_sensor`] refuses. (More than [`MAX_SAMPLES`]
    /// samples are refused by [`robust`] once the first are timed, with the estimate.)
    pub fn check(&self) -> Result<(), FfError> {
        self.perturbation.check(self.distribution)?;
        if self.samples == 0 {
            return Err(FfError::InvalidArgument(
                "a robustness study needs at least one sample".into(),
            ));
        }
        self.check_sensor()
    }

    /// Refuses a negative or non-finite quantization step or noise, and a time budget that
    /// is not a positive number of seconds (what [`sensitivity`] checks).
    pub fn check_sensor(&self) -> Result<(), FfError> {
        for (name, what, v) in [
            ("quantization", "quantization step", self.quantization),
            ("noise", "noise RMS", self.noise_rms),
        ] {
            if v < 0.0 {
                return Err(FfError::InvalidArgument(format!(
                    "a negative {what} ({name} = {}) has no meaning: the sensor's {what} is a number >= 0 in the output's unit (0: none)",
                    crate::lti::sim::number_text(v)
                )));
            }
            if !v.is_finite() {
                return Err(FfError::InvalidArgument(format!(
                    "the sensor's {what} ({name}) must be a finite number >= 0, got {v}"
                )));
            }
        }
        if self.max_seconds.is_nan() || self.max_seconds <= 0.0 {
            return Err(FfError::InvalidArgument(format!(
                "the time budget (max_seconds) must be a positive number of seconds, got {}",
                self.max_seconds
            )));
        }
        Ok(())
    }

    /// The sensor of sample `sample`, `None` without quantization and noise.
    fn sensor(&self, sample: u64) -> Option<Sensor> {
        (self.quantization > 0.0 || self.noise_rms > 0.0).then_some(Sensor {
            quantization: self.quantization,
            noise_rms: self.noise_rms,
            seed: self.seed,
            stream: sample,
        })
    }
}

use crate::sim::Sensor;

/// What a study reports while it runs ([`robust`], [`sensitivity`]): every run done, and the
/// estimate of its time once the first runs are timed. A closure `Fn()` is a `Progress` that
/// counts the runs and ignores the estimate.
pub trait Progress: Sync {
    /// One run (a perturbed plant, a sweep value) is done; called from any thread.
    fn done(&self);
    /// The estimated time of the study, once, after the first runs, when it goes on (a study
    /// beyond its budget is refused instead, [`FfError::TooLong`]).
    fn estimate(&self, _estimate: &Estimate) {}
}

impl<F: Fn() + Sync> Progress for F {
    fn done(&self) {
        self()
    }
}

/// The estimated wall-clock time of a study, extrapolated from its first runs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Estimate {
    /// The runs of the study (perturbed plants, or sweep values).
    pub runs: usize,
    /// The first runs, timed.
    pub timed: usize,
    /// The seconds they took, wall clock.
    pub timed_seconds: f64,
    /// The threads the runs share.
    pub threads: usize,
    /// The seconds the whole study is estimated at, from its start (the designs included).
    pub seconds: f64,
}

/// A duration as text, as the estimates and [`FfError::TooLong`] give it: seconds below two
/// minutes, then minutes, hours, days.
pub fn duration_text(seconds: f64) -> String {
    crate::ff::duration(seconds)
}

/// Runs `job(i)` for `i` in `0..count` in parallel, the results in index order (the first
/// error in index order ends the study), within the time budget `max_seconds` counted from
/// `started`: the first runs (one a thread, then as many more as fill [`ESTIMATE_SECONDS`])
/// are timed, the rest extrapolated from them; a study estimated beyond the budget, or of more
/// than `max_runs` runs, is refused ([`FfError::TooLong`], `what` naming it) before the rest
/// runs, else the estimate goes to `progress` and the rest runs. A study whose first runs are
/// all of it is not estimated.
#[allow(clippy::too_many_arguments)]
fn run_timed<T: Send>(
    what: &str,
    count: usize,
    max_runs: usize,
    started: std::time::Instant,
    max_seconds: f64,
    progress: &dyn Progress,
    job: impl Fn(usize) -> Result<T, crate::Error> + Sync,
) -> Result<Vec<T>, crate::Error> {
    let threads = rayon::current_num_threads().max(1);
    let mut out: Vec<T> = Vec::with_capacity(count.min(max_runs));
    let run = |from: usize, to: usize, out: &mut Vec<T>| -> Result<(), crate::Error> {
        let batch: Vec<Result<T, crate::Error>> = (from..to)
            .into_par_iter()
            .map(|i| {
                let r = job(i);
                progress.done();
                r
            })
            .collect();
        for r in batch {
            out.push(r?);
        }
        Ok(())
    };
    // the runs timed for the estimate: where there are more than a study takes, never all of
    // them (however fast they are, the refusal must not depend on the clock)
    let timed_at_most = if count > max_runs {
        max_runs.min(count - 1).max(1)
    } else {
        count
    };
    let timing = std::time::Instant::now();
    let mut done = threads.min(timed_at_most);
    run(0, done, &mut out)?;
    let mut timed_seconds = timing.elapsed().as_secs_f64();
    if done < timed_at_most && timed_seconds < ESTIMATE_SECONDS {
        // as many more runs as fill the timing window at the rate of the first
        let rate = timed_seconds.max(1e-6) / done as f64;
        let more = (((ESTIMATE_SECONDS - timed_seconds) / rate).ceil() as usize)
            .div_ceil(threads)
            .saturating_mul(threads)
            .max(threads)
            .min(timed_at_most - done);
        run(done, done + more, &mut out)?;
        done += more;
        timed_seconds = timing.elapsed().as_secs_f64();
    }
    if done < count {
        let estimate = Estimate {
            runs: count,
            timed: done,
            timed_seconds,
            threads,
            seconds: started.elapsed().as_secs_f64()
                + timed_seconds / done as f64 * (count - done) as f64,
        };
        if estimate.seconds > max_seconds || count > max_runs {
            return Err(FfError::TooLong {
                what: what.to_string(),
                seconds: estimate.seconds,
                timed: estimate.timed,
                timed_seconds: estimate.timed_seconds,
                threads: estimate.threads,
                max_seconds,
                runs: count,
                max_runs,
            }
            .into());
        }
        progress.estimate(&estimate);
        run(done, count, &mut out)?;
    }
    Ok(out)
}

/// One method's figures over the samples.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MethodRobustness {
    /// The method.
    pub method: Method,
    /// Median of the largest error on the samples over the stable runs \[output unit\].
    pub median: f64,
    /// Its 90th percentile.
    pub p90: f64,
    /// Its 99th percentile.
    pub p99: f64,
    /// Its maximum.
    pub max: f64,
    /// The fraction of the samples whose loop is unstable (or whose run diverged).
    pub unstable_fraction: f64,
    /// RMS of the feedback input over every sample of the stable runs \[input unit\].
    pub rms_feedback: f64,
    /// The error at the nominal plant (every deviation zero, the same sensor).
    pub nominal: f64,
    /// Median of the largest error at the frames `t = i T_r` over the stable runs (every
    /// sample for the single-rate methods): PPTC's is zero on the model, so what it shows is
    /// the floor that mismatch, quantization and noise set.
    pub median_at_frames: f64,
    /// Each sample's largest error, in sample order (NaN: unstable).
    #[serde(skip)]
    pub errors: Vec<f64>,
}

/// The result of [`robust`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Robustness {
    /// The settings it ran with.
    pub settings: RobustSettings,
    /// Per method, in the order asked.
    pub methods: Vec<MethodRobustness>,
    /// The methods that do not apply to the nominal plant.
    pub skipped: Vec<Skipped>,
    /// The samples whose loop is unstable.
    pub unstable_samples: Vec<usize>,
    /// The spreads drawn from the plant's measured uncertainty (`--perturb fit`).
    pub fit_spread: Option<FitSpread>,
}

impl Robustness {
    /// The figures of `method`, if it ran.
    pub fn method(&self, method: Method) -> Option<&MethodRobustness> {
        self.methods.iter().find(|m| m.method == method)
    }
}

/// The designs of `methods` on the nominal problem, as [`compare`](super::compare) makes them.
type Designs<'a> = Vec<(Problem<'a>, Feedforward)>;

fn designs<'a>(
    p: &Problem<'a>,
    methods: &[Method],
    finite_preactuation: Option<f64>,
) -> Result<(Designs<'a>, Vec<Skipped>), FfError> {
    let mut out = Vec::new();
    let mut skipped = Vec::new();
    for &method in methods {
        let pm = p.for_method(method, finite_preactuation);
        match design(method, &pm) {
            Ok(ff) => out.push((pm, ff)),
            Err(e) if e.is_not_applicable() => skipped.push(Skipped {
                method,
                reason: e.to_string(),
            }),
            Err(e) => return Err(e),
        }
    }
    Ok((out, skipped))
}

/// Every design's run on one plant: `None` where the loop is unstable, else each method's
/// figures (a non-finite error where the run diverged).
fn run_on(
    plant: &Plant,
    ts: f64,
    designs: &Designs,
    feedback: &PidDesign,
    sensor: Option<Sensor>,
) -> Result<Option<Vec<RunFigures>>, crate::Error> {
    if !stabilizes(plant, ts, feedback)? {
        return Ok(None);
    }
    let runs = designs
        .iter()
        .map(|(pm, ff)| {
            let opts = SimOptions {
                feedback: Some(feedback),
                true_plant: Some(plant),
                substeps: 0,
                sensor,
                ..Default::default()
            };
            simulate_figures(pm, ff, &opts)
        })
        .collect::<Result<Vec<_>, FfError>>()?;
    Ok(Some(runs))
}

/// What a study keeps of a method's run: the largest error on the samples, at the frames,
/// and the RMS of the feedback input ([`RunFigures`]).
#[derive(Debug, Clone, Copy)]
struct Kept {
    max_error_samples: f64,
    max_error_frames: f64,
    rms_feedback: f64,
}

impl From<&RunFigures> for Kept {
    fn from(r: &RunFigures) -> Self {
        Kept {
            max_error_samples: r.metrics.max_error_samples,
            max_error_frames: r.metrics.max_error_frames,
            rms_feedback: r.rms_feedback,
        }
    }
}

/// Refuses a study whose plants' delays (the nominal one plus the largest extra) the
/// sampled loop cannot hold ([`crate::sim::check_loop_states`]), before anything runs.
fn check_delays(p: &Problem, extra: f64) -> Result<(), crate::Error> {
    if extra > 0.0 {
        let longest = p.plant.clone().with_delay(p.plant.delay() + extra)?;
        crate::sim::check_loop_states(&longest, p.ts)?;
    }
    Ok(())
}

/// Designs every method of `methods` on the nominal problem `p` (the finite-preactuation
/// methods share `finite_preactuation`, as in [`compare`](super::compare)) and runs each
/// design in the 2-DOF loop with `feedback` on `settings.samples` perturbed plants, in
/// parallel; `progress` is told when a sample is done (from any thread) and, once the first
/// samples are timed, the estimated time of the study, which is refused beyond
/// [`RobustSettings::max_seconds`] ([`FfError::TooLong`]). The figures per method are
/// described in the module docs.
pub fn robust(
    p: &Problem,
    methods: &[Method],
    feedback: &PidDesign,
    finite_preactuation: Option<f64>,
    settings: &RobustSettings,
    progress: &dyn Progress,
) -> Result<Robustness, crate::Error> {
    let started = std::time::Instant::now();
    settings.check()?;
    check_delays(p, settings.perturbation.delay_max)?;
    let fit_spread = if settings.perturbation.fit {
        let spread = FitSpread::of(p.plant)?;
        let plants = (0..settings.samples.min(MAX_SPREAD_DRAWS))
            .into_par_iter()
            .map(|i| {
                Deviation::draw(
                    p.plant,
                    &settings.perturbation,
                    settings.distribution,
                    settings.seed,
                    i as u64,
                )
                .apply(p.plant)
            })
            .collect::<Result<Vec<_>, _>>()?;
        Some(spread.with_draws(p.plant, &plants))
    } else {
        None
    };
    let (designs, skipped) = designs(p, methods, finite_preactuation)?;
    let keep = |runs: Option<Vec<RunFigures>>| runs.map(|r| r.iter().map(Kept::from).collect());
    // the nominal plant's errors with the same sensor (stream of the first sample)
    let nominal: Option<Vec<Kept>> = keep(run_on(
        &Deviation::zero(p.plant).apply(p.plant)?,
        p.ts,
        &designs,
        feedback,
        settings.sensor(0),
    )?);
    let outcomes: Vec<Option<Vec<Kept>>> = run_timed(
        &format!(
            "the robustness study of {} perturbed plants",
            settings.samples
        ),
        settings.samples,
        MAX_SAMPLES,
        started,
        settings.max_seconds,
        progress,
        |i| {
            let dev = Deviation::draw(
                p.plant,
                &settings.perturbation,
                settings.distribution,
                settings.seed,
                i as u64,
            );
            let plant = dev.apply(p.plant)?;
            Ok(keep(run_on(
                &plant,
                p.ts,
                &designs,
                feedback,
                settings.sensor(i as u64),
            )?))
        },
    )?;
    let unstable_samples: Vec<usize> = outcomes
        .iter()
        .enumerate()
        .filter(|(_, o)| o.is_none())
        .map(|(i, _)| i)
        .collect();
    let n = settings.samples as f64;
    let rows = designs
        .iter()
        .enumerate()
        .map(|(j, (_, ff))| {
            let errors: Vec<f64> = outcomes
                .iter()
                .map(|o| {
                    o.as_ref()
                        .map(|runs| runs[j].max_error_samples)
                        .filter(|e| e.is_finite())
                        .unwrap_or(f64::NAN)
                })
                .collect();
            let mut stable: Vec<f64> = errors.iter().copied().filter(|e| e.is_finite()).collect();
            let mut frames: Vec<f64> = outcomes
                .iter()
                .filter_map(|o| o.as_ref().map(|r| r[j].max_error_frames))
                .filter(|e| e.is_finite())
                .collect();
            frames.sort_by(f64::total_cmp);
            stable.sort_by(f64::total_cmp);
            let (sq, runs) = outcomes
                .iter()
                .filter_map(|o| o.as_ref().map(|r| &r[j]))
                .filter(|r| r.max_error_samples.is_finite())
                .fold((0.0, 0usize), |(s, c), r| {
                    (s + r.rms_feedback * r.rms_feedback, c + 1)
                });
            MethodRobustness {
                method: ff.method,
                median: quantile(&stable, 0.5),
                p90: quantile(&stable, 0.9),
                p99: quantile(&stable, 0.99),
                max: stable.last().copied().unwrap_or(f64::NAN),
                unstable_fraction: (errors.len() - stable.len()) as f64 / n,
                rms_feedback: if runs > 0 {
                    (sq / runs as f64).sqrt()
                } else {
                    f64::NAN
                },
                nominal: nominal
                    .as_ref()
                    .map_or(f64::NAN, |r| r[j].max_error_samples),
                median_at_frames: quantile(&frames, 0.5),
                errors,
            }
        })
        .collect();
    Ok(Robustness {
        settings: *settings,
        methods: rows,
        skipped,
        unstable_samples,
        fit_spread,
    })
}

/// The parameter a [`sensitivity`] sweep varies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum SweepParameter {
    /// The gain (relative).
    Gain,
    /// Every pole's and zero's natural frequency (relative).
    Wn,
    /// Every complex pair's damping (relative).
    Zeta,
    /// The extra delay \[s\].
    Delay,
    /// One pole group's natural frequency (relative; 1-based, by natural frequency).
    PoleWn(usize),
    /// One pole group's damping.
    PoleZeta(usize),
    /// One zero group's natural frequency.
    ZeroWn(usize),
    /// One zero group's damping.
    ZeroZeta(usize),
}

impl SweepParameter {
    /// `gain`, `wn`, `zeta`, `delay`, `pole<i>.wn`, `pole<i>.zeta`, `zero<i>.wn`,
    /// `zero<i>.zeta` (groups numbered from 1 by natural frequency, a conjugate pair once).
    pub fn parse(s: &str) -> Result<Self, FfError> {
        let s = s.trim();
        let bad = || {
            FfError::InvalidArgument(format!(
                "unknown sweep parameter '{s}': gain, wn, zeta, delay, pole<i>.wn, pole<i>.zeta, zero<i>.wn or zero<i>.zeta (i from 1, by natural frequency)"
            ))
        };
        Ok(match s {
            "gain" => SweepParameter::Gain,
            "wn" => SweepParameter::Wn,
            "zeta" => SweepParameter::Zeta,
            "delay" => SweepParameter::Delay,
            _ => {
                let (root, what) = s.split_once('.').ok_or_else(bad)?;
                let (kind, index) = if let Some(i) = root.strip_prefix("pole") {
                    (true, i)
                } else if let Some(i) = root.strip_prefix("zero") {
                    (false, i)
                } else {
                    return Err(bad());
                };
                let i: usize = index.parse().ok().filter(|i| *i >= 1).ok_or_else(bad)?;
                match (kind, what) {
                    (true, "wn") => SweepParameter::PoleWn(i),
                    (true, "zeta") => SweepParameter::PoleZeta(i),
                    (false, "wn") => SweepParameter::ZeroWn(i),
                    (false, "zeta") => SweepParameter::ZeroZeta(i),
                    _ => return Err(bad()),
                }
            }
        })
    }

    /// Whether values are absolute seconds (the delay) rather than relative.
    pub fn is_delay(self) -> bool {
        self == SweepParameter::Delay
    }

    /// The deviation of `plant` with this parameter at `value`, every other zero.
    pub fn deviation(self, plant: &Plant, value: f64) -> Result<Deviation, FfError> {
        fn pick<'v>(
            v: &'v mut [(f64, f64)],
            i: usize,
            what: &str,
        ) -> Result<&'v mut (f64, f64), FfError> {
            let len = v.len();
            v.get_mut(i - 1).ok_or_else(|| {
                FfError::InvalidArgument(format!(
                    "the plant has {len} {what} groups (a conjugate pair counts once); asked for number {i}"
                ))
            })
        }
        match self {
            SweepParameter::PoleWn(i) => has_natural_frequency(plant.zpk().poles(), i, "pole")?,
            SweepParameter::ZeroWn(i) => has_natural_frequency(plant.zpk().zeros(), i, "zero")?,
            SweepParameter::PoleZeta(i) => has_damping(plant.zpk().poles(), i, "pole")?,
            SweepParameter::ZeroZeta(i) => has_damping(plant.zpk().zeros(), i, "zero")?,
            _ => {}
        }
        let mut d = Deviation::zero(plant);
        match self {
            SweepParameter::Gain => d.gain = value,
            SweepParameter::Wn => {
                for g in d.poles.iter_mut().chain(d.zeros.iter_mut()) {
                    g.0 = value;
                }
            }
            SweepParameter::Zeta => {
                for g in d.poles.iter_mut().chain(d.zeros.iter_mut()) {
                    g.1 = value;
                }
            }
            SweepParameter::Delay => d.delay = value,
            SweepParameter::PoleWn(i) => pick(&mut d.poles, i, "pole")?.0 = value,
            SweepParameter::PoleZeta(i) => pick(&mut d.poles, i, "pole")?.1 = value,
            SweepParameter::ZeroWn(i) => pick(&mut d.zeros, i, "zero")?.0 = value,
            SweepParameter::ZeroZeta(i) => pick(&mut d.zeros, i, "zero")?.1 = value,
        }
        let ok = if self.is_delay() {
            value.is_finite() && value >= 0.0
        } else {
            value.is_finite() && value > -1.0
        };
        if !ok {
            return Err(FfError::InvalidArgument(if self.is_delay() {
                format!("an extra delay must be a finite number of seconds >= 0, got {value}")
            } else {
                format!("a relative deviation must be finite and above -100 %, got {value}")
            }));
        }
        Ok(d)
    }
}

/// Refuses to sweep the natural frequency of root group `i` (1-based, [`root_groups`]'s order)
/// where it lies at the origin (an integrator, or a differentiator among the zeros): scaling
/// it leaves the plant as it is, and the sweep's curves would be flat. A group beyond the
/// plant's is left to [`SweepParameter::deviation`]'s count.
fn has_natural_frequency(roots: &[Complex64], i: usize, what: &str) -> Result<(), FfError> {
    let groups = root_groups(roots);
    match groups.get(i - 1) {
        Some(g) if roots[g[0]].norm() == 0.0 => {
            let hint = match groups.iter().position(|g| roots[g[0]].norm() > 0.0) {
                Some(j) => format!("the first {what} with one is {what}{}", j + 1),
                None => format!("the plant has no {what} off the origin"),
            };
            Err(FfError::InvalidArgument(format!(
                "{what}{i}.wn: {what} {i} lies at the origin ({}), which has no natural frequency to perturb; {hint}",
                if what == "pole" {
                    "an integrator"
                } else {
                    "a differentiator"
                }
            )))
        }
        _ => Ok(()),
    }
}

/// Refuses to sweep the damping of root group `i` where it is a real root: only a complex pair
/// has a damping, and the sweep's curves would be flat.
fn has_damping(roots: &[Complex64], i: usize, what: &str) -> Result<(), FfError> {
    let groups = root_groups(roots);
    match groups.get(i - 1) {
        Some(g) if is_real(roots[g[0]]) => {
            let hint = match groups.iter().position(|g| !is_real(roots[g[0]])) {
                Some(j) => format!("the first complex pair is {what}{}", j + 1),
                None => format!("the plant has no complex {what}s"),
            };
            Err(FfError::InvalidArgument(format!(
                "{what}{i}.zeta: {what} {i} is real ({}), which has no damping to perturb (only a complex pair has one); {hint}",
                roots[g[0]].re
            )))
        }
        _ => Ok(()),
    }
}

/// The grid of a [`sensitivity`] sweep: one parameter and its values (relative, or seconds
/// for the delay).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepGrid {
    /// The parameter.
    pub parameter: SweepParameter,
    /// Its values.
    pub values: Vec<f64>,
}

impl SweepGrid {
    /// Parses `PARAM:FROM:TO:N` (`nmp robust --sweep`, e.g. `pole2.wn:-10%:10%:21`): `N`
    /// values evenly from `FROM` to `TO`, relative (a `%` suffix or a fraction) or seconds for
    /// the delay.
    pub fn parse(spec: &str) -> Result<Self, FfError> {
        let bad = |why: &str| FfError::InvalidArgument(format!("`sweep` '{spec}': {why}"));
        let parts: Vec<&str> = spec.split(':').collect();
        if parts.len() != 4 {
            return Err(bad("expected PARAM:FROM:TO:N, e.g. pole2.wn:-10%:10%:21"));
        }
        let param = SweepParameter::parse(parts[0]).map_err(|e| bad(&e.to_string()))?;
        let value = |s: &str| -> Result<f64, FfError> {
            let s = s.trim();
            let v = match s.strip_suffix('%') {
                Some(p) if !param.is_delay() => p.trim().parse::<f64>().map(|v| v / 100.0),
                _ => s.parse::<f64>(),
            };
            v.ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| bad(&format!("'{s}' is not a number")))
        };
        let (from, to) = (value(parts[1])?, value(parts[2])?);
        let n: usize = parts[3]
            .trim()
            .parse()
            .ok()
            .filter(|n| (1..=MAX_SWEEP_VALUES).contains(n))
            .ok_or_else(|| {
                bad(&format!(
                    "N must be a whole number from 1 to {MAX_SWEEP_VALUES}, got '{}'",
                    parts[3]
                ))
            })?;
        if to < from {
            return Err(bad("needs FROM <= TO"));
        }
        let values = (0..n)
            .map(|i| {
                if n == 1 {
                    from
                } else {
                    from + (to - from) * i as f64 / (n - 1) as f64
                }
            })
            .collect();
        Ok(SweepGrid {
            parameter: param,
            values,
        })
    }
}

/// One method's curve of a [`sensitivity`] sweep.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SensitivityCurve {
    /// The method.
    pub method: Method,
    /// The largest error on the samples at each value (NaN: unstable).
    pub max_error: Vec<f64>,
    /// RMS of the feedback input at each value (NaN: unstable).
    pub rms_feedback: Vec<f64>,
}

/// The result of [`sensitivity`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Sensitivity {
    /// The parameter swept.
    pub parameter: SweepParameter,
    /// Its values (relative, or seconds for the delay).
    pub values: Vec<f64>,
    /// Whether the loop is stable at each value.
    pub stable: Vec<bool>,
    /// Per method.
    pub curves: Vec<SensitivityCurve>,
    /// The methods that do not apply to the nominal plant.
    pub skipped: Vec<Skipped>,
}

/// The largest error of every method against one parameter's mismatch (`grid`), every
/// other parameter nominal; in parallel over the values; the sensor of `settings` (its
/// perturbation and samples are not used; the noise is the seed's stream 0 at every value, so
/// that the curves show the parameter, not the noise). Timed and refused beyond
/// [`RobustSettings::max_seconds`] as [`robust`] is.
pub fn sensitivity(
    p: &Problem,
    methods: &[Method],
    feedback: &PidDesign,
    finite_preactuation: Option<f64>,
    grid: &SweepGrid,
    settings: &RobustSettings,
    progress: &dyn Progress,
) -> Result<Sensitivity, crate::Error> {
    let started = std::time::Instant::now();
    let (parameter, values) = (grid.parameter, &grid.values);
    settings.check_sensor()?;
    if values.is_empty() {
        return Err(FfError::InvalidArgument(
            "a sensitivity sweep needs at least one value".into(),
        )
        .into());
    }
    if values.len() > MAX_SWEEP_VALUES {
        return Err(FfError::InvalidArgument(format!(
            "a sensitivity sweep takes at most {MAX_SWEEP_VALUES} values, got {}",
            values.len()
        ))
        .into());
    }
    let plants: Vec<Plant> = values
        .iter()
        .map(|&v| parameter.deviation(p.plant, v)?.apply(p.plant))
        .collect::<Result<_, crate::Error>>()?;
    // the longest delay swept, refused before the designs where the loop cannot hold it
    if let Some(longest) = plants
        .iter()
        .filter(|q| q.delay() > p.plant.delay())
        .max_by(|a, b| a.delay().total_cmp(&b.delay()))
    {
        crate::sim::check_loop_states(longest, p.ts)?;
    }
    let (designs, skipped) = designs(p, methods, finite_preactuation)?;
    let outcomes: Vec<Option<Vec<RunFigures>>> = run_timed(
        &format!("the sensitivity sweep of {} values", plants.len()),
        plants.len(),
        MAX_SWEEP_VALUES,
        started,
        settings.max_seconds,
        progress,
        |i| run_on(&plants[i], p.ts, &designs, feedback, settings.sensor(0)),
    )?;
    let curves = designs
        .iter()
        .enumerate()
        .map(|(j, (_, ff))| {
            let at = |f: fn(&RunFigures) -> f64| {
                outcomes
                    .iter()
                    .map(|o| o.as_ref().map_or(f64::NAN, |r| f(&r[j])))
                    .collect()
            };
            SensitivityCurve {
                method: ff.method,
                max_error: at(|r| r.metrics.max_error_samples),
                rms_feedback: at(|r| r.rms_feedback),
            }
        })
        .collect();
    Ok(Sensitivity {
        parameter,
        values: values.clone(),
        stable: outcomes.iter().map(Option::is_some).collect(),
        curves,
        skipped,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::time::{Duration, Instant};

    /// `--perturb fit`'s spreads move the response at each root's frequency by `W` at the
    /// 90th percentile: checked on the exact response, each parameter alone at `1.645 σ`.
    #[test]
    fn the_fit_spreads_move_the_response_by_w_at_each_root() {
        let tau = std::f64::consts::TAU;
        let (f, zeta) = (50.0, 0.02);
        let w = tau * f;
        let wd = w * (1.0f64 - zeta * zeta).sqrt();
        let zpk = Zpk::new(
            vec![],
            vec![
                Complex64::new(-zeta * w, wd),
                Complex64::new(-zeta * w, -wd),
                Complex64::new(-tau * 5.0, 0.0),
            ],
            1e6,
        )
        .unwrap();
        let unc = crate::plants::Uncertainty::new(vec![1.0, 1000.0], vec![0.05, 0.05]).unwrap();
        let plant = Plant::from_zpk("p", "p", Default::default(), zpk.clone())
            .unwrap()
            .with_uncertainty(unc);
        let s = FitSpread::of(&plant).unwrap();
        assert_eq!(s.roots.len(), 2);
        let moved = |dev: Deviation, hz: f64| {
            let p = dev.apply(&plant).unwrap();
            (p.zpk().freq_response(tau * hz) / zpk.freq_response(tau * hz) - 1.0).norm()
        };
        let none = Deviation::zero(&plant);
        // groups by natural frequency: the real pole at 5 Hz, then the pair at 50 Hz
        let (real, pair) = (&s.roots[0], &s.roots[1]);
        assert!((pair.hz - f).abs() < 1e-9 && (real.hz - 5.0).abs() < 1e-9);
        for (dev, hz) in [
            (
                Deviation {
                    poles: vec![(0.0, 0.0), (NORMAL_90 * pair.wn_sigma, 0.0)],
                    ..none.clone()
                },
                f,
            ),
            (
                Deviation {
                    poles: vec![(0.0, 0.0), (0.0, NORMAL_90 * pair.zeta_sigma)],
                    ..none.clone()
                },
                f,
            ),
            (
                Deviation {
                    poles: vec![(NORMAL_90 * real.wn_sigma, 0.0), (0.0, 0.0)],
                    ..none.clone()
                },
                5.0,
            ),
            (
                Deviation {
                    gain: NORMAL_90 * s.gain_sigma,
                    ..none.clone()
                },
                f,
            ),
        ] {
            let m = moved(dev, hz);
            // first order: within a tenth of W
            assert!((m / 0.05 - 1.0).abs() < 0.1, "{m}");
        }
        // a plant without a measured uncertainty is refused
        let bare = Plant::from_zpk("p", "p", Default::default(), zpk).unwrap();
        assert!(
            FitSpread::of(&bare)
                .unwrap_err()
                .to_string()
                .contains("[uncertainty]")
        );
        let p = Perturbation::parse("fit,delay=0:1e-4").unwrap();
        assert!(p.fit && p.delay_max == 1e-4);
        assert!(
            Perturbation::parse("fit,wn=3%")
                .unwrap()
                .check(Distribution::Uniform)
                .is_err()
        );
    }

    /// Counts the runs and the estimates it is told of.
    #[derive(Default)]
    struct Count {
        done: AtomicUsize,
        estimates: AtomicUsize,
    }

    impl Progress for Count {
        fn done(&self) {
            self.done.fetch_add(1, Ordering::Relaxed);
        }
        fn estimate(&self, e: &Estimate) {
            assert!(e.timed > 0 && e.timed < e.runs && e.seconds > 0.0, "{e:?}");
            self.estimates.fetch_add(1, Ordering::Relaxed);
        }
    }

    /// 100 000 runs of 20 ms would take at least 1000 s on two threads: refused after its first
    /// runs (a quarter of a second of them, fewer than 1000), with the estimate, not after
    /// hours.
    #[test]
    fn a_run_beyond_the_time_budget_is_refused_from_its_first_runs() {
        let count = Count::default();
        let started = Instant::now();
        let e = run_timed(
            "the test of 100000 runs",
            100_000,
            usize::MAX,
            started,
            5.0,
            &count,
            |i| {
                std::thread::sleep(Duration::from_millis(20));
                Ok(i)
            },
        )
        .unwrap_err();
        // refused from its first runs (a count, not the wall clock: a loaded machine slows
        // the test, not the rule; the speed of the refusal is the bench's to show)
        let crate::Error::Ff(FfError::TooLong {
            seconds,
            timed,
            max_seconds,
            ..
        }) = e
        else {
            panic!("{e}")
        };
        assert!(seconds > 100.0 && max_seconds == 5.0, "{seconds}");
        assert!(timed < 1000, "refused after {timed} of the 100000 runs");
        assert_eq!(count.done.load(Ordering::Relaxed), timed);
        assert_eq!(count.estimates.load(Ordering::Relaxed), 0);
        let text = e.to_string();
        assert!(
            text.starts_with("the test of 100000 runs would take about")
                && text.contains("beyond the time budget of 5.0 s (max_seconds)"),
            "{text}"
        );
    }

    /// Within the budget every run is done once, in index order, and the estimate is told
    /// once; the first error in index order ends the run.
    #[test]
    fn a_run_within_the_budget_keeps_the_order_and_reports_its_estimate() {
        let count = Count::default();
        let out = run_timed(
            "t",
            5000,
            5000,
            Instant::now(),
            f64::INFINITY,
            &count,
            |i| {
                std::thread::sleep(Duration::from_micros(200));
                Ok(i)
            },
        )
        .unwrap();
        assert_eq!(out, (0..5000).collect::<Vec<_>>());
        assert_eq!(count.done.load(Ordering::Relaxed), 5000);
        assert_eq!(count.estimates.load(Ordering::Relaxed), 1);
        // every count around the thread count is run once, in order
        let threads = rayon::current_num_threads();
        for n in [threads + 1, 2 * threads - 1, 2 * threads + 1, 3 * threads] {
            let out = run_timed("t", n, n, Instant::now(), f64::INFINITY, &|| {}, Ok).unwrap();
            assert_eq!(out, (0..n).collect::<Vec<_>>());
        }
        // a run that fits in its first batch is not estimated
        let small = Count::default();
        assert_eq!(
            run_timed("t", 1, 1, Instant::now(), 1.0, &small, Ok).unwrap(),
            vec![0]
        );
        assert_eq!(small.estimates.load(Ordering::Relaxed), 0);
        let e = run_timed("t", 50, 50, Instant::now(), f64::INFINITY, &|| {}, |i| {
            if i % 7 == 3 {
                Err(FfError::InvalidArgument(format!("run {i}")).into())
            } else {
                Ok(i)
            }
        })
        .unwrap_err();
        assert_eq!(e.to_string(), "run 3");
    }

    /// More runs than a study takes are refused once the first are timed, with the estimate,
    /// and without advice to raise the time budget, which would not be enough.
    #[test]
    fn more_runs_than_a_study_takes_are_refused_with_the_estimate() {
        let e = run_timed(
            "t of 1000 runs",
            1000,
            100,
            Instant::now(),
            f64::INFINITY,
            &|| {},
            Ok,
        )
        .unwrap_err();
        let text = e.to_string();
        assert!(
            matches!(
                e,
                crate::Error::Ff(FfError::TooLong {
                    runs: 1000,
                    max_runs: 100,
                    ..
                })
            ) && text.starts_with("t of 1000 runs would take about")
                && text.contains("run at most 100")
                && !text.contains("max_seconds"),
            "{text}"
        );
    }

    fn settings() -> RobustSettings {
        RobustSettings {
            perturbation: Perturbation::parse("wn=3%").unwrap(),
            distribution: Distribution::Uniform,
            samples: 10,
            seed: 1,
            quantization: 0.0,
            noise_rms: 0.0,
            max_seconds: DEFAULT_MAX_SECONDS,
        }
    }

    /// The settings are refused with what the domain says: a negative step or noise, a time
    /// budget that is not positive, more samples than [`MAX_SAMPLES`].
    #[test]
    fn settings_out_of_their_domain_are_refused_naming_it() {
        assert!(settings().check().is_ok());
        let e = RobustSettings {
            quantization: -1.0,
            ..settings()
        }
        .check()
        .unwrap_err()
        .to_string();
        assert!(e.starts_with("a negative quantization step"), "{e}");
        let e = RobustSettings {
            noise_rms: -1e-9,
            ..settings()
        }
        .check_sensor()
        .unwrap_err()
        .to_string();
        assert!(e.starts_with("a negative noise RMS (noise = -1e-9)"), "{e}");
        for bad in [0.0, -1.0, f64::NAN] {
            let e = RobustSettings {
                max_seconds: bad,
                ..settings()
            }
            .check()
            .unwrap_err()
            .to_string();
            assert!(e.contains("max_seconds"), "{e}");
        }
        assert!(
            RobustSettings {
                max_seconds: f64::INFINITY,
                ..settings()
            }
            .check()
            .is_ok()
        );
        assert!(SweepGrid::parse("gain:-5%:5%:100001").is_err());
        assert!(SweepGrid::parse("gain:-5%:5%:100000").is_ok());
    }

    /// A swept parameter that does not move the plant is refused: an integrator's natural
    /// frequency, a real pole's damping; the parameters that move it are taken.
    #[test]
    fn a_sweep_of_a_parameter_the_plant_lacks_is_refused() {
        // ch6: an integrator (pole 1), then a complex pair
        let ch6 = crate::plants::from_spec("ch6").unwrap();
        let e = SweepParameter::PoleWn(1)
            .deviation(&ch6, 0.1)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("pole1.wn") && e.contains("origin") && e.contains("natural frequency"),
            "{e}"
        );
        assert!(e.contains("the first pole with one is pole2"), "{e}");
        // a double integrator has no pole off the origin
        let tf = crate::lti::Tf::from_descending(&[1.0], &[1.0, 0.0, 0.0]).unwrap();
        let di = Plant::new("di", "double integrator", Default::default(), tf).unwrap();
        for i in [1, 2] {
            let e = SweepParameter::PoleWn(i)
                .deviation(&di, 0.1)
                .unwrap_err()
                .to_string();
            assert!(e.contains("the plant has no pole off the origin"), "{e}");
        }
        // case 8: pole 3 is the real one at 1e4 rad/s, zero 1 the real one at 140
        let case8 = crate::plants::from_spec("stage-case8").unwrap();
        let e = SweepParameter::PoleZeta(3)
            .deviation(&case8, 0.1)
            .unwrap_err()
            .to_string();
        assert!(e.contains("pole3.zeta") && e.contains("no damping"), "{e}");
        assert!(e.contains("the first complex pair is pole1"), "{e}");
        let e = SweepParameter::ZeroZeta(1)
            .deviation(&case8, 0.1)
            .unwrap_err()
            .to_string();
        assert!(e.contains("the plant has no complex zeros"), "{e}");
        for ok in [
            SweepParameter::PoleWn(2),
            SweepParameter::PoleWn(3),
            SweepParameter::PoleZeta(2),
            SweepParameter::ZeroWn(1),
        ] {
            let d = ok.deviation(&case8, 0.1).unwrap();
            assert_ne!(d.apply(&case8).unwrap().zpk(), case8.zpk(), "{ok:?}");
        }
        assert!(SweepParameter::PoleWn(2).deviation(&ch6, 0.1).is_ok());
        // a group beyond the plant's is still counted
        let e = SweepParameter::PoleWn(9)
            .deviation(&case8, 0.1)
            .unwrap_err()
            .to_string();
        assert!(e.contains("has 3 pole groups"), "{e}");
    }

    /// An extra delay the loop cannot hold is refused before the designs.
    #[test]
    fn an_extra_delay_beyond_the_loop_is_refused_before_the_study() {
        let plant = crate::plants::from_spec("stage-case8").unwrap();
        let r = crate::traj::default_step();
        let p = Problem::new(&plant, &r, 400e-6, None).unwrap();
        let fb = crate::control::design_pid(&plant, 400e-6, 37.0).unwrap();
        let s = RobustSettings {
            perturbation: Perturbation::parse("delay=0:1").unwrap(),
            ..settings()
        };
        let started = Instant::now();
        let e = robust(&p, &[Method::Pptc], &fb, None, &s, &|| {}).unwrap_err();
        assert!(
            matches!(
                e,
                crate::Error::Lti(crate::lti::LtiError::DelayTooLong { .. })
            ),
            "{e}"
        );
        let grid = SweepGrid::parse("delay:0:1:3").unwrap();
        let e = sensitivity(&p, &[Method::Pptc], &fb, None, &grid, &s, &|| {}).unwrap_err();
        assert!(e.to_string().contains("2500 samples"), "{e}");
        assert!(started.elapsed().as_secs_f64() < 5.0);
    }
}
