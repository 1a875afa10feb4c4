//! Perturbed plants: the model's ZPK form with relative deviations of its gain, its roots' natural
//! frequencies and dampings, and an extra delay, drawn from a counter-based generator so that a
//! draw depends only on its seed and sample (the robustness study `nmp robust` and the learning
//! study `nmp learn` draw their plants here).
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

use super::Plant;
use super::PlantError;
use crate::lti::Zpk;
use crate::stats::{quantile, random};
use num_complex::Complex64;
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
    pub fn parse(s: &str) -> Result<Self, PlantError> {
        match s.trim() {
            "uniform" => Ok(Distribution::Uniform),
            "normal" => Ok(Distribution::Normal),
            other => Err(PlantError::Perturbation(format!(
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
    pub fn parse(spec: &str) -> Result<Self, PlantError> {
        let mut p = Perturbation::default();
        let bad = |token: &str, why: &str| {
            PlantError::Perturbation(format!("perturbation '{spec}': bad token '{token}': {why}"))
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
    pub fn check(&self, distribution: Distribution) -> Result<(), PlantError> {
        if self.fit && (self.gain != 0.0 || self.wn != 0.0 || self.zeta != 0.0) {
            return Err(PlantError::Perturbation(
                "perturbation fit draws every spread from the plant's measured uncertainty: give it alone (or with delay=LO:HI), not beside gain, wn or zeta".into(),
            ));
        }
        let max = distribution.max_width();
        for (name, a) in [("gain", self.gain), ("wn", self.wn), ("zeta", self.zeta)] {
            if !(a.is_finite() && a >= 0.0 && a < max) {
                return Err(PlantError::Perturbation(format!(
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
            return Err(PlantError::Perturbation(format!(
                "perturbation delay {}:{}: needs 0 <= lo <= hi seconds",
                self.delay_min, self.delay_max
            )));
        }
        Ok(())
    }
}

/// The roots of a ZPK list grouped as a study perturbs them: each real root alone, each
/// conjugate pair together (indices into the list), ordered by natural frequency.
pub(crate) fn root_groups(roots: &[Complex64]) -> Vec<Vec<usize>> {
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

pub(crate) fn is_real(z: Complex64) -> bool {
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
    pub fn apply(&self, plant: &Plant) -> Result<Plant, PlantError> {
        let zpk = plant.zpk();
        let poles = perturb_roots(zpk.poles(), &self.poles)?;
        let zeros = perturb_roots(zpk.zeros(), &self.zeros)?;
        let perturbed = Zpk::new(zeros, poles, zpk.gain() * (1.0 + self.gain))?;
        Plant::from_zpk(
            plant.name(),
            format!("{} (perturbed)", plant.description()),
            plant.units().clone(),
            perturbed,
        )?
        .with_delay(plant.delay() + self.delay)
    }
}

/// `roots` with each group's `(δ_ω, δ_ζ)` applied.
fn perturb_roots(roots: &[Complex64], dev: &[(f64, f64)]) -> Result<Vec<Complex64>, PlantError> {
    let groups = root_groups(roots);
    if groups.len() != dev.len() {
        return Err(PlantError::Perturbation(format!(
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
    /// The draws against `W` (filled in by `nmp::robust::robust`, over its first [`MAX_SPREAD_DRAWS`]
    /// draws at most).
    pub draws: Vec<DrawSpread>,
}

impl FitSpread {
    /// The spreads of `plant`'s roots; refused where it carries no uncertainty.
    pub fn of(plant: &Plant) -> Result<Self, PlantError> {
        let w = plant.uncertainty().ok_or_else(|| {
            PlantError::Perturbation(format!(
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
    pub(crate) fn with_draws(mut self, plant: &Plant, plants: &[Plant]) -> Self {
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

#[cfg(test)]
mod tests {
    use super::*;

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
}
