//! `nmp learn`: iterative learning control on the feedforward, in simulation or from a trial
//! measured on the machine, as a request ([`LearnRequest`]) and its records ([`LearnReport`],
//! [`NextTrialReport`]). The learning itself (the loop model, the laws, the convergence check,
//! the trials) is [`crate::learn`]'s, with the measurements behind its defaults; the tables it
//! reads and writes are [`crate::ff::table`]'s.

use super::request::{DesignRequest, FeedbackSettings, PlantSource};
use crate::control::{PidDesign, stabilizes};
use crate::ff::design;
use crate::ff::table::{FeedforwardTable, MAX_TABLE_VALUE, MeasuredTrial, check_coverage, read};
use crate::learn::contraction::Given;
use crate::learn::{
    LawKind, LoopModel, MeasuredLoop, NextTrial, NormOptimal, PlantTrial, PlantTrials, TrialRun,
    contraction_on, default_law, next_from_trial, run_trials, settle,
};
use crate::plants::Plant;
use crate::plants::perturb::{Deviation, Distribution, FitSpread, Perturbation};
use crate::setting::{Message, SettingError, key, text};
use crate::sim::{ErrorMode, SimOptions, simulate};
use crate::stats::quantile;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// `nmp learn` / `nmp.learn` in simulation: method `M`'s feedforward designed on the nominal
/// plant, then `trials` trials on each true plant (`true_plant`, or `samples` plants drawn by
/// `perturb`), each with fresh sensor noise, the feedforward updated after each by
/// [`NormOptimal`] on the nominal loop.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(default)]
pub struct LearnRequest {
    /// Plant (the model), reference, sampling period, method (default PPTC), window, limits.
    #[serde(flatten)]
    pub design: DesignRequest,
    /// The feedback controller, designed on the model.
    #[serde(flatten)]
    pub feedback_settings: FeedbackSettings,
    /// Close the loop (`false`: the feedforward alone is learned).
    pub feedback: bool,
    /// The plant the trials run on (instead of `perturb`).
    pub true_plant: Option<PlantSource>,
    /// The plants the trials run on, drawn from the model ([`Perturbation::parse`]).
    pub perturb: Option<String>,
    /// How `perturb`'s deviations are drawn: `uniform` or `normal`.
    pub distribution: String,
    /// Plants drawn by `perturb`.
    pub samples: usize,
    /// Seed of the draws and of the sensor noise.
    pub seed: u64,
    /// Learning trials after the first run (trial 0).
    pub trials: usize,
    /// RMS of the sensor's white noise \[output unit\] (0: none).
    pub noise: f64,
    /// The sensor's quantization step \[output unit\] (0: none).
    pub quantization: f64,
    /// `β_Δ` (`None`: [`default_law`]).
    pub change_weight: Option<f64>,
    /// `β_u` (`None`: [`default_law`]).
    pub input_weight: Option<f64>,
    /// `γ` (`None`: 1, lowered where a trial would amplify the error on a plant).
    pub learning_gain: Option<f64>,
    /// The learning law: `norm-optimal` (the default) or `inverse` ([`LawKind`]).
    pub law: String,
    /// The cutoff \[Hz\] of the zero-phase low-pass on the measured error (`None`: none).
    pub error_filter_hz: Option<f64>,
    /// Keep the errors of the first and last trial of the median plant (`traces` in the
    /// report, for its plots; not in the JSON, nor a key of the request).
    #[serde(skip)]
    pub traces: bool,
    /// The trial's first sample's time \[s\] (`None`: the starting feedforward's first
    /// sample, e.g. `-t_pa` for PPTC): where it is earlier, the feedforward is zero from there
    /// to its table, and the learning may preactuate (a start without preactuation, ZPETC's or
    /// none, cannot learn what the unstable zeros ask before `t = 0` without it).
    pub trial_start: Option<f64>,
    /// A measured FRF of the plant (what `nmp frf` writes, CSV or JSON): the law's one-trial
    /// amplification on the measured loop is checked at every line below the Nyquist
    /// frequency, with the plants' ([`MeasuredLoop`]).
    pub frf: Option<std::path::PathBuf>,
    /// On the machine: the feedforward that ran (the CSV of `nmp design --out`, `t,u,y_nominal`),
    /// with `trial` instead of `true_plant`/`perturb` ([`LearnRequest::next`]).
    pub ff: Option<std::path::PathBuf>,
    /// On the machine: the measured trial, a CSV with `t` and `error` (`r - y`) or `y`.
    pub trial: Option<std::path::PathBuf>,
}

