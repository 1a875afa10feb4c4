//! The refinement's least squares: a dense Levenberg-Marquardt.

use nalgebra::{DMatrix, DVector};

/// A dense Levenberg-Marquardt on `r(θ)` with a forward-difference Jacobian; returns the best
/// parameters found and their cost `Σ r²`.
pub(super) fn levenberg_marquardt(
    mut th: Vec<f64>,
    r: &dyn Fn(&[f64]) -> Option<Vec<f64>>,
    max_iter: usize,
) -> Option<(Vec<f64>, f64)> {
    let cost = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>();
    let mut res = r(&th)?;
    let mut c = cost(&res);
    let mut mu = 1e-3;
    for _ in 0..max_iter {
        let n = th.len();
        let mut jac = DMatrix::<f64>::zeros(res.len(), n);
        for j in 0..n {
            let h = 1e-7 * th[j].abs().max(1e-3);
            let mut t2 = th.clone();
            t2[j] += h;
            let r2 = r(&t2)?;
            for (i, (a, b)) in r2.iter().zip(&res).enumerate() {
                jac[(i, j)] = (a - b) / h;
            }
        }
        let jt = jac.transpose();
        let jtj = &jt * &jac;
        let g = &jt * DVector::from_column_slice(&res);
        let mut improved = false;
        for _ in 0..30 {
            let mut a = jtj.clone();
            for k in 0..n {
                a[(k, k)] += mu * jtj[(k, k)].max(1e-12);
            }
            let Some(step) = a.cholesky().map(|ch| ch.solve(&(-&g))) else {
                mu *= 10.0;
                continue;
            };
            let t2: Vec<f64> = th.iter().zip(step.iter()).map(|(a, b)| a + b).collect();
            if let Some(r2) = r(&t2) {
                let c2 = cost(&r2);
                if c2.is_finite() && c2 < c {
                    let rel = step.norm() / (DVector::from_column_slice(&th).norm() + 1e-12);
                    th = t2;
                    res = r2;
                    let dc = (c - c2) / c.max(1e-300);
                    c = c2;
                    mu = (mu * 0.3).max(1e-12);
                    improved = true;
                    if rel < 1e-10 || dc < 1e-10 {
                        return Some((th, c));
                    }
                    break;
                }
            }
            mu *= 10.0;
        }
        if !improved {
            break;
        }
    }
    Some((th, c))
}
