//! The nonparametric frequency response of periodic data (Section 2.6.2 identifies the stage
//! from an FRF, Fig. 2.17): a record of whole periods of a periodic excitation, the first
//! periods left out (the transient from rest), each remaining period transformed (`rustfft`),
//! and at every excited line the mean of the input and output spectra over the periods, their
//! ratio `Ĝ = Ȳ/Ū`, and the spread of the per-period ratios `Y_m/U_m` (the noise).
//!
//! The excited lines are found from the input, or named by the user. The candidates are the
//! lines (DC left out) whose mean input power `|Ū_k|²` is at least [`EXCITED_SNR`] times its own
//! variance over the periods. Sorted by amplitude, an excitation stands apart from what the
//! loop and the nonlinearities put on the other lines: where the largest drop between
//! consecutive amplitudes is at least [`EXCITED_GAP_DB`], the lines above it are the excited
//! ones; without such a gap, those within [`EXCITED_FLOOR`] of the largest.
//!
//! Why not `dsmc::...::excited_lines` for this step: it keeps every line with a floor of 1e-12
//! and a signal-to-noise ratio of 100, which on the measured current of the FdiTools rig
//! (`../shared/data/fditools-multisine/`) is 1186 lines of the 1250 (the current loop puts
//! power on every line), and a floor of -30 dB still 539; the multisine's 240 lines lie within
//! 1.6 dB of each other and 14.8 dB above the next line, which the gap finds. The transforms
//! are `rustfft`'s.

use rustfft::FftPlanner;
use rustfft::num_complex::Complex64;
use serde::Serialize;
use std::path::Path;

/// Without a gap, the lowest input power of an excited line relative to the largest (-30 dB).
pub const EXCITED_FLOOR: f64 = 1e-3;

/// The drop between consecutive sorted line amplitudes that separates an excitation \[dB\].
pub const EXCITED_GAP_DB: f64 = 10.0;

/// Lowest ratio of an excited line's input power to its variance over the periods.
pub const EXCITED_SNR: f64 = 100.0;

/// Errors of measured data and of identification.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IdentError {
    /// The data file cannot be read or parsed.
    #[error("{0}")]
    Data(String),
    /// A setting is out of range.
    #[error("{0}")]
    InvalidArgument(String),
    /// A fit failed numerically (not a verdict on the data).
    #[error("{0}")]
    Internal(String),
}

fn data_err(m: impl Into<String>) -> IdentError {
    IdentError::Data(m.into())
}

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

/// Settings of [`frf`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FrfOptions {
    /// Samples per period (`None`: detected from the input, [`detect_period`]).
    pub period: Option<usize>,
    /// Periods left out at the start (the transient); `None`: 1.
    pub skip: Option<usize>,
    /// The excited lines (indices `k`, `hz = k fs / period`), `None`: found from the input.
    pub lines: Option<Vec<usize>>,
}

/// One excited line of [`Frf`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrfLine {
    /// Line index `k` of the period's DFT.
    pub line: usize,
    /// Frequency \[Hz\].
    pub hz: f64,
    /// `Re Ĝ`.
    pub re: f64,
    /// `Im Ĝ`.
    pub im: f64,
    /// `20 log10 |Ĝ|`.
    pub magnitude_db: f64,
    /// Phase of `Ĝ` \[deg\], unwrapped along the lines.
    pub phase_deg: f64,
    /// Standard deviation of the per-period responses `Y_m/U_m` over the periods, relative to
    /// `|Ĝ|` (the noise of one period).
    pub std_relative: f64,
    /// The same for the mean `Ĝ`: `std_relative / √M` (what weights the fit).
    pub std_mean_relative: f64,
    /// `|Ū|`, the mean input amplitude at the line.
    pub input_amplitude: f64,
    /// `|Ȳ|`, the mean output amplitude at the line.
    pub output_amplitude: f64,
}

impl FrfLine {
    /// `Ĝ`.
    pub fn response(&self) -> Complex64 {
        Complex64::new(self.re, self.im)
    }
}

/// The result of [`frf`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Frf {
    /// Sampling frequency \[Hz\].
    pub fs: f64,
    /// Samples per period.
    pub period_samples: usize,
    /// Periods averaged (after the skipped ones).
    pub periods: usize,
    /// Periods left out at the start.
    pub skipped_periods: usize,
    /// Whether the period was detected (else given).
    pub period_detected: bool,
    /// Whether the lines were found from the input (else given).
    pub lines_detected: bool,
    /// The excited lines.
    pub lines: Vec<FrfLine>,
    /// Mean input amplitude `|Ū_k|` at every line `k = 0 ..= period/2` (the input spectrum).
    pub input_spectrum: Vec<f64>,
    /// Mean output amplitude `|Ȳ_k|` at every line.
    pub output_spectrum: Vec<f64>,
}

