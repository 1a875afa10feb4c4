//! The measured response a model is fitted to: [`FitData`], from a measured FRF or from the
//! files `nmp frf` writes.

use super::error::IdentError;
use super::frf::Frf;
use super::record::Record;
use num_complex::Complex64;

/// The measured response a model is fitted to.
#[derive(Debug, Clone, PartialEq)]
pub struct FitData {
    /// Frequencies \[Hz\], increasing.
    pub hz: Vec<f64>,
    /// The response at each.
    pub response: Vec<Complex64>,
    /// Its noise relative to `|G|` (the standard deviation of the mean), or `None` where not
    /// measured (every line weighted alike).
    pub std_relative: Option<Vec<f64>>,
}

impl FitData {
    /// The lines of a measured FRF, with their noise.
    pub fn from_frf(frf: &Frf) -> Self {
        Self {
            hz: frf.lines.iter().map(|l| l.hz).collect(),
            response: frf.lines.iter().map(|l| l.response()).collect(),
            std_relative: Some(frf.lines.iter().map(|l| l.std_mean_relative).collect()),
        }
    }

    /// Refuses data no fit takes: lengths that differ, fewer than 4 lines, a frequency that is
    /// not positive or a response that is not finite and nonzero, frequencies that do not
    /// increase, a noise that is not a number >= 0.
    pub(super) fn check(&self) -> Result<(), IdentError> {
        let bad = |m: String| Err(IdentError::Data(m));
        if self.hz.len() != self.response.len()
            || self
                .std_relative
                .as_ref()
                .is_some_and(|s| s.len() != self.hz.len())
        {
            return bad("the frequencies, responses and noise are not of one length".into());
        }
        if self.hz.len() < 4 {
            return bad(format!(
                "{} lines are too few to fit a model",
                self.hz.len()
            ));
        }
        if let Some(i) = (0..self.hz.len()).find(|&i| {
            !(self.hz[i].is_finite()
                && self.hz[i] > 0.0
                && self.response[i].re.is_finite()
                && self.response[i].im.is_finite())
                || self.response[i].norm() == 0.0
        }) {
            return bad(format!(
                "line {} ({} Hz): a frequency must be positive and a response finite and nonzero",
                i + 1,
                self.hz[i]
            ));
        }
        if self.hz.windows(2).any(|w| w[1] <= w[0]) {
            return bad("the frequencies must increase".into());
        }
        if let Some(s) = &self.std_relative
            && let Some(i) = s.iter().position(|v| !(v.is_finite() && *v >= 0.0))
        {
            return bad(format!(
                "line {}: the noise {} is not a number >= 0",
                i + 1,
                s[i]
            ));
        }
        Ok(())
    }

    /// The lines `i` for which `keep(i)`.
    pub(super) fn subset(&self, keep: impl Fn(usize) -> bool) -> Self {
        let idx: Vec<usize> = (0..self.hz.len()).filter(|&i| keep(i)).collect();
        Self {
            hz: idx.iter().map(|&i| self.hz[i]).collect(),
            response: idx.iter().map(|&i| self.response[i]).collect(),
            std_relative: self
                .std_relative
                .as_ref()
                .map(|s| idx.iter().map(|&i| s[i]).collect()),
        }
    }

    /// The noise of each line relative to `|G|`: the spread over periods where measured (which
    /// the weights floor), 0 otherwise.
    pub(super) fn spread(&self) -> Vec<f64> {
        self.std_relative
            .clone()
            .unwrap_or_else(|| vec![0.0; self.hz.len()])
    }

    /// A measured FRF from a file: the CSV of `nmp frf --out` (columns `hz`, `re`, `im`, and the
    /// noise as `std_mean_relative` or else `std_relative`, optional), or its JSON (`nmp frf
    /// --json`: `lines[]` with the same keys). The noise only weights the lines against each
    /// other, so either column serves.
    pub fn from_path(path: &std::path::Path) -> Result<Self, IdentError> {
        let shown = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| IdentError::Data(format!("cannot read '{shown}': {e}")))?;
        let json = path
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| e.eq_ignore_ascii_case("json"));
        let data = if json {
            Self::from_json_str(&text, &shown)?
        } else {
            Self::from_csv_str(&text, &shown)?
        };
        data.check()?;
        Ok(data)
    }

    /// The CSV form of [`FitData::from_path`].
    pub fn from_csv_str(text: &str, source: &str) -> Result<Self, IdentError> {
        let rec = Record::from_csv_str(text, source)?;
        let noise = rec
            .column("std_mean_relative")
            .or_else(|_| rec.column("std_relative"))
            .ok()
            .map(<[f64]>::to_vec);
        Ok(Self {
            hz: rec.column("hz")?.to_vec(),
            response: rec
                .column("re")?
                .iter()
                .zip(rec.column("im")?)
                .map(|(&re, &im)| Complex64::new(re, im))
                .collect(),
            std_relative: noise,
        })
    }

    /// The JSON form of [`FitData::from_path`].
    pub fn from_json_str(text: &str, source: &str) -> Result<Self, IdentError> {
        let v: serde_json::Value = serde_json::from_str(text)
            .map_err(|e| IdentError::Data(format!("{source}: not JSON: {e}")))?;
        let lines = v["lines"].as_array().ok_or_else(|| {
            IdentError::Data(format!("{source}: no 'lines' array (the JSON of nmp frf)"))
        })?;
        let num = |l: &serde_json::Value, k: &str, i: usize| {
            l[k].as_f64().ok_or_else(|| {
                IdentError::Data(format!("{source}: lines[{i}] has no number '{k}'"))
            })
        };
        let mut data = Self {
            hz: Vec::new(),
            response: Vec::new(),
            std_relative: Some(Vec::new()),
        };
        for (i, l) in lines.iter().enumerate() {
            data.hz.push(num(l, "hz", i)?);
            data.response
                .push(Complex64::new(num(l, "re", i)?, num(l, "im", i)?));
            let s = l["std_mean_relative"]
                .as_f64()
                .or_else(|| l["std_relative"].as_f64());
            match (&mut data.std_relative, s) {
                (Some(v), Some(s)) => v.push(s),
                (opt, _) => *opt = None,
            }
        }
        Ok(data)
    }
}
