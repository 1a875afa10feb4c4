//! The lines' weights: the residual scatter over neighbouring lines and the floored inverse
//! error level.

use num_complex::Complex64;

/// Half-width, in lines, of the window over which a line's residual scatter is measured.
pub const SCATTER_HALF_WIDTH: usize = 8;

/// The residual scatter of each line: from the second differences `d_k = e_{k-1} - 2 e_k +
/// e_{k+1}` of the complex relative residuals `e` of a model (which cancel a residual that is
/// smooth over three lines, so a model's own misfit hardly counts), `σ_k² = median |d_j|² /
/// (6 ln 2)` over the lines within [`SCATTER_HALF_WIDTH`] of `k`: for independent residuals of
/// variance `σ²`, `|d|²` is exponential with mean `6σ²` and median `6σ² ln 2`.
pub fn residual_scatter(e: &[Complex64]) -> Vec<f64> {
    let n = e.len();
    if n < 3 {
        return vec![0.0; n];
    }
    let d2: Vec<f64> = (0..n)
        .map(|k| {
            let k = k.clamp(1, n - 2);
            (e[k - 1] - 2.0 * e[k] + e[k + 1]).norm_sqr()
        })
        .collect();
    (0..n)
        .map(|k| {
            let lo = k.saturating_sub(SCATTER_HALF_WIDTH);
            let hi = (k + SCATTER_HALF_WIDTH + 1).min(n);
            let mut w: Vec<f64> = d2[lo..hi].to_vec();
            w.sort_by(|a, b| a.total_cmp(b));
            (w[w.len() / 2] / (6.0 * std::f64::consts::LN_2)).sqrt()
        })
        .collect()
}

/// The weight of each line, `1/σ_k` with `σ_k` floored at a quarter of its median (and
/// `1e-6`), so that no quiet line dominates.
pub(super) fn weights_of(sigma: &[f64]) -> Vec<f64> {
    let mut sorted = sigma.to_vec();
    sorted.sort_by(|a, b| a.total_cmp(b));
    let floor = (0.25 * sorted[sorted.len() / 2]).max(1e-6);
    sigma.iter().map(|v| 1.0 / v.max(floor)).collect()
}
