//! `nmp sweep`: the largest tracking error against the preactuation time (Figs. 3.7, 9.1,
//! [`nmp::sim::sweep`], in parallel) with a progress bar (indicatif), and the exponential fit
//! of the truncated PPTC error (Section 3.4).

use super::args::{CONTROLLER_HELP, PlantOrDefault, TrajArgs};
use crate::error::{CliError, CliResult};
use crate::output::{print_json, to_json};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use nmp::ff::Method;
use nmp::study::request::{ControllerSource, SweepRequest};

/// Arguments of `nmp sweep`.
#[derive(Args, Debug)]
pub struct SweepArgs {
    #[command(flatten)]
    pub plant: PlantOrDefault,
    #[arg(long, help = CONTROLLER_HELP)]
    pub controller: Option<std::path::PathBuf>,
    #[arg(help = super::sim::method_help("Comma-separated methods"), long, default_value_t = super::args::methods_flag(&nmp::study::request::SWEEP_METHODS))]
    pub methods: String,
    /// Preactuation times FROM:TO:COUNT \[s\] (with --in-tau, in units of τ).
    #[arg(long, default_value = "0.5:8:16", allow_hyphen_values = true)]
    pub preactuation: String,
    /// Read FROM and TO in units of τ, the time constant of the dominant unstable zero.
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set)]
    pub in_tau: bool,
    #[command(flatten)]
    pub traj: TrajArgs,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// One swept point: method, asked preactuation, largest error, largest error after the
/// preactuation, preactuation actually used.
type Point = (Method, f64, f64, f64, f64);

impl SweepArgs {
    /// The request these flags ask for.
    pub fn request(&self) -> CliResult<SweepRequest> {
        let parts: Vec<&str> = self.preactuation.split(':').collect();
        let bad = || {
            CliError::input(format!(
                "--preactuation must be FROM:TO:COUNT, got '{}'",
                self.preactuation
            ))
        };
        if parts.len() != 3 {
            return Err(bad());
        }
        let from: f64 = parts[0].trim().parse().map_err(|_| bad())?;
        let to: f64 = parts[1].trim().parse().map_err(|_| bad())?;
        let count: usize = parts[2].trim().parse().map_err(|_| bad())?;
        Ok(SweepRequest {
            setup: self.traj.setup(&self.plant.plant),
            methods: Some(super::sim::method_list(&self.methods)?),
            preactuation: (from, to, count),
            in_tau: self.in_tau,
            controller: self.controller.clone().map(ControllerSource::File),
        })
    }
}

/// Runs `nmp sweep`.
pub fn run(a: &SweepArgs) -> CliResult {
    let request = a.request()?;
    let points = request.methods.as_ref().map_or(0, Vec::len) * request.preactuation.2;
    let bar = ProgressBar::new(points as u64);
    bar.set_style(
        ProgressStyle::with_template("sweep {bar:40} {pos}/{len} {elapsed}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let run = request.run(&|| bar.inc(1));
    bar.finish_and_clear();
    let run = run?;
    let (plant, methods, times, tau) = (&run.setup.plant, &run.methods, &run.times, run.report.tau);
    let rows: Vec<Point> = run
        .points
        .iter()
        .map(|p| {
            (
                p.method,
                p.asked,
                p.max_error,
                p.max_error_after_preactuation,
                p.preactuation_time,
            )
        })
        .collect();
    if a.json {
        return print_json(&to_json(&run.report)?);
    }
    let tau_or = |t: f64| tau.map(|tau| t / tau);
    let fit_text = run.report.methods.iter().find_map(|m| m.fit.as_ref()).map(|f| {
        format!(
            "truncated PPTC: ‖e‖∞ ≈ exp({:.3} t_pa/τ {:+.3}) (fit over {} points; Section 3.4 reports e^(0.94 t_pa/τ - 7.45) with t_pa < 0, i.e. a slope of -0.94 per τ)",
            f.slope_per_tau, f.intercept, f.points
        )
    });
    let unit_s = plant.units().output.clone();
    println!(
        "{}: largest tracking error against the preactuation (τ = {} s)",
        plant.name(),
        tau.map(|t| format!("{t:.6}")).unwrap_or("n/a".into())
    );
    print!("{:>12} {:>8}", "t_pa [s]", "t_pa/τ");
    for m in methods {
        print!(" {:>16}", m.name());
    }
    println!();
    for (i, _) in times.iter().enumerate() {
        let t_shown = rows
            .iter()
            .find(|r| r.0 == methods[0])
            .map(|_| {
                rows.iter()
                    .filter(|r| r.0 == methods[0])
                    .nth(i)
                    .map(|r| r.4)
                    .unwrap_or(0.0)
            })
            .unwrap_or(0.0);
        print!(
            "{:>12.5} {:>8.3}",
            t_shown,
            tau_or(t_shown).unwrap_or(f64::NAN)
        );
        for m in methods {
            let v = rows
                .iter()
                .filter(|r| r.0 == *m)
                .nth(i)
                .map(|r| r.2)
                .unwrap_or(f64::NAN);
            let shown = if v.is_nan() {
                "infeasible".to_string()
            } else {
                super::sim::eng(v, &unit_s)
            };
            print!(" {shown:>16}");
        }
        println!();
    }
    if let Some(f) = fit_text {
        println!("\n{f}");
    }
    Ok(())
}
