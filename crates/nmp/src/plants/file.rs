//! TOML plant files.
//!
//! ```toml
//! name = "my stage"                 # optional
//! description = "x over f"          # optional
//! num = [470.0, -1.833e5, 1.645e7]  # descending powers of s
//! den = [1.0, 1.0108e4, 1.2452e6, 1.6080e8, 1.1158e10, 2.31e11]
//!
//! [units]                           # optional
//! input = "N"
//! output = "m"
//! ```
//!
//! or, instead of `num`/`den`, zero-pole-gain form with complex numbers as `[re, im]` (a real
//! number may be written plainly; complex ones need their conjugate listed too):
//!
//! ```toml
//! zeros = [250.0, 140.0]
//! poles = [-1e4, [-41.5, 19.44], [-41.5, -19.44], [-12.5, 104.1], [-12.5, -104.1]]
//! gain = 470.0
//! ```
//!
//! Either form may carry an input delay, `delay = 1.2e-4` (seconds, `>= 0`): the model is then
//! `e^{-s delay} G(s)` (what `nmp fit --delay auto` writes), and the model's measured
//! uncertainty (what `nmp fit` writes; `nmp robust --perturb fit` draws plants from it):
//!
//! ```toml
//! [uncertainty]                     # optional: a bound on |P/P_model - 1|
//! hz = [11.0, 13.0, 15.3]           # increasing
//! relative = [0.08, 0.07, 0.09]     # >= 0, one per frequency
//! ```

use super::plant::{Plant, PlantError, Uncertainty, Units};
use crate::lti::{Tf, Zpk};
use crate::poly::Poly;
use num_complex::Complex64;
use serde::Deserialize;
use std::path::Path;

/// A complex number in a plant file: `x` or `[re, im]`.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(untagged)]
pub enum FileRoot {
    /// A real number.
    Real(f64),
    /// `[re, im]`.
    Complex([f64; 2]),
}

/// The `[units]` table.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FileUnits {
    /// Input unit.
    pub input: Option<String>,
    /// Output unit.
    pub output: Option<String>,
}

/// The `[uncertainty]` table.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FileUncertainty {
    /// Frequencies \[Hz\], increasing.
    pub hz: Vec<f64>,
    /// The bound on `|P/P_model - 1|` at each.
    pub relative: Vec<f64>,
}

/// The contents of a plant file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantFile {
    /// Optional name.
    pub name: Option<String>,
    /// Optional description.
    pub description: Option<String>,
    /// Numerator, descending powers of `s`.
    pub num: Option<Vec<f64>>,
    /// Denominator, descending powers of `s`.
    pub den: Option<Vec<f64>>,
    /// Zeros.
    pub zeros: Option<Vec<FileRoot>>,
    /// Poles.
    pub poles: Option<Vec<FileRoot>>,
    /// ZPK gain.
    pub gain: Option<f64>,
    /// Input delay \[s\] (optional, `>= 0`).
    pub delay: Option<f64>,
    /// Units.
    pub units: Option<FileUnits>,
    /// The model's measured uncertainty.
    pub uncertainty: Option<FileUncertainty>,
}

pub(super) fn from_path(path: &Path) -> Result<Plant, PlantError> {
    let shown = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| PlantError::File {
        path: shown.clone(),
        message: format!("cannot read it: {e}"),
    })?;
    from_toml_str(&text, &shown)
}

fn file_err(path: &str, message: impl Into<String>) -> PlantError {
    PlantError::File {
        path: path.into(),
        message: message.into(),
    }
}

fn finite_list(path: &str, field: &str, v: &[f64]) -> Result<(), PlantError> {
    for (i, x) in v.iter().enumerate() {
        if !x.is_finite() {
            return Err(file_err(path, format!("{field}[{i}] is not finite ({x})")));
        }
    }
    Ok(())
}

