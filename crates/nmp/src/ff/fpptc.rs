//! Finite preactuation perfect tracking control (FPPTC, Section 3.5).
//!
//! The PPTC state trajectory is kept for `t ≥ 0` and regenerated on `[-t_pa, 0]` (3.3) as
//! `x̃_d = [x̃1, x̃1', …, x̃1^{(n-1)}]` (3.4) with `x̃1` a polynomial of degree
//! `n_t = 2n - 1 + n_r` (3.5)-(3.7) that rests at `-t_pa` and meets `x_d(0)` at `0` (3.12),
//! minimizing the jerk of the output it implies, `J = ∫ (y_d''')² dt`, `y_d = c x̃_d = B(ρ) x̃1`
//! (3.8)-(3.11). The multirate feedforward (3.13) then makes the plant follow it exactly at the
//! frames, so the tracking is perfect from `t = 0` on; the error during the preactuation is
//! `-y_d`.
//!
//! Numerics: `x̃1` is expanded in Legendre polynomials of `u = 2t/t_pa + 1 ∈ [-1, 1]` (the
//! monomial basis of degree 17 on an interval of a few milliseconds is hopeless), the boundary
//! conditions are scaled by `(t_pa/2)^i`, `J` is integrated exactly by Gauss-Legendre
//! quadrature, and the equality-constrained least-squares problem is solved through its KKT
//! system with full pivoting.

pub use super::method::DEFAULT_REDUNDANCY;

use super::error::FfError;
use super::feedforward::Feedforward;
use super::method::Method;
use super::problem::Problem;
use super::stateref::{DerivativeGrid, StableInverse};
use crate::lti::LtiError;
use crate::poly::Poly;
use nalgebra::{DMatrix, DVector};

/// `P_k^{(j)}(u)` for `k = 0..=degree`, `j = 0..=derivs`, as `table[j][k]`.
fn legendre_table(u: f64, degree: usize, derivs: usize) -> Vec<Vec<f64>> {
    let mut t = vec![vec![0.0; degree + 1]; derivs + 1];
    t[0][0] = 1.0;
    if degree >= 1 {
        t[0][1] = u;
        if derivs >= 1 {
            t[1][1] = 1.0;
        }
    }
    for k in 1..degree {
        let kf = k as f64;
        t[0][k + 1] = ((2.0 * kf + 1.0) * u * t[0][k] - kf * t[0][k - 1]) / (kf + 1.0);
        for j in 1..=derivs {
            t[j][k + 1] = t[j][k - 1] + (2.0 * kf + 1.0) * t[j - 1][k];
        }
    }
    t
}

/// Gauss-Legendre nodes and weights on `[-1, 1]` (Newton on `P_m`).
fn gauss_legendre(m: usize) -> Vec<(f64, f64)> {
    (0..m)
        .map(|i| {
            let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (m as f64 + 0.5)).cos();
            for _ in 0..100 {
                let t = legendre_table(x, m, 1);
                let dx = t[0][m] / t[1][m];
                x -= dx;
                if dx.abs() < 1e-16 {
                    break;
                }
            }
            let dp = legendre_table(x, m, 1)[1][m];
            (x, 2.0 / ((1.0 - x * x) * dp * dp))
        })
        .collect()
}

/// A regenerated trajectory on `[-t_pa, 0]`.
#[derive(Debug, Clone)]
pub(crate) struct Regeneration {
    /// Preactuation `t_pa > 0` \[s\].
    pub t_pa: f64,
    /// Legendre coefficients of `x̃1` in `u = 2t/t_pa + 1`.
    pub coeffs: Vec<f64>,
    /// The minimized jerk integral `J` (3.11).
    pub objective: f64,
}

impl Regeneration {
    /// `[x̃1, …, x̃1^{(count-1)}]` at `t ∈ [-t_pa, 0]`.
    pub fn derivatives(&self, t: f64, count: usize) -> Vec<f64> {
        let degree = self.coeffs.len() - 1;
        let u = 2.0 * t / self.t_pa + 1.0;
        let tab = legendre_table(u, degree, count.saturating_sub(1));
        let s = 2.0 / self.t_pa;
        (0..count)
            .map(|j| {
                s.powi(j as i32)
                    * tab[j]
                        .iter()
                        .zip(&self.coeffs)
                        .map(|(p, a)| p * a)
                        .sum::<f64>()
            })
            .collect()
    }
}

