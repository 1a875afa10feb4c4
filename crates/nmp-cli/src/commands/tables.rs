//! `nmp tables`: Chapter 9's comparison (Tables 9.1-9.3) computed on one of our plants
//! ([`nmp::study::TablesRequest`]).

use super::args::{CONTROLLER_HELP, PlantOrDefault, TrajArgs};
use super::sim::eng;
use crate::error::CliResult;
use crate::output::{print_json, to_json};
use clap::Args;
use nmp::study::request::ControllerSource;
use nmp::study::{TableRecord, TablesRequest};

/// Arguments of `nmp tables`.
#[derive(Args, Debug)]
pub struct TablesArgs {
    #[command(flatten)]
    pub plant: PlantOrDefault,
    #[arg(long, help = CONTROLLER_HELP)]
    pub controller: Option<std::path::PathBuf>,
    #[command(flatten)]
    pub traj: TrajArgs,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

impl TablesArgs {
    /// The request these flags ask for.
    pub fn request(&self) -> TablesRequest {
        TablesRequest {
            setup: self.traj.setup(&self.plant.plant),
            controller: self.controller.clone().map(ControllerSource::File),
        }
    }
}

/// Runs `nmp tables`.
pub fn run(a: &TablesArgs) -> CliResult {
    let run = a.request().run()?;
    let report = &run.report;
    if a.json {
        return print_json(&to_json(report)?);
    }
    let unit = &run.setup.plant.units().output;
    println!(
        "Chapter 9 on {} (τ = {:.5} s); dissertation: identified 6th-order model (not printed)",
        report.plant, report.tau
    );
    let mut last = "";
    for row in &report.rows {
        let TableRecord {
            table,
            method,
            dissertation_max_error,
            ..
        } = row;
        let Some(r) = &row.ran else {
            let why = row.refused.as_deref().unwrap_or("");
            println!("{:<15} refused: {why}", method.name());
            continue;
        };
        if *table != last {
            println!("\nTable {table}");
            println!(
                "{:<15} {:>13} {:>13} {:>9} {:>11}  {:<16} {:<18} perfect tracking",
                "method", "ours", "dissertation", "diff", "t_pa [τ]", "preview", "preactuation"
            );
            last = table;
        }
        println!(
            "{:<15} {:>13} {:>13} {:>8.0}% {:>11.2}  {:<16} {:<18} {}",
            method.name(),
            eng(r.max_error, unit),
            eng(*dissertation_max_error, unit),
            100.0 * r.difference_relative,
            r.preactuation_tau,
            r.preview,
            r.preactuation,
            r.perfect_tracking
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The flags' defaults are the request's ([`TablesRequest::default`]).
    #[test]
    fn the_defaults_are_the_requests() {
        let a: TablesArgs = super::super::parse_args(&["tables"]);
        super::super::assert_default_request(
            a.request(),
            TablesRequest::default(),
            Some(nmp::study::request::DEFAULT_PLANT),
        );
    }
}
