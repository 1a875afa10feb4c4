//! PPTC through the full-order lift in block-modal coordinates: the route for plants whose
//! lifted CCF matrix is numerically singular (orders 10-24 at 400 µs), over frames of `N ≥ n`
//! samples (`pptc` chooses `N`, and designs through this lift).
//!
//! The lift (2.36) of the CCF is a Vandermonde-like matrix in powers of the companion matrix;
//! from order 10 on its condition number passes 1e16 at 400 µs and the balanced CCF route
//! refuses. In the block-modal coordinates of [`crate::lti::block_modal`] (close poles in one
//! block, each block in its own companion form, balanced) the same `n`-sample lift,
//! row-equilibrated, stays at 1e6-1e9 (test10-test24), and where it does not (slow modes: a
//! Vandermonde matrix in clustered discrete poles) longer frames bring it down. What limits
//! this route is not the lift but getting the desired state into these coordinates: through a
//! transformation matrix `x_mf = T x_ccf` (6.16) the CCF state `[x1, x1', …, x1^{(n-1)}]` is
//! combined with coefficients of the size of products of the poles, and the frame error
//! follows `T`'s residual (measured 1.8e-7 of the move at order 10, 5.8e-4 at order 16).
//! Instead each block's state is obtained by applying the other blocks' denominators to `x1`
//! one real factor at a time: with `u = A(D) x1 / b_0` (our CCF), block `B` with denominator
//! `d_B` has `w_B = u/d_B = R_B(D) x1 / b_0` and the state `[w_B, w_B', …]`. Each factor
//! `y ← ÿ + a_1 ẏ + a_0 y` acts on the vector of derivatives (shortening it by the factor's
//! degree), and nothing larger than the operands is ever formed. Measured frame errors on the
//! true plant: 4e-17 (order 10) to 5e-16 (order 24) of the move.

use super::error::FfError;
use super::problem::{Problem, frame_delay};
use super::refine::{Dd, DdLift, Refined};
use super::stateref::DerivativeGrid;
use crate::linalg::{axpy, dot};
use crate::lti::block_modal::{Block, BlockModal};
use nalgebra::{DMatrix, DVector};

/// How a frame's equations `B_N u = r` (`n` rows, `N` unknowns) are solved.
#[derive(Debug, Clone)]
enum FrameSolver {
    /// `N = n`: the square row-equilibrated lift, LU with full pivoting.
    Square(nalgebra::linalg::FullPivLU<f64, nalgebra::Dyn, nalgebra::Dyn>),
    /// `N > n`: the minimum-norm solution through `(R B_N)ᵀ = Q R̃` (`Q` is `N × n` with
    /// orthonormal columns): `u = Q R̃⁻ᵀ R r`, backward stable whatever the condition number.
    MinNorm { q: DMatrix<f64>, r: DMatrix<f64> },
}

/// The lift over frames of `N ≥ n` samples in modal coordinates with its row-equilibrated
/// factors.
#[derive(Debug, Clone)]
pub(crate) struct ModalLift {
    /// The realization it lifts.
    model: FrameConditioning,
    frame: usize,
    a_lift: DMatrix<f64>,
    b_lift: DMatrix<f64>,
    row_scale: Vec<f64>,
    solver: FrameSolver,
    cond: f64,
    /// `Φ^{N-1} Γ₁` of a fractional input delay: the previous frame's last input in this
    /// frame's end state ([`super::lifted::LiftedPlant::with_delay`]).
    carry: Option<DVector<f64>>,
}

/// The largest condition number of a frame lift that is factorized at all.
pub(crate) const MAX_LIFT_CONDITION: f64 = 1e15;

impl ModalLift {
    /// The lift over frames of `frame ≥ n` samples; refused with its condition number when that
    /// reaches [`MAX_LIFT_CONDITION`].
    pub fn with_frame(lift: &FrameConditioning, frame: usize) -> Result<Self, FfError> {
        let n = lift.n;
        if frame < n {
            return Err(FfError::InvalidArgument(format!(
                "frames of {frame} samples cannot reach the {n} states of the plant: give at least {n}"
            )));
        }
        let (b_lift, row_scale, cond) = lift.lift(frame);
        if !cond.is_finite() || cond >= MAX_LIFT_CONDITION {
            return Err(FfError::SingularLiftedMatrix { condition: cond });
        }
        let scaled = DMatrix::from_fn(n, frame, |i, j| b_lift[(i, j)] * row_scale[i]);
        let solver = if frame == n {
            FrameSolver::Square(scaled.full_piv_lu())
        } else {
            let qr = scaled.transpose().qr();
            FrameSolver::MinNorm {
                q: qr.q(),
                r: qr.r(),
            }
        };
        let a_lift = lift.phi.pow(frame as u32);
        Ok(Self {
            model: lift.clone(),
            frame,
            a_lift,
            b_lift,
            row_scale,
            solver,
            cond,
            carry: lift.carry_state(frame),
        })
    }