impl Default for LearnRequest {
    fn default() -> Self {
        LearnRequest {
            design: DesignRequest {
                method: "pptc".into(),
                ..DesignRequest::default()
            },
            feedback_settings: FeedbackSettings::default(),
            feedback: true,
            true_plant: None,
            perturb: None,
            distribution: "uniform".into(),
            samples: 50,
            seed: 1,
            trials: 10,
            noise: 0.0,
            quantization: 0.0,
            change_weight: None,
            input_weight: None,
            learning_gain: None,
            law: "norm-optimal".into(),
            error_filter_hz: None,
            traces: false,
            trial_start: None,
            frf: None,
            ff: None,
            trial: None,
        }
    }
}

/// The most trials a study runs.
pub const MAX_TRIALS: usize = 1000;

/// The largest sensor noise RMS or quantization step a simulated trial may have
/// ([`MAX_TABLE_VALUE`] over ten: the noise's samples stay below the table bound).
pub const MAX_SENSOR_LEVEL: f64 = 1e149;

/// The figures of one trial over the plants.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TrialRecord {
    /// The trial (0: before learning).
    pub trial: usize,
    /// Median over the plants of the largest true `|r - y|` on the samples.
    pub median_max_error: f64,
    /// Its 90th percentile.
    pub p90_max_error: f64,
    /// Its largest.
    pub max_max_error: f64,
    /// Median of the largest true `|r - y|` on the intersample grid.
    pub median_max_error_intersample: f64,
    /// Median of the RMS of the true `r - y` on the samples.
    pub median_rms_error: f64,
    /// The largest `|u|` (feedforward and feedback) over the plants.
    pub max_abs_input: f64,
}

/// The record of `nmp learn --json` (a contract: `trials[]`, `monotone_fraction`,
/// `diverged_fraction`, `samples`, `seed`, `law`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LearnReport {
    /// The model's name.
    pub plant: String,
    /// The method the learning starts from.
    pub method: String,
    /// The reference.
    pub traj: String,
    /// Sampling period \[s\].
    pub ts: f64,
    /// Samples per trial.
    pub trial_samples: usize,
    /// The trial's first sample's time \[s\].
    pub trial_start: f64,
    /// Per trial, over the plants whose loop is stable.
    pub trials: Vec<TrialRecord>,
    /// Plants whose `‖e‖₂` (true, on the samples) never rose from trial to trial.
    pub monotone_fraction: f64,
    /// Plants whose last trial's `‖e‖₂` exceeds the first's, or is not finite.
    pub diverged_fraction: f64,
    /// Plants whose loop the feedback does not stabilize (left out of the figures).
    pub unstable_fraction: f64,
    /// The largest one-trial amplification over the stable plants ([`crate::learn::contraction()`]): below 1,
    /// every trial shrinks the error at every frequency on every plant.
    pub contraction: f64,
    /// The frequency where it is largest \[Hz\].
    pub contraction_hz: f64,
    /// With `frf`: the one-trial amplification on the measured loop (included in
    /// `contraction`), and the line where it is largest \[Hz\].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub frf_contraction: Option<f64>,
    /// Its line \[Hz\].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub frf_contraction_hz: Option<f64>,
    /// What the study found that the figures do not say.
    pub notes: Vec<String>,
    /// Plants.
    pub samples: usize,
    /// Seed.
    pub seed: u64,
    /// The learning law.
    pub law: &'static str,
    /// Its weights.
    pub weights: NormOptimal,
    /// The sensor noise RMS and quantization step.
    pub noise: f64,
    /// The quantization step.
    pub quantization: f64,
    /// With `traces`: the median plant's errors of the first and last trial (not in the JSON).
    #[serde(skip)]
    pub traces: Option<LearnTraces>,
}

/// The errors of one plant's first and last trial (`traces` of [`LearnRequest`]): the plant
/// whose last trial's largest error is the median.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LearnTraces {
    /// The plant's index among the draws.
    pub plant: usize,
    /// Sample times \[s\].
    pub t: Vec<f64>,
    /// `r - y` on the samples of trial 0.
    pub first: Vec<f64>,
    /// `r - y` on the samples of the last trial.
    pub last: Vec<f64>,
}

