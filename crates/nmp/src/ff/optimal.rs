//! Optimal regeneration of the state trajectory under constraints: minimum-time preactuation
//! (Chapter 4, `mintime`) and no preactuation at all (Chapter 5, `optmrff`).
//!
//! On a window of whole frames (`[-t_pa, 0]` for mintime (4.1), `[0, t_traj]` for optmrff
//! (5.1)) the regenerated trajectory is parametrized by its **states at the frames** (in the
//! balanced CCF coordinates of [`LiftedPlant`]), with the window's two ends fixed (4.3)/(5.3).
//! Between frames the state follows the plant under the multirate inputs (4.8)/(4.12), which
//! is exactly what the controller produces.
//!
//! Deviation from the dissertation (Sections 4.3.2, 5.3.2), on purpose: there `x̃1` is a
//! B-spline of high degree. We implemented that too ([`crate::traj::bspline`], and a variant
//! in which `x̃1^{(n)}` is a cubic B-spline and the lower derivatives its exact integrals), but
//! the frame inputs are then `n`-th differences of spline coefficients over milliseconds:
//! about four digits cancel, and the interior-point solver either stops on a singular system
//! or returns inputs up to 0.2 % beyond their bound. The frame-state variables keep every
//! constraint row well scaled (the lifted inverse in balanced coordinates has a condition
//! number of 4e4 on `stage-case8`), and every problem solved. `USE_SPLINE` switches back.
//!
//! Through the multirate feedforward the frame inputs, the sampled outputs and the output on
//! an intersample grid are linear in the variables, so that every objective of (4.2)/(4.5) and
//! (5.2)/(5.5) is a linear or quadratic program:
//! `‖e‖₁`, `‖e‖∞` and `‖u̇‖∞` through slack variables, `‖e‖₂` as a QP, solved by Clarabel.
//! The boundary conditions (4.3)/(5.3) are equalities; the bounds (4.4)/(5.4) on `u`, `y` and
//! `e` are imposed on every sample and on the 20-point intersample grid of the simulator,
//! tightened by a small margin, and checked on the solution (1e-6 relative). Outside the window
//! the PPTC trajectory is kept, so the tracking is exact after it.
//!
//! The minimum preactuation (4.2.4) is found by bisection over whole frames between a feasible
//! upper bound (PPTC's own untruncated preactuation) and zero.

use super::{DerivativeGrid, Feedforward, FfError, LiftedPlant, Method, Problem, StableInverse};
use crate::lti::LtiError;
use crate::traj::bspline::BSplineBasis;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus,
    SupportedConeT, ZeroConeT,
};
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// The objective of the regeneration.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Objective {
    /// `‖e‖₁` on the samples of the window.
    E1,
    /// `‖e‖₂²` on the samples of the window.
    E2,
    /// `‖e‖∞` on the samples of the window (default).
    #[default]
    Einf,
    /// `‖u̇‖∞`: the largest input step between samples (4.5), (5.5).
    Du,
}

impl Objective {
    /// Parses `e1`, `e2`, `einf`, `du`.
    pub fn parse(s: &str) -> Result<Self, FfError> {
        match s.trim().to_ascii_lowercase().as_str() {
            "e1" => Ok(Objective::E1),
            "e2" => Ok(Objective::E2),
            "einf" => Ok(Objective::Einf),
            "du" => Ok(Objective::Du),
            other => Err(FfError::InvalidArgument(format!(
                "unknown objective '{other}': e1, e2, einf or du"
            ))),
        }
    }
}

/// Bounds on every sample and intersample point of the regenerated window.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Constraints {
    /// Lower input bound.
    pub umin: Option<f64>,
    /// Upper input bound.
    pub umax: Option<f64>,
    /// Lower output bound.
    pub ymin: Option<f64>,
    /// Upper output bound.
    pub ymax: Option<f64>,
    /// Lower error bound (`e = r - y`).
    pub emin: Option<f64>,
    /// Upper error bound.
    pub emax: Option<f64>,
}