/// Solves (3.11)-(3.12): `b` is `B(s)` normalized to `B(0) = 1`, `x0 = x_d(0)` (`n` values).
pub(crate) fn regenerate(
    b: &Poly,
    x0: &[f64],
    t_pa: f64,
    redundancy: usize,
) -> Result<Regeneration, FfError> {
    let n = x0.len();
    if !(t_pa.is_finite() && t_pa > 0.0) {
        return Err(FfError::InvalidArgument(format!(
            "FPPTC needs a positive preactuation, got {t_pa} s"
        )));
    }
    let nt = 2 * n - 1 + redundancy;
    let m = b.degree();
    let derivs = (n - 1).max(m + 3);
    let s = 2.0 / t_pa;
    // objective rows: sqrt(w_q) Σ_i b_i s^i P_k^{(i+3)}(u_q) (a common factor s³ t_pa/2 dropped)
    let nodes = gauss_legendre(nt + 4);
    let mut w = DMatrix::zeros(nodes.len(), nt + 1);
    for (q, (uq, wq)) in nodes.iter().enumerate() {
        let tab = legendre_table(*uq, nt, derivs);
        for k in 0..=nt {
            let mut v = 0.0;
            for i in 0..=m {
                v += b.coeff(i) * s.powi(i as i32) * tab[i + 3][k];
            }
            w[(q, k)] = wq.sqrt() * v;
        }
    }
    // boundary rows, scaled by (t_pa/2)^i: rest at u = -1, x_d(0) at u = 1
    let mut mrows = DMatrix::zeros(2 * n, nt + 1);
    let mut rhs = DVector::zeros(2 * n);
    let left = legendre_table(-1.0, nt, n - 1);
    let right = legendre_table(1.0, nt, n - 1);
    for i in 0..n {
        for k in 0..=nt {
            mrows[(i, k)] = left[i][k];
            mrows[(n + i, k)] = right[i][k];
        }
        rhs[n + i] = x0[i] / s.powi(i as i32);
    }
    // KKT: [2WᵀW Mᵀ; M 0] [a; λ] = [0; rhs]
    let dim = nt + 1 + 2 * n;
    let mut kkt = DMatrix::zeros(dim, dim);
    let wtw = w.transpose() * &w;
    let scale = wtw.amax().max(f64::MIN_POSITIVE);
    kkt.view_mut((0, 0), (nt + 1, nt + 1))
        .copy_from(&(wtw * (2.0 / scale)));
    kkt.view_mut((0, nt + 1), (nt + 1, 2 * n))
        .copy_from(&mrows.transpose());
    kkt.view_mut((nt + 1, 0), (2 * n, nt + 1)).copy_from(&mrows);
    let mut full = DVector::zeros(dim);
    full.rows_mut(nt + 1, 2 * n).copy_from(&rhs);
    let sol = kkt
        .full_piv_lu()
        .solve(&full)
        .ok_or_else(|| FfError::Internal("the FPPTC optimality system is singular".into()))?;
    let coeffs: Vec<f64> = sol.iter().take(nt + 1).copied().collect();
    let a = DVector::from_column_slice(&coeffs);
    let objective = (&w * &a).norm_squared() * s.powi(6) * t_pa / 2.0;
    Ok(Regeneration {
        t_pa,
        coeffs,
        objective,
    })
}