fn roots(path: &str, field: &str, v: &[FileRoot]) -> Result<Vec<Complex64>, PlantError> {
    v.iter()
        .enumerate()
        .map(|(i, r)| {
            let z = match *r {
                FileRoot::Real(x) => Complex64::new(x, 0.0),
                FileRoot::Complex([re, im]) => Complex64::new(re, im),
            };
            if z.re.is_finite() && z.im.is_finite() {
                Ok(z)
            } else {
                Err(file_err(path, format!("{field}[{i}] is not finite ({z})")))
            }
        })
        .collect()
}

/// Parses a plant file's text; `path` is used in messages and as the default name.
pub fn from_toml_str(text: &str, path: &str) -> Result<Plant, PlantError> {
    let f: PlantFile = toml::from_str(text).map_err(|e| {
        let msg = e.message().to_string();
        let at = e
            .span()
            .map(|s| {
                let line = text[..s.start.min(text.len())].lines().count().max(1);
                format!(" (line {line})")
            })
            .unwrap_or_default();
        file_err(path, format!("malformed TOML{at}: {msg}"))
    })?;
    let units = match &f.units {
        None => Units::default(),
        Some(u) => Units {
            input: u.input.clone().unwrap_or_else(|| "u".into()),
            output: u.output.clone().unwrap_or_else(|| "y".into()),
        },
    };
    let tf_form = f.num.is_some() || f.den.is_some();
    let zpk_form = f.zeros.is_some() || f.poles.is_some() || f.gain.is_some();
    enum Model {
        Tf(Tf<crate::lti::Continuous>),
        Zpk(Zpk<crate::lti::Continuous>),
    }
    let model = match (tf_form, zpk_form) {
        (true, true) => {
            return Err(file_err(
                path,
                "give either num/den or zeros/poles/gain, not both",
            ));
        }
        (false, false) => {
            return Err(file_err(
                path,
                "no model: give num and den (descending powers of s), or poles and gain (and zeros)",
            ));
        }
        (true, false) => {
            let num = f
                .num
                .as_deref()
                .ok_or_else(|| file_err(path, "den given but num missing"))?;
            let den = f
                .den
                .as_deref()
                .ok_or_else(|| file_err(path, "num given but den missing"))?;
            finite_list(path, "num", num)?;
            finite_list(path, "den", den)?;
            if num.iter().all(|v| *v == 0.0) {
                return Err(file_err(path, "num is empty or all zero"));
            }
            if den.iter().all(|v| *v == 0.0) {
                return Err(file_err(path, "den is empty or all zero"));
            }
            Model::Tf(Tf::new(
                Poly::from_descending(num),
                Poly::from_descending(den),
            )?)
        }
        (false, true) => {
            let poles = f
                .poles
                .as_deref()
                .ok_or_else(|| file_err(path, "poles missing"))?;
            let gain = f.gain.ok_or_else(|| file_err(path, "gain missing"))?;
            if !gain.is_finite() {
                return Err(file_err(path, format!("gain is not finite ({gain})")));
            }
            let zeros = roots(path, "zeros", f.zeros.as_deref().unwrap_or(&[]))?;
            let poles = roots(path, "poles", poles)?;
            Model::Zpk(Zpk::new(zeros, poles, gain).map_err(|e| file_err(path, e.to_string()))?)
        }
    };
    let name = f.name.clone().unwrap_or_else(|| path.to_string());
    let description = f
        .description
        .clone()
        .unwrap_or_else(|| format!("plant file {path}"));
    let plant = match model {
        Model::Tf(tf) => Plant::new(name, description, units, tf),
        Model::Zpk(zpk) => Plant::from_zpk(name, description, units, zpk),
    }?;
    let plant = match f.delay {
        None => plant,
        Some(t) => plant
            .with_delay(t)
            .map_err(|e| file_err(path, format!("delay: {e}")))?,
    };
    match f.uncertainty {
        None => Ok(plant),
        Some(u) => Ok(plant.with_uncertainty(
            Uncertainty::new(u.hz, u.relative)
                .map_err(|e| file_err(path, format!("[uncertainty]: {e}")))?,
        )),
    }
}
