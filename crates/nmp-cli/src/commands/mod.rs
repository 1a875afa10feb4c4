//! One module per subcommand.

pub mod advise;
pub mod bode;
pub mod ident;
pub mod mrff;
pub mod plant;
pub mod pneumatic;
pub mod reproduce;
pub mod robust;
pub mod sim;
pub mod sweep;
pub mod tables;
pub mod wave;

use crate::error::{CliError, CliResult};

/// Resolves a plant spec.
pub fn load_plant(spec: &str) -> CliResult<nmp::Plant> {
    Ok(nmp::plants::from_spec(spec)?)
}

/// Checks an optional sampling period.
pub fn check_ts(ts: Option<f64>) -> CliResult<Option<f64>> {
    match ts {
        Some(t) if !(t.is_finite() && t > 0.0) => Err(CliError::input(format!(
            "--ts must be a positive number of seconds, got {t}"
        ))),
        other => Ok(other),
    }
}
