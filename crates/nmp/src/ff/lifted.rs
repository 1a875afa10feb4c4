//! The lifted plant of the multirate feedforward (2.35)-(2.38).
//!
//! The state coordinates are those of the controllable canonical form (2.4), in which the state
//! trajectory is generated. The ZOH discretization is computed on the CCF balanced by a diagonal
//! similarity `x_c = D x̃` (powers of two, exact), and the lifted system is solved in the balanced
//! coordinates: `u[i] = B̃⁻¹ (D⁻¹ x_d[i+1] - Ã D⁻¹ x_d[i])`, which is (2.38) with
//! `B = D B̃`, `A = D Ã D⁻¹`. The solve uses one LU factorization with full pivoting of the
//! row-equilibrated `B̃`, computed once; the frames are then solved with its factors, and
//! (2.38) is applied to the design model's propagated state (see [`LiftedPlant::inputs`]). Both condition numbers are reported: that of the CCF lifted matrix `B` as the
//! dissertation defines it (Table 6.2), and that of the matrix actually factorized.

use super::error::FfError;
use super::stateref::DerivativeGrid;
use crate::lti::c2d::zoh_matrices;
use crate::lti::{Continuous, Ss, Tf};
use nalgebra::{DMatrix, DVector, RowDVector};

/// A two-point grid (for single frames).
fn two_points(a: &[f64], b: &[f64]) -> DerivativeGrid {
    DerivativeGrid {
        t0: 0.0,
        h: 1.0,
        stride: a.len(),
        data: a.iter().chain(b).copied().collect(),
        points: 2,
        rest_from: 2,
        rest: vec![0.0; a.len()],
    }
}

/// `P M Q = L U` as row-major arrays: `x ← Q U⁻¹ L⁻¹ P x` with `y_i = x[row_perm[i]]` and
/// `x[col_perm[i]] = z_i`.
#[derive(Debug, Clone)]
struct LuFactors {
    lower: Vec<f64>,
    upper: Vec<f64>,
    inv_diag: Vec<f64>,
    row_perm: Vec<usize>,
    col_perm: Vec<usize>,
}

impl LuFactors {
    fn of(lu: &nalgebra::linalg::FullPivLU<f64, nalgebra::Dyn, nalgebra::Dyn>, n: usize) -> Self {
        let l = lu.l();
        let u = lu.u();
        let mut row_perm: Vec<usize> = (0..n).collect();
        let mut col_perm: Vec<usize> = (0..n).collect();
        // apply the permutation sequences to index vectors to read them off
        let mut rp = DVector::from_iterator(n, (0..n).map(|i| i as f64));
        lu.p().permute_rows(&mut rp);
        for (i, v) in rp.iter().enumerate() {
            row_perm[i] = *v as usize;
        }
        let mut cp = DVector::from_iterator(n, (0..n).map(|i| i as f64));
        lu.q().inv_permute_rows(&mut cp);
        for (i, v) in cp.iter().enumerate() {
            col_perm[v.round() as usize] = i;
        }
        LuFactors {
            lower: (0..n * n).map(|k| l[(k / n, k % n)]).collect(),
            upper: (0..n * n).map(|k| u[(k / n, k % n)]).collect(),
            inv_diag: (0..n).map(|i| 1.0 / u[(i, i)]).collect(),
            row_perm,
            col_perm,
        }
    }
}

