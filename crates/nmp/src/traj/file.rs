//! TOML reference files.
//!
//! ```toml
//! # the polynomial step (defaults as shown)
//! type = "step"
//! height = 1.6e-3
//! duration = 0.05
//! degree = 15
//! start = 0.0
//! ```
//!
//! or a general piecewise polynomial, each segment a polynomial in the local time
//! `τ = t - t0` with coefficients in **ascending** powers of `τ`:
//!
//! ```toml
//! type = "piecewise"
//! [[segment]]
//! t0 = 0.0
//! t1 = 0.1
//! coeffs = [0.0, 0.0, 0.0, 10.0, -150.0, 600.0]
//! ```
//!
//! Segments must be contiguous; the reference is 0 before the first and holds its final value
//! after the last.

use super::{PiecewisePolynomial, TrajError};
use crate::poly::Poly;
use serde::Deserialize;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Segment {
    t0: f64,
    t1: f64,
    coeffs: Vec<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RefFile {
    #[serde(rename = "type")]
    kind: String,
    height: Option<f64>,
    duration: Option<f64>,
    degree: Option<usize>,
    start: Option<f64>,
    segment: Option<Vec<Segment>>,
}

/// Parses a reference file's text; `path` is used in messages.
pub fn reference_from_toml_str(text: &str, path: &str) -> Result<PiecewisePolynomial, TrajError> {
    let err = |m: String| TrajError::File {
        path: path.into(),
        message: m,
    };
    let f: RefFile =
        toml::from_str(text).map_err(|e| err(format!("malformed TOML: {}", e.message())))?;
    match f.kind.as_str() {
        "step" => {
            if f.segment.is_some() {
                return Err(err("a step takes no [[segment]]".into()));
            }
            PiecewisePolynomial::step(
                f.height.unwrap_or(1.6e-3),
                f.duration.unwrap_or(0.05),
                f.degree.unwrap_or(15),
                f.start.unwrap_or(0.0),
            )
        }
        "piecewise" => {
            let segs = f.segment.unwrap_or_default();
            if segs.is_empty() {
                return Err(err(
                    "a piecewise reference needs at least one [[segment]]".into()
                ));
            }
            let mut knots = vec![segs[0].t0];
            let mut pieces = Vec::new();
            for (i, s) in segs.iter().enumerate() {
                if i > 0 && s.t0 != knots[knots.len() - 1] {
                    return Err(err(format!(
                        "segment {i} starts at {} but the previous one ends at {}",
                        s.t0,
                        knots[knots.len() - 1]
                    )));
                }
                if s.coeffs.is_empty() {
                    return Err(err(format!("segment {i} has no coefficients")));
                }
                if let Some(j) = s.coeffs.iter().position(|c| !c.is_finite()) {
                    return Err(err(format!("segment {i}: coeffs[{j}] is not finite")));
                }
                knots.push(s.t1);
                pieces.push(Poly::new(s.coeffs.clone()));
            }
            PiecewisePolynomial::new(knots, pieces).map_err(|e| err(e.to_string()))
        }
        other => Err(err(format!("unknown type '{other}' (step or piecewise)"))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_and_piecewise_files() {
        let s = reference_from_toml_str("type = \"step\"\nheight = 1e-3\n", "a.toml").unwrap();
        assert_eq!(s.final_value(), 1e-3);
        // smoothstep 10τ³ - 15τ⁴ + 6τ⁵ on [0, 1] has two continuous derivatives
        let p = reference_from_toml_str(
            "type = \"piecewise\"\n[[segment]]\nt0 = 0.0\nt1 = 1.0\ncoeffs = [0.0, 0.0, 0.0, 10.0, -15.0, 6.0]\n",
            "b.toml",
        )
        .unwrap();
        assert_eq!(p.continuous_derivatives(), 3);
        assert!(
            reference_from_toml_str(
                "type = \"piecewise\"\n[[segment]]\nt0 = 0.0\nt1 = 1.0\ncoeffs = [1.0]\n",
                "c"
            )
            .is_err()
        );
        assert!(reference_from_toml_str("type = \"spline\"\n", "c").is_err());
        assert!(reference_from_toml_str("type = \"step\"\nheight = nan\n", "c").is_err());
    }
}