impl Constraints {
    /// Checks that every bound is finite and every pair ordered.
    pub fn validate(&self) -> Result<(), FfError> {
        for (name, v) in [
            ("umin", self.umin),
            ("umax", self.umax),
            ("ymin", self.ymin),
            ("ymax", self.ymax),
            ("emin", self.emin),
            ("emax", self.emax),
        ] {
            if let Some(v) = v.filter(|v| !v.is_finite()) {
                return Err(FfError::InvalidArgument(format!(
                    "--{name} must be finite, got {v}"
                )));
            }
        }
        for (lo, hi, what) in [
            (self.umin, self.umax, "u"),
            (self.ymin, self.ymax, "y"),
            (self.emin, self.emax, "e"),
        ] {
            if let (Some(lo), Some(hi)) = (lo, hi)
                && lo > hi
            {
                return Err(FfError::InvalidArgument(format!(
                    "the bounds on {what} are empty: min {lo} > max {hi}"
                )));
            }
        }
        Ok(())
    }
}

/// Whether the spline parametrization is used (see the module docs: it is numerically fragile
/// with the interior-point solver, so the frame states are the default variables).
const USE_SPLINE: bool = false;

/// Interior knots of the spline on a window of `frames` frames.
pub fn knots_for(frames: usize) -> usize {
    frames.clamp(4, 24)
}

/// Degree of the B-spline of `x̃1^{(n)}` (so `x̃1` is a spline of degree `n + 3`).
pub const SPLINE_DEGREE: usize = 3;

/// Relative margin by which the bounds are tightened inside the solver.
pub const BOUND_MARGIN: f64 = 1e-5;

/// The ridge added to the objective on the scaled spline coefficients.
pub const RIDGE: f64 = 1e-9;

/// Intersample points per sample in the constraints.
pub const CONSTRAINT_SUBSTEPS: usize = crate::sim::DEFAULT_SUBSTEPS;

/// The outcome of one regeneration.
struct Solved {
    /// CCF states at the frames of the window (`frames + 1` points).
    states: Vec<f64>,
}

/// Linear maps of the window: rows in the spline coefficients.
struct Window {
    /// `x̃` at the frames, CCF, `(frames+1)` blocks of `n` rows.
    frame_states: Vec<DMatrix<f64>>,
    /// Inputs at the samples (`frames · n` rows).
    inputs: DMatrix<f64>,
    /// Outputs on the intersample grid (`frames · n · sub` rows).
    outputs: DMatrix<f64>,
    /// Reference on that grid.
    reference: Vec<f64>,
    /// Which grid rows are samples.
    sub: usize,
}

/// How the regenerated trajectory is parametrized.
enum Param<'a> {
    /// `x̃1^{(n)}` as a B-spline (see the module docs).
    Spline(&'a BSplineBasis),
    /// The balanced states at the frames themselves.
    FrameStates,
}