impl Frf {
    /// The frequency of line `k` \[Hz\].
    pub fn line_hz(&self, k: usize) -> f64 {
        k as f64 * self.fs / self.period_samples as f64
    }
}

/// The period of a periodic input: of the divisors `P` of the record length that leave at least
/// three periods, the smallest whose periods differ from each other (RMS of `u[k + P] - u[k]`
/// relative to the RMS of `u`) by at most 1.5 times the least such difference; `None` where even
/// that one exceeds 0.5 (no period).
pub fn detect_period(u: &[f64]) -> Option<usize> {
    let n = u.len();
    let mean = u.iter().sum::<f64>() / n as f64;
    let power: f64 = u.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64;
    if power.is_nan() || power <= 0.0 {
        return None;
    }
    let diff = |p: usize| -> f64 {
        let d: f64 = (0..n - p).map(|k| (u[k + p] - u[k]).powi(2)).sum::<f64>() / (n - p) as f64;
        (d / (2.0 * power)).sqrt()
    };
    let candidates: Vec<(usize, f64)> = (8..=n / 3)
        .filter(|p| n.is_multiple_of(*p))
        .map(|p| (p, diff(p)))
        .collect();
    let best = candidates.iter().map(|c| c.1).fold(f64::INFINITY, f64::min);
    if best.is_nan() || best > 0.5 {
        return None;
    }
    candidates
        .iter()
        .find(|c| c.1 <= 1.5 * best + 1e-12)
        .map(|c| c.0)
}

/// The FRF of the periodic record `u` (input), `y` (output) sampled at `fs` Hz: see the module
/// documentation. Refused with the reason: records of different lengths, a period that does not
/// divide the record, fewer than two periods after the skipped ones, lines beyond the Nyquist
/// line, no excited line.
pub fn frf(u: &[f64], y: &[f64], fs: f64, opts: &FrfOptions) -> Result<Frf, IdentError> {
    if u.len() != y.len() {
        return Err(data_err(format!(
            "input and output have {} and {} samples",
            u.len(),
            y.len()
        )));
    }
    if !(fs.is_finite() && fs > 0.0) {
        return Err(IdentError::InvalidArgument(format!(
            "the sampling frequency must be positive, got {fs}"
        )));
    }
    if let Some(i) = u.iter().chain(y).position(|v| !v.is_finite()) {
        return Err(data_err(format!("sample {} is not finite", i % u.len())));
    }
    let n = u.len();
    let (period, period_detected) = match opts.period {
        Some(p) => (p, false),
        None => (
            detect_period(u).ok_or_else(|| {
                data_err("no period found in the input: give the samples per period (`period`)")
            })?,
            true,
        ),
    };
    if period < 4 {
        return Err(IdentError::InvalidArgument(format!(
            "a period of {period} samples is too short (at least 4)"
        )));
    }
    if !n.is_multiple_of(period) {
        return Err(data_err(format!(
            "the period of {period} samples does not divide the record of {n} samples ({:.3} periods)",
            n as f64 / period as f64
        )));
    }
    let total = n / period;
    let skip = opts.skip.unwrap_or(1);
    if total < skip + 2 {
        return Err(data_err(format!(
            "{total} periods of {period} samples with {skip} skipped leave fewer than the 2 needed for the noise"
        )));
    }
    let m = total - skip;
    let mut planner = FftPlanner::<f64>::new();
    let fft = planner.plan_fft_forward(period);
    let half = period / 2;
    let spectra = |x: &[f64]| -> Vec<Vec<Complex64>> {
        (skip..total)
            .map(|j| {
                let mut buf: Vec<Complex64> = x[j * period..(j + 1) * period]
                    .iter()
                    .map(|&v| Complex64::new(v / period as f64, 0.0))
                    .collect();
                fft.process(&mut buf);
                buf.truncate(half + 1);
                buf
            })
            .collect()
    };
    let us = spectra(u);
    let ys = spectra(y);
    let mean =
        |s: &[Vec<Complex64>], k: usize| s.iter().map(|p| p[k]).sum::<Complex64>() / m as f64;
    let u_mean: Vec<Complex64> = (0..=half).map(|k| mean(&us, k)).collect();
    let y_mean: Vec<Complex64> = (0..=half).map(|k| mean(&ys, k)).collect();
    let var_mean = |s: &[Vec<Complex64>], mu: &[Complex64], k: usize| {
        s.iter().map(|p| (p[k] - mu[k]).norm_sqr()).sum::<f64>() / ((m - 1) * m) as f64
    };
    let (lines, lines_detected) = match &opts.lines {
        Some(l) => {
            if let Some(k) = l.iter().find(|&&k| k == 0 || k > half) {
                return Err(IdentError::InvalidArgument(format!(
                    "line {k} is outside 1..={half} (the lines of a {period}-sample period up to Nyquist)"
                )));
            }
            let mut l = l.clone();
            l.sort_unstable();
            l.dedup();
            (l, false)
        }
        None => {
            let mut cand: Vec<(f64, usize)> = (1..=half)
                .filter(|&k| {
                    let p = u_mean[k].norm_sqr();
                    p > 0.0 && p >= EXCITED_SNR * var_mean(&us, &u_mean, k)
                })
                .map(|k| (10.0 * u_mean[k].norm_sqr().log10(), k))
                .collect();
            cand.sort_by(|a, b| b.0.total_cmp(&a.0));
            let gap = cand
                .windows(2)
                .enumerate()
                .map(|(i, w)| (w[0].0 - w[1].0, i))
                .fold((0.0, 0), |best, g| if g.0 > best.0 { g } else { best });
            let keep = if gap.0 >= EXCITED_GAP_DB {
                gap.1 + 1
            } else {
                let top = cand.first().map_or(0.0, |c| c.0);
                let floor_db = top + 10.0 * EXCITED_FLOOR.log10();
                cand.iter().take_while(|c| c.0 >= floor_db).count()
            };
            let mut l: Vec<usize> = cand[..keep].iter().map(|c| c.1).collect();
            l.sort_unstable();
            (l, true)
        }
    };
    if lines.is_empty() {
        return Err(data_err(
            "no excited line: no line of the input has a signal-to-noise ratio of 100 over the periods",
        ));
    }
    let mut out = Vec::with_capacity(lines.len());
    let mut prev_phase: Option<f64> = None;
    for &k in &lines {
        if u_mean[k].norm() == 0.0 {
            return Err(data_err(format!("line {k} is not excited (zero input)")));
        }
        let g = y_mean[k] / u_mean[k];
        let per: Vec<Complex64> = us.iter().zip(&ys).map(|(a, b)| b[k] / a[k]).collect();
        let pm = per.iter().sum::<Complex64>() / m as f64;
        let sd = (per.iter().map(|p| (p - pm).norm_sqr()).sum::<f64>() / (m - 1) as f64).sqrt();
        let mut phase = g.arg().to_degrees();
        if let Some(p0) = prev_phase {
            while phase - p0 > 180.0 {
                phase -= 360.0;
            }
            while phase - p0 < -180.0 {
                phase += 360.0;
            }
        }
        prev_phase = Some(phase);
        let rel = sd / g.norm();
        out.push(FrfLine {
            line: k,
            hz: k as f64 * fs / period as f64,
            re: g.re,
            im: g.im,
            magnitude_db: 20.0 * g.norm().log10(),
            phase_deg: phase,
            std_relative: if rel.is_finite() { rel } else { f64::INFINITY },
            std_mean_relative: rel / (m as f64).sqrt(),
            input_amplitude: u_mean[k].norm(),
            output_amplitude: y_mean[k].norm(),
        });
    }
    Ok(Frf {
        fs,
        period_samples: period,
        periods: m,
        skipped_periods: skip,
        period_detected,
        lines_detected,
        lines: out,
        input_spectrum: u_mean.iter().map(|c| c.norm()).collect(),
        output_spectrum: y_mean.iter().map(|c| c.norm()).collect(),
    })
}

