//! `nmp robust`: every method designed on the nominal model and run on perturbed plants, with
//! sensor quantization and noise ([`nmp::robust`], in parallel over the samples, with a
//! progress bar); the deterministic sensitivity sweep of one parameter (`--sweep`).

use super::args::{LimitArgs, LoopArgs, PlantOrDefault, TrajArgs};
use super::sim::eng;
use crate::error::{CliError, CliResult};
use crate::output::{print_json, to_json};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use nmp::ff::FfError;
use nmp::plants::perturb::Distribution;
use nmp::robust::{DEFAULT_MAX_SECONDS, Estimate, Progress, duration_text};
use nmp::study::report::robustness_page;
use nmp::study::request::{NO_ROBUST_STUDY, RobustPhase, RobustRequest};
use std::path::PathBuf;

/// Arguments of `nmp robust`.
#[derive(Args, Debug)]
pub struct RobustArgs {
    #[command(flatten)]
    pub plant: PlantOrDefault,
    #[arg(help = super::sim::method_help("Comma-separated methods"), long, default_value_t = super::args::methods_flag(&nmp::robust::DEFAULT_METHODS))]
    pub methods: String,
    #[command(flatten)]
    pub traj: TrajArgs,
    /// Preactuation budget of the finite-preactuation methods \[s\] (default 2.4 τ).
    #[arg(long, allow_hyphen_values = true)]
    pub preactuation: Option<f64>,
    #[command(flatten)]
    pub loop_args: LoopArgs,
    #[command(flatten)]
    pub limits: LimitArgs,
    /// Relative uncertainties of the ZPK form and an extra delay, e.g.
    /// gain=5%,wn=3%,zeta=30%,delay=0:200e-6 (gain: the ZPK gain; wn: every pole's and zero's
    /// natural frequency, each drawn on its own; zeta: every complex pair's damping; delay:
    /// LO:HI seconds, drawn uniformly), or `fit`: each root's spread from the plant file's
    /// measured [uncertainty] (what `nmp fit` writes), normal draws.
    #[arg(long)]
    pub perturb: Option<String>,
    /// How the relative deviations are drawn: uniform on [-a, a] or normal with σ = a
    /// (truncated at 3σ).
    #[arg(long, default_value = "uniform")]
    pub distribution: String,
    /// Perturbed plants (at most 1000000).
    #[arg(long, default_value_t = 500, allow_hyphen_values = true, value_parser = super::whole::<usize>)]
    pub samples: usize,
    /// Seed of the draws (sample i uses stream i: the figures do not depend on the threads).
    #[arg(long, default_value_t = 1, allow_hyphen_values = true, value_parser = super::whole::<u64>)]
    pub seed: u64,
    /// Encoder step of the sensor [output unit] (the reading is a whole number of steps).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub quantization: f64,
    /// RMS of the white measurement noise [output unit].
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub noise: f64,
    /// Time budget of the study [s]: its first runs are timed (about a quarter of a second),
    /// the estimate of the whole is printed to stderr, and a study estimated to take longer is
    /// refused before it goes on; raise it for long studies.
    #[arg(long, default_value_t = DEFAULT_MAX_SECONDS, allow_hyphen_values = true)]
    pub max_seconds: f64,
    /// A deterministic sensitivity sweep PARAM:FROM:TO:N: PARAM gain, wn, zeta, delay,
    /// pole<i>.wn, pole<i>.zeta, zero<i>.wn or zero<i>.zeta (groups numbered from 1 by natural
    /// frequency, a conjugate pair once); FROM and TO relative (-10% or -0.1), seconds for the
    /// delay.
    #[arg(long, allow_hyphen_values = true)]
    pub sweep: Option<String>,
    /// Write an HTML page with the table, the box plots and the sensitivity curves into this
    /// directory.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// The progress bar of a study (drawn where stderr is a terminal) and its estimate, printed
/// to stderr above the bar in any case.
struct Bar {
    bar: ProgressBar,
    /// What the runs are, for the estimate: "perturbed plants", "sweep values".
    runs: &'static str,
}

fn bar(len: usize, what: &str, runs: &'static str) -> Bar {
    let b = ProgressBar::new(len as u64);
    b.set_style(
        ProgressStyle::with_template(&format!("{what} {{bar:40}} {{pos}}/{{len}} {{elapsed}}"))
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    Bar { bar: b, runs }
}

impl Progress for Bar {
    fn done(&self) {
        self.bar.inc(1);
    }

    fn estimate(&self, e: &Estimate) {
        self.bar.suspend(|| {
            eprintln!(
                "nmp robust: {} {}, about {} (the first {} took {:.2} s on {} thread{})",
                e.runs,
                self.runs,
                duration_text(e.seconds),
                e.timed,
                e.timed_seconds,
                e.threads,
                if e.threads == 1 { "" } else { "s" }
            )
        });
    }
}

/// The library's errors, with the flag that raises the time budget named where a study is
/// refused for it.
fn with_budget_flag(e: nmp::Error) -> CliError {
    match &e {
        nmp::Error::Ff(FfError::TooLong {
            seconds,
            runs,
            max_runs,
            ..
        }) if runs <= max_runs => {
            CliError::input(format!("{e} (--max-seconds {:.0})", seconds.ceil()))
        }
        _ => e.into(),
    }
}

impl RobustArgs {
    /// The request these flags ask for.
    pub fn request(&self) -> CliResult<RobustRequest> {
        Ok(RobustRequest {
            setup: self.traj.setup(&self.plant.plant),
            methods: Some(super::sim::method_list(&self.methods)?),
            preactuation: self.preactuation,
            feedback_settings: self.loop_args.settings(),
            limits: self.limits.limits(),
            perturb: self.perturb.clone(),
            distribution: self.distribution.clone(),
            samples: self.samples,
            seed: self.seed,
            quantization: self.quantization,
            noise: self.noise,
            max_seconds: self.max_seconds,
            sweep: self.sweep.clone(),
        })
    }
}

impl Drop for Bar {
    fn drop(&mut self) {
        self.bar.finish_and_clear();
    }
}

/// Runs `nmp robust`.
pub fn run(a: &RobustArgs) -> CliResult {
    crate::output::check_outputs(&[(a.report.as_deref(), "--report", true)])?;
    let request = a.request()?;
    // the settings are refused before the plant is loaded and the feedback designed, the
    // sensor and the budget even before a study is asked for
    if let Err(e) = request.validate() {
        return Err(match e {
            nmp::Error::Ff(FfError::InvalidArgument(m)) if m == NO_ROBUST_STUDY => CliError::input(
                "give --perturb SPEC (e.g. wn=3%), --sweep PARAM:FROM:TO:N, or both",
            ),
            e => e.into(),
        });
    }
    let run = request
        .run(&|phase, runs| -> Box<dyn Progress> {
            Box::new(match phase {
                RobustPhase::Perturbed => bar(runs, "robust", "perturbed plants"),
                RobustPhase::Sweep => bar(runs, "sweep", "sweep values"),
            })
        })
        .map_err(with_budget_flag)?;
    let (plant, study, sens, fb, settings) = (
        &run.setup.plant,
        &run.study,
        &run.sensitivity,
        &run.feedback,
        &run.plan.settings,
    );
    let distribution = settings.distribution;
    let spec = a.perturb.clone().unwrap_or_default();
    if let Some(dir) = &a.report {
        let page = robustness_page(&run.problem()?, study.as_ref(), sens.as_ref(), &spec);
        super::reproduce::write_report(dir, &[page], "nmp robust")?;
    }
    let unit = plant.units().output.clone();
    let unit_in = plant.units().input.clone();
    if a.json {
        return print_json(&to_json(&run.report)?);
    }
    let (traj, ts) = (&run.setup.traj, run.report.ts);
    println!(
        "{} — {}, Ts = {} s, feedback designed on the nominal plant ({})",
        plant.name(),
        traj,
        ts,
        fb.source
    );
    if let Some(s) = &study {
        println!(
            "perturbation {spec} ({}), {} samples, seed {}{}",
            match distribution {
                Distribution::Uniform => "uniform",
                Distribution::Normal => "normal, truncated at 3σ",
            },
            settings.samples,
            settings.seed,
            if settings.quantization > 0.0 || settings.noise_rms > 0.0 {
                format!(
                    "; sensor: step {}, noise {} RMS",
                    eng(settings.quantization, &unit),
                    eng(settings.noise_rms, &unit)
                )
            } else {
                String::new()
            }
        );
        println!(
            "largest |e| on the samples of each run (unstable loops left out of the percentiles):"
        );
        println!();
        println!(
            "{:<13} {:>13} {:>13} {:>13} {:>13} {:>13} {:>9} {:>13}",
            "method", "nominal", "median", "p90", "p99", "max", "unstable", "rms u_fb"
        );
        for m in &s.methods {
            println!(
                "{:<13} {:>13} {:>13} {:>13} {:>13} {:>13} {:>8.1}% {:>13}",
                m.method.name(),
                eng(m.nominal, &unit),
                eng(m.median, &unit),
                eng(m.p90, &unit),
                eng(m.p99, &unit),
                eng(m.max, &unit),
                100.0 * m.unstable_fraction,
                eng(m.rms_feedback, &unit_in)
            );
        }
        for sk in &s.skipped {
            println!("{:<13} not applicable: {}", sk.method.name(), sk.reason);
        }
        if let Some(f) = &s.fit_spread {
            println!();
            println!(
                "spreads from the measured uncertainty W (σ, relative; gain {:.4}):",
                f.gain_sigma
            );
            for r in f.roots.iter().filter(|r| r.hz > 0.0) {
                println!(
                    "  {:<5} {:>10.3} Hz  damping {:>7.4}  W {:.3}  σ_wn {:.2e}  σ_zeta {:.2e}",
                    r.kind, r.hz, r.zeta, r.w, r.wn_sigma, r.zeta_sigma
                );
            }
            if let Some(worst) = f
                .draws
                .iter()
                .max_by(|a, b| (a.p90 / a.w).total_cmp(&(b.p90 / b.w)))
            {
                println!(
                    "  the draws' |P_i/P - 1|, 90th percentile, against W at its {} points: at most {:.2} W (at {:.1} Hz)",
                    f.draws.len(),
                    worst.p90 / worst.w,
                    worst.hz
                );
            }
        }
    }
    if let Some(s) = &sens {
        println!();
        let delay = s.parameter.is_delay();
        println!(
            "sensitivity: largest |e| on the samples against {} ({})",
            a.sweep
                .as_deref()
                .unwrap_or("")
                .split(':')
                .next()
                .unwrap_or(""),
            if delay {
                "extra delay"
            } else {
                "relative deviation"
            }
        );
        print!("{:>10}", if delay { "delay [s]" } else { "deviation" });
        for c in &s.curves {
            print!(" {:>13}", c.method.name());
        }
        println!();
        for (i, v) in s.values.iter().enumerate() {
            if delay {
                print!("{v:>10.3e}");
            } else {
                print!("{:>9.2}%", 100.0 * v);
            }
            for c in &s.curves {
                let e = c.max_error[i];
                let shown = if s.stable[i] {
                    eng(e, &unit)
                } else {
                    "unstable".to_string()
                };
                print!(" {shown:>13}");
            }
            println!();
        }
    }
    Ok(())
}
