//! `nmp export`: a design made ready for a C controller (`nmp::study::export`): `DIR/nmp_design.h`
//! (C99, needs only the nmp-c crate's `nmp.h`) and `DIR/design.json` (the same data).

use super::args::LoopArgs;
use super::sim::DesignSpec;
use crate::error::{CliError, CliResult};
use crate::output::{to_json, write_dir_atomic};
use clap::Args;
use nmp::study::export::ExportRequest;
use std::path::PathBuf;

/// Arguments of `nmp export`.
#[derive(Args, Debug)]
pub struct ExportArgs {
    #[command(flatten)]
    pub spec: DesignSpec,
    #[command(flatten)]
    pub loop_args: LoopArgs,
    /// The directory to write nmp_design.h and design.json into (created if missing, in an
    /// existing parent; the two files are replaced together, or nothing is written).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Export this feedforward table instead of designing one (the CSV of `nmp design --out`
    /// or of `nmp learn --out`: t,u,y_nominal, e.g. one learned from trials), as it is (no
    /// --method then; the record's method is `table`).
    #[arg(long, value_name = "FILE")]
    pub ff: Option<PathBuf>,
}

impl ExportArgs {
    /// The request these flags ask for.
    pub fn request(&self) -> ExportRequest {
        ExportRequest {
            design: self.spec.request(),
            feedback_settings: self.loop_args.settings(),
            ff: self.ff.clone(),
        }
    }
}

/// Runs `nmp export`.
pub fn run(a: &ExportArgs) -> CliResult {
    crate::output::check_outputs(&[(Some(a.out.as_path()), "--out", true)])?;
    let e = a.request().run()?;
    let mut json = serde_json::to_string_pretty(&to_json(&e.record)?)
        .map_err(|e| CliError::Internal(format!("JSON encoding failed: {e}")))?;
    json.push('\n');
    write_dir_atomic(
        &a.out,
        "export directory",
        &[
            ("nmp_design.h".to_string(), e.header.into_bytes()),
            ("design.json".to_string(), json.into_bytes()),
        ],
    )?;
    let r = &e.record;
    eprintln!(
        "wrote {}/nmp_design.h and design.json: {} on {}, {} from t = {} s, {}, plant of order {}",
        a.out.display(),
        r.method,
        r.plant,
        nmp::fmt::count(r.u_ff.len(), "sample", "samples"),
        nmp::fmt::seconds(r.t0),
        nmp::fmt::count(
            r.feedback.sections.len(),
            "feedback section",
            "feedback sections"
        ),
        r.plant_model.order
    );
    Ok(())
}