impl LearnRequest {
    /// Checks the settings before any plant is loaded.
    pub fn validate(&self) -> Result<(LawKind, NormOptimal), crate::Error> {
        let bad = |k: &'static str, m: Message| -> crate::Error { SettingError::new(k, m).into() };
        if self.trials > MAX_TRIALS {
            return Err(bad(
                "trials",
                key("trials") + format!(" {}: at most {MAX_TRIALS}", self.trials),
            ));
        }
        for (name, v) in [("noise", self.noise), ("quantization", self.quantization)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(
                    name,
                    key(name)
                        + format!(" must be a finite number >= 0 in the output's unit, got {v}"),
                ));
            }
            // the noise's samples reach several times its RMS: a tenth of the table bound keeps
            // every measured error's square finite
            if v > MAX_SENSOR_LEVEL {
                return Err(bad(
                    name,
                    key(name)
                        + format!(
                            " = {v:e} is beyond {MAX_SENSOR_LEVEL:e}: the trials' errors would exceed {MAX_TABLE_VALUE:e}, whose square overflows double precision"
                        ),
                ));
            }
        }
        let machine = self.ff.is_some() || self.trial.is_some();
        match (&self.true_plant, &self.perturb) {
            _ if machine => {
                if self.ff.is_none() || self.trial.is_none() {
                    return Err(bad(
                        if self.ff.is_none() { "ff" } else { "trial" },
                        text("learning from a measured trial takes the feedforward that ran (")
                            + key("ff")
                            + ") and the trial ("
                            + key("trial")
                            + ")",
                    ));
                }
                if self.true_plant.is_some() || self.perturb.is_some() {
                    return Err(bad(
                        if self.true_plant.is_some() {
                            "true_plant"
                        } else {
                            "perturb"
                        },
                        text("give a measured trial (")
                            + key("ff")
                            + " and "
                            + key("trial")
                            + ") or plants to simulate ("
                            + key("true_plant")
                            + ", "
                            + key("perturb")
                            + "), not both",
                    ));
                }
            }
            (Some(_), Some(_)) => {
                return Err(bad(
                    "perturb",
                    text("give the plant the trials run on (")
                        + key("true_plant")
                        + ") or the plants to draw ("
                        + key("perturb")
                        + "), not both",
                ));
            }
            (None, None) => {
                return Err(bad(
                    "perturb",
                    text("give the plant the trials run on (")
                        + key("true_plant")
                        + ") or the plants to draw ("
                        + key("perturb")
                        + ", e.g. wn=3%)",
                ));
            }
            _ => {}
        }
        if self.perturb.is_some() && !(1..=crate::robust::MAX_SAMPLES).contains(&self.samples) {
            return Err(bad(
                "samples",
                key("samples")
                    + format!(
                        " must lie in [1, {}], got {}",
                        crate::robust::MAX_SAMPLES,
                        self.samples
                    ),
            ));
        }
        let kind = LawKind::parse(&self.law)?;
        if kind == LawKind::Inverse && self.input_weight.is_some_and(|w| w != 0.0) {
            return Err(bad(
                "input_weight",
                text("the inversion-based law has no input weight: give ")
                    + key("input_weight")
                    + " with the norm-optimal law",
            ));
        }
        let d = default_law(kind, self.noise);
        let law = NormOptimal {
            change_weight: self.change_weight.unwrap_or(d.change_weight),
            input_weight: self.input_weight.unwrap_or(d.input_weight),
            error_filter_hz: self.error_filter_hz,
            learning_gain: self.learning_gain.unwrap_or(d.learning_gain),
        };
        law.check_at(self.design.setup.ts)?;
        Ok((kind, law))
    }

    /// On the machine: the next feedforward from the one that ran (`ff`) and the measured
    /// `trial`, on the model's loop with the feedback (the defaults of [`default_law`] follow
    /// `noise`). Refused, before anything is computed, where the files' times are not the
    /// samples of `ts`, a value is missing or not finite, or the trial starts before the
    /// feedforward's table.
    pub fn next(&self) -> Result<(NextTrial, NextTrialReport), crate::Error> {
        let (kind, mut law) = self.validate()?;
        let (Some(ffp), Some(trp)) = (&self.ff, &self.trial) else {
            return Err(SettingError::new(
                if self.ff.is_none() { "ff" } else { "trial" },
                text("learning from a measured trial takes ") + key("ff") + " and " + key("trial"),
            )
            .into());
        };
        let d = &self.design;
        let setup = d.setup.resolve(Some(super::request::DEFAULT_PLANT))?;
        let ts = setup.ts;
        let ff = FeedforwardTable::from_path(ffp, ts)?;
        let trial =
            MeasuredTrial::from_csv_str(&read(trp)?, &trp.display().to_string(), ts, &|t| {
                setup.reference.eval(t, 0)
            })?;
        check_coverage(&ff, &trial, ffp, trp)?;
        let fb = if self.feedback {
            Some(self.feedback_settings.design(&setup.plant, ts)?)
        } else {
            None
        };
        let model = LoopModel::new(&setup.plant, ts, fb.as_ref())?;
        let measured = self.measured_loop(&model, fb.as_ref())?;
        let mut notes = Vec::new();
        let amplification = measured.as_ref().map(|m| {
            let worst = |l: &NormOptimal| m.contraction(l);
            settle(kind, &mut law, &worst, ts, self.given(), &mut notes)
        });
        let next = next_from_trial(&model, &law, &ff, &trial)?;
        let report = NextTrialReport {
            samples: trial.error.len(),
            trial_start: trial.k0 as f64 * ts,
            measured_max_error: next.measured_max_error,
            predicted_max_error: next.predicted_max_error,
            contraction: amplification.map(|a| a.0),
            contraction_hz: amplification.map(|a| a.1 / (std::f64::consts::TAU * ts)),
            notes,
            law: kind.name(),
            weights: law,
        };
        Ok((next, report))
    }

    /// The measured loop of `frf` beside `model` (`None` without `frf`).
    fn measured_loop(
        &self,
        model: &LoopModel,
        fb: Option<&PidDesign>,
    ) -> Result<Option<MeasuredLoop>, crate::Error> {
        let Some(path) = &self.frf else {
            return Ok(None);
        };
        let data = crate::ident::FitData::from_path(path)?;
        Ok(Some(MeasuredLoop::new(&data, model, fb)?))
    }

    /// Which settings of the law the user gave ([`settle`] keeps them).
    fn given(&self) -> Given {
        Given {
            learning_gain: self.learning_gain.is_some(),
            change_weight: self.change_weight.is_some(),
        }
    }

    /// The plants the trials run on: `true_plant`, or `samples` draws of `perturb` around the
    /// model.
    fn plants(&self, model: &Plant) -> Result<Vec<Plant>, crate::Error> {
        Ok(match (&self.true_plant, &self.perturb) {
            (Some(t), _) => vec![t.resolve()?],
            (None, Some(spec)) => {
                let pert = Perturbation::parse(spec)?;
                let dist = Distribution::parse(&self.distribution)?;
                pert.check(dist)?;
                if pert.fit {
                    // the spreads come from the plant file's [uncertainty]: refused without one
                    FitSpread::of(model)?;
                }
                (0..self.samples)
                    .map(|i| Deviation::draw(model, &pert, dist, self.seed, i as u64).apply(model))
                    .collect::<Result<_, _>>()?
            }
            (None, None) => Vec::new(),
        })
    }

    /// Designs, draws the plants and runs the trials (plants in parallel; the figures do not
    /// depend on the number of threads).
    pub fn run(&self) -> Result<LearnReport, crate::Error> {
        let (kind, mut law) = self.validate()?;
        if self.ff.is_some() {
            return Err(SettingError::new(
                "ff",
                text("a measured trial (")
                    + key("ff")
                    + ", "
                    + key("trial")
                    + ") gives the next feedforward (LearnRequest::next), not a simulated study",
            )
            .into());
        }
        let d = &self.design;
        let method = d.validate()?;
        let setup = d.setup.resolve(Some(super::request::DEFAULT_PLANT))?;
        let p = d.window.problem(&setup, &d.limits)?;
        let ff0 = design(method, &p)?;
        let fb = if self.feedback {
            Some(self.feedback_settings.design(&setup.plant, p.ts())?)
        } else {
            None
        };
        let model = LoopModel::new(&setup.plant, p.ts(), fb.as_ref())?;
        let error_mode = if method.feedback_on_reference() {
            ErrorMode::Reference
        } else {
            ErrorMode::Nominal
        };
        // the trial's samples and the nominal output the feedback tracks, from the nominal run
        let nominal = simulate(
            &p,
            &ff0,
            &SimOptions {
                feedback: fb.as_ref(),
                error_mode,
                substeps: 0,
                ..Default::default()
            },
        )?;
        // an earlier trial start: the nominal output at rest before the simulated window
        let pad = trial_padding(self.trial_start, nominal.k0, nominal.y.len(), &p)?;
        let k0 = nominal.k0 - pad as i64;
        let len = nominal.y.len() + pad;
        let y_nominal: Vec<f64> =
            std::iter::repeat_n(nominal.y_nominal.first().copied().unwrap_or(0.0), pad)
                .chain(nominal.y_nominal.iter().copied())
                .collect();
        let u0: Vec<f64> = (0..len).map(|i| ff0.input_at(k0 + i as i64)).collect();
        let plants = self.plants(&setup.plant)?;
        // each stable plant's loop response on the grid, computed once for every law tried
        let truths: Vec<Option<Vec<num_complex::Complex64>>> = plants
            .par_iter()
            .map(|plant| -> Result<Option<_>, crate::Error> {
                if let Some(fb) = &fb
                    && !stabilizes(plant, p.ts(), fb)?
                {
                    return Ok(None);
                }
                Ok(Some(
                    LoopModel::new(plant, p.ts(), fb.as_ref())?.grid_response(),
                ))
            })
            .collect::<Result<_, _>>()?;
        let nominal_grid = model.grid_response();
        let worst = |law: &NormOptimal| {
            truths
                .par_iter()
                .flatten()
                .map(|t| contraction_on(&nominal_grid, t, model.gain(), p.ts(), law))
                .reduce(|| (0.0, 0.0), |b, c| if c.0 > b.0 { c } else { b })
        };
        let measured = self.measured_loop(&model, fb.as_ref())?;
        let worst_all = |law: &NormOptimal| {
            let plants = worst(law);
            match &measured {
                Some(m) => {
                    let f = m.contraction(law);
                    if f.0 > plants.0 { f } else { plants }
                }
                None => plants,
            }
        };
        let mut notes = Vec::new();
        let amplification = settle(kind, &mut law, &worst_all, p.ts(), self.given(), &mut notes);
        let frf_amp = measured.as_ref().map(|m| m.contraction(&law));
        let hz = |w: f64| w / (std::f64::consts::TAU * p.ts());
        let run = TrialRun {
            problem: &p,
            feedback: fb.as_ref(),
            error_mode,
            model: &model,
            law: &law,
            method,
            start: &ff0,
            k0,
            u0: &u0,
            y_nominal: &y_nominal,
            trials: self.trials,
            noise: self.noise,
            quantization: self.quantization,
            seed: self.seed,
            keep_errors: self.traces,
        };
        let runs: Vec<Option<PlantTrials>> = plants
            .par_iter()
            .enumerate()
            .map(|(j, plant)| -> Result<Option<PlantTrials>, crate::Error> {
                if truths[j].is_none() {
                    return Ok(None);
                }
                Ok(Some(run_trials(&run, j, plant)?))
            })
            .collect::<Result<_, _>>()?;
        let summary = self.summary(&runs, k0, p.ts());
        Ok(LearnReport {
            contraction: amplification.0,
            contraction_hz: hz(amplification.1),
            frf_contraction: frf_amp.map(|a| a.0),
            frf_contraction_hz: frf_amp.map(|a| hz(a.1)),
            notes,
            plant: setup.plant.name().to_string(),
            method: method.name().to_string(),
            traj: setup.traj.clone(),
            ts: p.ts(),
            trial_samples: len,
            trial_start: k0 as f64 * p.ts(),
            trials: summary.trials,
            monotone_fraction: summary.monotone_fraction,
            diverged_fraction: summary.diverged_fraction,
            unstable_fraction: summary.unstable_fraction,
            samples: runs.len(),
            seed: self.seed,
            law: kind.name(),
            weights: law,
            noise: self.noise,
            quantization: self.quantization,
            traces: summary.traces,
        })
    }

    /// The figures of the plants' trials `runs` (`None`: an unstable loop) from sample `k0` at
    /// `ts`: per trial over the stable plants, the fractions, the median plant's traces.
    fn summary(&self, runs: &[Option<PlantTrials>], k0: i64, ts: f64) -> TrialsSummary {
        let trials = self.trials;
        let stable: Vec<&PlantTrials> = runs.iter().flatten().collect();
        let traces = if self.traces {
            let mut order: Vec<(usize, f64)> = runs
                .iter()
                .enumerate()
                .filter_map(|(j, r)| r.as_ref().map(|r| (j, r.figures[trials].max_error)))
                .collect();
            order.sort_by(|a, b| a.1.total_cmp(&b.1));
            order.get(order.len() / 2).and_then(|&(j, _)| {
                let (first, last) = runs[j].as_ref()?.errors.clone()?;
                Some(LearnTraces {
                    plant: j,
                    t: (0..first.len())
                        .map(|i| (k0 + i as i64) as f64 * ts)
                        .collect(),
                    first,
                    last,
                })
            })
        } else {
            None
        };
        let per = |k: usize, f: fn(&PlantTrial) -> f64| -> Vec<f64> {
            let mut v: Vec<f64> = stable.iter().map(|r| f(&r.figures[k])).collect();
            v.sort_by(f64::total_cmp);
            v
        };
        let trials_out = (0..=trials)
            .map(|k| {
                let max = per(k, |t| t.max_error);
                TrialRecord {
                    trial: k,
                    median_max_error: quantile(&max, 0.5),
                    p90_max_error: quantile(&max, 0.9),
                    max_max_error: max.last().copied().unwrap_or(f64::NAN),
                    median_max_error_intersample: quantile(
                        &per(k, |t| t.max_error_intersample),
                        0.5,
                    ),
                    median_rms_error: quantile(&per(k, |t| t.rms_error), 0.5),
                    max_abs_input: per(k, |t| t.max_abs_input)
                        .last()
                        .copied()
                        .unwrap_or(f64::NAN),
                }
            })
            .collect();
        let count = stable.len().max(1) as f64;
        let monotone = stable
            .iter()
            .filter(|r| r.norms.windows(2).all(|w| w[1] <= w[0]))
            .count() as f64
            / count;
        let diverged = stable
            .iter()
            .filter(|r| {
                let (a, b) = (r.norms[0], r.norms[r.norms.len() - 1]);
                !b.is_finite() || b > a
            })
            .count() as f64
            / count;
        TrialsSummary {
            trials: trials_out,
            monotone_fraction: monotone,
            diverged_fraction: diverged,
            unstable_fraction: (runs.len() - stable.len()) as f64 / runs.len().max(1) as f64,
            traces,
        }
    }
}

