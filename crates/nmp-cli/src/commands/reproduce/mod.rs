//! `nmp reproduce`: every experiment of the dissertation our models can reproduce, as an HTML
//! report with SVG plots (`index.html`), the table figures as JSON (`results.json`) and a
//! terminal summary.
//!
//! The experiments are the library's ([`nmp::study::report`], one function per chapter); this
//! module renders them (SVG through [`crate::plot`], the page through [`html`]) and writes the
//! directory in one step ([`crate::output::Outputs`]).

mod html;

use crate::error::{CliError, CliResult};
use crate::output::{Outputs, check_dir};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use nmp::study::report::{CHAPTERS, Chapter, ReportRow, chapters};
use serde_json::json;
use std::path::{Path, PathBuf};

/// Arguments of `nmp reproduce`.
#[derive(Args, Debug)]
pub struct ReproduceArgs {
    /// Output directory (created if missing; its index.html, results.json and figures are
    /// replaced).
    #[arg(long, default_value = "report")]
    pub out: PathBuf,
    /// No progress bar and no summary.
    #[arg(long)]
    pub quiet: bool,
}

/// Refuses, before anything is computed, a report directory that cannot be written
/// ([`check_dir`]: its parent must exist; the directory is created).
pub fn check_report_dir(dir: &Path, flag: &str) -> CliResult {
    check_dir(dir, flag)
}

/// Renders `sections` (every figure as SVG, the page, `results.json`) into the directory
/// `dir` of `outputs` (written with the command's other outputs); returns the table rows.
pub fn add_report(
    outputs: &mut Outputs,
    dir: &Path,
    sections: &[Chapter],
    generated_by: &str,
) -> CliResult<Vec<ReportRow>> {
    let mut files: Vec<(String, Vec<u8>)> = Vec::new();
    for f in sections.iter().flat_map(|s| s.figures()) {
        let svg = crate::plot::render(&f.plot)
            .map_err(|e| CliError::Internal(format!("plot {}: {e}", f.file)))?;
        files.push((f.file.clone(), svg.into_bytes()));
    }
    let rows: Vec<ReportRow> = sections.iter().flat_map(|s| s.rows()).cloned().collect();
    let results = json!({
        "generated_by": generated_by,
        "sections": sections.iter().map(|s| json!({"id": s.id, "title": s.title})).collect::<Vec<_>>(),
        "figures": files.iter().map(|f| f.0.clone()).collect::<Vec<_>>(),
        "rows": rows,
    });
    let text = serde_json::to_string_pretty(&results)
        .map_err(|e| CliError::Internal(format!("JSON encoding failed: {e}")))?;
    files.push(("results.json".into(), text.into_bytes()));
    files.push((
        "index.html".into(),
        html::page(sections, generated_by).into_bytes(),
    ));
    outputs.dir(dir, "report directory", files);
    Ok(rows)
}

/// Renders `sections` and writes them into `dir` in one step ([`add_report`]).
pub fn write_report(
    dir: &Path,
    sections: &[Chapter],
    generated_by: &str,
) -> CliResult<Vec<ReportRow>> {
    let mut o = Outputs::new();
    let rows = add_report(&mut o, dir, sections, generated_by)?;
    o.commit()?;
    Ok(rows)
}

/// Runs `nmp reproduce`.
pub fn run(a: &ReproduceArgs) -> CliResult {
    check_report_dir(&a.out, "--out")?;
    let progress = if a.quiet {
        ProgressBar::hidden()
    } else {
        let pb = ProgressBar::new(CHAPTERS.len() as u64);
        pb.set_style(
            ProgressStyle::with_template("{bar:30} {pos}/{len} {msg}")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        pb
    };
    let start = std::time::Instant::now();
    let mut started = 0;
    // the report runs on embedded models only: any failure is ours, not the user's
    let sections = chapters(|name| {
        if started > 0 {
            progress.inc(1);
        }
        started += 1;
        progress.set_message(name.to_string());
    })
    .map_err(|e| CliError::Internal(e.to_string()))?;
    progress.finish_and_clear();
    let rows = write_report(&a.out, &sections, "nmp reproduce")?;
    if !a.quiet {
        let compared = rows
            .iter()
            .filter(|r| r.difference_relative.is_some())
            .count();
        println!(
            "nmp reproduce: {} sections, {} figures, {} table rows ({} with the dissertation's value beside ours) in {:.1} s",
            sections.len(),
            sections.iter().map(|s| s.figures().count()).sum::<usize>(),
            rows.len(),
            compared,
            start.elapsed().as_secs_f64()
        );
        for r in rows.iter().filter(|r| {
            r.ours.is_some()
                && (r.table == "2.2" || r.table == "7.3" || r.table.starts_with("Fig. 8.14"))
        }) {
            println!(
                "  {:<12} {:<48} dissertation {:>12}  ours {:>12} {}",
                r.table,
                r.quantity,
                html::num(r.dissertation),
                html::num(r.ours),
                r.unit
            );
        }
        println!("report: {}", a.out.join("index.html").display());
    }
    Ok(())
}