fn build_window(
    lifted: &LiftedPlant,
    param: &Param,
    p: &Problem,
    t_from: f64,
    frames: usize,
) -> Window {
    let n = lifted.frame_samples();
    let ts = p.ts;
    let tr = n as f64 * ts;
    let d = lifted.balancing();
    let (m, basis) = match param {
        Param::Spline(b) => (b.len(), Some(*b)),
        Param::FrameStates => ((frames + 1) * n, None),
    };
    // CCF states at the frames. The spline parametrizes the highest derivative,
    // x1^{(n)} = Σ c_j B_j, and x1^{(r)}(t) = ∫_{t0}^{t} (t-σ)^{k-1}/(k-1)! x1^{(n)}(σ) dσ with
    // k = n - r (the state rests at t0): integration is well conditioned, whereas n-fold
    // differentiation of a spline for x1 cancels about four digits at these time scales.
    let nodes = gauss_legendre_nodes(8);
    let knots: Vec<f64> = {
        let mut k: Vec<f64> = basis.map(|b| b.knots().to_vec()).unwrap_or_default();
        k.dedup();
        k
    };
    let frame_states: Vec<DMatrix<f64>> = (0..=frames)
        .map(|i| {
            let Some(basis) = basis else {
                // CCF state of frame i = D · (balanced variables of block i)
                return DMatrix::from_fn(n, m, |r, j| if j == i * n + r { d[r] } else { 0.0 });
            };
            let t = t_from + i as f64 * tr;
            let mut s = DMatrix::zeros(n, m);
            // pieces [a, b] of [t_from, t] between knots
            let mut edges: Vec<f64> = knots
                .iter()
                .copied()
                .filter(|k| *k > t_from && *k < t)
                .collect();
            edges.insert(0, t_from);
            edges.push(t);
            for w2 in edges.windows(2) {
                let (a, b) = (w2[0], w2[1]);
                if b <= a {
                    continue;
                }
                for (x, wq) in &nodes {
                    let sigma = 0.5 * (a + b) + 0.5 * (b - a) * x;
                    let weight = 0.5 * (b - a) * wq;
                    let bv = &basis.derivatives(sigma, 0)[0];
                    for r in 0..n {
                        let k = n - r;
                        let kern = (t - sigma).powi(k as i32 - 1)
                            / (1..k).map(|v| v as f64).product::<f64>();
                        for (j, bj) in bv.iter().enumerate() {
                            if *bj != 0.0 {
                                s[(r, j)] += weight * kern * bj;
                            }
                        }
                    }
                }
            }
            s
        })
        .collect();
    let bal = |s: &DMatrix<f64>| DMatrix::from_fn(n, m, |r, j| s[(r, j)] / d[r]);
    let a = lifted.a_lift();
    let phi = lifted.phi();
    let gamma = lifted.gamma();
    let c = lifted.c();
    let sub = CONSTRAINT_SUBSTEPS;
    let inter: Vec<(DMatrix<f64>, DVector<f64>)> = (0..sub)
        .map(|j| lifted.transition(ts * j as f64 / sub as f64))
        .collect();
    let mut inputs = DMatrix::zeros(frames * n, m);
    let mut outputs = DMatrix::zeros(frames * n * sub, m);
    let mut reference = Vec::with_capacity(frames * n * sub);
    for i in 0..frames {
        let from = bal(&frame_states[i]);
        let to = bal(&frame_states[i + 1]);
        let g = lifted.solve_matrix(&(&to - a * &from)); // n × m: the frame's inputs
        inputs.rows_mut(i * n, n).copy_from(&g);
        // sample states within the frame
        let mut x = from.clone();
        for j in 0..n {
            let uj = g.row(j).into_owned();
            for (q, (pt, gt)) in inter.iter().enumerate() {
                let row = c * pt * &x + uj.clone() * (c * gt)[0];
                outputs.row_mut((i * n + j) * sub + q).copy_from(&row);
                let t = t_from + (i * n + j) as f64 * ts + ts * q as f64 / sub as f64;
                reference.push(p.reference.eval(t, 0));
            }
            x = phi * &x + gamma * &uj;
        }
    }
    Window {
        frame_states,
        inputs,
        outputs,
        reference,
        sub,
    }
}

/// Gauss-Legendre nodes and weights on `[-1, 1]`.
fn gauss_legendre_nodes(m: usize) -> Vec<(f64, f64)> {
    (0..m)
        .map(|i| {
            let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (m as f64 + 0.5)).cos();
            let eval = |x: f64| {
                let (mut p0, mut p1) = (1.0, x);
                for k in 1..m {
                    let kf = k as f64;
                    let p2 = ((2.0 * kf + 1.0) * x * p1 - kf * p0) / (kf + 1.0);
                    p0 = p1;
                    p1 = p2;
                }
                let dp = m as f64 * (x * p1 - p0) / (x * x - 1.0);
                (p1, dp)
            };
            for _ in 0..100 {
                let (p, dp) = eval(x);
                let dx = p / dp;
                x -= dx;
                if dx.abs() < 1e-16 {
                    break;
                }
            }
            let (_, dp) = eval(x);
            (x, 2.0 / ((1.0 - x * x) * dp * dp))
        })
        .collect()
}

/// Sparse copy of `m`, dropping entries below `1e-13` of its largest (rows are normalized to
/// unit max-norm: such entries are rounding, and left in they defeat the solver's scaling).
fn dense_to_csc(m: &DMatrix<f64>) -> CscMatrix<f64> {
    let floor = 1e-13 * m.amax();
    let mut colptr = vec![0usize];
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            let v = m[(i, j)];
            if v.abs() > floor {
                rowval.push(i);
                nzval.push(v);
            }
        }
        colptr.push(rowval.len());
    }
    CscMatrix::new(m.nrows(), m.ncols(), colptr, rowval, nzval)
}

