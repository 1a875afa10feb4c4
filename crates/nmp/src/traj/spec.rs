//! A reference by its spec (`step:height=…` or the path of a TOML file) and the default step.

use super::file::reference_from_toml_str;
use super::{MAX_STEP_DEGREE, PiecewisePolynomial, TrajError};

/// Parses a reference spec: `step[:height=1.6e-3,duration=0.05,degree=15,start=0]` (these are
/// the defaults), or the path of a TOML reference file (see [`reference_from_toml_str`]).
pub fn from_spec(spec: &str) -> Result<PiecewisePolynomial, TrajError> {
    let spec = spec.trim();
    let path = std::path::Path::new(spec);
    if spec.to_ascii_lowercase().ends_with(".toml") || path.is_file() {
        let text = std::fs::read_to_string(path).map_err(|e| TrajError::File {
            path: spec.into(),
            message: format!("cannot read it: {e}"),
        })?;
        return reference_from_toml_str(&text, spec);
    }
    let (name, rest) = spec.split_once(':').unwrap_or((spec, ""));
    if name.trim() != "step" {
        return Err(TrajError::BadSpec {
            spec: spec.into(),
            message:
                "unknown reference; use step:height=…,duration=…,degree=…,start=… or a .toml file"
                    .into(),
        });
    }
    let (mut h, mut d, mut deg, mut t0) = (1.6e-3, 0.05, 15usize, 0.0);
    for part in rest.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let (k, v) = part.split_once('=').ok_or_else(|| TrajError::BadSpec {
            spec: spec.into(),
            message: format!("expected key=value, got '{part}'"),
        })?;
        let num = |v: &str| -> Result<f64, TrajError> {
            v.trim()
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| TrajError::BadSpec {
                    spec: spec.into(),
                    message: format!("'{k}' needs a finite number, got '{}'", v.trim()),
                })
        };
        match k.trim() {
            "height" => h = num(v)?,
            "duration" => d = num(v)?,
            "start" => t0 = num(v)?,
            "degree" => {
                deg = v.trim().parse().map_err(|_| TrajError::BadSpec {
                    spec: spec.into(),
                    message: format!("'degree' needs an odd whole number, got '{}'", v.trim()),
                })?
            }
            other => {
                return Err(TrajError::BadSpec {
                    spec: spec.into(),
                    message: format!(
                        "step has no parameter '{other}' (height, duration, degree, start)"
                    ),
                });
            }
        }
    }
    PiecewisePolynomial::step(h, d, deg, t0)
}

/// The default reference of the dissertation: 1.6 mm in 0.05 s, degree 15.
pub fn default_step() -> PiecewisePolynomial {
    PiecewisePolynomial::step(1.6e-3, 0.05, 15, 0.0).expect("valid defaults")
}

/// The spec of [`default_step`]: the dissertation's 1.6 mm in 50 ms, degree 15.
pub const DEFAULT_STEP_SPEC: &str = "step:height=1.6e-3,duration=0.05,degree=15";

/// `spec`, except that the default step ([`DEFAULT_STEP_SPEC`]) is raised to degree `2n - 1`
/// (at most [`MAX_STEP_DEGREE`]) for a plant of order `n > 8`: the `n - 1` continuous
/// derivatives the state trajectory (2.28) needs.
pub fn step_spec_for_order(spec: &str, order: usize) -> String {
    if spec == DEFAULT_STEP_SPEC && order > 8 {
        let degree = (2 * order - 1).min(MAX_STEP_DEGREE);
        DEFAULT_STEP_SPEC.replace("degree=15", &format!("degree={degree}"))
    } else {
        spec.to_string()
    }
}
