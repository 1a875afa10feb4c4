//! `nmp sweep`: the largest tracking error against the preactuation time (Figs. 3.7, 9.1,
//! [`nmp::study::sweep`], in parallel) with a progress bar (indicatif), and the exponential fit
//! of the truncated PPTC error (Section 3.4).

use super::load_plant;
use super::sim::{DEFAULT_TRAJ, DEFAULT_TS};
use crate::error::{CliError, CliResult};
use crate::output::print_json;
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use nmp::control::DEFAULT_PHASE_MARGIN_DEG;
use nmp::ff::{Method, Problem};

/// Arguments of `nmp sweep`.
#[derive(Args, Debug)]
pub struct SweepArgs {
    /// Plant spec.
    #[arg(long, default_value = "stage-case8")]
    pub plant: String,
    #[arg(long, help = super::sim::CONTROLLER_HELP)]
    pub controller: Option<std::path::PathBuf>,
    #[arg(help = super::sim::method_help("Comma-separated methods"), long, default_value = "pptc-truncated,cpmi-truncated,tsa,fpptc")]
    pub methods: String,
    /// Preactuation times FROM:TO:COUNT \[s\] (with --in-tau, in units of τ).
    #[arg(long, default_value = "0.5:8:16", allow_hyphen_values = true)]
    pub preactuation: String,
    /// Read FROM and TO in units of τ, the time constant of the dominant unstable zero.
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set)]
    pub in_tau: bool,
    /// Reference spec (the default step is raised to degree 2n-1 for a plant of order n > 8).
    #[arg(long, default_value = DEFAULT_TRAJ)]
    pub traj: String,
    /// Sampling period \[s\].
    #[arg(long, default_value_t = DEFAULT_TS, allow_hyphen_values = true)]
    pub ts: f64,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// One swept point: method, asked preactuation, largest error, largest error after the
/// preactuation, preactuation actually used.
type Point = (Method, f64, f64, f64, f64);

/// Runs `nmp sweep`.
pub fn run(a: &SweepArgs) -> CliResult {
    let plant = load_plant(&a.plant)?;
    let traj = super::sim::traj_for(&a.traj, plant.order());
    let r = nmp::traj::from_spec(&traj)?;
    let methods = super::sim::parse_methods(&a.methods)?;
    let parts: Vec<&str> = a.preactuation.split(':').collect();
    let bad = || {
        CliError::input(format!(
            "--preactuation must be FROM:TO:COUNT, got '{}'",
            a.preactuation
        ))
    };
    if parts.len() != 3 {
        return Err(bad());
    }
    let from: f64 = parts[0].trim().parse().map_err(|_| bad())?;
    let to: f64 = parts[1].trim().parse().map_err(|_| bad())?;
    let count: usize = parts[2].trim().parse().map_err(|_| bad())?;
    let base = Problem::new(&plant, &r, a.ts, None)?;
    let tau = base.dominant_time_constant();
    let times = nmp::study::contract::sweep_times(&base, from, to, count, a.in_tau)?;
    let fb = super::sim::feedback_from(
        &plant,
        base.ts,
        DEFAULT_PHASE_MARGIN_DEG,
        a.controller.as_deref(),
    )?;
    let bar = ProgressBar::new((methods.len() * times.len()) as u64);
    bar.set_style(
        ProgressStyle::with_template("sweep {bar:40} {pos}/{len} {elapsed}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let points = nmp::study::sweep(&base, &methods, &times, &fb, &|| bar.inc(1));
    bar.finish_and_clear();
    let points = points?;
    let rows: Vec<Point> = points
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
    let v = nmp::study::contract::sweep_record(&plant, &traj, &base, &methods, &points);
    if a.json {
        return print_json(&v);
    }
    let tau_or = |t: f64| tau.map(|tau| t / tau);
    let fit_text = v["methods"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(|m| m.get("fit"))
        .next()
        .map(|f| {
            let (slope, intercept) = (
                f["slope_per_tau"].as_f64().unwrap_or(f64::NAN),
                f["intercept"].as_f64().unwrap_or(f64::NAN),
            );
            format!(
                "truncated PPTC: ‖e‖∞ ≈ exp({slope:.3} t_pa/τ {intercept:+.3}) (fit over {} points; Section 3.4 reports e^(0.94 t_pa/τ - 7.45) with t_pa < 0, i.e. a slope of -0.94 per τ)",
                f["points"]
            )
        });
    let unit_s = plant.units().output.clone();
    println!(
        "{}: largest tracking error against the preactuation (τ = {} s)",
        plant.name(),
        tau.map(|t| format!("{t:.6}")).unwrap_or("n/a".into())
    );
    print!("{:>12} {:>8}", "t_pa [s]", "t_pa/τ");
    for m in &methods {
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
        for m in &methods {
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