/// [`regenerate_with_margin`] with the bound margin raised (1e-5, 1e-4, 1e-3 relative) until
/// the solution meets the original bounds within 1e-6 relative on every sample and grid point;
/// `None` (infeasible) if the solver finds none or no verified one.
fn regenerate(
    lifted: &LiftedPlant,
    p: &Problem,
    t_from: f64,
    frames: usize,
    x_start: &[f64],
    x_end: &[f64],
    state_scale: &[f64],
) -> Result<Option<Solved>, FfError> {
    for margin in [BOUND_MARGIN, 10.0 * BOUND_MARGIN, 100.0 * BOUND_MARGIN] {
        let out = regenerate_with_margin(
            lifted,
            p,
            t_from,
            frames,
            x_start,
            x_end,
            state_scale,
            margin,
        )?;
        match out {
            None => return Ok(None),
            Some((sol, violation)) if violation <= 1e-6 => return Ok(Some(sol)),
            Some(_) => {}
        }
    }
    // the solver reports a solution that misses the bounds whatever the margin: this happens at
    // the edge of feasibility, and counts as infeasible (a feasible window is a verified one)
    Ok(None)
}

/// Builds and solves the regeneration LP/QP on `frames` frames from `t_from`, with `x̃` at the
/// start `x_start` and at the end `x_end` (CCF), the bounds tightened by `margin` (relative).
/// `None` when infeasible; otherwise the solution and its worst violation of the original bounds.
#[allow(clippy::too_many_arguments)]
fn regenerate_with_margin(
    lifted: &LiftedPlant,
    p: &Problem,
    t_from: f64,
    frames: usize,
    x_start: &[f64],
    x_end: &[f64],
    state_scale: &[f64],
    margin: f64,
) -> Result<Option<(Solved, f64)>, FfError> {
    let n = lifted.frame_samples();
    let tr = n as f64 * p.ts;
    let t_to = t_from + frames as f64 * tr;
    let basis = BSplineBasis::clamped_uniform(t_from, t_to, SPLINE_DEGREE, knots_for(frames));
    let param = if USE_SPLINE {
        Param::Spline(&basis)
    } else {
        Param::FrameStates
    };
    let w = build_window(lifted, &param, p, t_from, frames);
    let m = w.frame_states[0].ncols();
    // variables scaled to be near 1: the balanced end state per component (frame states), or
    // the minimum-norm solution of the end conditions (spline)
    let colscale: Vec<f64> = match param {
        Param::FrameStates => {
            // the size of each (balanced) state component along the PPTC trajectory
            let d = lifted.balancing();
            let xb: Vec<f64> = (0..n).map(|r| (state_scale[r] / d[r]).abs()).collect();
            let big = xb
                .iter()
                .fold(0.0f64, |a, v| a.max(*v))
                .max(f64::MIN_POSITIVE);
            (0..m).map(|j| xb[j % n].max(1e-6 * big)).collect()
        }
        Param::Spline(_) => {
            let end = &w.frame_states[frames];
            let rhs = DVector::from_column_slice(x_end);
            let svd = end.clone().svd(true, true);
            let c = svd.solve(&rhs, 1e-14).map(|c| c.amax()).unwrap_or(1.0);
            vec![if c.is_finite() && c > 0.0 { c } else { 1.0 }; m]
        }
    };
    let height = p.reference.peak_abs().max(f64::MIN_POSITIVE);
    let u_scale = p
        .constraints
        .umax
        .or(p.constraints.umin)
        .map(f64::abs)
        .filter(|v| *v > 0.0)
        .unwrap_or_else(|| p.final_input().abs().max(1.0));
    let obj = p.objective;
    let sub = w.sub;
    let samples = frames * n;
    // variables: spline coefficients (scaled by 1/scale), then slacks
    let slacks = match obj {
        Objective::E1 => samples,
        Objective::Einf | Objective::Du => 1,
        Objective::E2 => 0,
    };
    let nv = m + slacks;
    let mut eq_rows: Vec<(Vec<f64>, f64)> = Vec::new();
    let mut ineq_rows: Vec<(Vec<f64>, f64)> = Vec::new();
    // rows are normalized; an empty row (a boundary condition the parametrization meets by
    // construction) is dropped, as the solver's KKT system would be singular with it
    // (normalized by the larger of |a|∞ and |b|: the solver's tolerances are relative to the
    // norms of b and A x, so one row with a huge normalized bound would loosen all the others)
    let push = |rows: &mut Vec<(Vec<f64>, f64)>, mut a: Vec<f64>, mut b: f64| {
        let norm_a = a.iter().fold(0.0f64, |x, v| x.max(v.abs()));
        if norm_a == 0.0 {
            return;
        }
        let norm = norm_a.max(b.abs());
        for v in a.iter_mut() {
            *v /= norm;
        }
        b /= norm;
        rows.push((a, b));
    };
    // boundary equalities (4.3)/(5.3)
    for (block, target) in [
        (&w.frame_states[0], x_start),
        (&w.frame_states[frames], x_end),
    ] {
        for r in 0..n {
            let mut a = vec![0.0; nv];
            for j in 0..m {
                a[j] = block[(r, j)] * colscale[j];
            }
            push(&mut eq_rows, a, target[r]);
        }
    }
    // e = r - y on the samples: rows of y
    let sample_rows: Vec<usize> = (0..samples).map(|k| k * sub).collect();
    match obj {
        Objective::Einf | Objective::E1 => {
            for (kk, &row) in sample_rows.iter().enumerate() {
                let slack = if obj == Objective::E1 { m + kk } else { m };
                let y: Vec<f64> = (0..m).map(|j| w.outputs[(row, j)] * colscale[j]).collect();
                let r = w.reference[row];
                // r - y ≤ s  and  y - r ≤ s
                // slacks in units of the move
                let mut a1: Vec<f64> = y.iter().map(|v| -v).collect();
                a1.resize(nv, 0.0);
                a1[slack] = -height;
                push(&mut ineq_rows, a1, -r);
                let mut a2 = y.clone();
                a2.resize(nv, 0.0);
                a2[slack] = -height;
                push(&mut ineq_rows, a2, r);
            }
        }
        Objective::Du => {
            for k in 0..samples.saturating_sub(1) {
                let du: Vec<f64> = (0..m)
                    .map(|j| (w.inputs[(k + 1, j)] - w.inputs[(k, j)]) * colscale[j])
                    .collect();
                // |Δu| ≤ s T, the slack in units of u_scale / T
                for sign in [1.0, -1.0] {
                    let mut a: Vec<f64> = du.iter().map(|v| sign * v).collect();
                    a.resize(nv, 0.0);
                    a[m] = -u_scale;
                    push(&mut ineq_rows, a, 0.0);
                }
            }
        }
        Objective::E2 => {}
    }
    // bounds (4.4)/(5.4) on the samples (u) and the intersample grid (y, e)
    // bounds tightened by a relative margin, so that the solver's tolerance cannot carry the
    // result past them
    let c = &p.constraints;
    let um = margin * u_scale;
    let ym = margin * height;
    let c = Constraints {
        umax: c.umax.map(|v| v - um),
        umin: c.umin.map(|v| v + um),
        ymax: c.ymax.map(|v| v - ym),
        ymin: c.ymin.map(|v| v + ym),
        emax: c.emax.map(|v| v - ym),
        emin: c.emin.map(|v| v + ym),
    };
    for k in 0..samples {
        let u: Vec<f64> = (0..m).map(|j| w.inputs[(k, j)] * colscale[j]).collect();
        if let Some(hi) = c.umax {
            let mut a = u.clone();
            a.resize(nv, 0.0);
            push(&mut ineq_rows, a, hi);
        }
        if let Some(lo) = c.umin {
            let mut a: Vec<f64> = u.iter().map(|v| -v).collect();
            a.resize(nv, 0.0);
            push(&mut ineq_rows, a, -lo);
        }
    }
    for row in 0..w.outputs.nrows() {
        let y: Vec<f64> = (0..m).map(|j| w.outputs[(row, j)] * colscale[j]).collect();
        let r = w.reference[row];
        let bounds = [
            (c.ymax, 1.0, 0.0),
            (c.ymin.map(|v| -v), -1.0, 0.0),
            // e = r - y ≤ emax  ⇔  -y ≤ emax - r ;  e ≥ emin  ⇔  y ≤ r - emin
            (c.emax.map(|v| v - r), -1.0, 0.0),
            (c.emin.map(|v| r - v), 1.0, 0.0),
        ];
        for (b, sign, _) in bounds {
            if let Some(b) = b {
                let mut a: Vec<f64> = y.iter().map(|v| sign * v).collect();
                a.resize(nv, 0.0);
                push(&mut ineq_rows, a, b);
            }
        }
    }
    // objective
    let mut pm = DMatrix::<f64>::zeros(nv, nv);
    let mut q = vec![0.0; nv];
    match obj {
        Objective::E2 => {
            // Σ (r - y)² = pᵀ YᵀY p - 2 rᵀ Y p + const, normalized by the move
            for &row in &sample_rows {
                let y: Vec<f64> = (0..m)
                    .map(|j| w.outputs[(row, j)] * colscale[j] / height)
                    .collect();
                let r = w.reference[row] / height;
                for a in 0..m {
                    q[a] -= 2.0 * r * y[a];
                    for b in 0..m {
                        pm[(a, b)] += 2.0 * y[a] * y[b];
                    }
                }
            }
        }
        Objective::E1 => {
            for v in q.iter_mut().skip(m) {
                *v = 1.0 / samples as f64;
            }
        }
        Objective::Einf | Objective::Du => q[m] = 1.0,
    }
    // a tiny ridge on the (scaled) coefficients makes every problem strictly convex: directions
    // that barely move any sample (the last basis functions of x̃1^{(n)} enter x̃1 through five
    // integrations over a few milliseconds) would otherwise leave the KKT system singular
    for j in 0..m {
        pm[(j, j)] += RIDGE;
    }
    let neq = eq_rows.len();
    let nin = ineq_rows.len();
    let mut a = DMatrix::zeros(neq + nin, nv);
    let mut b = Vec::with_capacity(neq + nin);
    for (i, (row, rhs)) in eq_rows.iter().chain(ineq_rows.iter()).enumerate() {
        for (j, v) in row.iter().enumerate() {
            a[(i, j)] = *v;
        }
        b.push(*rhs);
    }
    let mut cones: Vec<SupportedConeT<f64>> = vec![ZeroConeT(neq)];
    if nin > 0 {
        cones.push(NonnegativeConeT(nin));
    }
    // P upper triangle
    let pu = DMatrix::from_fn(nv, nv, |i, j| if i <= j { pm[(i, j)] } else { 0.0 });
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .max_iter(400)
        .tol_feas(1e-10)
        .tol_gap_abs(1e-10)
        .tol_gap_rel(1e-10)
        .build()
        .map_err(|e| FfError::Internal(format!("solver settings: {e}")))?;
    let mut solver = DefaultSolver::new(
        &dense_to_csc(&pu),
        &q,
        &dense_to_csc(&a),
        &b,
        &cones,
        settings,
    )
    .map_err(|e| FfError::Internal(format!("solver setup: {e}")))?;
    solver.solve();
    let sol = &solver.solution;
    match sol.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {}
        _ => return Ok(None),
    }
    let coeffs = DVector::from_iterator(m, sol.x.iter().take(m).zip(&colscale).map(|(v, c)| v * c));
    let mut states = Vec::with_capacity((frames + 1) * n);
    for (i, block) in w.frame_states.iter().enumerate() {
        let x = block * &coeffs;
        if i == 0 {
            states.extend_from_slice(x_start);
        } else if i == frames {
            states.extend_from_slice(x_end);
        } else {
            states.extend(x.iter());
        }
    }
    // the solver's tolerance: verify the bounds on the solution itself (within 1e-6 relative)
    // how far the solution is from the original bounds, relative to their scales
    let u = &w.inputs * &coeffs;
    let y = &w.outputs * &coeffs;
    let b = &p.constraints;
    let over = |v: f64, bound: Option<f64>, upper: bool, sc: f64| -> f64 {
        bound
            .map_or(0.0, |bd| if upper { (v - bd) / sc } else { (bd - v) / sc })
            .max(0.0)
    };
    let mut violation: f64 = 0.0;
    for v in u.iter() {
        violation = violation
            .max(over(*v, b.umax, true, u_scale))
            .max(over(*v, b.umin, false, u_scale));
    }
    for (yv, r) in y.iter().zip(&w.reference) {
        let e = r - yv;
        violation = violation
            .max(over(*yv, b.ymax, true, height))
            .max(over(*yv, b.ymin, false, height))
            .max(over(e, b.emax, true, height))
            .max(over(e, b.emin, false, height));
    }
    Ok(Some((Solved { states }, violation)))
}

