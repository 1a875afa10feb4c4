//! Dense linear algebra the lowest layers share: Parlett-Reinsch balancing, bounded.
//!
//! nalgebra's `balance_parlett_reinsch` loops until its sweep leaves every row alone, with no
//! limit; on the matrix of a fitted stage model (a real pole at -4e-96 rad/s beside poles of
//! 1e4) its scale factors never settle and the call does not return, which hung the PID design
//! of `nmp simulate` on that plant. [`balance`] is the same algorithm with the same arithmetic
//! (so the same result wherever nalgebra's converges), bounded: at most [`MAX_SWEEPS`] sweeps,
//! each scaling loop at most [`MAX_STEPS`] halvings or doublings, and a row skipped whose norms
//! are not finite or whose scale would leave `2^±MAX_EXPONENT`. What it returns is always a
//! similarity `D⁻¹ A D` with a diagonal `D` of powers of two, balanced as far as it got.

use nalgebra::{DMatrix, DVector};

/// The largest number of sweeps over the rows.
pub const MAX_SWEEPS: usize = 200;
/// The largest number of halvings or doublings of one row's scale in one sweep.
pub const MAX_STEPS: usize = 2100;
/// The largest exponent of a scale factor.
pub const MAX_EXPONENT: i32 = 900;

/// Balances `m` in place (`m ← D⁻¹ m D`) and returns the diagonal of `D`.
pub fn balance(m: &mut DMatrix<f64>) -> DVector<f64> {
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
