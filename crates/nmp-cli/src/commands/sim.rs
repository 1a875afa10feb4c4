//! `nmp simulate`, `nmp design`, `nmp compare` and `nmp cases`: feedforward design and the 2-DOF
//! simulation of Chapter 2.

use crate::error::{CliError, CliResult};
use crate::output::{Outputs, check_outputs, csv_bytes, print_json, write_atomic};
use clap::Args;
use nmp::ff::Method;
use nmp::sim::Trace;
use std::path::PathBuf;

use super::args::PlantOrDefault;
pub use super::args::{DEFAULT_TRAJ, LimitArgs};
use super::args::{LoopArgs, PlantArgs, TrajArgs, WindowArgs};
use crate::output::to_json;
pub use nmp::study::request::DEFAULT_TS;
use nmp::study::request::{CompareRequest, DesignRequest, PlantSource, SimulateRequest};

/// `what: m1, m2, …` with every method of the registry ([`nmp::ff::METHODS`]), for help
/// texts; `--help` (long) adds each method's line.
pub fn method_help(what: &str) -> String {
    format!("{what}: {}", Method::ALL.map(|m| m.name()).join(", "))
}

/// Each method of the registry with its summary, one a line, for `--help`.
pub fn method_long_help(what: &str) -> String {
    let lines: Vec<String> = nmp::ff::METHODS
        .iter()
        .map(|i| format!("  {:16} {}", i.name, i.summary))
        .collect();
    format!("{what}:\n{}", lines.join("\n"))
}

/// What `nmp simulate` and `nmp design` share: the design asked for.
#[derive(Args, Debug)]
pub struct DesignSpec {
    #[command(flatten)]
    pub plant: PlantArgs,
    #[command(flatten)]
    pub traj: TrajArgs,
    #[command(flatten)]
    pub window: WindowArgs,
    #[command(flatten)]
    pub limits: LimitArgs,
    /// (`nmp design` needs it; `simulate` and `export` take it or `--ff`.)
    #[arg(long, help = method_help("Method"), long_help = method_long_help("Method"))]
    pub method: Option<String>,
}

impl DesignSpec {
    /// The design request these flags ask for (an empty method where none is given: the
    /// library refuses it, or runs `--ff`'s table).
    pub fn request(&self) -> DesignRequest {
        DesignRequest {
            setup: self.traj.setup(&self.plant.plant),
            method: self.method.clone().unwrap_or_default(),
            window: self.window.window(),
            limits: self.limits.limits(),
        }
    }
}

/// Arguments of `nmp simulate`.
#[derive(Args, Debug)]
pub struct SimulateArgs {
    #[command(flatten)]
    pub spec: DesignSpec,
    #[command(flatten)]
    pub loop_args: LoopArgs,
    /// Run the feedforward alone, without feedback.
    #[arg(long)]
    pub no_feedback: bool,
    /// Let the feedback act on r - y (the wrong 2-DOF error of Fig. 2.23).
    #[arg(long)]
    pub wrong_error: bool,
    /// The plant actually driven (model mismatch), a plant spec.
    #[arg(long)]
    pub true_plant: Option<String>,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
    /// Write the trace at the samples as CSV.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write the intersample output as CSV.
    #[arg(long)]
    pub out_intersample: Option<PathBuf>,
    /// Points per sample of the intersample grid (the largest error between the samples).
    #[arg(long, default_value_t = nmp::sim::DEFAULT_SUBSTEPS, allow_hyphen_values = true, value_parser = super::whole::<usize>)]
    pub substeps: usize,
    /// Run this feedforward table as it is (t,u,y_nominal: the CSV of `nmp design --out` or
    /// `nmp learn --out`) instead of designing one (no --method then; the run is labelled
    /// `table`).
    #[arg(long, value_name = "FILE")]
    pub ff: Option<PathBuf>,
}

impl SimulateArgs {
    /// The request these flags ask for.
    pub fn request(&self) -> SimulateRequest {
        SimulateRequest {
            design: self.spec.request(),
            feedback_settings: self.loop_args.settings(),
            feedback: !self.no_feedback,
            wrong_error: self.wrong_error,
            true_plant: self.true_plant.clone().map(PlantSource::Spec),
            keep_trace: self.out.is_some() || self.out_intersample.is_some(),
            substeps: self.substeps,
            ff: self.ff.clone(),
        }
    }
}