/// Assembles the feedforward: zero before `k0`, the regenerated frames, then the PPTC frames.
fn assemble(
    p: &Problem,
    lifted: &LiftedPlant,
    method: Method,
    regen_from_frame: i64,
    regen: &Solved,
    after: &DerivativeGrid,
    notes: Vec<String>,
) -> Feedforward {
    let n = lifted.frame_samples();
    let tr = n as f64 * p.ts;
    let regen_points = regen.states.len() / n; // includes both ends
    let mut data = regen.states[..(regen_points - 1) * n].to_vec();
    data.extend_from_slice(&after.data);
    let grid = DerivativeGrid {
        t0: regen_from_frame as f64 * tr,
        h: tr,
        stride: n,
        data,
        points: regen_points - 1 + after.points,
        rest_from: regen_points - 1 + after.rest_from,
        rest: after.rest.clone(),
    };
    super::pptc::multirate_feedforward(p, lifted, &grid, method, notes)
}

struct Setup {
    lifted: LiftedPlant,
    inv: StableInverse,
    n: usize,
    tr: f64,
}

fn setup(p: &Problem, what: &'static str) -> Result<Setup, FfError> {
    let tf = p.tf();
    if !tf.is_strictly_proper() {
        return Err(FfError::Lti(LtiError::NotStrictlyProper { what }));
    }
    p.constraints.validate()?;
    let n = tf.order();
    p.reference.check_smooth(n, n)?;
    if p.reference.start() < 0.0 {
        return Err(FfError::InvalidArgument(format!(
            "{what} regenerates the trajectory around t = 0: the motion must start at t ≥ 0"
        )));
    }
    Ok(Setup {
        lifted: LiftedPlant::new(tf, p.ts)?,
        inv: StableInverse::with_zeros(tf, p.plant.zpk().zeros(), n)?,
        n,
        tr: n as f64 * p.ts,
    })
}