    /// Condition number of the row-equilibrated lifted input matrix.
    pub fn condition_number(&self) -> f64 {
        self.cond
    }

    /// Samples per frame `N ≥ n`.
    pub fn frame_samples(&self) -> usize {
        self.frame
    }

    /// As [`super::lifted::LiftedPlant::carried_input_gain`]: the factor by which a frame's last input
    /// follows the frame before's behind a fractional input delay (the solution this lift
    /// takes, the minimum-norm one for `N > n`). `None` without a delay.
    pub fn carried_input_gain(&self) -> Option<f64> {
        let c = self.carry.as_ref()?;
        Some(self.solve(c).map_or(f64::INFINITY, |v| -v[self.frame - 1]))
    }

    /// The block-modal state of the CCF state `[x1, x1', …]` (see
    /// [`FrameConditioning::to_state`]).
    pub fn to_modal(&self, x_ccf: &[f64]) -> DVector<f64> {
        self.model.to_state(x_ccf)
    }

    /// The solution of `B_N u = rhs` (the unique one for `N = n`, the minimum-norm one for
    /// `N > n`).
    fn solve(&self, rhs: &DVector<f64>) -> Option<DVector<f64>> {
        let scaled = DVector::from_iterator(
            self.model.n,
            rhs.iter().zip(&self.row_scale).map(|(r, s)| r * s),
        );
        match &self.solver {
            FrameSolver::Square(lu) => lu.solve(&scaled),
            FrameSolver::MinNorm { q, r } => {
                let w = r.transpose().solve_lower_triangular(&scaled)?;
                Some(q * w)
            }
        }
    }

    /// PPTC's inputs over the grid of desired CCF frame states, with error feedback on the
    /// modal design model (2.38); from frame `first_eq` on, written about the equilibrium
    /// `(x_eq, u_eq)` so that a resting trajectory gives `u_eq` exactly. For `N > n` the frame
    /// equations leave `N - n` inputs free: each frame takes the solution nearest to `u_ref`
    /// (the frame's samples of the continuous inverse, see `pptc`), or the
    /// minimum-norm one without it.
    pub fn inputs(
        &self,
        grid: &DerivativeGrid,
        first_eq: usize,
        x_eq: &[f64],
        u_eq: f64,
        u_ref: Option<&[f64]>,
    ) -> Result<Vec<f64>, FfError> {
        let n = self.frame;
        let frames = grid.len().saturating_sub(1);
        let z_eq = self.to_modal(x_eq);
        // the frame inputs u_eq·1 keep z_eq: its lifted image
        let ones = DVector::from_element(n, u_eq);
        let mut zh = self.to_modal(grid.at(0));
        let mut u = Vec::with_capacity(frames * n);
        let mut u_last = 0.0;
        for i in 0..frames {
            let target = self.to_modal(grid.at(i + 1));
            let mut rhs = if i >= first_eq {
                let d_now = &zh - &z_eq;
                let d_next = &target - &z_eq;
                d_next - &self.a_lift * d_now
            } else {
                target - &self.a_lift * &zh
            };
            if let Some(c) = &self.carry {
                let ueq = if i >= first_eq { u_eq } else { 0.0 };
                rhs -= c * (u_last - ueq);
            }
            // the offset from the reference inputs (deviations from u_eq at rest)
            let offset = u_ref.and_then(|r| r.get(i * n..(i + 1) * n)).map(|r| {
                let ueq = if i >= first_eq { u_eq } else { 0.0 };
                DVector::from_iterator(n, r.iter().map(|v| v - ueq))
            });
            if let Some(o) = &offset {
                rhs -= &self.b_lift * o;
            }
            let mut du = self
                .solve(&rhs)
                .ok_or_else(|| FfError::Internal("modal lift: singular factors".into()))?;
            if let Some(o) = &offset {
                du += o;
            }
            let uj = if i >= first_eq {
                &du + &ones
            } else {
                du.clone()
            };
            zh = &self.a_lift * &zh + &self.b_lift * &uj;
            if let Some(c) = &self.carry {
                zh += c * u_last;
                u_last = uj[n - 1];
            }
            u.extend(uj.iter().copied());
        }
        Ok(u)
    }

