//! `nmp advise`: Chapter 9's decision guide made executable. For the preactuation the user can
//! afford, the dissertation recommends (Section 9, "strategies for compensating unstable
//! zeros"):
//!
//! - infinite (long enough) preactuation: PPTC (truncated PPTC once the budget is several τ);
//! - finite preactuation: FPPTC;
//! - minimum-time preactuation under input/output limits: minimum-time PPTC;
//! - no preactuation: the optimal regeneration without preactuation (optmrff).
//!
//! `advise` designs every candidate of the budget's class (and the classic baselines) on the
//! user's plant and move, simulates each in the 2-DOF loop with the automatically designed PID,
//! and reports the predicted error, peak input and preactuation of each; the recommendation is
//! the guide's method if it meets `--umax`/`--emax`, otherwise the candidate with the smallest
//! error that does, and none if no candidate does.

use super::args::{CONTROLLER_HELP, LimitArgs, PlantArgs, TrajArgs};
use super::sim::eng;
use crate::error::CliResult;
use crate::output::{print_json, to_json};
use clap::Args;
use nmp::study::request::{AdviseRequest, ControllerSource};

/// Arguments of `nmp advise`.
#[derive(Args, Debug)]
pub struct AdviseArgs {
    #[command(flatten)]
    pub plant: PlantArgs,
    #[command(flatten)]
    pub traj: TrajArgs,
    /// Preactuation the application allows \[s\]: 0 for none; omit for unlimited.
    #[arg(long, allow_hyphen_values = true)]
    pub preactuation_budget: Option<f64>,
    #[arg(long, help = CONTROLLER_HELP)]
    pub controller: Option<std::path::PathBuf>,
    #[command(flatten)]
    pub limits: LimitArgs,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

impl AdviseArgs {
    /// The request these flags ask for.
    pub fn request(&self) -> AdviseRequest {
        AdviseRequest {
            setup: self.traj.setup(&self.plant.plant),
            preactuation_budget: self.preactuation_budget,
            controller: self.controller.clone().map(ControllerSource::File),
            limits: self.limits.limits(),
        }
    }
}

/// Runs `nmp advise` ([`nmp::sim::advise`]).
pub fn run(a: &AdviseArgs) -> CliResult {
    let run = a.request().run()?;
    if a.json {
        return print_json(&to_json(&run.report)?);
    }
    let (plant, advice, tau) = (&run.setup.plant, &run.advice, run.report.tau);
    let (class, pick, best, cands) = (
        advice.class,
        advice.recommendation,
        advice.smallest_error,
        &advice.candidates,
    );
    let why = advice.reason.clone();
    let meets = |c: &nmp::sim::advise::AdviceCandidate| c.meets_limits;
    let why = match best {
        Some(m) => format!(
            "{why} ({} has a smaller predicted error within the same limits)",
            m.name()
        ),
        None => why,
    };
    let (uo, ui) = (&plant.units().output, &plant.units().input);
    println!(
        "{} ({}; τ = {}): {why}",
        plant.name(),
        class,
        tau.map(|t| format!("{t:.5} s"))
            .unwrap_or_else(|| "no unstable zero".into())
    );
    println!(
        "{:<16} {:>13} {:>13} {:>13}",
        "method", "max |e|", "peak |u|", "preactuation"
    );
    for c in cands {
        let mark = if Some(c.method) == pick {
            "  ← recommended"
        } else {
            ""
        };
        match &c.refused {
            Some(w) if c.max_error.is_none() => println!("{:<16} refused: {w}", c.method.name()),
            _ => println!(
                "{:<16} {:>13} {:>13} {:>11.4} s  {}{}{mark}",
                c.method.name(),
                eng(c.max_error.unwrap_or(f64::NAN), uo),
                eng(c.peak_input.unwrap_or(f64::NAN), ui),
                c.preactuation_time.unwrap_or(f64::NAN),
                if meets(c) { "" } else { "(outside the limits)" },
                c.refused
                    .as_deref()
                    .map(|w| format!(" {w}"))
                    .unwrap_or_default()
            ),
        }
    }
    Ok(())
}
