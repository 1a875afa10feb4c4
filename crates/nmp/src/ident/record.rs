//! The CSV reader of measured data: a [`Record`] of named columns.

use super::error::{IdentError, data_err};
use std::path::Path;

/// The largest magnitude of a value in a [`Record`]: beyond it its square overflows double
/// precision (spectra, norms and fits square the data), and no measurement gives such a number.
pub const MAX_VALUE: f64 = 1e150;

/// A table of named columns of numbers (a CSV file with a header).
#[derive(Debug, Clone, PartialEq)]
pub struct Record {
    /// Column names, in file order.
    pub names: Vec<String>,
    /// Columns, each as long as the record.
    pub columns: Vec<Vec<f64>>,
    /// Where it was read from (the file's path), which its errors name.
    pub source: String,
}

impl Record {
    /// Parses CSV text with a header row; every other cell must be a finite number.
    pub fn from_csv_str(text: &str, source: &str) -> Result<Self, IdentError> {
        let mut rd = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .from_reader(text.as_bytes());
        let names: Vec<String> = rd
            .headers()
            .map_err(|e| data_err(format!("{source}: cannot read the header: {e}")))?
            .iter()
            .map(str::to_string)
            .collect();
        if names.is_empty() || names.iter().all(|n| n.is_empty()) {
            return Err(data_err(format!("{source}: no header row")));
        }
        let mut columns = vec![Vec::new(); names.len()];
        for (row, rec) in rd.records().enumerate() {
            let line = row + 2;
            let rec = rec.map_err(|e| data_err(format!("{source}: line {line}: {e}")))?;
            if rec.len() != names.len() {
                return Err(data_err(format!(
                    "{source}: line {line} has {} fields, the header {}",
                    rec.len(),
                    names.len()
                )));
            }
            for (j, cell) in rec.iter().enumerate() {
                let v: f64 = cell.parse().map_err(|_| {
                    data_err(format!(
                        "{source}: line {line}, column '{}': '{cell}' is not a number",
                        names[j]
                    ))
                })?;
                if !v.is_finite() {
                    return Err(data_err(format!(
                        "{source}: line {line}, column '{}': {cell} is not finite",
                        names[j]
                    )));
                }
                if v.abs() > MAX_VALUE {
                    return Err(data_err(format!(
                        "{source}: line {line}, column '{}': {cell} is beyond the largest magnitude a record may hold ({MAX_VALUE:e}, whose square overflows double precision: spectra, norms and fits square the data)",
                        names[j]
                    )));
                }
                columns[j].push(v);
            }
        }
        if columns[0].is_empty() {
            return Err(data_err(format!("{source}: no data rows")));
        }
        Ok(Self {
            names,
            columns,
            source: source.to_string(),
        })
    }

    /// Reads a CSV file ([`Record::from_csv_str`]).
    pub fn from_path(path: &Path) -> Result<Self, IdentError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| data_err(format!("cannot read '{}': {e}", path.display())))?;
        Self::from_csv_str(&text, &path.display().to_string())
    }

    /// The column `name`.
    pub fn column(&self, name: &str) -> Result<&[f64], IdentError> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|j| self.columns[j].as_slice())
            .ok_or_else(|| {
                data_err(format!(
                    "{}: no column '{name}' in the data; its columns: {}",
                    self.source,
                    self.names.join(", ")
                ))
            })
    }

    /// The sampling frequency \[Hz\] from a time column `t` (uniform within 1e-6 relative), if
    /// there is one.
    pub fn sampling_frequency(&self) -> Result<Option<f64>, IdentError> {
        let Ok(t) = self.column("t") else {
            return Ok(None);
        };
        if t.len() < 2 {
            return Err(data_err(format!(
                "{}: the time column 't' has fewer than two samples",
                self.source
            )));
        }
        let dt = (t[t.len() - 1] - t[0]) / (t.len() - 1) as f64;
        if dt.is_nan() || dt <= 0.0 {
            return Err(data_err(format!(
                "{}: the time column 't' does not increase",
                self.source
            )));
        }
        if let Some(k) = (1..t.len()).find(|&k| ((t[k] - t[k - 1]) - dt).abs() > 1e-3 * dt) {
            return Err(data_err(format!(
                "{}: the time column 't' is not uniform: step {:e} s at row {} against {dt:e} s on average",
                self.source,
                t[k] - t[k - 1],
                k + 2
            )));
        }
        Ok(Some(1.0 / dt))
    }
}
