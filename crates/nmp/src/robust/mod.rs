//! How the methods hold up on a plant that is not the model: model mismatch, sensor
//! quantization and measurement noise (`nmp robust`).
//!
//! In simulation PPTC is exact; on the dissertation's stage it tracks to 41.1 µm against
//! 0.00491 µm simulated, and CPMI to 72.3 µm against 20.0 (Table 2.2, experiment row). What
//! separates the rows is the error of the model the feedforward is designed on, and the sensor.
//! [`robust`] designs every method on the nominal model ([`Problem::for_method`], as
//! [`compare`](crate::sim::compare::compare) does) and runs each design in the 2-DOF loop of Fig. 2.4 on
//! `samples` perturbed plants ([`SimOptions::true_plant`]), with the feedback controller of
//! the nominal design, optionally measured by a quantizing, noisy [`Sensor`]. Per method it
//! gives the distribution of the largest tracking error on the samples: median, 90th and 99th
//! percentiles and maximum, the fraction of unstable loops and the RMS of the feedback input.
//! [`sensitivity`] is the deterministic counterpart: the largest error against one parameter's
//! mismatch on a grid.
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
//! sample's error is [`compare`](crate::sim::compare::compare)'s `max_error_samples` exactly.

use crate::control::{PidDesign, stabilizes};
use crate::ff::{Feedforward, FfError, Method, Problem, Skipped, design};
use crate::plants::Plant;
use crate::plants::perturb::{
    Deviation, Distribution, FitSpread, MAX_SPREAD_DRAWS, Perturbation, is_real, root_groups,
};
use crate::setting::{SettingError, key};
use crate::sim::{RunFigures, SimOptions, simulate_figures};
use crate::stats::quantile;
use num_complex::Complex64;
use rayon::prelude::*;
use serde::Serialize;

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
    pub fn check(&self) -> Result<(), crate::Error> {
        self.perturbation.check(self.distribution)?;
        if self.samples == 0 {
            return Err(FfError::InvalidArgument(
                "a robustness study needs at least one sample".into(),
            )
            .into());
        }
        Ok(self.check_sensor()?)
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
                    crate::lti::number_text(v)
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

/// The designs of `methods` on the nominal problem, as [`compare`](crate::sim::compare::compare) makes them.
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
        let longest = p.plant().clone().with_delay(p.plant().delay() + extra)?;
        crate::sim::check_loop_states(&longest, p.ts())?;
    }
    Ok(())
}

/// Designs every method of `methods` on the nominal problem `p` (the finite-preactuation
/// methods share `finite_preactuation`, as in [`compare`](crate::sim::compare::compare)) and runs each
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
        let spread = FitSpread::of(p.plant())?;
        let plants = (0..settings.samples.min(MAX_SPREAD_DRAWS))
            .into_par_iter()
            .map(|i| {
                Deviation::draw(
                    p.plant(),
                    &settings.perturbation,
                    settings.distribution,
                    settings.seed,
                    i as u64,
                )
                .apply(p.plant())
            })
            .collect::<Result<Vec<_>, _>>()?;
        Some(spread.with_draws(p.plant(), &plants))
    } else {
        None
    };
    let (designs, skipped) = designs(p, methods, finite_preactuation)?;
    let keep = |runs: Option<Vec<RunFigures>>| runs.map(|r| r.iter().map(Kept::from).collect());
    // the nominal plant's errors with the same sensor (stream of the first sample)
    let nominal: Option<Vec<Kept>> = keep(run_on(
        &Deviation::zero(p.plant()).apply(p.plant())?,
        p.ts(),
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
                p.plant(),
                &settings.perturbation,
                settings.distribution,
                settings.seed,
                i as u64,
            );
            let plant = dev.apply(p.plant())?;
            Ok(keep(run_on(
                &plant,
                p.ts(),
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
        let bad = |why: &str| -> FfError {
            SettingError::new("sweep", key("sweep") + format!(" '{spec}': {why}")).into()
        };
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
        .map(|&v| Ok(parameter.deviation(p.plant(), v)?.apply(p.plant())?))
        .collect::<Result<_, crate::Error>>()?;
    // the longest delay swept, refused before the designs where the loop cannot hold it
    if let Some(longest) = plants
        .iter()
        .filter(|q| q.delay() > p.plant().delay())
        .max_by(|a, b| a.delay().total_cmp(&b.delay()))
    {
        crate::sim::check_loop_states(longest, p.ts())?;
    }
    let (designs, skipped) = designs(p, methods, finite_preactuation)?;
    let outcomes: Vec<Option<Vec<RunFigures>>> = run_timed(
        &format!("the sensitivity sweep of {} values", plants.len()),
        plants.len(),
        MAX_SWEEP_VALUES,
        started,
        settings.max_seconds,
        progress,
        |i| run_on(&plants[i], p.ts(), &designs, feedback, settings.sensor(0)),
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
        // refused before any plant ran: the progress callback (one call a plant) never called
        let ran = std::sync::atomic::AtomicUsize::new(0);
        let tick = || {
            ran.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        };
        let e = robust(&p, &[Method::Pptc], &fb, None, &s, &tick).unwrap_err();
        assert!(
            matches!(
                e,
                crate::Error::Lti(crate::lti::LtiError::DelayTooLong { .. })
            ),
            "{e}"
        );
        let grid = SweepGrid::parse("delay:0:1:3").unwrap();
        let e = sensitivity(&p, &[Method::Pptc], &fb, None, &grid, &s, &tick).unwrap_err();
        assert!(e.to_string().contains("2500 samples"), "{e}");
        assert_eq!(ran.load(std::sync::atomic::Ordering::Relaxed), 0);
    }
}
