//! `nmp tables`: Chapter 9's comparison (Tables 9.1-9.3) computed on one of our plants.

use super::load_plant;
use super::sim::{DEFAULT_TRAJ, DEFAULT_TS, eng};
use crate::error::{CliError, CliResult};
use crate::output::print_json;
use clap::Args;
use nmp::control::DEFAULT_PHASE_MARGIN_DEG;
use nmp::ff::{Method, Problem, design};
use nmp::sim::{SimOptions, metrics, simulate};
use serde_json::{Value, json};

/// Arguments of `nmp tables`.
#[derive(Args, Debug)]
pub struct TablesArgs {
    /// Plant spec (needs an unstable zero for τ).
    #[arg(long, default_value = "stage-case8")]
    pub plant: String,
    #[arg(long, help = super::sim::CONTROLLER_HELP)]
    pub controller: Option<std::path::PathBuf>,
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

/// One row: table, method, preactuation in τ (None: the method's own), dissertation value \[m\],
/// preview, preactuation, perfect-tracking period (the dissertation's qualitative columns).
type Spec = (
    &'static str,
    Method,
    Option<f64>,
    f64,
    &'static str,
    &'static str,
    &'static str,
);

const ROWS: [Spec; 11] = [
    (
        "9.1",
        Method::Cpmi,
        None,
        20.0e-6,
        "infinite",
        "infinite",
        "none",
    ),
    (
        "9.1",
        Method::Pptc,
        None,
        0.00491e-6,
        "infinite",
        "infinite",
        "every n T_u, all time",
    ),
    (
        "9.2",
        Method::CpmiTruncated,
        Some(6.0),
        21.6e-6,
        "infinite",
        "finite",
        "none",
    ),
    (
        "9.2",
        Method::PptcTruncated,
        Some(6.0),
        2.22e-6,
        "infinite",
        "finite",
        "none",
    ),
    (
        "9.2",
        Method::Tsa,
        Some(6.0),
        5.49e-6,
        "finite",
        "finite",
        "every T_u for t ≥ t_traj",
    ),
    (
        "9.2",
        Method::Fpptc,
        Some(6.0),
        0.359e-6,
        "infinite",
        "finite",
        "every n T_u for t ≥ 0",
    ),
    (
        "9.2",
        Method::Mintime,
        None,
        48.9e-6,
        "infinite",
        "finite (minimal)",
        "every n T_u for t ≥ 0",
    ),
    (
        "9.3",
        Method::Npzi,
        None,
        1024e-6,
        "0",
        "0",
        "every T_u for t ≥ t_traj",
    ),
    ("9.3", Method::Zmetc, None, 1360e-6, "0", "0", "none"),
    (
        "9.3",
        Method::Zpetc,
        None,
        658e-6,
        "a few samples",
        "a few samples",
        "every T_u for t ≥ t_traj",
    ),
    (
        "9.3",
        Method::Optmrff,
        None,
        212e-6,
        "infinite",
        "0",
        "every n T_u for t ≥ t_traj",
    ),
];

/// Tables 9.1-9.3 on `plant` with reference `r` at `ts`: the sampling period used, τ, and one
/// JSON row per method (`max_error`, `dissertation_max_error`, `difference_relative`, or
/// `refused`).
pub fn table_rows(
    plant: &nmp::Plant,
    r: &nmp::traj::PiecewisePolynomial,
    ts: f64,
    controller: Option<&std::path::Path>,
) -> CliResult<(f64, f64, Vec<Value>)> {
    let base = Problem::new(plant, r, ts, None).map_err(|e| CliError::input(e.to_string()))?;
    let tau = base.dominant_time_constant().ok_or_else(|| {
        CliError::input(format!(
            "{} has no unstable zero: Chapter 9's tables need one (for τ)",
            plant.name()
        ))
    })?;
    let fb = super::sim::feedback_from(plant, base.ts, DEFAULT_PHASE_MARGIN_DEG, controller)?;
    let mut rows: Vec<Value> = Vec::new();
    for (table, method, taus, diss, preview, pre, ptc) in ROWS {
        let p = Problem {
            preactuation: taus.map(|k| k * tau),
            ..base.clone()
        };
        let ff = match design(method, &p) {
            Ok(ff) => ff,
            // a method whose default bounds cannot be met on this plant is reported, not fatal
            Err(e) if e.is_not_applicable() => {
                rows.push(
                    json!({"table": table, "method": method.name(), "refused": e.to_string(),
                    "dissertation_max_error": diss}),
                );
                continue;
            }
            Err(e) => return Err(CliError::input(format!("{}: {e}", method.name()))),
        };
        let tr = simulate(&p, &ff, &SimOptions::with_feedback(&fb))
            .map_err(|e| CliError::input(e.to_string()))?;
        let m = metrics(&p, &tr);
        // PPTC's entry in the dissertation is its error between frames (it is exact at them)
        let ours = if method == Method::Pptc {
            m.max_error_between_frames
        } else {
            m.max_error_samples
        };
        rows.push(json!({
            "table": table,
            "method": method.name(),
            "max_error": ours,
            "dissertation_max_error": diss,
            "difference_relative": (ours - diss) / diss,
            "preactuation_time": ff.preactuation_time,
            "preactuation_tau": ff.preactuation_time / tau,
            "preview": preview,
            "preactuation": pre,
            "perfect_tracking": ptc,
        }));
    }
    Ok((base.ts, tau, rows))
}

/// Runs `nmp tables`.
pub fn run(a: &TablesArgs) -> CliResult {
    let plant = load_plant(&a.plant)?;
    let traj = super::sim::traj_for(&a.traj, plant.order());
    let r = nmp::traj::from_spec(&traj).map_err(|e| CliError::input(e.to_string()))?;
    let (base_ts, tau, rows) = table_rows(&plant, &r, a.ts, a.controller.as_deref())?;
    if a.json {
        return print_json(&json!({
            "plant": plant.name(), "traj": traj, "ts": base_ts, "tau": tau, "rows": rows,
            "note": "the dissertation's figures come from its identified 6th-order model (Fig. 4.1), which it does not print",
        }));
    }
    let unit = &plant.units().output;
    println!(
        "Chapter 9 on {} (τ = {:.5} s); dissertation: identified 6th-order model (not printed)",
        plant.name(),
        tau
    );
    let mut last = "";
    for row in &rows {
        let t = row["table"].as_str().unwrap_or("");
        if let Some(why) = row["refused"].as_str() {
            println!(
                "{:<15} refused: {why}",
                row["method"].as_str().unwrap_or("")
            );
            continue;
        }
        if t != last {
            println!("\nTable {t}");
            println!(
                "{:<15} {:>13} {:>13} {:>9} {:>11}  {:<16} {:<18} perfect tracking",
                "method", "ours", "dissertation", "diff", "t_pa [τ]", "preview", "preactuation"
            );
            last = t;
        }
        println!(
            "{:<15} {:>13} {:>13} {:>8.0}% {:>11.2}  {:<16} {:<18} {}",
            row["method"].as_str().unwrap_or(""),
            eng(row["max_error"].as_f64().unwrap_or(f64::NAN), unit),
            eng(
                row["dissertation_max_error"].as_f64().unwrap_or(f64::NAN),
                unit
            ),
            100.0 * row["difference_relative"].as_f64().unwrap_or(f64::NAN),
            row["preactuation_tau"].as_f64().unwrap_or(f64::NAN),
            row["preview"].as_str().unwrap_or(""),
            row["preactuation"].as_str().unwrap_or(""),
            row["perfect_tracking"].as_str().unwrap_or("")
        );
    }
    Ok(())
}
