//! `nmp mrff`: the realizations of the multirate feedforward (Chapter 6), their frame lengths
//! and lifted condition numbers (Table 6.2), and Table 6.1's comparison on the plant.

use super::load_plant;
use super::sim::{DEFAULT_TRAJ, DEFAULT_TS, eng};
use crate::error::CliResult;
use crate::output::print_json;
use clap::Args;
use nmp::ff::Problem;

/// Arguments of `nmp mrff`.
#[derive(Args, Debug)]
pub struct MrffArgs {
    /// Plant spec.
    #[arg(long, default_value = "ch6")]
    pub plant: String,
    /// Sampling period \[s\].
    #[arg(long, default_value_t = DEFAULT_TS, allow_hyphen_values = true)]
    pub ts: f64,
    /// Reference for Table 6.1 (the default step is raised to degree 2n-1 for a plant of order n > 8).
    #[arg(long, default_value = DEFAULT_TRAJ)]
    pub traj: String,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// Runs `nmp mrff`.
pub fn run(a: &MrffArgs) -> CliResult {
    let plant = load_plant(&a.plant)?;
    let traj = super::sim::traj_for(&a.traj, plant.order());
    let r = nmp::traj::from_spec(&traj)?;
    let p = Problem::new(&plant, &r, a.ts, None)?;
    let study = nmp::study::MrffStudy::run(&p)?;
    let v = &study.record;
    if a.json {
        return print_json(v);
    }
    let (ccf, modal) = (&v["realizations"][0], &v["realizations"][1]);
    let num = |x: &serde_json::Value| x.as_f64().unwrap_or(f64::NAN);
    println!(
        "{}: multirate feedforward realizations at Ts = {} s",
        plant.name(),
        p.ts
    );
    match ccf["reason"].as_str() {
        None => println!(
            "  ccf    frame {} samples, lifted condition number {:.3e} (balanced, as solved: {:.3e})",
            ccf["frame_samples"],
            num(&ccf["condition_number"]),
            num(&ccf["condition_number_balanced"])
        ),
        Some(e) => println!("  ccf    frame {} samples: {e}", plant.order()),
    }
    println!(
        "  modal  frame {} samples, lifted condition number {:.3e} (T by {}, residual {:.1e})",
        modal["frame_samples"],
        num(&modal["condition_number"]),
        modal["transform_route"].as_str().unwrap_or(""),
        num(&modal["transform_residual"])
    );
    println!("\nTable 6.1 (no feedback): largest |r - y|");
    println!(
        "{:<16} {:>14} {:>14} {:>14} {:>14}",
        "method",
        "samples",
        format!("every {} T_u", plant.order()),
        "every 2 T_u",
        "intersample"
    );
    let unit = &plant.units().output;
    for row in v["table_6_1"].as_array().into_iter().flatten() {
        if let Some(why) = row["refused"].as_str() {
            println!(
                "{:<16} refused: {why}",
                row["method"].as_str().unwrap_or("")
            );
            continue;
        }
        println!(
            "{:<16} {:>14} {:>14} {:>14} {:>14}",
            row["method"].as_str().unwrap_or(""),
            eng(row["max_error_samples"].as_f64().unwrap_or(f64::NAN), unit),
            eng(
                row["max_error_every_n_samples"]
                    .as_f64()
                    .unwrap_or(f64::NAN),
                unit
            ),
            eng(
                row["max_error_every_2_samples"]
                    .as_f64()
                    .unwrap_or(f64::NAN),
                unit
            ),
            eng(
                row["max_error_intersample"].as_f64().unwrap_or(f64::NAN),
                unit
            ),
        );
    }
    Ok(())
}
