//! Rational approximations of a pure delay `e^{-τs}`.
//!
//! | approximation | equation | matches the Taylor series of `e^{-τs}` through |
//! |---|---|---|
//! | Padé `(L, M)` | (1.7)-(1.9) | `s^{L+M}` |
//! | Laguerre of order `L` | (1.10) | `s²` (the `s³` error is `τ³/(12L²)`) |
//! | Kautz of order `L` | (1.11) | `s²` (the `s³` error is `τ³/(24L²)`) |
//!
//! Note on (1.8)-(1.9): as printed, the coefficients carry `(-τ)^i` in the denominator and
//! `(-1)^i(-τ)^i = τ^i` in the numerator, which is the Padé approximant of `e^{+τs}` (unstable
//! poles). We implement the standard approximant of `e^{-τs}`,
//! `p_i = (L+M-i)! L! / ((L+M)! i! (L-i)!) (-τ)^i`, `q_i = (L+M-i)! M! / ((L+M)! i! (M-i)!) τ^i`,
//! which reduces to (1.6) for `L = M = 1` and has the same normalization `p_0 = q_0` as printed.

use super::DelayError;
use crate::lti::{Continuous, Tf};
use crate::poly::Poly;

fn check_tau(tau: f64) -> Result<(), DelayError> {
    if tau.is_finite() && tau >= 0.0 {
        Ok(())
    } else {
        Err(DelayError::InvalidDelay(tau))
    }
}

fn factorial(n: usize) -> f64 {
    (1..=n).map(|k| k as f64).product()
}

/// Padé approximant of `e^{-τs}` with numerator degree `l` and denominator degree `m`
/// (1.7)-(1.9); `l ≤ m` keeps it proper.
pub fn pade(tau: f64, l: usize, m: usize) -> Result<Tf<Continuous>, DelayError> {
    check_tau(tau)?;
    if l > m {
        return Err(DelayError::InvalidOrder(format!(
            "Padé numerator order {l} exceeds denominator order {m}: the approximant would be improper"
        )));
    }
    if l + m > 30 {
        return Err(DelayError::InvalidOrder(format!(
            "Padé order L+M = {} is beyond what double precision represents (at most 30)",
            l + m
        )));
    }
    let lm = factorial(l + m);
    let p: Vec<f64> = (0..=l)
        .map(|i| {
            factorial(l + m - i) * factorial(l) / (lm * factorial(i) * factorial(l - i))
                * (-tau).powi(i as i32)
        })
        .collect();
    let q: Vec<f64> = (0..=m)
        .map(|i| {
            factorial(l + m - i) * factorial(m) / (lm * factorial(i) * factorial(m - i))
                * tau.powi(i as i32)
        })
        .collect();
    Ok(Tf::new(Poly::new(p), Poly::new(q))?)
}

/// Laguerre approximation `((1 - τs/(2L)) / (1 + τs/(2L)))^L` (1.10).
pub fn laguerre(tau: f64, order: usize) -> Result<Tf<Continuous>, DelayError> {
    check_tau(tau)?;
    if order == 0 {
        return Err(DelayError::InvalidOrder(
            "Laguerre order must be at least 1".into(),
        ));
    }
    let a = tau / (2.0 * order as f64);
    let num = Poly::new(vec![1.0, -a]).powi(order);
    let den = Poly::new(vec![1.0, a]).powi(order);
    Ok(Tf::new(num, den)?)
}

/// Kautz approximation `((1 - τs/(2L) + τ²s²/(8L²)) / (1 + τs/(2L) + τ²s²/(8L²)))^L` (1.11).
pub fn kautz(tau: f64, order: usize) -> Result<Tf<Continuous>, DelayError> {
    check_tau(tau)?;
    if order == 0 {
        return Err(DelayError::InvalidOrder(
            "Kautz order must be at least 1".into(),
        ));
    }
    let lf = order as f64;
    let a = tau / (2.0 * lf);
    let b = tau * tau / (8.0 * lf * lf);
    let num = Poly::new(vec![1.0, -a, b]).powi(order);
    let den = Poly::new(vec![1.0, a, b]).powi(order);
    Ok(Tf::new(num, den)?)
}

/// The first `count` Taylor coefficients at `s = 0` of `num(s)/den(s)` (requires
/// `den(0) ≠ 0`), by series division.
pub fn series_coefficients(tf: &Tf<Continuous>, count: usize) -> Result<Vec<f64>, DelayError> {
    let q = tf.den();
    let p = tf.num();
    let q0 = q.coeff(0);
    if q0 == 0.0 {
        return Err(DelayError::InvalidOrder(
            "the model has a pole at s = 0: no Taylor series there".into(),
        ));
    }
    let mut c: Vec<f64> = Vec::with_capacity(count);
    for k in 0..count {
        let mut v = p.coeff(k);
        for j in 1..=k {
            v -= q.coeff(j) * c[k - j];
        }
        c.push(v / q0);
    }
    Ok(c)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn exp_series(tau: f64, count: usize) -> Vec<f64> {
        (0..count)
            .map(|k| (-tau).powi(k as i32) / factorial(k))
            .collect()
    }

    #[test]
    fn pade_matches_to_order_l_plus_m() {
        let tau = 0.01;
        for m in 1..=6 {
            for l in 0..=m {
                let tf = pade(tau, l, m).unwrap();
                let got = series_coefficients(&tf, l + m + 2).unwrap();
                let want = exp_series(tau, l + m + 2);
                for k in 0..=l + m {
                    assert!(
                        (got[k] - want[k]).abs() <= 1e-12 * want[k].abs(),
                        "({l},{m}) k={k}"
                    );
                }
                let k = l + m + 1;
                assert!(
                    (got[k] - want[k]).abs() > 1e-3 * want[k].abs(),
                    "({l},{m}) is better than promised"
                );
            }
        }
        // (1.6)
        let p11 = pade(2.0, 1, 1).unwrap().normalized();
        assert_eq!(p11.num().coeffs_descending(), vec![-1.0, 1.0]);
        assert_eq!(p11.den().coeffs_descending(), vec![1.0, 1.0]);
        assert!(pade(1.0, 3, 2).is_err());
        assert!(pade(-1.0, 1, 1).is_err());
    }

    #[test]
    fn laguerre_and_kautz_match_to_second_order_with_the_predicted_error() {
        let tau = 0.02;
        for order in 1..=8 {
            let lf = order as f64;
            let want = exp_series(tau, 4);
            let lag = series_coefficients(&laguerre(tau, order).unwrap(), 4).unwrap();
            let kau = series_coefficients(&kautz(tau, order).unwrap(), 4).unwrap();
            for k in 0..=2 {
                assert!(
                    (lag[k] - want[k]).abs() <= 1e-12 * want[k].abs(),
                    "laguerre {order} k={k}"
                );
                assert!(
                    (kau[k] - want[k]).abs() <= 1e-12 * want[k].abs(),
                    "kautz {order} k={k}"
                );
            }
            let e_lag = lag[3] - want[3];
            let e_kau = kau[3] - want[3];
            assert!(
                (e_lag + tau.powi(3) / (12.0 * lf * lf)).abs() < 1e-9 * tau.powi(3),
                "{order}"
            );
            assert!(
                (e_kau - tau.powi(3) / (24.0 * lf * lf)).abs() < 1e-9 * tau.powi(3),
                "{order}"
            );
        }
        // all-pass: unit magnitude everywhere
        let k = kautz(0.01, 3).unwrap();
        assert!((k.freq_response(321.0).norm() - 1.0).abs() < 1e-12);
    }
}
