//! The bounds and the objective of the constrained regenerations (`mintime`, Chapter 4, and
//! `optmrff`, Chapter 5): what a `Problem` carries for them, in a file of their own below the
//! problem and the regenerations (`optimal`), which both use them.

use super::error::FfError;
use serde::Serialize;

/// The objective of the regeneration.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Objective {
    /// `‖e‖₁` on the samples of the window.
    E1,
    /// `‖e‖₂²` on the samples of the window.
    E2,
    /// `‖e‖∞` on the samples of the window (default).
    #[default]
    Einf,
    /// `‖u̇‖∞`: the largest input step between samples (4.5), (5.5).
    Du,
}

impl Objective {
    /// Parses `e1`, `e2`, `einf`, `du`.
    pub fn parse(s: &str) -> Result<Self, FfError> {
        match s.trim().to_ascii_lowercase().as_str() {
            "e1" => Ok(Objective::E1),
            "e2" => Ok(Objective::E2),
            "einf" => Ok(Objective::Einf),
            "du" => Ok(Objective::Du),
            other => Err(FfError::InvalidArgument(format!(
                "unknown objective '{other}': e1, e2, einf or du"
            ))),
        }
    }
}

/// Bounds on every sample and intersample point of the regenerated window.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Constraints {
    /// Lower input bound.
    pub umin: Option<f64>,
    /// Upper input bound.
    pub umax: Option<f64>,
    /// Lower output bound.
    pub ymin: Option<f64>,
    /// Upper output bound.
    pub ymax: Option<f64>,
    /// Lower error bound (`e = r - y`).
    pub emin: Option<f64>,
    /// Upper error bound.
    pub emax: Option<f64>,
}

impl Constraints {
    /// Checks that every bound is finite and every pair ordered.
    pub fn validate(&self) -> Result<(), FfError> {
        for (name, v) in [
            ("umin", self.umin),
            ("umax", self.umax),
            ("ymin", self.ymin),
            ("ymax", self.ymax),
            ("emin", self.emin),
            ("emax", self.emax),
        ] {
            if let Some(v) = v.filter(|v| !v.is_finite()) {
                return Err(FfError::InvalidArgument(format!(
                    "the bound {name} must be finite, got {v}"
                )));
            }
        }
        for (lo, hi, what) in [
            (self.umin, self.umax, "u"),
            (self.ymin, self.ymax, "y"),
            (self.emin, self.emax, "e"),
        ] {
            if let (Some(lo), Some(hi)) = (lo, hi)
                && lo > hi
            {
                return Err(FfError::InvalidArgument(format!(
                    "the bounds on {what} are empty: min {lo} > max {hi}"
                )));
            }
        }
        Ok(())
    }
}
