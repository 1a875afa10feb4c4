//! `nmp frf`: the frequency response of a measurement, a request ([`FrfRequest`]) and its record
//! ([`FrfReport`]). The estimation is [`crate::ident::frf()`] (the docs of [`crate::ident`] say
//! how).

use crate::ident::{self, Frf, FrfLine, FrfOptions, IdentError};
use crate::setting::{SettingError, key, text};
use serde::Serialize;
use std::path::Path;

/// `nmp frf` / `nmp.frf`: the FRF of a measurement, a CSV file with a header row and the
/// columns of input and output ([`ident::frf()`]).
#[derive(Debug, Clone, Default, PartialEq, Serialize, serde::Deserialize)]
#[serde(default)]
pub struct FrfRequest {
    /// The CSV file (a time column `t` gives the sampling frequency).
    pub data: Option<std::path::PathBuf>,
    /// The input column.
    pub input: Option<String>,
    /// The output column.
    pub output: Option<String>,
    /// Samples per period (`None`: detected from the input).
    pub period: Option<usize>,
    /// Periods left out at the start, the transient (`None`: 1).
    pub skip: Option<usize>,
    /// Sampling frequency \[Hz\] (`None`: from the column `t`).
    pub fs: Option<f64>,
    /// The excited lines as DFT indices (`None`: found from the input spectrum).
    pub lines: Option<Vec<usize>>,
}

/// The result of an [`FrfRequest`].
#[derive(Debug, Clone)]
pub struct FrfStudy {
    /// The record (the `frf` contract).
    pub report: FrfReport,
    /// The FRF.
    pub frf: Frf,
    /// The input column's name.
    pub input: String,
    /// The output column's name.
    pub output: String,
}

/// The record of `nmp frf --json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrfReport {
    /// Sampling frequency \[Hz\].
    pub fs: f64,
    /// Samples per period.
    pub period_samples: usize,
    /// Periods averaged.
    pub periods: usize,
    /// Periods left out at the start.
    pub skipped_periods: usize,
    /// Whether the period was detected.
    pub period_detected: bool,
    /// Whether the lines were found from the input.
    pub lines_detected: bool,
    /// The excited lines.
    pub lines: Vec<FrfLine>,
    /// The spectra at every line of the period's DFT.
    pub spectrum: SpectrumRecord,
}

/// The spectra of an [`FrfReport`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SpectrumRecord {
    /// The frequency of each line \[Hz\].
    pub hz: Vec<f64>,
    /// `|Ū_k|`.
    pub input_amplitude: Vec<f64>,
    /// `|Ȳ_k|`.
    pub output_amplitude: Vec<f64>,
}

impl FrfReport {
    /// The record of `f`.
    pub fn new(f: &Frf) -> Self {
        FrfReport {
            fs: f.fs,
            period_samples: f.period_samples,
            periods: f.periods,
            skipped_periods: f.skipped_periods,
            period_detected: f.period_detected,
            lines_detected: f.lines_detected,
            lines: f.lines.clone(),
            spectrum: SpectrumRecord {
                hz: (0..f.input_spectrum.len()).map(|k| f.line_hz(k)).collect(),
                input_amplitude: f.input_spectrum.clone(),
                output_amplitude: f.output_spectrum.clone(),
            },
        }
    }
}

impl FrfRequest {
    /// The data file and the input and output columns, which are required.
    pub fn validate(&self) -> Result<(&Path, &str, &str), IdentError> {
        let required = |k: &'static str, what: &str| -> IdentError {
            let m = key(k) + format!(" {what} is required");
            SettingError::new(
                k,
                if k == "data" {
                    m
                } else {
                    m + " with " + key("data")
                },
            )
            .into()
        };
        let path = self
            .data
            .as_deref()
            .ok_or_else(|| required("data", "FILE.csv"))?;
        let input = self
            .input
            .as_deref()
            .ok_or_else(|| required("input", "COLUMN"))?;
        let output = self
            .output
            .as_deref()
            .ok_or_else(|| required("output", "COLUMN"))?;
        Ok((path, input, output))
    }

    /// Reads the data and computes the FRF.
    pub fn run(&self) -> Result<FrfStudy, IdentError> {
        let (path, input, output) = self.validate()?;
        let rec = ident::Record::from_path(path)?;
        // what is wrong with the data names its file (a fit reads two: the data and the
        // validation measurement)
        let source = path.display().to_string();
        self.frf_of(&rec, input, output).map_err(|e| match e {
            IdentError::Data(m) if !m.starts_with(&source) => {
                IdentError::Data(format!("{source}: {m}"))
            }
            IdentError::InvalidArgument(m) if m.contains("the data") => {
                IdentError::InvalidArgument(format!("{source}: {m}"))
            }
            e => e,
        })
    }

    fn frf_of(
        &self,
        rec: &ident::Record,
        input: &str,
        output: &str,
    ) -> Result<FrfStudy, IdentError> {
        let u = rec.column(input)?;
        let y = rec.column(output)?;
        let fs = match (self.fs, rec.sampling_frequency()?) {
            (Some(f), _) => f,
            (None, Some(f)) => f,
            (None, None) => {
                return Err(SettingError::new(
                    "fs",
                    text("the data has no time column 't': give the sampling frequency with ")
                        + key("fs"),
                )
                .into());
            }
        };
        let opts = FrfOptions {
            period: self.period,
            skip: self.skip,
            lines: self.lines.clone(),
        };
        let frf = ident::frf(u, y, fs, &opts)?;
        Ok(FrfStudy {
            report: FrfReport::new(&frf),
            frf,
            input: input.to_string(),
            output: output.to_string(),
        })
    }
}

#[cfg(test)]
mod request_tests {
    use super::*;

    /// The file and both columns are required, in that order.
    #[test]
    fn the_data_and_columns_are_required() {
        let mut r = FrfRequest::default();
        assert!(r.run().unwrap_err().to_string().contains("`data`"));
        r.data = Some("x.csv".into());
        assert!(r.run().unwrap_err().to_string().contains("`input`"));
        r.input = Some("u".into());
        assert!(r.run().unwrap_err().to_string().contains("`output`"));
        let r: FrfRequest = serde_json::from_str(r#"{"data": "m.csv", "lines": [3, 5]}"#).unwrap();
        assert_eq!(r.lines, Some(vec![3, 5]));
    }
}
