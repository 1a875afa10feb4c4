//! The nonparametric frequency response of periodic data: [`frf`] and its lines (the docs of
//! `ident` say how).

use super::error::{IdentError, data_err};
use crate::setting::{SettingError, key, text};
use rustfft::FftPlanner;
use rustfft::num_complex::Complex64;
use serde::Serialize;

/// Without a gap, the lowest input power of an excited line relative to the largest (-30 dB).
pub const EXCITED_FLOOR: f64 = 1e-3;

/// The drop between consecutive sorted line amplitudes that separates an excitation \[dB\].
pub const EXCITED_GAP_DB: f64 = 10.0;

/// Lowest ratio of an excited line's input power to its variance over the periods.
pub const EXCITED_SNR: f64 = 100.0;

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

/// The excited lines of the input, from its spectra `us` over the periods and their mean
/// `u_mean` (lines `0 ..= period/2`): of the lines whose power is at least [`EXCITED_SNR`]
/// times the variance of their mean, those above the largest gap of [`EXCITED_GAP_DB`] or
/// more between sorted amplitudes, else those within [`EXCITED_FLOOR`] of the largest; in
/// increasing order.
fn excited_lines(us: &[Vec<Complex64>], u_mean: &[Complex64]) -> Vec<usize> {
    let m = us.len();
    let half = u_mean.len() - 1;
    let var_mean = |s: &[Vec<Complex64>], mu: &[Complex64], k: usize| {
        s.iter().map(|p| (p[k] - mu[k]).norm_sqr()).sum::<f64>() / ((m - 1) * m) as f64
    };
    let mut cand: Vec<(f64, usize)> = (1..=half)
        .filter(|&k| {
            let p = u_mean[k].norm_sqr();
            p > 0.0 && p >= EXCITED_SNR * var_mean(us, u_mean, k)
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
    l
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
                IdentError::from(SettingError::new(
                    "period",
                    text("no period found in the input: give the samples per period (")
                        + key("period")
                        + ")",
                ))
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
        None => (excited_lines(&us, &u_mean), true),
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