    /// The design model's output `y_k = c z_k` under the held inputs `u` from modal state `z0`,
    /// and the final state.
    pub fn nominal_output(&self, u: &[f64], z0: DVector<f64>) -> (Vec<f64>, DVector<f64>) {
        let m = &self.model;
        stepped_output(&m.phi, &m.gamma, m.gamma1.as_ref(), &m.c, z0, u)
    }

    /// The design model's outputs at the frame boundaries under `u` from the CCF state `x_ccf`,
    /// a frame at a time (2.35).
    pub fn frame_outputs(&self, u: &[f64], x_ccf: &[f64]) -> Vec<f64> {
        lifted_frame_outputs(
            &self.a_lift,
            &self.b_lift,
            self.carry.as_ref(),
            &self.model.c,
            self.to_modal(x_ccf),
            u,
            0.0,
        )
    }

    /// The table `u` (from [`ModalLift::inputs`] over the grid of desired CCF frame states)
    /// refined once with its residuals in double-double ([`super::refine`]), and the plant's
    /// output less the desired one at every frame boundary. `None` behind a fractional input
    /// delay (not refined), or where the lift's solve fails.
    pub(crate) fn refine(&self, grid: &DerivativeGrid, u: &[f64]) -> Option<Refined> {
        if self.carry.is_some() {
            return None;
        }
        let frames = u.len() / self.frame;
        if grid.len() < frames + 1 {
            return None;
        }
        let lift = self.model.dd_lift(self.frame);
        let targets: Vec<Vec<Dd>> = (0..=frames)
            .map(|i| self.model.to_state_dd(grid.at(i)))
            .collect();
        super::refine::refine(&lift, &targets, u, self.model.c.as_slice(), |r| {
            self.solve(r)
        })
    }

    /// The realization it lifts.
    pub(crate) fn conditioning(&self) -> &FrameConditioning {
        &self.model
    }
}

/// The block-modal realization at the sampling period, from which lifts of any frame length and
/// their condition numbers are formed.
#[derive(Debug, Clone)]
pub(crate) struct FrameConditioning {
    n: usize,
    blocks: Vec<Block>,
    b0_ccf: f64,
    /// `z = D z̃` of the balanced coordinates.
    balancing: Vec<f64>,
    c: DVector<f64>,
    phi: DMatrix<f64>,
    /// `Γ`, or `Γ₀ = Γ(T - θ)` behind a fractional input delay `θ`.
    gamma: DVector<f64>,
    /// `Γ₁ = e^{A(T-θ)} Γ(θ)` of a fractional input delay ([`crate::lti::c2d::zoh_split`]).
    gamma1: Option<DVector<f64>>,
    /// The sampling period.
    ts: f64,
}

impl FrameConditioning {
    /// The ZOH of the block-modal realization of `p`'s plant
    /// ([`crate::lti::block_modal`]).
    pub fn new(p: &Problem) -> Result<Self, FfError> {
        let zpk = p.plant().zpk();
        if zpk.zeros().len() >= zpk.poles().len() {
            return Err(FfError::Lti(crate::lti::LtiError::NotStrictlyProper {
                what: "the block-modal lift",
            }));
        }
        let bm = BlockModal::new(zpk)?;
        let n = bm.ss.order();
        let ccf = crate::lti::Ss::controllable_canonical(p.tf())?;
        let b0_ccf = ccf.b()[n - 1];
        let c = DVector::from_iterator(n, bm.ss.c().iter().copied());
        let theta = frame_delay(p)?;
        let (phi, gamma, gamma1) = if theta > 0.0 {
            let (phi, g0, g1) = crate::lti::c2d::zoh_split(bm.ss.a(), bm.ss.b(), p.ts(), theta);
            (phi, g0, Some(g1))
        } else {
            let (phi, g) = crate::lti::c2d::zoh_matrices(bm.ss.a(), bm.ss.b(), p.ts());
            (phi, g, None)
        };
        Ok(Self {
            n,
            blocks: bm.blocks,
            b0_ccf,
            balancing: bm.balancing,
            c,
            phi,
            gamma,
            gamma1,
            ts: p.ts(),
        })
    }