/// Arguments of `nmp design`.
#[derive(Args, Debug)]
pub struct DesignArgs {
    #[command(flatten)]
    pub spec: DesignSpec,
    /// Output CSV (t, u, y_nominal); standard output if absent.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Arguments of `nmp compare`.
#[derive(Args, Debug)]
pub struct CompareArgs {
    #[command(flatten)]
    pub plant: PlantOrDefault,
    #[command(flatten)]
    pub traj: TrajArgs,
    #[arg(long, help = method_help("Comma-separated methods (default: all that apply to the plant)"))]
    pub methods: Option<String>,
    #[command(flatten)]
    pub loop_args: LoopArgs,
    /// Preactuation budget of the finite-preactuation methods \[s\] (default 2.4 τ).
    #[arg(long, allow_hyphen_values = true)]
    pub preactuation: Option<f64>,
    #[command(flatten)]
    pub limits: LimitArgs,
    /// Also write an HTML page with the table and the error and input plots into this
    /// directory.
    #[arg(long)]
    pub report: Option<std::path::PathBuf>,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

impl CompareArgs {
    /// The request these flags ask for.
    pub fn request(&self) -> CliResult<CompareRequest> {
        Ok(CompareRequest {
            setup: self.traj.setup(&self.plant.plant),
            methods: self.methods.as_deref().map(method_list).transpose()?,
            feedback_settings: self.loop_args.settings(),
            preactuation: self.preactuation,
            limits: self.limits.limits(),
        })
    }
}

/// Arguments of `nmp cases`.
#[derive(Args, Debug)]
pub struct CasesArgs {
    /// Sampling period \[s\].
    #[arg(long, default_value_t = DEFAULT_TS, allow_hyphen_values = true)]
    pub ts: f64,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

fn trace_csv(tr: &Trace) -> CliResult<Vec<u8>> {
    csv_bytes(
        &nmp::sim::TRACE_COLUMNS,
        (0..tr.y.len()).map(|i| tr.row(i).to_vec()),
    )
}

fn intersample_csv(tr: &Trace) -> CliResult<Vec<u8>> {
    csv_bytes(
        &["t", "r", "y", "error"],
        (0..tr.y_fine.len()).map(|j| {
            let t = tr.k0 as f64 * tr.ts + j as f64 * tr.ts / tr.substeps as f64;
            vec![t, tr.r_fine[j], tr.y_fine[j], tr.r_fine[j] - tr.y_fine[j]]
        }),
    )
}

/// Formats `v` with an SI prefix: `20.1 µm` ([`nmp::fmt::quantity`]).
pub fn eng(v: f64, unit: &str) -> String {
    nmp::fmt::quantity(v, unit)
}

/// Runs `nmp simulate`.
pub fn run_simulate(a: &SimulateArgs) -> CliResult {
    check_outputs(&[
        (a.out.as_deref(), "--out", false),
        (a.out_intersample.as_deref(), "--out-intersample", false),
    ])?;
    let run = a.request().run()?;
    if let Some(tr) = &run.trace {
        let mut outputs = Outputs::new();
        if let Some(path) = &a.out {
            outputs.file(path, trace_csv(tr)?);
        }
        if let Some(path) = &a.out_intersample {
            outputs.file(path, intersample_csv(tr)?);
        }
        outputs.commit()?;
    }
    if a.json {
        return print_json(&to_json(&run.report)?);
    }
    let (plant, ff, m, fb) = (&run.setup.plant, &run.ff, &run.metrics, &run.feedback);
    let u = plant.units();
    let label = match ff.table_source() {
        Some(file) => format!("{} {file}", ff.label()),
        None => ff.label().to_string(),
    };
    println!(
        "{label} on {} ({}), Ts = {} s",
        plant.name(),
        run.setup.traj,
        nmp::fmt::seconds(ff.ts())
    );
    if ff.table_source().is_some() {
        println!(
            "  table: {} from t = {} s; preactuation {} s",
            nmp::fmt::count(ff.u().len(), "sample", "samples"),
            nmp::fmt::seconds(ff.time(0)),
            nmp::fmt::seconds(ff.preactuation_time()),
        );
    } else {
        println!(
            "  frame: {}; preactuation {} s; preview {}",
            nmp::fmt::count(ff.frame_samples(), "sample", "samples"),
            // a whole number of samples times Ts is 0.018000000000000002 in full
            nmp::fmt::seconds(ff.preactuation_time()),
            nmp::fmt::count(ff.preview_samples(), "sample", "samples")
        );
    }
    for (label, value, unit) in [
        ("max error at frames", m.max_error_frames, &u.output),
        ("max error at samples", m.max_error_samples, &u.output),
        (
            "max error between frames",
            m.max_error_between_frames,
            &u.output,
        ),
        ("max error intersample", m.max_error_intersample, &u.output),
        (
            "max error after preactuation",
            m.max_error_after_preactuation,
            &u.output,
        ),
        ("undershoot", m.undershoot, &u.output),
        ("max |u|", m.max_abs_input, &u.input),
        ("max |u_fb|", m.max_abs_feedback, &u.input),
    ] {
        println!("  {label:<28} {}", eng(value, unit));
    }
    if let Some(cn) = ff.lifted_condition_number() {
        println!(
            "  lifted condition number      {cn:.3e} (CCF), {}",
            match ff.lifted_condition_number_balanced() {
                Some(b) if b.is_finite() => format!("{b:.3e} (balanced, solved)"),
                _ => "the balanced one (of the system solved) not available".into(),
            }
        );
    }
    if let Some(fb) = fb {
        println!(
            "  feedback: {}, PM {:.1}°{}, GM {} dB, crossover {:.2} Hz",
            if fb.source == "automatic" {
                "PID + shaping filter"
            } else {
                fb.source.as_str()
            },
            fb.margins.phase_margin_deg.unwrap_or(f64::NAN),
            if fb.target_phase_margin_deg.is_finite() {
                match fb.binding_margin {
                    Some("gain") => format!(
                        " (asked {:.1}°; the {} dB gain margin binds)",
                        fb.target_phase_margin_deg,
                        nmp::control::MIN_GAIN_MARGIN_DB
                    ),
                    _ => format!(" (asked {:.1}°)", fb.target_phase_margin_deg),
                }
            } else {
                String::new()
            },
            fb.margins
                .gain_margin_db
                .map(|g| format!("{g:.1}"))
                .unwrap_or("∞".into()),
            fb.margins.gain_crossover_rad_s.unwrap_or(f64::NAN) / std::f64::consts::TAU
        );
        for n in &fb.notes {
            println!("  feedback note: {n}");
        }
    }
    for n in ff.notes() {
        println!("  note: {n}");
    }
    Ok(())
}

/// Runs `nmp design`.
pub fn run_design(a: &DesignArgs) -> CliResult {
    check_outputs(&[(a.out.as_deref(), "--out", false)])?;
    let designed = a.spec.request().run()?;
    let ff = designed.ff;
    let bytes = csv_bytes(
        &["t", "u", "y_nominal"],
        (0..ff.u().len()).map(|i| vec![ff.time(i), ff.u()[i], ff.y_nominal()[i]]),
    )?;
    match &a.out {
        Some(path) => {
            write_atomic(path, &bytes)?;
            eprintln!(
                "wrote {} ({} from t = {} s, then u = {} held)",
                path.display(),
                nmp::fmt::count(ff.u().len(), "sample", "samples"),
                nmp::fmt::seconds(ff.time(0)),
                eng(ff.u_final(), &designed.setup.plant.units().input)
            );
        }
        None => print!("{}", String::from_utf8_lossy(&bytes)),
    }
    Ok(())
}

pub use nmp::printed::TABLE_2_2_SIM;

/// The entries of a comma-separated `--methods` list (empty entries skipped), refused when
/// none is left; the names are checked by the study.
pub fn method_list(list: &str) -> CliResult<Vec<String>> {
    let methods: Vec<String> = list
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(String::from)
        .collect();
    if methods.is_empty() {
        return Err(CliError::input("--methods is empty"));
    }
    Ok(methods)
}

/// Runs `nmp compare`.
pub fn run_compare(a: &CompareArgs) -> CliResult {
    check_outputs(&[(a.report.as_deref(), "--report", true)])?;
    let request = a.request()?;
    let run = request.run()?;
    let (plant, traj, fb, comparison, report) = (
        &run.setup.plant,
        &run.setup.traj,
        &run.feedback,
        &run.comparison,
        &run.report,
    );
    let (rows, skipped) = (&comparison.rows, &comparison.skipped);
    let default_setup =
        plant.name() == "stage-case8" && a.traj.traj == DEFAULT_TRAJ && report.ts == DEFAULT_TS;
    if let Some(dir) = &a.report {
        let diss = |m: Method| {
            TABLE_2_2_SIM
                .iter()
                .find(|(x, _)| *x == m && default_setup)
                .map(|(_, v)| *v)
        };
        let p = run.problem()?;
        let page = nmp::study::report::comparison_page(&p, traj, comparison, fb, &diss)?;
        super::reproduce::write_report(dir, &[page], "nmp compare")?;
    }
    if a.json {
        return print_json(&to_json(report)?);
    }
    let unit = &plant.units().output;
    println!(
        "{} — {}, Ts = {} s, PID feedback: PM {:.1}°, GM {} dB, crossover {:.2} Hz",
        plant.name(),
        traj,
        report.ts,
        fb.margins.phase_margin_deg.unwrap_or(f64::NAN),
        fb.margins
            .gain_margin_db
            .map(|g| format!("{g:.1}"))
            .unwrap_or("∞".into()),
        fb.margins.gain_crossover_rad_s.unwrap_or(f64::NAN) / std::f64::consts::TAU
    );
    println!();
    println!(
        "{:<13} {:>14} {:>14} {:>14} {:>14} {:>11} {:>12}{}",
        "method",
        "max |e| samples",
        "between frames",
        "intersample",
        "at frames",
        "preact [s]",
        "max |u|",
        if default_setup {
            "   Table 2.2 (sim)"
        } else {
            ""
        }
    );
    for row in rows {
        let diss = TABLE_2_2_SIM
            .iter()
            .find(|(m, _)| *m == row.ff.method())
            .map(|(_, v)| *v);
        let shown = row.metrics.table_error(row.ff.method());
        let cmp = match (default_setup, diss) {
            (true, Some(d)) => format!(
                "   {:>10} ({:+.1} %)",
                eng(d, unit),
                100.0 * (shown - d) / d
            ),
            _ => String::new(),
        };
        println!(
            "{:<13} {:>14} {:>14} {:>14} {:>14} {:>11.4} {:>12}{}",
            row.ff.method().name(),
            eng(row.metrics.max_error_samples, unit),
            eng(row.metrics.max_error_between_frames, unit),
            eng(row.metrics.max_error_intersample, unit),
            eng(row.metrics.max_error_frames, unit),
            row.ff.preactuation_time(),
            eng(row.metrics.max_abs_input, &plant.units().input),
            cmp
        );
    }
    for s in skipped {
        println!("{:<13} not applicable: {}", s.method.name(), s.reason);
    }
    if default_setup {
        println!(
            "\nTable 2.2 compares PPTC's error on the samples between frames (its error at frames is zero);"
        );
        println!(
            "the dissertation's row comes from its identified 8th-order model, ours from (2.56)."
        );
    }
    println!(
        "\nTable 2.2 ordering ZPETC < NPZI < ZMETC < FB only: {}",
        report.table_2_2_ordering.verdict
    );
    println!(
        "Table 3.1 ordering FPPTC < truncated PPTC < TSA (t_pa = {:.4} s{}): {}",
        report.finite_preactuation_time,
        report
            .tau
            .map(|t| format!(" ≈ 2.4 τ, τ = {t:.5} s"))
            .unwrap_or_default(),
        report.table_3_1_ordering.verdict
    );
    Ok(())
}

impl CasesArgs {
    /// The request these flags ask for.
    pub fn request(&self) -> nmp::study::CasesRequest {
        nmp::study::CasesRequest { ts: self.ts }
    }
}

/// Runs `nmp cases`: Section 2.5's eight zero placements ([`nmp::study::CasesRequest`]).
pub fn run_cases(a: &CasesArgs) -> CliResult {
    let report = a.request().run()?;
    if a.json {
        return print_json(&to_json(&report)?);
    }
    println!(
        "Section 2.5: the eight zero placements, PPTC on the default step, Ts = {} s",
        report.ts
    );
    println!(
        "{:<6} {:<44} {:<46} {:>9} {:>9} {:>13}",
        "case", "continuous zeros", "needs", "pre [s]", "post [s]", "|e| frames"
    );
    for c in &report.cases {
        let zs: Vec<String> = c
            .zeros
            .iter()
            .map(|z| crate::output::fmt_complex(z[0], z[1]))
            .collect();
        let zs = if zs.is_empty() {
            "none".to_string()
        } else {
            zs.join(", ")
        };
        // the case number unpadded, as this table has always printed it
        println!(
            "{} {:<44} {:<46} {:>9.4} {:>9.4} {:>13.3e}",
            c.case,
            zs.chars().take(44).collect::<String>(),
            c.needs,
            c.preactuation_time,
            c.postactuation_time,
            c.max_error_frames
        );
    }
    println!(
        "\nPreactuation: the input starts before t = 0 (unstable zeros); postactuation: it settles after the motion (stable zeros),"
    );
    println!(
        "both to 1e-9 of the peak input. The error at every frame is the tracking error of the closed loop, in m."
    );
    Ok(())
}

#[cfg(test)]
mod cases_tests {
    use super::*;

    /// `nmp cases`'s defaults are the request's.
    #[test]
    fn the_cases_defaults_are_the_requests() {
        let a: CasesArgs = super::super::parse_args(&["cases"]);
        super::super::assert_default_request(
            a.request(),
            nmp::study::CasesRequest::default(),
            None,
        );
    }
}