/// The terms of a fractional input delay `0 < θ < T` in the lift ([`LiftedPlant::with_delay`]):
/// the previous frame's last input still acts for `θ` at the start of the frame.
#[derive(Debug, Clone)]
struct Carry {
    /// `Γ₁ = e^{A(T-θ)} Γ(θ)` (balanced).
    gamma1: Vec<f64>,
    /// `Φ^{n-1} Γ₁`: the previous frame's last input in this frame's end state.
    state: Vec<f64>,
    /// `c Φ^{j-1} Γ₁` for the frame's outputs `j = 0..n` (0 at `j = 0`).
    output: Vec<f64>,
}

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
    b_lift_flat: DMatrix<f64>,
    /// `c Φ^j`, `j = 0..n`, row-major.
    c_pows: Vec<f64>,
    /// `c Φ^k Γ`, `k = 0..n`.
    markov: Vec<f64>,
    /// Row equilibration of the factorized matrix.
    row_scale: Vec<f64>,
    /// The same factors in plain arrays for the per-frame solve.
    lu_factors: LuFactors,
    cond_ccf: f64,
    cond_balanced: f64,
    /// The continuous balanced CCF `(Ã, b̃)`, for intersample maps.
    a_bal: DMatrix<f64>,
    b_bal: DVector<f64>,
    /// A fractional input delay's terms.
    carry: Option<Carry>,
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
        Self::with_delay(plant, ts, 0.0)
    }

    /// Lifts `e^{-sθ} plant`, a fractional input delay `0 ≤ θ < T`: with
    /// `x_{k+1} = Φ x_k + Γ₀ u_k + Γ₁ u_{k-1}` ([`crate::lti::c2d::zoh_split`]) the frame from
    /// `x_i` gives
    ///
    /// ```text
    /// x_{i+1} = Φⁿ x_i + B u_i + Φ^{n-1} Γ₁ u_{i-1,n-1},
    /// B = [Φ^{n-1}Γ₀ + Φ^{n-2}Γ₁ … ΦΓ₀ + Γ₁  Γ₀],
    /// ```
    ///
    /// (2.35)-(2.36) with the last input of the frame before carried into this one: the
    /// frames are solved in order, each with its predecessor's last input known. Without a
    /// delay it is [`LiftedPlant::new`].
    pub fn with_delay(plant: &Tf<Continuous>, ts: f64, theta: f64) -> Result<Self, FfError> {
        let ccf = Ss::controllable_canonical(plant)?;
        let n = ccf.order();
        let mut a = ccf.a().clone();
        let d = crate::linalg::balance(&mut a);
        let b = DVector::from_iterator(n, ccf.b().iter().zip(d.iter()).map(|(b, d)| b / d));
        let c = RowDVector::from_iterator(n, ccf.c().iter().zip(d.iter()).map(|(c, d)| c * d));
        let ts = crate::lti::Discrete::new(ts)?.period();
        if !(theta.is_finite() && (0.0..ts).contains(&theta)) {
            return Err(FfError::Internal(format!(
                "the lift takes a fractional delay within one sample, got {theta:e} s at {ts:e} s"
            )));
        }
        let (phi, gamma, gamma1) = if theta > 0.0 {
            let (phi, g0, g1) = crate::lti::c2d::zoh_split(&a, &b, ts, theta);
            (phi, g0, Some(g1))
        } else {
            let (phi, g) = zoh_matrices(&a, &b, ts);
            (phi, g, None)
        };
        let mut b_lift = DMatrix::zeros(n, n);
        let mut col = gamma.clone();
        for j in (0..n).rev() {
            b_lift.set_column(j, &col);
            col = &phi * &col;
            if let (Some(g1), true) = (&gamma1, j == n - 1) {
                col += g1;
            }
        }
        let mut a_lift = DMatrix::identity(n, n);
        for _ in 0..n {
            a_lift = &phi * &a_lift;
        }
        let mut c_pows = Vec::with_capacity(n * n);
        let mut markov = Vec::with_capacity(n);
        let mut row = c.clone();
        let mut carry_output = vec![0.0];
        for _ in 0..n {
            c_pows.extend(row.iter());
            let h0 = (&row * &gamma)[0];
            match &gamma1 {
                // c Φ^k Γ₀ + c Φ^{k-1} Γ₁: the carried output of the sample before
                Some(g1) => {
                    let h1 = (&row * g1)[0];
                    markov.push(h0 + carry_output.last().copied().unwrap_or(0.0));
                    carry_output.push(h1);
                }
                None => markov.push(h0),
            }
            row = &row * &phi;
        }
        let carry = gamma1.map(|g1| {
            let mut state = g1.clone();
            for _ in 1..n {
                state = &phi * &state;
            }
            carry_output.truncate(n);
            Carry {
                gamma1: g1.iter().copied().collect(),
                state: state.iter().copied().collect(),
                output: carry_output,
            }
        });
        let cond_balanced = condition_number(&b_lift);
        // equilibrate the rows (powers of two) before factorizing: the rows of B̃ are the
        // per-frame increments of states of very different sizes, and a backward-stable solve
        // of the equilibrated system keeps each row's residual small on that row's own scale
        let row_scale: Vec<f64> = (0..n)
            .map(|i| {
                let m = b_lift.row(i).iter().fold(0.0f64, |m, v| m.max(v.abs()));
                if m > 0.0 {
                    2f64.powi(-(m.log2().round() as i32))
                } else {
                    1.0
                }
            })
            .collect();
        let scaled = DMatrix::from_fn(n, n, |i, j| row_scale[i] * b_lift[(i, j)]);
        let lu = scaled.full_piv_lu();
        let inv = match lu
            .try_inverse()
            .map(|m| DMatrix::from_fn(n, n, |i, j| m[(i, j)] * row_scale[j]))
        {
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
            b_lift_flat: b_lift,
            c_pows,
            markov,
            lu_factors: LuFactors::of(&lu, n),
            a_bal: a.clone(),
            b_bal: b.clone(),
            row_scale,
            cond_ccf,
            cond_balanced,
            carry,
        })
    }

    /// Samples per frame.
    pub fn frame_samples(&self) -> usize {
        self.n
    }

    /// Behind a fractional input delay, the factor `κ` by which a frame's last input follows
    /// the last input of the frame before where the states rest: the frames' inputs carry a
    /// mode of their own, `κ = -[B⁻¹ Φ^{n-1} Γ₁]_{n-1}` per frame (the states at the frames
    /// are exact whatever it is, the inputs grow without bound where `|κ| ≥ 1`). `None`
    /// without a delay.
    pub fn carried_input_gain(&self) -> Option<f64> {
        let c = self.carry.as_ref()?;
        let mut v: Vec<f64> = c
            .state
            .iter()
            .zip(&self.row_scale)
            .map(|(x, s)| x * s)
            .collect();
        self.lu_solve(&mut v);
        Some(-v[self.n - 1])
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

    /// The balancing `d` of `x_c = D x̃`.
    pub fn balancing(&self) -> &DVector<f64> {
        &self.d
    }
    /// `Φ = e^{Ã T_u}` (balanced).
    pub fn phi(&self) -> &DMatrix<f64> {
        &self.phi
    }
    /// `Γ` (balanced).
    pub fn gamma(&self) -> &DVector<f64> {
        &self.gamma
    }
    /// `c̃` (balanced).
    pub fn c(&self) -> &RowDVector<f64> {
        &self.c
    }
    /// `Ã = Φⁿ` (balanced, lifted).
    pub fn a_lift(&self) -> &DMatrix<f64> {
        &self.a_lift
    }
    /// `(Φ(τ), Γ(τ))` of the balanced model over `τ ∈ [0, T_u]`.
    pub fn transition(&self, tau: f64) -> (DMatrix<f64>, DVector<f64>) {
        crate::lti::c2d::zoh_matrices(&self.a_bal, &self.b_bal, tau)
    }
    /// `B̃⁻¹ M`, column by column, with the stored factors.
    pub(crate) fn solve_matrix(&self, m: &DMatrix<f64>) -> DMatrix<f64> {
        let mut out = m.clone();
        for mut col in out.column_iter_mut() {
            let mut v: Vec<f64> = col
                .iter()
                .zip(&self.row_scale)
                .map(|(x, s)| x * s)
                .collect();
            self.lu_solve(&mut v);
            for (c, x) in col.iter_mut().zip(v) {
                *c = x;
            }
        }
        out
    }

    /// The lifted inverse as the gains of [`nmp_rt::FramePlayback`]: the `n` inputs of the frame
    /// from CCF state `x_j` to `x_{j+1}` are `G_next x_{j+1} + G_prev x_j` (2.38), with
    /// `G_next = B̃⁻¹ D⁻¹` and `G_prev = -B̃⁻¹ Ã D⁻¹` in the balanced coordinates `x_c = D x̃`
    /// (row-major `n × n` each). A controller holding the desired frame states can then
    /// compute PPTC's input frame by frame, without the precomputed table.
    pub fn playback_gains(&self) -> (Vec<f64>, Vec<f64>) {
        let n = self.n;
        let dinv = DMatrix::from_fn(n, n, |i, j| if i == j { 1.0 / self.d[i] } else { 0.0 });
        let g_next = self.solve_matrix(&dinv);
        let g_prev = -self.solve_matrix(&(&self.a_lift * &dinv));
        let flat = |m: &DMatrix<f64>| (0..n * n).map(|k| m[(k / n, k % n)]).collect::<Vec<_>>();
        (flat(&g_next), flat(&g_prev))
    }

    /// Converts a CCF state to the balanced coordinates.
    pub(crate) fn to_balanced(&self, x_ccf: &[f64]) -> DVector<f64> {
        DVector::from_iterator(self.n, x_ccf.iter().zip(self.d.iter()).map(|(x, d)| x / d))
    }

    /// The `n` inputs of the frame from CCF states `x_d[i]` to `x_d[i+1]` (2.38).
    pub fn frame_inputs(&self, from_ccf: &[f64], to_ccf: &[f64]) -> DVector<f64> {
        DVector::from_vec(self.inputs(&two_points(from_ccf, to_ccf), usize::MAX, &[], 0.0))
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
        DVector::from_vec(self.inputs(&two_points(from_ccf, to_ccf), 0, x_eq, u_eq))
    }

    /// The inputs of every frame from consecutive CCF frame states (`n` values per frame,
    /// point-major), (2.38); frames from `first_eq` on are written about the equilibrium
    /// `(x_eq, u_eq)` as in [`LiftedPlant::frame_inputs_about`]. One LU factorization, no
    /// allocation per frame.
    ///
    /// Numerically, (2.38) is applied to the *design model's propagated state* `x̂_i` rather
    /// than to `x_d[i]`: `u_i = B⁻¹ (x_d[i+1] - A x̂_i)`, `x̂_{i+1} = A x̂_i + B u_i`, starting
    /// from `x̂ = x_d[0]`. In exact arithmetic `x̂_i = x_d[i]` and nothing changes; in floating
    /// point, the rounding of each frame is corrected at the next one instead of being
    /// integrated by the plant's slow modes (with poles at 10 rad/s and `T_u = 400 µs` the
    /// plain form drifts to `2e-6` of the move within 0.25 s; this form stays at `1e-12`).
    pub fn inputs(
        &self,
        grid: &DerivativeGrid,
        first_eq: usize,
        x_eq: &[f64],
        u_eq: f64,
    ) -> Vec<f64> {
        let n = self.n;
        let frames = grid.len().saturating_sub(1);
        let mut u = Vec::with_capacity(frames * n);
        let inv_d: Vec<f64> = self.d.iter().map(|d| 1.0 / d).collect();
        let xeq = |j: usize| x_eq.get(j).copied().unwrap_or(0.0);
        let a = self.a_lift.as_slice();
        let b = self.b_lift_flat.as_slice();
        // x̂ in balanced coordinates, relative to the equilibrium in force
        let mut xh: Vec<f64> = (0..n).map(|j| grid.at(0)[j] * inv_d[j]).collect();
        let mut peak: Vec<f64> = xh.iter().map(|v| v.abs()).collect();
        let mut rhs = vec![0.0; n];
        let mut next = vec![0.0; n];
        // a fractional delay: the last input so far (absolute) and the largest input deviation
        let mut u_last = 0.0f64;
        let mut u_peak = 0.0f64;
        for i in 0..frames {
            let in_eq = i >= first_eq;
            if in_eq && i == first_eq {
                for j in 0..n {
                    xh[j] -= xeq(j) * inv_d[j];
                }
            }
            let ueq = if in_eq { u_eq } else { 0.0 };
            // the carried input's deviation, dropped where it is rounding
            let du_last = match &self.carry {
                Some(_) if (u_last - ueq).abs() > 1e-14 * u_peak => u_last - ueq,
                _ => 0.0,
            };
            let target = grid.at(i + 1);
            let mut target_rest = true;
            for j in 0..n {
                let t = if in_eq { target[j] - xeq(j) } else { target[j] };
                rhs[j] = t * inv_d[j];
                target_rest &= rhs[j] == 0.0;
            }
            // resting exactly at the equilibrium: x̂ only carries rounding from the frames before
            if target_rest
                && du_last == 0.0
                && xh.iter().zip(&peak).all(|(x, p)| x.abs() <= 1e-14 * p)
            {
                u_last = ueq;
                xh.fill(0.0);
                if in_eq && i + 1 >= grid.rest_from {
                    // the trajectory rests from here on: so do the inputs
                    u.extend(std::iter::repeat_n(ueq, (frames - i) * n));
                    break;
                }
                u.extend(std::iter::repeat_n(ueq, n));
                continue;
            }
            // rhs = x_d[i+1] - A x̂_i, row-equilibrated, solved by the stored LU factors
            for (j, xj) in xh.iter().enumerate() {
                for (r, p) in rhs.iter_mut().zip(&a[j * n..(j + 1) * n]) {
                    *r -= p * xj;
                }
            }
            if let Some(c) = &self.carry {
                for (r, p) in rhs.iter_mut().zip(&c.state) {
                    *r -= p * du_last;
                }
            }
            for (r, s) in rhs.iter_mut().zip(&self.row_scale) {
                *r *= s;
            }
            self.lu_solve(&mut rhs);
            u.extend(rhs.iter().map(|v| v + ueq));
            if self.carry.is_some() {
                u_last = rhs[n - 1] + ueq;
                u_peak = rhs.iter().fold(u_peak, |m, v| m.max(v.abs()));
            }
            // x̂_{i+1} = A x̂_i + B u_i
            next.fill(0.0);
            for (j, xj) in xh.iter().enumerate() {
                for (v, p) in next.iter_mut().zip(&a[j * n..(j + 1) * n]) {
                    *v += p * xj;
                }
            }
            for (j, uj) in rhs.iter().enumerate() {
                for (v, p) in next.iter_mut().zip(&b[j * n..(j + 1) * n]) {
                    *v += p * uj;
                }
            }
            if let Some(c) = &self.carry {
                for (v, p) in next.iter_mut().zip(&c.state) {
                    *v += p * du_last;
                }
            }
            std::mem::swap(&mut xh, &mut next);
            for (p, x) in peak.iter_mut().zip(&xh) {
                *p = p.max(x.abs());
            }
        }
        u
    }

    /// Solves `P (R B̃) Q = L U` in place: `x ← Q U⁻¹ L⁻¹ P x`.
    fn lu_solve(&self, x: &mut [f64]) {
        let n = self.n;
        let f = &self.lu_factors;
        let mut y: [f64; 64] = [0.0; 64];
        let y = &mut y[..n];
        for (i, yi) in y.iter_mut().enumerate() {
            *yi = x[f.row_perm[i]];
        }
        for i in 0..n {
            let row = &f.lower[i * n..i * n + i];
            let v = y[i] - row.iter().zip(&y[..i]).map(|(l, yk)| l * yk).sum::<f64>();
            y[i] = v;
        }
        for i in (0..n).rev() {
            let row = &f.upper[i * n + i + 1..(i + 1) * n];
            let v = y[i]
                - row
                    .iter()
                    .zip(&y[i + 1..])
                    .map(|(u, yk)| u * yk)
                    .sum::<f64>();
            y[i] = v * f.inv_diag[i];
        }
        for (i, yi) in y.iter().enumerate() {
            x[f.col_perm[i]] = *yi;
        }
    }

    /// Nominal output `y[k] = c x[k]` of the design model under the inputs `u`, from the
    /// balanced state `x0`; also returns the final state. Stepped a frame at a time through
    /// the lifted matrices (`y` within a frame from `c Φ^j x_i` and the Markov parameters),
    /// which shortens the chain of dependent operations `n` times.
    pub fn nominal_output(&self, u: &[f64], x0: DVector<f64>) -> (Vec<f64>, DVector<f64>) {
        self.nominal_output_about(u, x0, None)
    }

    /// As [`LiftedPlant::nominal_output`], switching at frame `first_eq` to deviations from
    /// the equilibrium `(x_eq, u_eq)` (CCF state, constant input). Where the inputs equal
    /// `u_eq` and the state has come to rest on the equilibrium (to rounding), the model stays
    /// there exactly and its output is the equilibrium's.
    pub fn nominal_output_about(
        &self,
        u: &[f64],
        x0: DVector<f64>,
        eq: Option<(usize, &[f64], f64)>,
    ) -> (Vec<f64>, DVector<f64>) {
        let n = self.n;
        let frames = u.len() / n;
        let mut x: Vec<f64> = x0.iter().copied().collect();
        let mut next = vec![0.0; n];
        let mut y = Vec::with_capacity(u.len());
        let a = self.a_lift.as_slice();
        let b = self.b_lift_flat.as_slice();
        let (first_eq, x_eq_bal, u_eq, y_eq) = match eq {
            Some((f, xe, ue)) => {
                let xb: Vec<f64> = (0..n)
                    .map(|j| xe.get(j).copied().unwrap_or(0.0) / self.d[j])
                    .collect();
                // c_ccf x_eq with c_ccf = c̃ D⁻¹ (exact: D is a power of two)
                let ye = (0..n).map(|j| self.c[j] * xb[j]).sum::<f64>();
                (f, xb, ue, ye)
            }
            None => (usize::MAX, vec![0.0; n], 0.0, 0.0),
        };
        let mut peak: Vec<f64> = x.iter().map(|v| v.abs()).collect();
        let mut du = vec![0.0; n];
        let mut skip_to = 0;
        // the input before each frame (absolute), for a fractional delay's carry
        let last_of = |f: usize| if f == 0 { 0.0 } else { u[f * n - 1] };
        for f in 0..frames {
            if f < skip_to {
                continue;
            }
            let in_eq = f >= first_eq;
            if in_eq && f == first_eq {
                for (v, e) in x.iter_mut().zip(&x_eq_bal) {
                    *v -= e;
                }
            }
            let (ueq, yeq) = if in_eq { (u_eq, y_eq) } else { (0.0, 0.0) };
            for (d, v) in du.iter_mut().zip(&u[f * n..(f + 1) * n]) {
                *d = v - ueq;
            }
            let du_last = if self.carry.is_some() {
                last_of(f) - ueq
            } else {
                0.0
            };
            if in_eq
                && du_last == 0.0
                && du.iter().all(|d| *d == 0.0)
                && x.iter().zip(&peak).all(|(v, p)| v.abs() <= 1e-14 * p)
            {
                x.fill(0.0);
                // at rest: stays so while the inputs hold u_eq
                let rest_until = crate::linalg::first_differing(&u[f * n..frames * n], ueq)
                    .map_or(frames, |k| f + k / n);
                y.extend(std::iter::repeat_n(yeq, (rest_until - f) * n));
                skip_to = rest_until;
                continue;
            }
            for j in 0..n {
                let row = &self.c_pows[j * n..(j + 1) * n];
                let mut v: f64 = row.iter().zip(&x).map(|(c, x)| c * x).sum();
                for (l, ul) in du.iter().enumerate().take(j) {
                    v += self.markov[j - 1 - l] * ul;
                }
                if let Some(c) = &self.carry {
                    v += c.output[j] * du_last;
                }
                y.push(v + yeq);
            }
            next.fill(0.0);
            for (j, xj) in x.iter().enumerate() {
                for (v, p) in next.iter_mut().zip(&a[j * n..(j + 1) * n]) {
                    *v += p * xj;
                }
            }
            for (j, uj) in du.iter().enumerate() {
                for (v, p) in next.iter_mut().zip(&b[j * n..(j + 1) * n]) {
                    *v += p * uj;
                }
            }
            if let Some(c) = &self.carry {
                for (v, p) in next.iter_mut().zip(&c.state) {
                    *v += p * du_last;
                }
            }
            std::mem::swap(&mut x, &mut next);
            // a decayed deviation would go on into the subnormal range (many times slower)
            nmp_rt::flush_tiny(&mut x);
            for (p, v) in peak.iter_mut().zip(&x) {
                *p = p.max(v.abs());
            }
        }
        if frames >= first_eq {
            for (v, e) in x.iter_mut().zip(&x_eq_bal) {
                *v += e;
            }
        }
        // a partial last frame, sample by sample (absolute coordinates)
        let phi = self.phi.as_slice();
        for (k, &uk) in u.iter().enumerate().skip(frames * n) {
            y.push(self.c.iter().zip(&x).map(|(c, x)| c * x).sum());
            for (i, v) in next.iter_mut().enumerate() {
                *v = self.gamma[i] * uk;
            }
            if let (Some(c), Some(k1)) = (&self.carry, k.checked_sub(1)) {
                for (v, g) in next.iter_mut().zip(&c.gamma1) {
                    *v += g * u[k1];
                }
            }
            for (j, xj) in x.iter().enumerate() {
                for (v, p) in next.iter_mut().zip(&phi[j * n..(j + 1) * n]) {
                    *v += p * xj;
                }
            }
            std::mem::swap(&mut x, &mut next);
        }
        (y, DVector::from_vec(x))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::poly::Poly;

    /// Behind a fraction `θ` of a sample, the integrator `1/s` steps as
    /// `x⁺ = x + (T - θ) u_k + θ u_{k-1}`: its one-sample frames carry the last input with the
    /// factor `-θ/(T - θ)`, the zero the delay adds to the sampled model; and the lift's
    /// nominal output is that recursion's.
    #[test]
    fn the_integrators_carried_input_is_the_delays_sampled_zero() {
        let tf = Tf::new(Poly::new(vec![1.0]), Poly::new(vec![0.0, 1.0])).unwrap();
        let ts = 1e-3;
        for frac in [0.1, 0.4, 0.6, 0.95] {
            let theta = frac * ts;
            let l = LiftedPlant::with_delay(&tf, ts, theta).unwrap();
            let k = l.carried_input_gain().unwrap();
            let want = -theta / (ts - theta);
            assert!(
                (k - want).abs() <= 1e-12 * want.abs(),
                "{frac}: {k} against {want}"
            );
            let u = [1.0, -2.0, 0.5, 3.0, 0.0];
            let (y, _) = l.nominal_output(&u, DVector::zeros(1));
            let (mut x, mut prev) = (0.0, 0.0);
            for (yk, uk) in y.iter().zip(u) {
                assert!((yk - x).abs() <= 1e-15);
                x += (ts - theta) * uk + theta * prev;
                prev = uk;
            }
        }
        assert!(
            LiftedPlant::new(&tf, ts)
                .unwrap()
                .carried_input_gain()
                .is_none()
        );
        assert!(LiftedPlant::with_delay(&tf, ts, ts).is_err());
    }
}
