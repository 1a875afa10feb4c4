//! `nmp robust`: every method designed on the nominal model and run on perturbed plants, with
//! sensor quantization and noise ([`nmp::study::robust`], in parallel over the samples, with a
//! progress bar); the deterministic sensitivity sweep of one parameter (`--sweep`).

use super::load_plant;
use super::sim::{DEFAULT_TRAJ, DEFAULT_TS, LimitArgs, eng, feedback_from, load_traj, traj_for};
use crate::error::{CliError, CliResult};
use crate::output::print_json;
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use nmp::control::DEFAULT_PHASE_MARGIN_DEG;
use nmp::ff::FfError;
use nmp::ff::Problem;
use nmp::study::report::robustness_page;
use nmp::study::robust::{
    DEFAULT_MAX_SECONDS, Distribution, Estimate, Perturbation, Progress, RobustSettings, SweepGrid,
    duration_text, robust, sensitivity,
};
use std::path::PathBuf;

/// The methods `nmp robust` runs by default (Table 2.2's and the finite-preactuation ones).
pub const DEFAULT_METHODS: &str = "fb-only,zpetc,zmetc,npzi,cpmi,pptc,fpptc,mintime";

/// Arguments of `nmp robust`.
#[derive(Args, Debug)]
pub struct RobustArgs {
    /// Plant spec.
    #[arg(long, default_value = "stage-case8")]
    pub plant: String,
    #[arg(help = super::sim::method_help("Comma-separated methods"), long, default_value = DEFAULT_METHODS)]
    pub methods: String,
    /// Reference spec (the default step is raised to degree 2n-1 for a plant of order n > 8).
    #[arg(long, default_value = DEFAULT_TRAJ)]
    pub traj: String,
    /// Sampling period \[s\].
    #[arg(long, default_value_t = DEFAULT_TS, allow_hyphen_values = true)]
    pub ts: f64,
    /// Preactuation budget of the finite-preactuation methods \[s\] (default 2.4 τ).
    #[arg(long, allow_hyphen_values = true)]
    pub preactuation: Option<f64>,
    /// Phase margin of the PID feedback \[deg\] (designed on the nominal plant).
    #[arg(long, default_value_t = DEFAULT_PHASE_MARGIN_DEG, allow_hyphen_values = true)]
    pub phase_margin: f64,
    #[arg(long, help = super::sim::CONTROLLER_HELP)]
    pub controller: Option<PathBuf>,
    #[command(flatten)]
    pub limits: LimitArgs,
    /// Relative uncertainties of the ZPK form and an extra delay, e.g.
    /// gain=5%,wn=3%,zeta=30%,delay=0:200e-6 (gain: the ZPK gain; wn: every pole's and zero's
    /// natural frequency, each drawn on its own; zeta: every complex pair's damping; delay:
    /// LO:HI seconds, drawn uniformly).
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

/// Runs `nmp robust`.
pub fn run(a: &RobustArgs) -> CliResult {
    if let Some(dir) = &a.report {
        super::reproduce::check_report_dir(dir, "--report")?;
    }
    let distribution = Distribution::parse(&a.distribution)?;
    let perturbation = match &a.perturb {
        Some(spec) => Some(Perturbation::parse(spec)?),
        None => None,
    };
    let sweep = a.sweep.as_deref().map(SweepGrid::parse).transpose()?;
    let settings = RobustSettings {
        perturbation: perturbation.unwrap_or_default(),
        distribution,
        samples: a.samples,
        seed: a.seed,
        quantization: a.quantization,
        noise_rms: a.noise,
        max_seconds: a.max_seconds,
    };
    // the settings are refused before the plant is loaded and the feedback designed, the
    // sensor and the budget even before a study is asked for
    settings.check_sensor()?;
    if perturbation.is_none() && sweep.is_none() {
        return Err(CliError::input(
            "give --perturb SPEC (e.g. wn=3%), --sweep PARAM:FROM:TO:N, or both",
        ));
    }
    if perturbation.is_some() {
        settings.check()?;
    }
    let plant = load_plant(&a.plant)?;
    let traj = traj_for(&a.traj, plant.order());
    let r = load_traj(&traj)?;
    let methods = super::sim::parse_methods(&a.methods)?;
    let mut p = Problem::new(&plant, &r, a.ts, None)?;
    a.limits.apply(&mut p)?;
    let fb = feedback_from(&plant, p.ts, a.phase_margin, a.controller.as_deref())?;
    let study = match perturbation {
        Some(_) => {
            let b = bar(settings.samples, "robust", "perturbed plants");
            let out = robust(&p, &methods, &fb, a.preactuation, &settings, &b);
            b.bar.finish_and_clear();
            Some(out.map_err(with_budget_flag)?)
        }
        None => None,
    };
    let sens = match &sweep {
        Some(grid) => {
            let b = bar(grid.values.len(), "sweep", "sweep values");
            let out = sensitivity(&p, &methods, &fb, a.preactuation, grid, &settings, &b);
            b.bar.finish_and_clear();
            Some(out.map_err(with_budget_flag)?)
        }
        None => None,
    };
    let spec = a.perturb.clone().unwrap_or_default();
    if let Some(dir) = &a.report {
        let page = robustness_page(&p, study.as_ref(), sens.as_ref(), &spec);
        super::reproduce::write_report(dir, &[page], "nmp robust")?;
    }
    let unit = plant.units().output.clone();
    let unit_in = plant.units().input.clone();
    if a.json {
        let v = nmp::study::contract::robust_record(
            &plant,
            &traj,
            p.ts,
            &spec,
            &settings,
            study.as_ref(),
            sens.as_ref(),
        );
        return print_json(&v);
    }
    println!(
        "{} — {}, Ts = {} s, feedback designed on the nominal plant ({})",
        plant.name(),
        traj,
        p.ts,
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

#[cfg(test)]
mod tests {
    /// The `--methods` default names the library's default list, in its order.
    #[test]
    fn the_default_methods_are_the_librarys() {
        assert_eq!(
            super::super::sim::parse_methods(super::DEFAULT_METHODS).unwrap(),
            nmp::study::robust::DEFAULT_METHODS.to_vec()
        );
    }
}