/// The regeneration on `[-frames T_r, 0]` for the minimum-time method; `None` if infeasible.
fn mintime_at(
    p: &Problem,
    s: &Setup,
    after: &DerivativeGrid,
    frames: usize,
) -> Result<Option<Solved>, FfError> {
    if frames == 0 {
        return Ok(None);
    }
    let zero = vec![0.0; s.n];
    regenerate(
        &s.lifted,
        p,
        -(frames as f64) * s.tr,
        frames,
        &zero,
        after.at(0),
        &component_peaks(after, s.n),
    )
}

/// The largest `|x_d,r|` of each CCF component over the stored points of a grid.
fn component_peaks(g: &DerivativeGrid, n: usize) -> Vec<f64> {
    let mut peaks = vec![0.0f64; n];
    for k in 0..g.len().min(g.rest_from + 1) {
        for (p, v) in peaks.iter_mut().zip(g.at(k)) {
            *p = p.max(v.abs());
        }
    }
    peaks
}

/// The problem with the input bounded by `±peak` where no input bound is given.
fn with_default_input_bound<'a>(
    p: &Problem<'a>,
    peak: impl FnOnce() -> Result<f64, FfError>,
) -> Result<Option<Problem<'a>>, FfError> {
    if p.constraints.umax.is_some() || p.constraints.umin.is_some() {
        return Ok(None);
    }
    let peak = peak()?;
    Ok(Some(Problem {
        constraints: Constraints {
            umax: Some(peak),
            umin: Some(-peak),
            ..p.constraints
        },
        ..p.clone()
    }))
}