/// What [`LearnRequest::run`] reads off the plants' trials for its record.
struct TrialsSummary {
    trials: Vec<TrialRecord>,
    monotone_fraction: f64,
    diverged_fraction: f64,
    unstable_fraction: f64,
    traces: Option<LearnTraces>,
}

/// The samples a trial starting at `trial_start` adds before the nominal run's first sample
/// `k0` (of `len` samples): refused where `trial_start` is not a time, lies after `k0` (a trial
/// starts at or before the feedforward's first sample, or it would not see the preactuation),
/// or makes the window exceed the sample budget (checked on the count, before anything is
/// allocated, as `until` is).
fn trial_padding(
    trial_start: Option<f64>,
    k0: i64,
    len: usize,
    p: &crate::ff::Problem,
) -> Result<usize, crate::Error> {
    let Some(t) = trial_start else {
        return Ok(0);
    };
    let bad = |m: Message| -> crate::Error { SettingError::new("trial_start", m).into() };
    if !t.is_finite() {
        return Err(bad(
            key("trial_start") + format!(" must be a time in seconds, got {t}")
        ));
    }
    let first = k0 as f64 * p.ts();
    let pad = (k0 as f64 - (t / p.ts()).round()).max(0.0);
    if t > first + 0.5 * p.ts() {
        return Err(bad(key("trial_start")
            + format!(
                " = {} s lies after the feedforward's first sample (t = {} s): a trial starts at or before it",
                crate::fmt::seconds(t),
                crate::fmt::seconds(first)
            )));
    }
    p.check_budget(
        text("the trial window (") + key("trial_start") + " to the window's end)",
        pad + len as f64,
    )?;
    Ok(pad as usize)
}

/// The record of `nmp learn --ff --trial --json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NextTrialReport {
    /// Samples of the trial (and of the next feedforward).
    pub samples: usize,
    /// The trial's first sample's time \[s\].
    pub trial_start: f64,
    /// The largest `|r - y|` measured.
    pub measured_max_error: f64,
    /// The largest error the model predicts for the next trial.
    pub predicted_max_error: f64,
    /// With `frf`: the law's one-trial amplification on the measured loop.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub contraction: Option<f64>,
    /// The line where it is largest \[Hz\].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub contraction_hz: Option<f64>,
    /// How the law was adjusted to the measured loop, and what the check found.
    pub notes: Vec<String>,
    /// The learning law.
    pub law: &'static str,
    /// Its weights.
    pub weights: NormOptimal,
}