/// `nmp frf` / `nmp.frf`: the FRF of a measurement, a CSV file with a header row and the
/// columns of input and output ([`frf`]).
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
        let bad = |m: &str| IdentError::InvalidArgument(m.into());
        let path = self
            .data
            .as_deref()
            .ok_or_else(|| bad("`data` FILE.csv is required"))?;
        let input = self
            .input
            .as_deref()
            .ok_or_else(|| bad("`input` COLUMN is required with `data`"))?;
        let output = self
            .output
            .as_deref()
            .ok_or_else(|| bad("`output` COLUMN is required with `data`"))?;
        Ok((path, input, output))
    }

    /// Reads the data and computes the FRF.
    pub fn run(&self) -> Result<FrfStudy, IdentError> {
        let (path, input, output) = self.validate()?;
        let rec = Record::from_path(path)?;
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

    fn frf_of(&self, rec: &Record, input: &str, output: &str) -> Result<FrfStudy, IdentError> {
        let u = rec.column(input)?;
        let y = rec.column(output)?;
        let fs = match (self.fs, rec.sampling_frequency()?) {
            (Some(f), _) => f,
            (None, Some(f)) => f,
            (None, None) => {
                return Err(IdentError::InvalidArgument(
                    "the data has no time column 't': give the sampling frequency with `fs`".into(),
                ));
            }
        };
        let opts = FrfOptions {
            period: self.period,
            skip: self.skip,
            lines: self.lines.clone(),
        };
        let frf = frf(u, y, fs, &opts)?;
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
