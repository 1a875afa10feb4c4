//! The lifted plant of the multirate feedforward (2.35)-(2.38).
//!
//! The state coordinates are those of the controllable canonical form (2.4), in which the state
//! trajectory is generated. The ZOH discretization is computed on the CCF balanced by a diagonal
//! similarity `x_c = D x̃` (powers of two, exact), and the lifted system is solved in the balanced
//! coordinates: `u[i] = B̃⁻¹ (D⁻¹ x_d[i+1] - Ã D⁻¹ x_d[i])`, which is (2.38) with
//! `B = D B̃`, `A = D Ã D⁻¹`. The solve uses one LU factorization with full pivoting, computed
//! once. Both condition numbers are reported: that of the CCF lifted matrix `B` as the
//! dissertation defines it (Table 6.2), and that of the matrix actually factorized.

use super::FfError;
use crate::lti::c2d::zoh_matrices;
use crate::lti::{Continuous, Ss, Tf};
use nalgebra::{DMatrix, DVector, RowDVector};

/// The lifted ZOH model over frames of `n` samples.
#[derive(Debug, Clone)]
pub struct LiftedPlant {
    n: usize,
    ts: f64,
    /// Balancing `x_c = D x̃`.
    d: DVector<f64>,
    phi: DMatrix<f64>,
    gamma: DVector<f64>,
    c: RowDVector<f64>,
    a_lift: DMatrix<f64>,
    lu: nalgebra::linalg::FullPivLU<f64, nalgebra::Dyn, nalgebra::Dyn>,
    cond_ccf: f64,
    cond_balanced: f64,
}

fn largest_singular_value(m: &DMatrix<f64>) -> f64 {
    m.singular_values().iter().copied().fold(0.0, f64::max)
}

fn condition_number(m: &DMatrix<f64>) -> f64 {
    let sv = m.singular_values();
    let max = sv.iter().copied().fold(0.0, f64::max);
    let min = sv.iter().copied().fold(f64::INFINITY, f64::min);
    if min == 0.0 { f64::INFINITY } else { max / min }
}

impl LiftedPlant {
    /// Lifts `plant` (strictly proper, `b0 ≠ 0`) at sampling period `ts`, frames of `n` samples.
    pub fn new(plant: &Tf<Continuous>, ts: f64) -> Result<Self, FfError> {
        let ccf = Ss::controllable_canonical(plant)?;
        let n = ccf.order();
        let mut a = ccf.a().clone();
        let d = nalgebra::linalg::balancing::balance_parlett_reinsch(&mut a);
        let b = DVector::from_iterator(n, ccf.b().iter().zip(d.iter()).map(|(b, d)| b / d));
        let c = RowDVector::from_iterator(n, ccf.c().iter().zip(d.iter()).map(|(c, d)| c * d));
        let ts = crate::lti::Discrete::new(ts)?.period();
        let (phi, gamma) = zoh_matrices(&a, &b, ts);
        let mut b_lift = DMatrix::zeros(n, n);
        let mut col = gamma.clone();
        for j in (0..n).rev() {
            b_lift.set_column(j, &col);
            col = &phi * &col;
        }
        let mut a_lift = DMatrix::identity(n, n);
        for _ in 0..n {
            a_lift = &phi * &a_lift;
        }
        let cond_balanced = condition_number(&b_lift);
        let lu = b_lift.clone().full_piv_lu();
        let inv = match lu.try_inverse() {
            Some(inv) if lu.is_invertible() && cond_balanced.is_finite() => inv,
            _ => {
                return Err(FfError::SingularLiftedMatrix {
                    condition: cond_balanced,
                });
            }
        };
        // cond(D B̃) = σ_max(D B̃) σ_max(B̃⁻¹ D⁻¹): both largest singular values are accurate
        // even when the smallest one of D B̃ is below ε σ_max (high orders in CCF coordinates)
        let b_ccf = DMatrix::from_fn(n, n, |i, j| d[i] * b_lift[(i, j)]);
        let inv_ccf = DMatrix::from_fn(n, n, |i, j| inv[(i, j)] / d[j]);
        let cond_ccf = largest_singular_value(&b_ccf) * largest_singular_value(&inv_ccf);
        Ok(LiftedPlant {
            n,
            ts,
            d,
            phi,
            gamma,
            c,
            a_lift,
            lu,
            cond_ccf,
            cond_balanced,
        })
    }

    /// Samples per frame.
    pub fn frame_samples(&self) -> usize {
        self.n
    }
    /// Sampling period.
    pub fn ts(&self) -> f64 {
        self.ts
    }
    /// Condition number of the CCF lifted input matrix `B` of (2.36).
    pub fn condition_number(&self) -> f64 {
        self.cond_ccf
    }
    /// Condition number of the balanced lifted matrix that is factorized.
    pub fn condition_number_balanced(&self) -> f64 {
        self.cond_balanced
    }

    /// Converts a CCF state to the balanced coordinates.
    pub fn to_balanced(&self, x_ccf: &[f64]) -> DVector<f64> {
        DVector::from_iterator(self.n, x_ccf.iter().zip(self.d.iter()).map(|(x, d)| x / d))
    }

    /// The `n` inputs of the frame from CCF states `x_d[i]` to `x_d[i+1]` (2.38).
    pub fn frame_inputs(&self, from_ccf: &[f64], to_ccf: &[f64]) -> DVector<f64> {
        let rhs = self.to_balanced(to_ccf) - &self.a_lift * self.to_balanced(from_ccf);
        self.lu
            .solve(&rhs)
            .unwrap_or_else(|| DVector::zeros(self.n))
    }

    /// The frame inputs written about an equilibrium `(x_eq, u_eq)` of the plant (CCF state,
    /// constant input): `u = u_eq + B⁻¹ (δx[i+1] - A δx[i])`, `δx = x - x_eq`. Where the state
    /// rests at `x_eq`, this gives `u_eq` exactly instead of the rounding of a difference of
    /// two nearly equal states.
    pub fn frame_inputs_about(
        &self,
        from_ccf: &[f64],
        to_ccf: &[f64],
        x_eq: &[f64],
        u_eq: f64,
    ) -> DVector<f64> {
        let from: Vec<f64> = from_ccf.iter().zip(x_eq).map(|(a, b)| a - b).collect();
        let to: Vec<f64> = to_ccf.iter().zip(x_eq).map(|(a, b)| a - b).collect();
        self.frame_inputs(&from, &to).add_scalar(u_eq)
    }

    /// Nominal output `y[k] = c x[k]` of the design model under the inputs `u`, from the
    /// balanced state `x0`; also returns the final state.
    pub fn nominal_output(&self, u: &[f64], x0: DVector<f64>) -> (Vec<f64>, DVector<f64>) {
        let mut x = x0;
        let mut y = Vec::with_capacity(u.len());
        for &uk in u {
            y.push((&self.c * &x)[0]);
            x = &self.phi * &x + &self.gamma * uk;
        }
        (y, x)
    }
}
