//! Trials: simulated on one plant ([`run_trials`]: the trials of `nmp learn` in simulation) or
//! measured on the machine ([`next_from_trial`]: `nmp learn --ff --trial`).

use super::law::NormOptimal;
use super::model::LoopModel;
use crate::control::PidDesign;
use crate::ff::table::{FeedforwardTable, MeasuredTrial};
use crate::ff::{Diagnostics, Feedforward, FfError, Method, Problem};
use crate::plants::Plant;
use crate::sim::{ErrorMode, Sensor, SimOptions, simulate};

/// One plant's figures of one trial (true errors).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantTrial {
    /// The largest true `|r - y|` on the samples.
    pub max_error: f64,
    /// The largest true `|r - y|` on the intersample grid.
    pub max_error_intersample: f64,
    /// The RMS of the true `r - y` on the samples.
    pub rms_error: f64,
    /// The largest `|u|` (feedforward and feedback).
    pub max_abs_input: f64,
}

/// One plant's trials.
#[derive(Debug, Clone, PartialEq)]
pub struct PlantTrials {
    /// Per trial, from trial 0.
    pub figures: Vec<PlantTrial>,
    /// Per trial, `‖e‖₂` of the true error on the samples.
    pub norms: Vec<f64>,
    /// With `keep_errors`: the true error on the samples of the first and the last trial.
    pub errors: Option<(Vec<f64>, Vec<f64>)>,
}

/// What every plant's trials share: the problem, the loop, the law, the starting input on the
/// trial's samples and the nominal output the feedback tracks.
pub struct TrialRun<'a> {
    /// The problem (sampling period, reference, window).
    pub problem: &'a Problem<'a>,
    /// The feedback controller (`None`: the feedforward alone).
    pub feedback: Option<&'a PidDesign>,
    /// What the feedback acts on.
    pub error_mode: ErrorMode,
    /// The nominal loop the law learns on.
    pub model: &'a LoopModel,
    /// The learning law.
    pub law: &'a NormOptimal,
    /// The method the tables are labelled with.
    pub method: Method,
    /// The starting design (its frames and preactuation label the tables).
    pub start: &'a Feedforward,
    /// The first sample of a trial.
    pub k0: i64,
    /// The starting input on the trial's samples.
    pub u0: &'a [f64],
    /// The nominal output on the trial's samples.
    pub y_nominal: &'a [f64],
    /// Learning trials after trial 0.
    pub trials: usize,
    /// The sensor's noise RMS (0: none).
    pub noise: f64,
    /// The sensor's quantization step (0: none).
    pub quantization: f64,
    /// The seed of the noise.
    pub seed: u64,
    /// Keep the first and last trial's errors.
    pub keep_errors: bool,
}

impl TrialRun<'_> {
    /// The feedforward of input `u` on the trial's samples.
    fn table(&self, u: Vec<f64>) -> Result<Feedforward, FfError> {
        let last = *u.last().unwrap_or(&0.0);
        Feedforward::new(
            self.method,
            self.problem.ts(),
            self.k0,
            u,
            last,
            self.y_nominal.to_vec(),
            Diagnostics::frames(
                self.start.frame_samples(),
                self.start.preactuation_time(),
                0,
            ),
        )
    }
}

/// The trials on `plant` (the `j`-th of a study: its sensor noise streams): trial 0 with the
/// starting input, then each trial's input updated by the law from the last trial's measured
/// error on the samples; the figures are the true errors (the sensor only measures).
pub fn run_trials(run: &TrialRun, j: usize, plant: &Plant) -> Result<PlantTrials, crate::Error> {
    let (trials, len) = (run.trials, run.u0.len());
    let substeps = crate::sim::DEFAULT_SUBSTEPS;
    let mut u = run.u0.to_vec();
    let mut figures = Vec::with_capacity(trials + 1);
    let mut norms = Vec::with_capacity(trials + 1);
    let (mut first, mut last) = (Vec::new(), Vec::new());
    for k in 0..=trials {
        let ff = run.table(u.clone())?;
        let sensor = (run.noise > 0.0 || run.quantization > 0.0).then_some(Sensor {
            quantization: run.quantization,
            noise_rms: run.noise,
            seed: run.seed,
            stream: (j * (trials + 1) + k) as u64,
        });
        let tr = simulate(
            run.problem,
            &ff,
            &SimOptions {
                feedback: run.feedback,
                error_mode: run.error_mode,
                true_plant: Some(plant),
                substeps,
                sensor,
            },
        )?;
        let n = tr.y.len().min(len);
        let truth: Vec<f64> = (0..n).map(|i| tr.r[i] - tr.y_fine[i * substeps]).collect();
        let max = truth.iter().fold(0.0f64, |m, e| m.max(e.abs()));
        let inter = tr
            .r_fine
            .iter()
            .zip(&tr.y_fine)
            .fold(0.0f64, |m, (r, y)| m.max((r - y).abs()));
        let norm = truth.iter().map(|e| e * e).sum::<f64>().sqrt();
        let u_max = tr
            .u_ff
            .iter()
            .zip(&tr.u_fb)
            .fold(0.0f64, |m, (a, b)| m.max((a + b).abs()));
        if run.keep_errors && k == 0 {
            first = truth.clone();
        }
        if run.keep_errors && k == trials {
            last = truth.clone();
        }
        figures.push(PlantTrial {
            max_error: max,
            max_error_intersample: inter,
            rms_error: norm / (n.max(1) as f64).sqrt(),
            max_abs_input: u_max,
        });
        norms.push(norm);
        if k < trials {
            let e: Vec<f64> = (0..len)
                .map(|i| if i < n { tr.r[i] - tr.y[i] } else { 0.0 })
                .collect();
            u = run.law.update(run.model, &u, &e)?;
        }
    }
    Ok(PlantTrials {
        figures,
        norms,
        errors: run.keep_errors.then_some((first, last)),
    })
}

/// The next trial's feedforward from a measured one ([`next_from_trial`]).
#[derive(Debug, Clone, PartialEq)]
pub struct NextTrial {
    /// The next feedforward on the trial's samples.
    pub table: FeedforwardTable,
    /// The largest `|r - y|` measured in the trial.
    pub measured_max_error: f64,
    /// The largest error the model predicts for the next trial (`e - G Δu`).
    pub predicted_max_error: f64,
}

/// The next feedforward after the trial `trial`, run with `ff` on the loop `model`: `ff`
/// is read on the trial's samples (0 before its table, its last values after) and updated by
/// `law`. A trial with a non-finite sample is refused.
pub fn next_from_trial(
    model: &LoopModel,
    law: &NormOptimal,
    ff: &FeedforwardTable,
    trial: &MeasuredTrial,
) -> Result<NextTrial, FfError> {
    let k0 = trial.k0;
    let n = trial.error.len();
    let u: Vec<f64> = (0..n).map(|i| ff.u_at(k0 + i as i64)).collect();
    let next = law.update(model, &u, &trial.error)?;
    let du: Vec<f64> = next.iter().zip(&u).map(|(a, b)| a - b).collect();
    let dy = model.response(&du);
    let predicted = trial
        .error
        .iter()
        .zip(&dy)
        .fold(0.0f64, |m, (e, d)| m.max((e - d).abs()));
    Ok(NextTrial {
        table: FeedforwardTable {
            k0,
            ts: ff.ts,
            u: next,
            y_nominal: (0..n).map(|i| ff.y_nominal_at(k0 + i as i64)).collect(),
        },
        measured_max_error: trial.error.iter().fold(0.0f64, |m, e| m.max(e.abs())),
        predicted_max_error: predicted,
    })
}
