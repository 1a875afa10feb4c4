//! `nmp mrff`: the realizations of the multirate feedforward (Chapter 6), their frame lengths
//! and lifted condition numbers (Table 6.2), and Table 6.1's comparison on the plant
//! ([`nmp::study::MrffRequest`]).

use super::args::TrajArgs;
use super::sim::eng;
use crate::error::CliResult;
use crate::output::{print_json, to_json};
use clap::Args;
use nmp::study::MrffRequest;
use nmp::study::mrff::Realization;

/// Arguments of `nmp mrff`.
#[derive(Args, Debug)]
pub struct MrffArgs {
    /// Plant spec.
    #[arg(long, default_value = nmp::study::mrff::DEFAULT_PLANT)]
    pub plant: String,
    #[command(flatten)]
    pub traj: TrajArgs,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

impl MrffArgs {
    /// The request these flags ask for.
    pub fn request(&self) -> MrffRequest {
        MrffRequest {
            setup: self.traj.setup(&self.plant),
        }
    }
}

/// Runs `nmp mrff`.
pub fn run(a: &MrffArgs) -> CliResult {
    let run = a.request().run()?;
    let v = &run.report;
    if a.json {
        return print_json(&to_json(v)?);
    }
    let order = run.setup.plant.order();
    println!(
        "{}: multirate feedforward realizations at Ts = {} s",
        v.plant, v.ts
    );
    for r in &v.realizations {
        match r {
            Realization::Ccf(c) => println!(
                "  ccf    frame {} samples, lifted condition number {:.3e} (balanced, as solved: {:.3e})",
                c.frame_samples, c.condition_number, c.condition_number_balanced
            ),
            Realization::CcfSingular(c) => {
                println!("  ccf    frame {order} samples: {}", c.reason)
            }
            Realization::Modal(m) => println!(
                "  modal  frame {} samples, lifted condition number {:.3e} (T by {}, residual {:.1e})",
                m.frame_samples, m.condition_number, m.transform_route, m.transform_residual
            ),
        }
    }
    println!("\nTable 6.1 (no feedback): largest |r - y|");
    println!(
        "{:<16} {:>14} {:>14} {:>14} {:>14}",
        "method",
        "samples",
        format!("every {order} T_u"),
        "every 2 T_u",
        "intersample"
    );
    let unit = &run.setup.plant.units().output;
    for row in &v.table_6_1 {
        let Some(r) = &row.ran else {
            let why = row.refused.as_deref().unwrap_or("");
            println!("{:<16} refused: {why}", row.method.name());
            continue;
        };
        println!(
            "{:<16} {:>14} {:>14} {:>14} {:>14}",
            row.method.name(),
            eng(r.max_error_samples, unit),
            eng(r.max_error_every_n_samples, unit),
            eng(r.max_error_every_2_samples, unit),
            eng(r.max_error_intersample, unit),
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The flags' defaults are the request's ([`MrffRequest::default`]).
    #[test]
    fn the_defaults_are_the_requests() {
        let a: MrffArgs = super::super::parse_args(&["mrff"]);
        super::super::assert_default_request(
            a.request(),
            MrffRequest::default(),
            Some(nmp::study::mrff::DEFAULT_PLANT),
        );
    }
}