/// FPPTC with the preactuation budget of the problem and redundancy `n_r`. The multirate part
/// runs on the lift [`super::pptc`] chooses (frames of `N ≥ n` samples); the budget is rounded
/// to whole frames of that lift.
pub fn design_with(p: &Problem, redundancy: usize) -> Result<Feedforward, FfError> {
    let tf = p.tf();
    if !tf.is_strictly_proper() {
        return Err(FfError::Lti(LtiError::NotStrictlyProper { what: "FPPTC" }));
    }
    let n = tf.order();
    p.reference().check_smooth(n, n)?;
    let inv = StableInverse::with_zeros(tf, p.plant().zpk().zeros(), n)?;
    if p.reference().start() < 0.0 {
        return Err(FfError::InvalidArgument(
            "FPPTC regenerates the trajectory before t = 0: the motion must start at t ≥ 0".into(),
        ));
    }
    let budget = p.finite_preactuation();
    let b = tf.num().scale(1.0 / tf.num().coeff(0));
    super::pptc::on_frames(p, false, |lift| {
        let nf = lift.frame_samples();
        let tr = nf as f64 * p.ts();
        let n_pa = p.finite_preactuation_frames_of(nf) as i64;
        if n_pa < 1 {
            return Err(FfError::InvalidArgument(format!(
                "preactuation {budget} s is too short for FPPTC: it needs at least one frame (T_r = {tr} s, {nf} samples)"
            )));
        }
        let t_pa = n_pa as f64 * tr;
        let i_stop = ((p.t_stop() / tr) - 1e-9).ceil().max(1.0) as usize;
        let after = inv.evaluate(p.reference(), 0.0, tr, i_stop + 1, n)?;
        let regen = regenerate(&b, after.at(0), t_pa, redundancy)?;
        let np = n_pa as usize;
        let mut data = Vec::with_capacity((np + after.rest_from) * n);
        data.extend(std::iter::repeat_n(0.0, n)); // rests exactly at -t_pa
        for i in 1..np {
            data.extend(regen.derivatives((i as f64 - np as f64) * tr, n));
        }
        data.extend_from_slice(&after.data);
        let grid = DerivativeGrid {
            t0: -t_pa,
            h: tr,
            stride: n,
            data,
            points: np + after.points,
            rest_from: np + after.rest_from,
            rest: after.rest.clone(),
        };
        let u_ref = if nf > n {
            // the continuous inverse of the regenerated trajectory before 0, PPTC's after it
            let before = np * nf;
            let samples = (grid.len() - 1) * nf;
            p.check_budget("the continuous inverse", (samples * (n + 1)) as f64)?;
            let inverse = super::cpmi::ContinuousInverse::new(tf);
            let inv1 = StableInverse::with_zeros(tf, p.plant().zpk().zeros(), n + 1)?;
            let at = inv1.evaluate(p.reference(), 0.0, p.ts(), samples - before + 1, n + 1)?;
            let ends = (0..before)
                .map(|k| inverse.input(&regen.derivatives(-t_pa + k as f64 * p.ts(), n + 1)))
                .chain((0..at.len()).map(|k| inverse.input(at.at(k))));
            Some(super::cpmi::means_of_ends(ends))
        } else {
            None
        };
        let notes = vec![format!(
            "trajectory regenerated on [-{t_pa:.6}, 0] s ({np} frames) by a degree-{} polynomial (n_r = {redundancy}), J = {:.3e}",
            2 * n - 1 + redundancy,
            regen.objective
        )];
        super::pptc::frames_feedforward(p, lift, &grid, Method::Fpptc, notes, u_ref.as_deref(), 0.0)
    })
}

/// FPPTC with the problem's redundancy ([`MethodSettings::fpptc_redundancy`](super::method::MethodSettings::fpptc_redundancy), default
/// [`DEFAULT_REDUNDANCY`]).
pub fn design(p: &Problem) -> Result<Feedforward, FfError> {
    design_with(p, p.settings().fpptc_redundancy)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn legendre_recurrences() {
        let t = legendre_table(0.3, 4, 2);
        assert!((t[0][2] - (3.0 * 0.09 - 1.0) / 2.0).abs() < 1e-15);
        assert!((t[1][2] - 0.9).abs() < 1e-15);
        assert!((t[2][3] - 15.0 * 0.3).abs() < 1e-14);
        let q = gauss_legendre(6);
        let integral: f64 = q.iter().map(|(x, w)| w * x.powi(10)).sum();
        assert!((integral - 2.0 / 11.0).abs() < 1e-14);
    }

    #[test]
    fn regeneration_meets_its_boundary_conditions() {
        let b = Poly::from_descending(&[1.0 / 35000.0, -390.0 / 35000.0, 1.0]);
        let x0 = [1e-5, 2e-3, 0.1, -3.0, 40.0];
        let r = regenerate(&b, &x0, 0.017, 8).unwrap();
        let at0 = r.derivatives(0.0, 5);
        let atp = r.derivatives(-0.017, 5);
        for i in 0..5 {
            assert!(
                (at0[i] - x0[i]).abs() <= 1e-9 * x0[i].abs(),
                "{i}: {} vs {}",
                at0[i],
                x0[i]
            );
            assert!(
                atp[i].abs() <= 1e-9 * x0[i].abs().max(1e-12),
                "{i}: {}",
                atp[i]
            );
        }
        // more redundancy never costs: J falls (or stays) with n_r (Fig. 3.13)
        let j: Vec<f64> = (0..10)
            .map(|nr| regenerate(&b, &x0, 0.017, nr).unwrap().objective)
            .collect();
        for w in j.windows(2) {
            assert!(w[1] <= w[0] * (1.0 + 1e-9), "{j:?}");
        }
    }
}
