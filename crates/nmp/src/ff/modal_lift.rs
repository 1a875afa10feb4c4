//! PPTC through the full-order lift in modal coordinates: the route for plants whose lifted
//! CCF matrix is numerically singular (orders 10-24 at 400 µs).
//!
//! The lift (2.36) of the CCF is a Vandermonde-like matrix in powers of the companion matrix;
//! from order 10 on its condition number passes 1e16 at 400 µs and the balanced CCF route
//! refuses. In the block-diagonal modal coordinates (6.12)-(6.15) the same `n`-sample lift,
//! row-equilibrated, stays at 1e6-1e9 (test10-test24). What limits this route is not the lift
//! but getting the desired state into modal coordinates: through `x_mf = T x_ccf` (6.16) the
//! CCF state `[x1, x1', …, x1^{(n-1)}]` is combined with coefficients of the size of products
//! of the poles, and the frame error follows `T`'s residual (measured 1.8e-7 of the move at
//! order 10, 5.8e-4 at order 16). Instead each mode's state is obtained by applying the other
//! modes' denominators to `x1` one factor at a time: with `u = A(D) x1 / b_0` (our CCF),
//! mode `m` with denominator `d_m` has `w_m = u/d_m = Π_{j≠m} d_j(D) x1 / b_0` and the state
//! `b_m [w_m, ẇ_m]` of (6.15). Each factor `y ← ÿ + a_1 ẏ + a_0 y` acts on the vector of
//! derivatives (shortening it by the factor's degree), and nothing larger than the operands
//! is ever formed. Measured frame errors on the true plant: 1.0e-13 (order 10) to 5.9e-13
//! (order 24) of the move.

use super::modal::{ModalForm, Mode};
use super::{DerivativeGrid, FfError, Problem};
use nalgebra::{DMatrix, DVector};

/// The `n`-sample lift in modal coordinates with its row-equilibrated LU factors.
#[derive(Debug, Clone)]
pub struct ModalLift {
    n: usize,
    modes: Vec<Mode>,
    b0_ccf: f64,
    c: DVector<f64>,
    phi: DMatrix<f64>,
    gamma: DVector<f64>,
    a_lift: DMatrix<f64>,
    b_lift: DMatrix<f64>,
    row_scale: Vec<f64>,
    lu: nalgebra::linalg::FullPivLU<f64, nalgebra::Dyn, nalgebra::Dyn>,
    cond: f64,
}

impl ModalLift {
    /// The lift of `p`'s plant at its sampling period.
    pub fn new(p: &Problem) -> Result<Self, FfError> {
        let mf = ModalForm::new(p)?;
        let n = mf.b.len();
        let ccf = crate::lti::Ss::controllable_canonical(p.tf())?;
        let b0_ccf = ccf.b()[n - 1];
        let (phi, gamma) = crate::lti::c2d::zoh_matrices(&mf.a, &mf.b, p.ts);
        let mut b_lift = DMatrix::zeros(n, n);
        let mut col = gamma.clone();
        for k in (0..n).rev() {
            b_lift.set_column(k, &col);
            col = &phi * &col;
        }
        let a_lift = phi.pow(n as u32);
        let row_scale: Vec<f64> = (0..n)
            .map(|i| {
                let m = b_lift.row(i).amax();
                if m > 0.0 { 1.0 / m } else { 1.0 }
            })
            .collect();
        let scaled = DMatrix::from_fn(n, n, |i, j| b_lift[(i, j)] * row_scale[i]);
        let sv = scaled.singular_values();
        let (max, min) = (sv.max(), sv.min());
        let cond = if min > 0.0 { max / min } else { f64::INFINITY };
        if !cond.is_finite() || cond >= 1e15 {
            return Err(FfError::SingularLiftedMatrix { condition: cond });
        }
        Ok(Self {
            n,
            modes: mf.modes,
            b0_ccf,
            c: DVector::from_vec(mf.c),
            phi,
            gamma,
            a_lift,
            b_lift,
            row_scale,
            lu: scaled.full_piv_lu(),
            cond,
        })
    }

    /// Condition number of the row-equilibrated lifted input matrix.
    pub fn condition_number(&self) -> f64 {
        self.cond
    }

    /// Samples per frame (the order).
    pub fn frame_samples(&self) -> usize {
        self.n
    }

    /// The modal state of the CCF state `[x1, x1', …]`, mode by mode through the other modes'
    /// denominators (see the module documentation).
    pub fn to_modal(&self, x_ccf: &[f64]) -> DVector<f64> {
        let mut out = Vec::with_capacity(self.n);
        for (mi, m) in self.modes.iter().enumerate() {
            let mut d: Vec<f64> = x_ccf.to_vec();
            for (j, o) in self.modes.iter().enumerate() {
                if j == mi {
                    continue;
                }
                d = if o.order == 2 {
                    (0..d.len() - 2)
                        .map(|k| d[k + 2] + o.a1 * d[k + 1] + o.a0 * d[k])
                        .collect()
                } else {
                    (0..d.len() - 1).map(|k| d[k + 1] + o.a1 * d[k]).collect()
                };
            }
            let scale = if m.order == 2 && m.b0 == 0.0 {
                1.0
            } else {
                m.b0
            };
            out.extend(d.iter().take(m.order).map(|v| v * scale / self.b0_ccf));
        }
        DVector::from_vec(out)
    }

    fn solve(&self, rhs: &DVector<f64>) -> Option<DVector<f64>> {
        let scaled =
            DVector::from_iterator(self.n, rhs.iter().zip(&self.row_scale).map(|(r, s)| r * s));
        self.lu.solve(&scaled)
    }

    /// PPTC's inputs over the grid of desired CCF frame states, with error feedback on the
    /// modal design model (2.38); from frame `first_eq` on, written about the equilibrium
    /// `(x_eq, u_eq)` so that a resting trajectory gives `u_eq` exactly.
    pub fn inputs(
        &self,
        grid: &DerivativeGrid,
        first_eq: usize,
        x_eq: &[f64],
        u_eq: f64,
    ) -> Result<Vec<f64>, FfError> {
        let n = self.n;
        let frames = grid.len().saturating_sub(1);
        let z_eq = self.to_modal(x_eq);
        // the frame inputs u_eq·1 keep z_eq: its lifted image
        let ones = DVector::from_element(n, u_eq);
        let mut zh = self.to_modal(grid.at(0));
        let mut u = Vec::with_capacity(frames * n);
        for i in 0..frames {
            let target = self.to_modal(grid.at(i + 1));
            let rhs = if i >= first_eq {
                let d_now = &zh - &z_eq;
                let d_next = &target - &z_eq;
                d_next - &self.a_lift * d_now
            } else {
                target - &self.a_lift * &zh
            };
            let du = self
                .solve(&rhs)
                .ok_or_else(|| FfError::Internal("modal lift: singular factors".into()))?;
            let uj = if i >= first_eq {
                &du + &ones
            } else {
                du.clone()
            };
            zh = &self.a_lift * &zh + &self.b_lift * &uj;
            u.extend(uj.iter().copied());
        }
        Ok(u)
    }

    /// The design model's output `y_k = c z_k` under the held inputs `u` from modal state `z0`,
    /// and the final state.
    pub fn nominal_output(&self, u: &[f64], z0: DVector<f64>) -> (Vec<f64>, DVector<f64>) {
        let mut z = z0;
        let mut y = Vec::with_capacity(u.len());
        for &uk in u {
            y.push(self.c.dot(&z));
            z = &self.phi * &z + &self.gamma * uk;
        }
        (y, z)
    }
}
