//! Dense linear algebra the lowest layers share: Parlett-Reinsch balancing, bounded; and the
//! scans of long tables (`max_abs`, `first_non_finite`, `first_differing`, `last_unrepeated`)
//! in lanes the compiler vectorizes; double-double numbers and matrices (`dd`). All of it is the crate's own machinery (`pub(crate)`):
//! callers outside the crate reach it through the models and designs that use it.
//!
//! nalgebra's `balance_parlett_reinsch` loops until its sweep leaves every row alone, with no
//! limit; on the matrix of a fitted stage model (a real pole at -4e-96 rad/s beside poles of
//! 1e4) its scale factors never settle and the call does not return, which hung the PID design
//! of `nmp simulate` on that plant. `balance` is the same algorithm with the same arithmetic
//! (so the same result wherever nalgebra's converges), bounded: at most `MAX_SWEEPS` sweeps,
//! each scaling loop at most `MAX_STEPS` halvings or doublings, and a row skipped whose norms
//! are not finite or whose scale would leave `2^±MAX_EXPONENT`. What it returns is always a
//! similarity `D⁻¹ A D` with a diagonal `D` of powers of two, balanced as far as it got.

pub(crate) mod dd;

use nalgebra::{DMatrix, DVector};

/// The largest number of sweeps over the rows.
pub(crate) const MAX_SWEEPS: usize = 200;
/// The largest number of halvings or doublings of one row's scale in one sweep.
pub(crate) const MAX_STEPS: usize = 2100;
/// The largest exponent of a scale factor.
pub(crate) const MAX_EXPONENT: i32 = 900;