fn peak_input(ff: &Feedforward) -> f64 {
    ff.u.iter().fold(0.0f64, |m, v| m.max(v.abs()))
}

/// Minimum-time preactuation PPTC (Chapter 4): with `--preactuation` the regeneration on that
/// many frames, else the bisection (4.2.4) to the shortest feasible one. Reports in its notes
/// that one frame less is infeasible.
pub fn design_mintime(p: &Problem) -> Result<Feedforward, FfError> {
    let s = setup(p, "mintime")?;
    // without an input bound the shortest preactuation is a single frame with huge inputs: the
    // default input bound is PPTC's own peak input
    let bounded = with_default_input_bound(p, || {
        let pptc = super::pptc::design(
            &Problem {
                preactuation: None,
                ..p.clone()
            },
            super::pptc::Kind::Infinite,
        )?;
        Ok(peak_input(&pptc))
    })?;
    let p = bounded.as_ref().unwrap_or(p);
    let i_stop = ((p.t_stop / s.tr) - 1e-9).ceil().max(1.0) as usize;
    let after = s.inv.evaluate(p.reference, 0.0, s.tr, i_stop + 1, s.n)?;
    let mut notes = Vec::new();
    let (frames, solved) = match p.preactuation {
        Some(t) => {
            let frames = (t / s.tr).round().max(1.0) as usize;
            let sol = mintime_at(p, &s, &after, frames)?.ok_or_else(|| {
                FfError::Infeasible(format!(
                    "no trajectory meets the constraints with {frames} frames ({:.6} s) of preactuation",
                    frames as f64 * s.tr
                ))
            })?;
            (frames, sol)
        }
        None => {
            // feasible upper bound: PPTC's own preactuation (at least one frame)
            let pptc = super::pptc::design(
                &Problem {
                    preactuation: None,
                    ..p.clone()
                },
                super::pptc::Kind::Infinite,
            )?;
            let mut hi = ((pptc.preactuation_time / s.tr).round() as usize).max(1);
            let mut best = mintime_at(p, &s, &after, hi)?;
            let mut tries = 0;
            while best.is_none() && tries < 3 {
                hi *= 2;
                best = mintime_at(p, &s, &after, hi)?;
                tries += 1;
            }
            let mut best = best.ok_or_else(|| {
                FfError::Infeasible(format!(
                    "the constraints cannot be met even with {hi} frames ({:.4} s) of preactuation",
                    hi as f64 * s.tr
                ))
            })?;
            let mut lo = 0usize; // infeasible (no preactuation at all)
            while hi - lo > 1 {
                let mid = (lo + hi) / 2;
                match mintime_at(p, &s, &after, mid)? {
                    Some(sol) => {
                        hi = mid;
                        best = sol;
                    }
                    None => lo = mid,
                }
            }
            notes.push(format!(
                "minimal preactuation {hi} frames ({:.6} s); {lo} frames ({:.6} s) is infeasible",
                hi as f64 * s.tr,
                lo as f64 * s.tr
            ));
            (hi, best)
        }
    };
    notes.push(format!(
        "objective {:?}; x̃1^(n) a cubic B-spline with {} uniform interior knots on the window (x̃1 of degree {})",
        p.objective,
        knots_for(frames),
        s.n + 3
    ));
    Ok(assemble(
        p,
        &s.lifted,
        Method::Mintime,
        -(frames as i64),
        &solved,
        &after,
        notes,
    ))
}