    /// [`FrameConditioning::to_state`] in double-double.
    pub(crate) fn to_state_dd(&self, x_ccf: &[f64]) -> Vec<Dd> {
        let mut out = Vec::with_capacity(self.n);
        for (bi, b) in self.blocks.iter().enumerate() {
            let mut d: Vec<Dd> = x_ccf.iter().map(|v| Dd::new(*v)).collect();
            for (j, o) in self.blocks.iter().enumerate() {
                if j != bi {
                    for f in &o.factors {
                        d = super::refine::apply_factor(f, &d);
                    }
                }
            }
            out.extend(d.iter().take(b.order()).map(|v| v.div_f64(self.b0_ccf)));
        }
        out.iter()
            .zip(&self.balancing)
            .map(|(z, d)| z.div_f64(*d))
            .collect()
    }

    /// The ZOH of the balanced block-modal model in double-double, each block's from its
    /// denominator multiplied out in double-double, lifted to frames of `frame` samples
    /// (without a fractional input delay).
    pub(crate) fn dd_lift(&self, frame: usize) -> DdLift {
        let mut at = 0;
        let mut blocks = Vec::with_capacity(self.blocks.len());
        for b in &self.blocks {
            let k = b.order();
            let den = super::refine::factor_product(&b.factors);
            let (phi, gamma) = super::refine::block_zoh(&den, &self.balancing[at..at + k], self.ts);
            blocks.push(super::refine::lift_block(at, &phi, &gamma, frame));
            at += k;
        }
        DdLift {
            n: self.n,
            frame,
            blocks,
        }
    }

    /// The largest miss of the plant's output against the desired trajectory's at the frame
    /// boundaries of the table `u` (and the one after it), the frames' desired CCF states `grid`, the desired output the
    /// final value from frame `settled` on, where the trajectory rests at `x_eq` under `u_eq`,
    /// on the double-double model ([`super::refine::frame_misses`]); `None` behind a fractional
    /// input delay.
    pub(crate) fn dd_frame_misses(
        &self,
        u: &[f64],
        grid: &DerivativeGrid,
        frame: usize,
        settled: usize,
        (x_eq, u_eq): (&[f64], f64),
    ) -> Option<f64> {
        if self.gamma1.is_some() {
            return None;
        }
        let frames = u.len() / frame;
        if grid.len() < frames + 1 {
            return None;
        }
        let lift = self.dd_lift(frame);
        let z_eq = self.to_state_dd(x_eq);
        Some(super::refine::frame_misses(
            &lift,
            &|i| self.to_state_dd(grid.at(i)),
            settled,
            &z_eq,
            u_eq,
            u,
            self.c.as_slice(),
            &|a, b, d, du, off| lifted_frame_outputs(a, b, None, &self.c, d, du, off),
        ))
    }

    /// `Φ^{N-1} Γ₁` of a fractional input delay for frames of `frame` samples.
    fn carry_state(&self, frame: usize) -> Option<DVector<f64>> {
        self.gamma1.as_ref().map(|g1| {
            let mut v = g1.clone();
            for _ in 1..frame {
                v = &self.phi * &v;
            }
            v
        })
    }

    /// The balanced block-modal state of the CCF state `[x1, x1', …, x1^{(n-1)}]`: block by
    /// block, `w_B = R_B(ρ) x1 / b0` with `R_B` the other blocks' denominators applied one real
    /// factor at a time (see the module documentation), then divided by the balancing.
    pub fn to_state(&self, x_ccf: &[f64]) -> DVector<f64> {
        let mut out = Vec::with_capacity(self.n);
        for (bi, b) in self.blocks.iter().enumerate() {
            let mut d: Vec<f64> = x_ccf.to_vec();
            for (j, o) in self.blocks.iter().enumerate() {
                if j != bi {
                    for f in &o.factors {
                        d = f.apply(&d);
                    }
                }
            }
            out.extend(d.iter().take(b.order()).map(|v| v / self.b0_ccf));
        }
        DVector::from_iterator(self.n, out.iter().zip(&self.balancing).map(|(z, d)| z / d))
    }

