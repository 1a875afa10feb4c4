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

use super::sim::{LimitArgs, eng, load_traj, problem, traj_for};
use crate::error::{CliError, CliResult};
use crate::output::print_json;
use clap::Args;
use nmp::control::DEFAULT_PHASE_MARGIN_DEG;

/// Arguments of `nmp advise`.
#[derive(Args, Debug)]
pub struct AdviseArgs {
    /// Plant spec (name[:key=value,…] or a .toml file).
    #[arg(long)]
    pub plant: String,
    /// Reference (as for `simulate`).
    #[arg(long, default_value = super::sim::DEFAULT_TRAJ)]
    pub traj: String,
    /// Sampling period T_u \[s\].
    #[arg(long, default_value_t = super::sim::DEFAULT_TS, allow_hyphen_values = true)]
    pub ts: f64,
    /// Preactuation the application allows \[s\]: 0 for none; omit for unlimited.
    #[arg(long, allow_hyphen_values = true)]
    pub preactuation_budget: Option<f64>,
    #[arg(long, help = super::sim::CONTROLLER_HELP)]
    pub controller: Option<std::path::PathBuf>,
    #[command(flatten)]
    pub limits: LimitArgs,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// Runs `nmp advise` ([`nmp::study::advise`]).
pub fn run(a: &AdviseArgs) -> CliResult {
    let plant = super::load_plant(&a.plant)?;
    let traj = traj_for(&a.traj, plant.order());
    let r = load_traj(&traj)?;
    super::check_ts(Some(a.ts))?;
    if let Some(b) = a.preactuation_budget
        && !(b.is_finite() && b >= 0.0)
    {
        return Err(CliError::input(format!(
            "--preactuation-budget must be a non-negative number of seconds, got {b}"
        )));
    }
    let mut base = problem(&plant, &r, a.ts, None, None)?;
    a.limits.apply(&mut base)?;
    let tau = base.dominant_time_constant();
    let fb = super::sim::feedback_from(
        &plant,
        base.ts,
        DEFAULT_PHASE_MARGIN_DEG,
        a.controller.as_deref(),
    )?;
    let advice = nmp::study::advise(
        &base,
        &fb,
        a.preactuation_budget,
        a.limits.umax,
        a.limits.emax,
    )?;
    let (class, pick, best, cands) = (
        advice.class,
        advice.recommendation,
        advice.smallest_error,
        &advice.candidates,
    );
    let why = advice.reason.clone();
    let meets = |c: &nmp::study::AdviceCandidate| c.meets_limits;
    if a.json {
        return print_json(&nmp::study::contract::advise_record(
            &plant, &traj, &base, &advice,
        ));
    }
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
