//! `nmp learn`: iterative learning control on the feedforward, in simulation
//! ([`nmp::learn`], its request [`nmp::study::learn`]).

use super::args::{LimitArgs, LoopArgs, PlantArgs, TrajArgs, WindowArgs};
use crate::error::CliResult;
use crate::output::{csv_bytes, print_json, to_json, write_atomic};
use clap::Args;
use nmp::study::learn::LearnRequest;
use nmp::study::request::{DesignRequest, PlantSource};
use std::path::PathBuf;

/// Arguments of `nmp learn`.
#[derive(Args, Debug)]
pub struct LearnArgs {
    #[command(flatten)]
    pub plant: PlantArgs,
    #[command(flatten)]
    pub traj: TrajArgs,
    #[command(flatten)]
    pub window: WindowArgs,
    #[command(flatten)]
    pub limits: LimitArgs,
    /// The method whose feedforward the learning starts from.
    #[arg(long, default_value = "pptc")]
    pub method: String,
    #[command(flatten)]
    pub loop_args: LoopArgs,
    /// Learn the feedforward alone, without feedback.
    #[arg(long)]
    pub no_feedback: bool,
    /// The plant the trials run on, a plant spec (instead of --perturb).
    #[arg(long, conflicts_with = "perturb")]
    pub true_plant: Option<String>,
    /// The plants the trials run on, drawn from the model as by `nmp robust --perturb`
    /// (e.g. wn=3%).
    #[arg(long)]
    pub perturb: Option<String>,
    /// How --perturb's deviations are drawn: uniform or normal.
    #[arg(long, default_value = "uniform")]
    pub distribution: String,
    /// Plants drawn by --perturb.
    #[arg(long, default_value_t = 50, allow_hyphen_values = true, value_parser = super::whole::<usize>)]
    pub samples: usize,
    /// Seed of the draws and of the sensor noise.
    #[arg(long, default_value_t = 1, allow_hyphen_values = true, value_parser = super::whole::<u64>)]
    pub seed: u64,
    /// Learning trials after the first run (trial 0).
    #[arg(long, default_value_t = 10, allow_hyphen_values = true, value_parser = super::whole::<usize>)]
    pub trials: usize,
    /// RMS of the sensor's white noise [output unit], fresh each trial (0: none).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub noise: f64,
    /// The sensor's quantization step [output unit] (0: none).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub quantization: f64,
    /// The weight of the input's change from trial to trial, relative to the loop's largest
    /// gain squared (default: 1e-10 without sensor noise, 1e-8 with it).
    #[arg(long, allow_hyphen_values = true)]
    pub change_weight: Option<f64>,
    /// The weight of the input itself, relative likewise (default: 0).
    #[arg(long, allow_hyphen_values = true)]
    pub input_weight: Option<f64>,
    /// The fraction of the optimal change taken each trial, in (0, 1] (default: 1, lowered
    /// where a trial would amplify the error on a plant).
    #[arg(long, allow_hyphen_values = true)]
    pub learning_gain: Option<f64>,
    /// The learning law: norm-optimal (weights on the error, the input's change and the
    /// input) or inverse (the lifted pseudo-inverse of the nominal loop, with --learning-gain,
    /// default 1, or 0.5 with --noise, and --error-filter).
    #[arg(long, default_value = "norm-optimal")]
    pub law: String,
    /// The cutoff [Hz] of a zero-phase low-pass on the measured error before the update
    /// (default: none).
    #[arg(long, value_name = "HZ", allow_hyphen_values = true)]
    pub error_filter: Option<f64>,
    /// The trial's first sample's time [s] (default: the starting feedforward's first
    /// sample, -t_pa for PPTC); earlier, the feedforward starts at zero there and the learning
    /// may preactuate (what a start without preactuation, zpetc or fb-only, needs).
    #[arg(long, value_name = "SECONDS", allow_hyphen_values = true)]
    pub trial_start: Option<f64>,
    /// A measured FRF of the plant (the CSV of `nmp frf --out` or its JSON): the law's
    /// one-trial amplification is checked on the measured loop at every line below the
    /// Nyquist frequency (`frf_contraction` in the JSON), and the gain lowered where it
    /// exceeds 1; in simulation and on the machine.
    #[arg(long, value_name = "FILE")]
    pub frf: Option<PathBuf>,
    /// On the machine: the feedforward that ran (the CSV of `nmp design --out` or of a
    /// previous `nmp learn --out`: t,u,y_nominal), with --trial.
    #[arg(long, value_name = "FILE", requires = "trial", conflicts_with_all = ["true_plant", "perturb"])]
    pub ff: Option<PathBuf>,
    /// On the machine: the measured trial, a CSV with t and error (r - y, as `nmp simulate
    /// --out` writes) or t and y, on the same samples.
    #[arg(long, value_name = "FILE", requires = "ff")]
    pub trial: Option<PathBuf>,
    /// Write the next feedforward (t,u,y_nominal on the trial's samples), with --ff.
    #[arg(long, value_name = "FILE", requires = "ff")]
    pub out: Option<PathBuf>,
    /// Write an HTML page with the error against the trial (median and spread over the
    /// plants) and the errors of the first and last trial into this directory.
    #[arg(long, value_name = "DIR", conflicts_with = "ff")]
    pub report: Option<PathBuf>,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

impl LearnArgs {
    /// The request these flags ask for.
    pub fn request(&self) -> LearnRequest {
        LearnRequest {
            design: DesignRequest {
                setup: self.traj.setup(&self.plant.plant),
                method: self.method.clone(),
                window: self.window.window(),
                limits: self.limits.limits(),
            },
            feedback_settings: self.loop_args.settings(),
            feedback: !self.no_feedback,
            true_plant: self.true_plant.clone().map(PlantSource::Spec),
            perturb: self.perturb.clone(),
            distribution: self.distribution.clone(),
            samples: self.samples,
            seed: self.seed,
            trials: self.trials,
            noise: self.noise,
            quantization: self.quantization,
            change_weight: self.change_weight,
            input_weight: self.input_weight,
            learning_gain: self.learning_gain,
            law: self.law.clone(),
            error_filter_hz: self.error_filter,
            frf: self.frf.clone(),
            trial_start: self.trial_start,
            traces: self.report.is_some(),
            ff: self.ff.clone(),
            trial: self.trial.clone(),
        }
    }
}

/// Runs `nmp learn`.
pub fn run(a: &LearnArgs) -> CliResult {
    crate::output::check_outputs(&[
        (a.out.as_deref(), "--out", false),
        (a.report.as_deref(), "--report", true),
    ])?;
    if a.ff.is_some() {
        return run_next(a);
    }
    let request = a.request();
    let r = request.run()?;
    if let Some(dir) = &a.report {
        let setup = request
            .design
            .setup
            .resolve(Some(nmp::study::request::DEFAULT_PLANT))?;
        let page = nmp::study::report::learning_page(&r, &setup.plant.units().output);
        super::reproduce::write_report(dir, &[page], "nmp learn")?;
    }
    if a.json {
        return print_json(&to_json(&r)?);
    }
    println!(
        "{} on {} ({}), Ts = {} s: {} trials of {} samples from t = {:.4} s on {} plant(s), {} (change weight {:e}, input weight {:e}){}",
        r.method,
        r.plant,
        r.traj,
        r.ts,
        r.trials.len() - 1,
        r.trial_samples,
        r.trial_start,
        r.samples,
        r.law,
        r.weights.change_weight,
        r.weights.input_weight,
        if r.noise > 0.0 || r.quantization > 0.0 {
            format!(
                "; sensor noise {:e} RMS, step {:e}",
                r.noise, r.quantization
            )
        } else {
            String::new()
        }
    );
    println!(
        "{:>5} {:>13} {:>13} {:>13} {:>13} {:>13} {:>13}",
        "trial", "median max", "p90 max", "max max", "median inter", "median rms", "max |u|"
    );
    for t in &r.trials {
        println!(
            "{:>5} {:>13.4e} {:>13.4e} {:>13.4e} {:>13.4e} {:>13.4e} {:>13.4e}",
            t.trial,
            t.median_max_error,
            t.p90_max_error,
            t.max_max_error,
            t.median_max_error_intersample,
            t.median_rms_error,
            t.max_abs_input
        );
    }
    println!(
        "monotone {:.1} %, diverged {:.1} %, unstable loops {:.1} %",
        100.0 * r.monotone_fraction,
        100.0 * r.diverged_fraction,
        100.0 * r.unstable_fraction
    );
    if let (Some(c), Some(hz)) = (r.frf_contraction, r.frf_contraction_hz) {
        println!("one-trial amplification on the measured loop: {c:.4} (largest at {hz:.1} Hz)");
    }
    for n in &r.notes {
        println!("note: {n}");
    }
    Ok(())
}

/// `nmp learn --ff --trial [--out]`: the next feedforward from a measured trial.
fn run_next(a: &LearnArgs) -> CliResult {
    let (next, report) = a.request().next()?;
    let bytes = csv_bytes(
        &["t", "u", "y_nominal"],
        next.table.rows().map(|r| r.to_vec()),
    )?;
    match &a.out {
        Some(p) => write_atomic(p, &bytes)?,
        None if !a.json => print!("{}", String::from_utf8_lossy(&bytes)),
        None => {}
    }
    if a.json {
        return print_json(&to_json(&report)?);
    }
    if let Some(p) = &a.out {
        println!(
            "{}: the next feedforward, {} from t = {} s ({}, change weight {}, input weight {})",
            p.display(),
            nmp::fmt::count(report.samples, "sample", "samples"),
            nmp::fmt::seconds(report.trial_start),
            report.law,
            nmp::fmt::scientific(report.weights.change_weight, 1),
            nmp::fmt::scientific(report.weights.input_weight, 1)
        );
        println!(
            "largest |r - y| measured {:.4e}; the model predicts {:.4e} for the next trial",
            report.measured_max_error, report.predicted_max_error
        );
        if let (Some(c), Some(hz)) = (report.contraction, report.contraction_hz) {
            println!(
                "one-trial amplification on the measured loop: {c:.4} (largest at {hz:.1} Hz)"
            );
        }
        for n in &report.notes {
            println!("note: {n}");
        }
    }
    Ok(())
}