    /// The outputs at the frame boundaries (every `frame` samples, from the first) of the ZOH
    /// model under `u` from the CCF state `x_ccf`, stepped a frame at a time through the lifted
    /// matrices `Φ^N`, `B_N`.
    pub fn frame_outputs(&self, u: &[f64], x_ccf: &[f64], frame: usize) -> Vec<f64> {
        let (b_lift, _) = self.lift_matrices(frame);
        let a_lift = self.phi.pow(frame as u32);
        let carry = self.carry_state(frame);
        lifted_frame_outputs(
            &a_lift,
            &b_lift,
            carry.as_ref(),
            &self.c,
            self.to_state(x_ccf),
            u,
            0.0,
        )
    }

    /// The lift `B_N = [Φ^{N-1}Γ … ΦΓ Γ]` (`n × N`; behind a fractional delay the columns of
    /// [`super::lifted::LiftedPlant::with_delay`]), its row equilibration and the condition
    /// number of the equilibrated matrix (infinite below `N = n`).
    fn lift(&self, frame: usize) -> (DMatrix<f64>, Vec<f64>, f64) {
        let n = self.n;
        let (b_lift, row_scale) = self.lift_matrices(frame);
        if frame < n {
            return (b_lift, row_scale, f64::INFINITY);
        }
        let scaled = DMatrix::from_fn(n, frame, |i, j| b_lift[(i, j)] * row_scale[i]);
        let sv = scaled.singular_values();
        let (max, min) = (sv.max(), sv.min());
        let cond = if min > 0.0 { max / min } else { f64::INFINITY };
        (b_lift, row_scale, cond)
    }

    /// `B_N` and its row equilibration.
    fn lift_matrices(&self, frame: usize) -> (DMatrix<f64>, Vec<f64>) {
        let mut b_lift = DMatrix::zeros(self.n, frame);
        let mut col = self.gamma.clone();
        for k in (0..frame).rev() {
            b_lift.set_column(k, &col);
            col = &self.phi * &col;
            if let (Some(g1), true) = (&self.gamma1, k + 1 == frame) {
                col += g1;
            }
        }
        let row_scale = row_equilibration(&b_lift);
        (b_lift, row_scale)
    }

    /// The condition number of the row-equilibrated lift over frames of `frame` samples.
    pub fn condition_number(&self, frame: usize) -> f64 {
        self.lift(frame).2
    }

    /// The smallest `N` in `[from, max]` whose lift has a condition number at most `target`,
    /// with that number: a geometric search (factor 5/4) for the first `N` that meets it, then
    /// bisection below it (the condition number falls with `N` until the frame outlasts the
    /// slowest mode, then grows slowly). `None` if no `N` up to `max` meets it.
    pub fn smallest_frame(&self, from: usize, max: usize, target: f64) -> Option<(usize, f64)> {
        let mut lo = from.max(self.n);
        let c = self.condition_number(lo);
        if c <= target {
            return Some((lo, c));
        }
        let mut hi = lo;
        let mut c_hi;
        loop {
            if hi >= max {
                return None;
            }
            lo = hi;
            hi = (hi + hi.div_ceil(4)).min(max);
            c_hi = self.condition_number(hi);
            if c_hi <= target {
                break;
            }
        }
        // cond(lo) > target >= cond(hi)
        while hi - lo > 1 {
            let mid = lo + (hi - lo) / 2;
            let c = self.condition_number(mid);
            if c <= target {
                hi = mid;
                c_hi = c;
            } else {
                lo = mid;
            }
        }
        Some((hi, c_hi))
    }
}

/// The row equilibration of a lift: each row divided by its largest entry (rows of zeros kept).
pub(crate) fn row_equilibration(b: &DMatrix<f64>) -> Vec<f64> {
    (0..b.nrows())
        .map(|i| {
            let m = b.row(i).amax();
            if m > 0.0 { 1.0 / m } else { 1.0 }
        })
        .collect()
}

