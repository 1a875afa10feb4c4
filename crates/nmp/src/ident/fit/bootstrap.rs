//! The paired bootstrap that compares two structures' held-out errors.

use crate::stats::median;

/// Resamples of the bootstrap that compares two structures' held-out errors (the module docs).
pub const BOOTSTRAP_RESAMPLES: usize = 200;

/// The bootstrap standard error of `median(a) - median(b)` for errors paired by line
/// ([`BOOTSTRAP_RESAMPLES`] resamples of the lines, from a fixed seed: the same data give the
/// same choice).
pub(super) fn standard_error_of_difference(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    if n == 0 {
        return 0.0;
    }
    let mut state = 0x2545_f491_4f6c_dd1d_u64;
    let mut next = || {
        state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) % n as u64) as usize
    };
    let (mut ra, mut rb) = (vec![0.0; n], vec![0.0; n]);
    let d: Vec<f64> = (0..BOOTSTRAP_RESAMPLES)
        .map(|_| {
            for k in 0..n {
                let i = next();
                ra[k] = a[i];
                rb[k] = b[i];
            }
            median(&ra) - median(&rb)
        })
        .collect();
    let mean = d.iter().sum::<f64>() / d.len() as f64;
    (d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (d.len() - 1) as f64).sqrt()
}
