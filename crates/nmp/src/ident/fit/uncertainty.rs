//! The model's uncertainty `W(f)` ([`uncertainty_of`]).

use crate::stats::quantile;
use serde::Serialize;

/// One point of the model's uncertainty bound `W(f)` ([`uncertainty_of`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct UncertaintyPoint {
    /// Frequency \[Hz\].
    pub hz: f64,
    /// The bound on `|P/P_model - 1|` there.
    pub relative: f64,
}

/// The quantile of the per-line bounds that `W(f)` states.
pub const UNCERTAINTY_QUANTILE: f64 = 0.9;

/// `sqrt(ln 10)`: the 90th percentile of the magnitude of a complex Gaussian of unit RMS (its
/// magnitude is Rayleigh, `P(|n| > x) = exp(-x²)`).
const RAYLEIGH_90: f64 = 1.517_427_129_385_146_6;

/// The model's multiplicative uncertainty `W(f)`: a bound on the relative error
/// `|P/P_model - 1|` between the plant and the model over the measured band.
///
/// Per line `k` the plant's response is known up to the measurement's own noise: the measured
/// `G_k = P(jω_k)(1 + n_k)` with `n_k` of RMS `σ_k` (the spread of the mean over periods), so
/// `|P/P_model - 1| ≤ |e_k| + |n_k|` to first order, `e_k = P_model/G_k - 1`. The line's bound
/// is `b_k = |e_k| + 1.52 σ_k` (`1.52 σ` is the 90th percentile of `|n_k|`); the nonlinear
/// distortion is in `e_k`, as it is in what the plant does that the model does not. `W` is
/// given on a grid log-spaced over the measured lines (a point per fifth of an octave, at least
/// 4): at each point, the [`UNCERTAINTY_QUANTILE`] of the bounds of the lines within one grid
/// step of it; between points it is read linearly in `log f`, beyond the ends it is the end's
/// value.
pub fn uncertainty_of(hz: &[f64], rel: &[f64], sigma: &[f64]) -> Vec<UncertaintyPoint> {
    let (lo, hi) = (hz[0], hz[hz.len() - 1]);
    let octaves = (hi / lo).log2();
    let points = ((5.0 * octaves).ceil() as usize + 1).max(4);
    let step = (hi / lo).ln() / (points - 1) as f64;
    let b: Vec<f64> = rel
        .iter()
        .zip(sigma)
        .map(|(e, s)| e + RAYLEIGH_90 * s)
        .collect();
    (0..points)
        .map(|j| {
            let f = lo * (step * j as f64).exp();
            let mut near: Vec<f64> = hz
                .iter()
                .zip(&b)
                .filter(|(h, _)| (h.ln() - f.ln()).abs() <= step * (1.0 + 1e-9))
                .map(|(_, v)| *v)
                .collect();
            if near.is_empty() {
                // the nearest line
                let k = (0..hz.len())
                    .min_by(|&a, &c| {
                        (hz[a].ln() - f.ln())
                            .abs()
                            .total_cmp(&(hz[c].ln() - f.ln()).abs())
                    })
                    .unwrap_or(0);
                near.push(b[k]);
            }
            near.sort_by(|a, c| a.total_cmp(c));
            UncertaintyPoint {
                hz: f,
                relative: quantile(&near, UNCERTAINTY_QUANTILE),
            }
        })
        .collect()
}
