//! `nmp tables`: Chapter 9's comparison (Tables 9.1-9.3) computed on one of our plants.

use super::load_plant;
use super::sim::{DEFAULT_TRAJ, DEFAULT_TS, eng};
use crate::error::{CliError, CliResult};
use crate::output::print_json;
use clap::Args;
use nmp::control::DEFAULT_PHASE_MARGIN_DEG;
use nmp::ff::Problem;
use nmp::study::TableOutcome;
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

/// Tables 9.1-9.3 on `plant` with reference `r` at `ts` ([`nmp::study::tables`]): the
/// sampling period used, τ, and one JSON row per method (`max_error`, `dissertation_max_error`,
/// `difference_relative`, or `refused`).
pub fn table_rows(
    plant: &nmp::Plant,
    r: &nmp::traj::PiecewisePolynomial,
    ts: f64,
    controller: Option<&std::path::Path>,
) -> CliResult<(f64, f64, Vec<Value>)> {
    let base = Problem::new(plant, r, ts, None)?;
    if base.dominant_time_constant().is_none() {
        return Err(CliError::input(format!(
            "{} has no unstable zero: Chapter 9's tables need one (for τ)",
            plant.name()
        )));
    }
    let fb = super::sim::feedback_from(plant, base.ts, DEFAULT_PHASE_MARGIN_DEG, controller)?;
    let t = nmp::study::tables(&base, &fb)?;
    let rows = t
        .rows
        .iter()
        .map(|row| {
            let d = &row.printed;
            match &row.outcome {
                TableOutcome::Refused(why) => json!({"table": d.table, "method": d.method.name(),
                    "refused": why, "dissertation_max_error": d.max_error}),
                TableOutcome::Ran {
                    max_error,
                    preactuation_time,
                } => json!({
                    "table": d.table,
                    "method": d.method.name(),
                    "max_error": max_error,
                    "dissertation_max_error": d.max_error,
                    "difference_relative": (max_error - d.max_error) / d.max_error,
                    "preactuation_time": preactuation_time,
                    "preactuation_tau": preactuation_time / t.tau,
                    "preview": d.preview,
                    "preactuation": d.preactuation,
                    "perfect_tracking": d.perfect_tracking,
                }),
            }
        })
        .collect();
    Ok((t.ts, t.tau, rows))
}

/// Runs `nmp tables`.
pub fn run(a: &TablesArgs) -> CliResult {
    let plant = load_plant(&a.plant)?;
    let traj = super::sim::traj_for(&a.traj, plant.order());
    let r = nmp::traj::from_spec(&traj)?;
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