/// The outputs `y_k = c z_k` of `z ← Φ z + Γ u_k (+ Γ₁ u_{k-1})` from `z0`, and the final state: without
/// allocation per sample, each row of the block-diagonal `Φ` summed over its block only (in
/// the order of a dense product, so the sums are those of `Φ z`).
fn stepped_output(
    phi: &DMatrix<f64>,
    gamma: &DVector<f64>,
    gamma1: Option<&DVector<f64>>,
    c: &DVector<f64>,
    z0: DVector<f64>,
    u: &[f64],
) -> (Vec<f64>, DVector<f64>) {
    let n = gamma.len();
    let rows: Vec<(usize, usize, Vec<f64>)> = (0..n)
        .map(|i| {
            let first = (0..n).find(|&j| phi[(i, j)] != 0.0).unwrap_or(0);
            let last = (0..n).rev().find(|&j| phi[(i, j)] != 0.0).unwrap_or(0);
            (
                first,
                last + 1,
                (first..=last).map(|j| phi[(i, j)]).collect(),
            )
        })
        .collect();
    let mut z: Vec<f64> = z0.iter().copied().collect();
    let mut next = vec![0.0; n];
    let mut y = Vec::with_capacity(u.len());
    for (k, &uk) in u.iter().enumerate() {
        if k % nmp_rt::FLUSH_EVERY == 0 {
            nmp_rt::flush_tiny(&mut z);
        }
        y.push(c.iter().zip(&z).map(|(c, z)| c * z).sum());
        for (i, (from, to, row)) in rows.iter().enumerate() {
            let acc: f64 = row.iter().zip(&z[*from..*to]).map(|(a, z)| a * z).sum();
            next[i] = acc + gamma[i] * uk;
        }
        if let (Some(g1), Some(k1)) = (gamma1, k.checked_sub(1)) {
            for (v, g) in next.iter_mut().zip(g1.iter()) {
                *v += g * u[k1];
            }
        }
        std::mem::swap(&mut z, &mut next);
    }
    (y, DVector::from_vec(z))
}

/// `c z_i` at the frame boundaries of `z_{i+1} = A_N z_i + B_N (u_i - offset)` (whole frames of `u`; plus
/// `carry` times the previous frame's last input behind a fractional delay), without
/// allocation per frame.
///
/// The products are accumulated column by column (`z ← Σ_j A_N[:, j] z_j + Σ_j B_N[:, j] u_j`),
/// so that the `n` sums advance side by side. Where the table ends in frames that repeat one
/// frame's inputs (the rest after a move, most of a long table), the model is affine in its
/// state with a constant term, and those frames' outputs come from [`affine_outputs`] in
/// blocks of frames, the same model evaluated with independent products instead of one long
/// chain of dependent ones.
fn lifted_frame_outputs(
    a_lift: &DMatrix<f64>,
    b_lift: &DMatrix<f64>,
    carry: Option<&DVector<f64>>,
    c: &DVector<f64>,
    z0: DVector<f64>,
    u: &[f64],
    offset: f64,
) -> Vec<f64> {
    let (n, frame) = (b_lift.nrows(), b_lift.ncols());
    // nalgebra stores column-major: column j is a[j n .. (j + 1) n]
    let a = a_lift.as_slice();
    let b = b_lift.as_slice();
    let c = c.as_slice();
    let mut z: Vec<f64> = z0.iter().copied().collect();
    let frames = u.len() / frame;
    let mut y = Vec::with_capacity(frames + 1);
    // the first frame from which every frame (and the one before it, whose last input is
    // carried) repeats the last frame's inputs
    let used = &u[..frames * frame];
    let last = frames
        .checked_sub(1)
        .map(|f| &u[f * frame..(f + 1) * frame]);
    let tail = match crate::linalg::last_unrepeated(used, frame) {
        Some(k) => k / frame + 1,
        None => frames.min(1),
    };
    let mut next = vec![0.0; n];
    let mut u_last = 0.0;
    for chunk in u[..tail * frame].chunks_exact(frame) {
        y.push(dot(c, &z));
        nmp_rt::flush_tiny(&mut z);
        next.fill(0.0);
        for (col, zj) in a.chunks_exact(n).zip(&z) {
            axpy(&mut next, col, *zj);
        }
        for (col, uj) in b.chunks_exact(n).zip(chunk) {
            axpy(&mut next, col, *uj - offset);
        }
        if let Some(carry) = carry {
            axpy(&mut next, carry.as_slice(), u_last);
            u_last = chunk[frame - 1] - offset;
        }
        std::mem::swap(&mut z, &mut next);
    }
    if let (Some(last), true) = (last, tail < frames) {
        // z ← A_N z + g with g = B_N u_last_frame (+ carry · its last input)
        let mut g = vec![0.0; n];
        for (col, uj) in b.chunks_exact(n).zip(last) {
            axpy(&mut g, col, *uj - offset);
        }
        if let Some(carry) = carry {
            axpy(&mut g, carry.as_slice(), last[frame - 1] - offset);
        }
        affine_outputs(a, &g, c, &mut z, frames - tail, &mut y);
    }
    y.push(dot(c, &z));
    y
}