/// Optimal regeneration without preactuation (Chapter 5): the trajectory on `[0, t_traj]`
/// (whole frames) regenerated under the constraints, PPTC's after it.
pub fn design_optmrff(p: &Problem) -> Result<Feedforward, FfError> {
    let s = setup(p, "optmrff")?;
    // default input bound, where none is given: the peak input of ZPETC (Section 5.4)
    let bounded = with_default_input_bound(p, || {
        Ok(peak_input(&super::single_rate::design(Method::Zpetc, p)?))
    })?;
    let defaulted = bounded.is_some();
    let p = bounded.as_ref().unwrap_or(p);
    let frames = ((p.reference.end() / s.tr) - 1e-9).ceil().max(1.0) as usize;
    let i_stop = ((p.t_stop / s.tr) - 1e-9).ceil().max(frames as f64 + 1.0) as usize;
    let full = s.inv.evaluate(p.reference, 0.0, s.tr, i_stop + 1, s.n)?;
    let zero = vec![0.0; s.n];
    let end_state = full.at(frames).to_vec();
    let sol = regenerate(
        &s.lifted,
        p,
        0.0,
        frames,
        &zero,
        &end_state,
        &component_peaks(&full, s.n),
    )?
    .ok_or_else(|| {
        FfError::Infeasible(format!(
            "no trajectory without preactuation meets the constraints (u from {} to {}{}); relax them, e.g. a larger --umax",
            p.constraints.umin.map_or("-inf".to_string(), |v| format!("{v:.4e}")),
            p.constraints.umax.map_or("inf".to_string(), |v| format!("{v:.4e}")),
            if defaulted { ", ZPETC's peak input by default" } else { "" }
        ))
    })?;
    // PPTC from the end of the window on
    let after = s.inv.evaluate(p.reference, 0.0, s.tr, i_stop + 1, s.n)?;
    let tail = DerivativeGrid {
        t0: frames as f64 * s.tr,
        h: s.tr,
        stride: s.n,
        data: after.data[(frames.min(after.rest_from)) * s.n..].to_vec(),
        points: after.points - frames,
        rest_from: after.rest_from.saturating_sub(frames),
        rest: after.rest.clone(),
    };
    let notes = vec![format!(
        "regenerated on [0, {:.6}] s ({frames} frames), objective {:?}",
        frames as f64 * s.tr,
        p.objective
    )];
    Ok(assemble(
        p,
        &s.lifted,
        Method::Optmrff,
        0,
        &sol,
        &tail,
        notes,
    ))
}