/// Balances `m` in place (`m ← D⁻¹ m D`) and returns the diagonal of `D`.
pub(crate) fn balance(m: &mut DMatrix<f64>) -> DVector<f64> {
    let n = m.nrows();
    let radix = 2.0;
    let mut d = DVector::from_element(n, 1.0);
    let (lo, hi) = (2f64.powi(-MAX_EXPONENT), 2f64.powi(MAX_EXPONENT));
    for _ in 0..MAX_SWEEPS {
        let mut converged = true;
        for i in 0..n {
            let mut n_col = m.column(i).norm_squared();
            let mut n_row = m.row(i).norm_squared();
            let mut f = 1.0;
            let s = n_col + n_row;
            n_col = n_col.sqrt();
            n_row = n_row.sqrt();
            if n_col == 0.0 || n_row == 0.0 || !s.is_finite() {
                continue;
            }
            let mut steps = 0;
            while n_col < n_row / radix && steps < MAX_STEPS {
                n_col *= radix;
                n_row /= radix;
                f *= radix;
                steps += 1;
            }
            while n_col >= n_row * radix && steps < MAX_STEPS {
                n_col /= radix;
                n_row *= radix;
                f /= radix;
                steps += 1;
            }
            let scaled = d[i] * f;
            if n_col * n_col + n_row * n_row < 0.95 * s && (lo..=hi).contains(&scaled) {
                converged = false;
                d[i] = scaled;
                m.column_mut(i).scale_mut(f);
                m.row_mut(i).unscale_mut(f);
            }
        }
        if converged {
            break;
        }
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn it_agrees_with_nalgebra_where_that_converges_and_returns_where_it_does_not() {
        let a = DMatrix::from_row_slice(3, 3, &[1.0, 1e6, 0.0, 1e-6, 2.0, 1e3, 0.0, 1e-3, 3.0]);
        let (mut x, mut y) = (a.clone(), a.clone());
        let dx = balance(&mut x);
        let dy = nalgebra::linalg::balancing::balance_parlett_reinsch(&mut y);
        assert_eq!(dx, dy);
        assert_eq!(x, y);
        // a similarity: the same eigenvalues' sum and the same determinant
        assert!((x.trace() - a.trace()).abs() < 1e-12);
        // the companion-like matrix of a fitted model with a pole at -4e-96: must return
        let mut m = DMatrix::from_row_slice(
            4,
            4,
            &[
                -1.9e4, -9.0e6, -2.3e11, -4.4e-81, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0,
                0.0, 1.0, 0.0,
            ],
        );
        let t = m.trace();
        let d = balance(&mut m);
        assert!(d.iter().all(|v| v.is_finite() && *v > 0.0));
        assert!((m.trace() - t).abs() <= 1e-12 * t.abs());
    }
}

/// `Σ x_i y_i`, summed in order.
pub(crate) fn dot(x: &[f64], y: &[f64]) -> f64 {
    x.iter().zip(y).map(|(p, q)| p * q).sum()
}

/// `v += s x`.
pub(crate) fn axpy(v: &mut [f64], x: &[f64], s: f64) {
    for (v, x) in v.iter_mut().zip(x) {
        *v += x * s;
    }
}

/// Lanes of the table scans: eight independent accumulators, which the compiler keeps in
/// vector registers (a plain fold is one chain of dependent operations).
const LANES: usize = 8;

/// The largest `|v_k|`, and `init` if that is larger; NaNs are passed over as by `f64::max`.
pub(crate) fn max_abs(v: &[f64], init: f64) -> f64 {
    max_abs_deviation(v, 0.0, init)
}

/// The largest `|v_k - center|`, and `init` if that is larger; NaNs are passed over as by
/// `f64::max` (an infinite entry gives infinity).
pub(crate) fn max_abs_deviation(v: &[f64], center: f64, init: f64) -> f64 {
    let mut acc = [init; LANES];
    let chunks = v.chunks_exact(LANES);
    let rest = chunks.remainder();
    for c in chunks {
        for (a, x) in acc.iter_mut().zip(c) {
            *a = a.max((x - center).abs());
        }
    }
    rest.iter()
        .fold(acc.iter().fold(init, |m, a| m.max(*a)), |m, x| {
            m.max((x - center).abs())
        })
}

/// The index of the first entry that is NaN or infinite.
pub(crate) fn first_non_finite(v: &[f64]) -> Option<usize> {
    // `x · 0` is 0 for every finite `x` and NaN otherwise: a lane's sum is NaN exactly when one
    // of its entries is not finite; only then is the entry looked for
    let mut acc = [0.0f64; LANES];
    let chunks = v.chunks_exact(LANES);
    let rest = chunks.remainder();
    for c in chunks {
        for (a, x) in acc.iter_mut().zip(c) {
            *a += x * 0.0;
        }
    }
    let tail = rest.iter().fold(0.0, |a, x| a + x * 0.0);
    if acc.iter().all(|a| *a == 0.0) && tail == 0.0 {
        None
    } else {
        v.iter().position(|x| !x.is_finite())
    }
}

/// Entries a scan compares before it looks for the one that differs.
const SCAN_BLOCK: usize = 64;

/// The index of the first entry of `v` whose bits differ from `value`'s (so `-0.0` differs
/// from `0.0`, and a NaN from everything).
pub(crate) fn first_differing(v: &[f64], value: f64) -> Option<usize> {
    let bits = value.to_bits();
    let mut from = 0;
    for block in v.chunks(SCAN_BLOCK) {
        // no early exit within a block: the comparisons vectorize
        if block.iter().fold(false, |d, x| d | (x.to_bits() != bits)) {
            return block
                .iter()
                .position(|x| x.to_bits() != bits)
                .map(|k| from + k);
        }
        from += block.len();
    }
    None
}

/// The largest `k ≥ lag` whose entry's bits differ from those of `v[k - lag]`: every entry
/// after it repeats the one `lag` before it (a table that ends in repetitions of one frame
/// of `lag` samples). `None` if there is none.
pub(crate) fn last_unrepeated(v: &[f64], lag: usize) -> Option<usize> {
    if lag == 0 || v.len() <= lag {
        return None;
    }
    let mut hi = v.len();
    while hi > lag {
        let lo = hi.saturating_sub(SCAN_BLOCK).max(lag);
        let (a, b) = (&v[lo..hi], &v[lo - lag..hi - lag]);
        if a.iter()
            .zip(b)
            .fold(false, |d, (x, y)| d | (x.to_bits() != y.to_bits()))
        {
            return (0..a.len())
                .rev()
                .find(|&k| a[k].to_bits() != b[k].to_bits())
                .map(|k| lo + k);
        }
        hi = lo;
    }
    None
}

#[cfg(test)]
mod scan_tests {
    use super::*;

    #[test]
    fn the_scans_agree_with_plain_folds() {
        for len in [0usize, 1, 7, 8, 9, 100, 1001] {
            let v: Vec<f64> = (0..len)
                .map(|k| ((k * 37 % 101) as f64 - 50.0) * 1e-3)
                .collect();
            let plain = v.iter().fold(0.25, |m: f64, x| m.max(x.abs()));
            assert_eq!(max_abs(&v, 0.25), plain);
            assert_eq!(first_non_finite(&v), None);
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                for at in [0, len / 2, len.saturating_sub(1)] {
                    if len == 0 {
                        continue;
                    }
                    let mut w = v.clone();
                    w[at] = bad;
                    // an earlier bad entry wins
                    let first = w.iter().position(|x| !x.is_finite());
                    assert_eq!(first_non_finite(&w), first);
                    if bad.is_nan() {
                        assert_eq!(
                            max_abs(&w, 0.25),
                            w.iter().fold(0.25, |m: f64, x| m.max(x.abs()))
                        );
                    } else {
                        assert_eq!(max_abs(&w, 0.25), f64::INFINITY);
                    }
                }
            }
        }
    }

    #[test]
    fn the_repetition_scans_agree_with_plain_searches() {
        for len in [0usize, 1, 5, 63, 64, 65, 300, 1000] {
            for lag in [1usize, 3, 5, 64] {
                for cut in [0usize, 1, len / 3, len.saturating_sub(2)] {
                    // a table that changes up to `cut`, then repeats a frame of `lag` samples
                    let v: Vec<f64> = (0..len)
                        .map(|k| {
                            if k < cut {
                                (k * k) as f64
                            } else {
                                ((k - cut) % lag) as f64 - 1.0
                            }
                        })
                        .collect();
                    let plain = (lag..len)
                        .rev()
                        .find(|&k| v[k].to_bits() != v[k - lag].to_bits());
                    assert_eq!(
                        last_unrepeated(&v, lag),
                        plain,
                        "len {len} lag {lag} cut {cut}"
                    );
                    let value = -1.0f64;
                    let first = v.iter().position(|x| x.to_bits() != value.to_bits());
                    assert_eq!(first_differing(&v, value), first);
                }
            }
        }
        assert_eq!(first_differing(&[0.0, -0.0], 0.0), Some(1));
        assert_eq!(first_differing(&[f64::NAN], f64::NAN), None);
    }
}
