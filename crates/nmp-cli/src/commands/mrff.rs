//! `nmp mrff`: the realizations of the multirate feedforward (Chapter 6), their frame lengths
//! and lifted condition numbers (Table 6.2), and Table 6.1's comparison on the plant.

use super::load_plant;
use super::sim::{DEFAULT_TRAJ, DEFAULT_TS, eng};
use crate::error::CliResult;
use crate::output::print_json;
use clap::Args;
use nmp::ff::modal::{ModalForm, lift_mode};
use nmp::ff::{LiftedPlant, Method, Problem, design};
use nmp::sim::{SimOptions, metrics, simulate};
use serde_json::json;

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
    // the CCF lift may be numerically singular for high orders: reported, not fatal
    let lifted = LiftedPlant::new(plant.tf(), p.ts);
    let mf = ModalForm::new(&p)?;
    let lift = lift_mode(&mf.modes[0], p.ts);
    let ccf_entry = match &lifted {
        Ok(l) => {
            json!({"name": "ccf", "frame_samples": l.frame_samples(), "condition_number": l.condition_number(),
            "condition_number_balanced": l.condition_number_balanced()})
        }
        Err(e) => json!({"name": "ccf", "frame_samples": plant.order(), "condition_number": null,
            "singular": true, "reason": e.to_string()}),
    };
    let realizations = json!([
        ccf_entry,
        {"name": "modal", "frame_samples": mf.modes[0].order, "condition_number": lift.condition,
         "transform_route": mf.route, "transform_residual": mf.residual},
    ]);
    let mut table = Vec::new();
    for m in [Method::Mrff2ndApprox, Method::MrffCcf, Method::MrffModal] {
        let ff = match design(m, &p) {
            Ok(ff) => ff,
            Err(e) if e.is_not_applicable() => {
                table.push(json!({"method": m.name(), "refused": e.to_string()}));
                continue;
            }
            Err(e) => return Err(e.into()),
        };
        let tr = simulate(&p, &ff, &SimOptions::default())?;
        let x = metrics(&p, &tr);
        // the error every 4 T_u (the CCF frames) and every 2 T_u, sample-wise
        let at = |every: i64| tr.max_error_every(every);
        table.push(json!({
            "method": m.name(), "frame_samples": ff.frame_samples,
            "max_error_samples": x.max_error_samples, "max_error_every_n_samples": at(plant.order() as i64),
            "max_error_every_2_samples": at(2), "max_error_intersample": x.max_error_intersample,
        }));
    }
    if a.json {
        return print_json(&json!({
            "plant": plant.name(), "ts": p.ts, "realizations": realizations, "table_6_1": table,
            "modes": mf.modes,
        }));
    }
    println!(
        "{}: multirate feedforward realizations at Ts = {} s",
        plant.name(),
        p.ts
    );
    match &lifted {
        Ok(l) => println!(
            "  ccf    frame {} samples, lifted condition number {:.3e} (balanced, as solved: {:.3e})",
            l.frame_samples(),
            l.condition_number(),
            l.condition_number_balanced()
        ),
        Err(e) => println!("  ccf    frame {} samples: {e}", plant.order()),
    }
    println!(
        "  modal  frame {} samples, lifted condition number {:.3e} (T by {}, residual {:.1e})",
        mf.modes[0].order, lift.condition, mf.route, mf.residual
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
    for row in &table {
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
