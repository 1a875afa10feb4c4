//! Statistics the studies share, at the bottom of the crate (it uses no other module): the
//! counter-based random draws ([`random`]) and the quantiles of sorted values ([`quantile`],
//! [`median`]).
//!
//! One quantile for the whole crate: linear interpolation between order statistics (the
//! definition 7 of Hyndman and Fan, 1996, numpy's default), so that a robustness study, a fit's
//! error figures and the learning record's medians are read the same way.

pub mod random;

/// The `q` quantile of sorted finite values: linear between the order statistics at position
/// `q (n - 1)` (`q` clamped to `[0, 1]`); NaN if there are none.
pub fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let pos = q.clamp(0.0, 1.0) * (sorted.len() - 1) as f64;
    let lo = pos.floor() as usize;
    let hi = (lo + 1).min(sorted.len() - 1);
    let frac = pos - lo as f64;
    if frac == 0.0 {
        sorted[lo]
    } else {
        sorted[lo] + frac * (sorted[hi] - sorted[lo])
    }
}

/// The median of `v` (in any order; NaN if empty): [`quantile`] at 0.5 of a sorted copy.
pub fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(|a, b| a.total_cmp(b));
    quantile(&s, 0.5)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_interpolate_between_order_statistics() {
        let v = [1.0, 2.0, 4.0, 8.0];
        assert_eq!(quantile(&v, 0.0), 1.0);
        assert_eq!(quantile(&v, 1.0), 8.0);
        assert_eq!(quantile(&v, 0.5), 3.0); // between 2 and 4
        assert!((quantile(&v, 0.9) - 6.8).abs() < 1e-12); // 4 + 0.7 * 4
        assert!(quantile(&[], 0.5).is_nan());
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
    }
}