/// Frames of an affine recursion taken a block at a time.
const AFFINE_BLOCK: usize = 64;

/// Pushes the outputs `c z_k` of `z_{k+1} = A z_k + g` for `k = 0..steps` onto `y` and leaves
/// `z_steps` in `z` (`A` column-major, `n × n`). In blocks of `M` = [`AFFINE_BLOCK`] steps:
/// `y_{k+j} = (c A^j) z_k + c S_j g` with `S_j = Σ_{i<j} A^i`, and
/// `z_{k+M} = A^M z_k + S_M g`, the rows `c A^j` and sums formed once. The `M` outputs of a
/// block are `n` updates of a vector of length `M` (vectorized), where stepping would chain
/// `M` dependent products: the same model, rounded differently (by a few units of the last
/// place of the state).
fn affine_outputs(a: &[f64], g: &[f64], c: &[f64], z: &mut [f64], steps: usize, y: &mut Vec<f64>) {
    let n = z.len();
    let m = AFFINE_BLOCK.min(steps.max(1));
    // rows c A^j (j = 0..m) and offsets c S_j g, built by stepping A on the rows' transposes:
    // (c A^{j+1})_l = Σ_i (c A^j)_i A[i, l]
    let mut rows = vec![0.0; m * n];
    let mut offsets = vec![0.0; m];
    rows[..n].copy_from_slice(c);
    // s = S_j g
    let mut s = vec![0.0; n];
    let mut s_next = vec![0.0; n];
    for j in 1..m {
        let (before, now) = rows.split_at_mut(j * n);
        let prev = &before[(j - 1) * n..];
        for (l, out) in now[..n].iter_mut().enumerate() {
            *out = dot(prev, &a[l * n..(l + 1) * n]);
        }
        // S_j g = A S_{j-1} g + g
        s_next.copy_from_slice(g);
        for (col, sj) in a.chunks_exact(n).zip(&s) {
            axpy(&mut s_next, col, *sj);
        }
        std::mem::swap(&mut s, &mut s_next);
        offsets[j] = dot(c, &s);
    }
    // A^m (column-major) and S_m g
    let mut a_m = vec![0.0; n * n];
    for (l, col) in a_m.chunks_exact_mut(n).enumerate() {
        // column l of A^m: A^m e_l, stepped
        let mut v = vec![0.0; n];
        v[l] = 1.0;
        let mut w = vec![0.0; n];
        for _ in 0..m {
            w.fill(0.0);
            for (acol, vj) in a.chunks_exact(n).zip(&v) {
                axpy(&mut w, acol, *vj);
            }
            std::mem::swap(&mut v, &mut w);
        }
        col.copy_from_slice(&v);
    }
    s_next.copy_from_slice(g);
    for (col, sj) in a.chunks_exact(n).zip(&s) {
        axpy(&mut s_next, col, *sj);
    }
    let g_m = s_next;
    // rows_t[l m + j] = (c A^j)_l: a block's outputs as n contiguous updates of length m
    let mut rows_t = vec![0.0; n * m];
    for j in 0..m {
        for l in 0..n {
            rows_t[l * m + j] = rows[j * n + l];
        }
    }
    let mut out = vec![0.0; m];
    let mut next = vec![0.0; n];
    let mut k = 0;
    while k < steps {
        nmp_rt::flush_tiny(z);
        let block = m.min(steps - k);
        out.copy_from_slice(&offsets);
        for (row, zl) in rows_t.chunks_exact(m).zip(z.iter()) {
            axpy(&mut out, row, *zl);
        }
        y.extend_from_slice(&out[..block]);
        if block == m {
            next.copy_from_slice(&g_m);
            for (col, zj) in a_m.chunks_exact(n).zip(z.iter()) {
                axpy(&mut next, col, *zj);
            }
            z.copy_from_slice(&next);
        } else {
            // the last, partial block: step the state
            for _ in 0..block {
                next.copy_from_slice(g);
                for (col, zj) in a.chunks_exact(n).zip(z.iter()) {
                    axpy(&mut next, col, *zj);
                }
                z.copy_from_slice(&next);
            }
        }
        k += block;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A lightly damped rotation, a slow real mode and an integrator: column-major `A`.
    fn model() -> (DMatrix<f64>, DVector<f64>) {
        let (r, w) = (0.999, 0.05f64);
        let a = DMatrix::from_row_slice(
            4,
            4,
            &[
                r * w.cos(),
                -r * w.sin(),
                0.0,
                0.0,
                r * w.sin(),
                r * w.cos(),
                0.0,
                0.0,
                0.0,
                0.0,
                0.9995,
                0.0,
                0.0,
                0.0,
                0.0,
                1.0,
            ],
        );
        (a, DVector::from_vec(vec![0.3, -0.7, 1.1, 2e-3]))
    }

    /// The blocked affine recursion gives the stepped outputs and final state, to rounding, for
    /// lengths around the block.
    #[test]
    fn affine_blocks_match_stepping() {
        let (a, g) = model();
        let c = [1.0, 0.5, -2.0, 3.0];
        for steps in [0usize, 1, 2, 63, 64, 65, 128, 1000] {
            let z0 = [0.2, -0.1, 0.05, 1.5];
            let (mut z, mut y) = (z0.to_vec(), Vec::new());
            affine_outputs(a.as_slice(), g.as_slice(), &c, &mut z, steps, &mut y);
            let mut zs = DVector::from_column_slice(&z0);
            let cv = DVector::from_column_slice(&c);
            assert_eq!(y.len(), steps);
            for (k, yk) in y.iter().enumerate() {
                let want = cv.dot(&zs);
                assert!(
                    (yk - want).abs() <= 1e-12 * (1.0 + want.abs()),
                    "{steps} steps, output {k}: {yk} against {want}"
                );
                zs = &a * &zs + &g;
            }
            for (got, want) in z.iter().zip(zs.iter()) {
                assert!((got - want).abs() <= 1e-12 * (1.0 + want.abs()));
            }
        }
    }

    /// The frame outputs with a repeated tail (and a fractional delay's carry) against a plain
    /// frame-by-frame run.
    #[test]
    fn frame_outputs_with_a_resting_tail_match_a_plain_run() {
        let (a, _) = model();
        let frame = 3;
        let b = DMatrix::from_fn(4, frame, |i, j| 0.1 * (i as f64 + 1.0) - 0.05 * j as f64);
        let c = DVector::from_vec(vec![1.0, 0.5, -2.0, 3.0]);
        let carry = DVector::from_vec(vec![0.01, 0.02, -0.03, 0.001]);
        for tail_frames in [0usize, 1, 2, 70, 300] {
            let mut u: Vec<f64> = (0..5 * frame).map(|k| (k as f64 * 0.7).sin()).collect();
            for _ in 0..tail_frames {
                u.extend([0.25, -0.5, 0.75]);
            }
            for cr in [None, Some(&carry)] {
                let z0 = DVector::from_vec(vec![0.2, -0.1, 0.05, 1.5]);
                let y = lifted_frame_outputs(&a, &b, cr, &c, z0.clone(), &u, 0.0);
                let (mut z, mut last) = (z0, 0.0);
                let mut want = Vec::new();
                for chunk in u.chunks_exact(frame) {
                    want.push(c.dot(&z));
                    let mut next = &a * &z + &b * DVector::from_column_slice(chunk);
                    if let Some(cr) = cr {
                        next += cr * last;
                        last = chunk[frame - 1];
                    }
                    z = next;
                }
                want.push(c.dot(&z));
                assert_eq!(y.len(), want.len());
                for (k, (g, w)) in y.iter().zip(&want).enumerate() {
                    assert!(
                        (g - w).abs() <= 1e-12 * (1.0 + w.abs()),
                        "tail {tail_frames}, carry {}, frame {k}: {g} against {w}",
                        cr.is_some()
                    );
                }
            }
        }
    }
}
