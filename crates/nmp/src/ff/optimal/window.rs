//! One regeneration window as a linear or quadratic program, and the verdict on it: a
//! verified solution, a verified proof of infeasibility, or neither.
//!
//! The window has `N` samples, starts from rest and must end on a given state `x_N` of the
//! design model (the balanced companion realization [`crate::lti::Ss::from_tf`], discretized
//! exactly by the ZOH). The inputs are normalized by the input bound, `v_k = u_k / u_s` with
//! `u_s = max(|u_min|, |u_max|)`, so every input row is `±v_k ≤ 1` whatever the plant's units.
//!
//! **Equilibration.** With `R = [Φ^{N-1}Γ, …, ΦΓ, Γ]` the window's reachability matrix, its
//! Gramian `W = R Rᵀ` is first scaled to a unit diagonal (`D`, powers of two, exact), then
//! `D R = U S Vᵀ`: in the coordinates `ξ = T x / u_s`, `T = S⁻¹ Uᵀ D`, the window's Gramian is
//! the identity. There the end state is `ξ_N = T x_N / u_s`, the dynamics
//! `ξ_{k+1} = Φ_T ξ_k + Γ_T v_k` have `‖Φ_T‖ ≈ 1` (from `Φ W_N Φᵀ + ΓΓᵀ = W_{N+1}`), and every
//! state the window reaches satisfies `‖ξ_k‖₂ ≤ ‖v‖₂ ≤ √N` (`W_k ≤ W_N = I`). The conditioning
//! no longer depends on the units or on fast, irrelevant poles: the gantry's current-loop pole at
//! -1e4 rad/s gave the 5 × 5 lifted input matrix of the frame-state formulation a condition number
//! of 9e13, while its windows here have reachability condition numbers of 50 before the
//! equilibration and 1 after. The diagonal step matters: without it the SVD's backward error is
//! relative to the largest state component, and the gantry's frame error after the window was
//! 1e-8 of the move instead of 2e-16.
//!
//! **The program.** Variables: the inputs `v_0 … v_{N-1}`, the states `ξ_1 … ξ_{N-1}` (the
//! dynamics are equality rows, `ξ_N` is the right-hand side of the last ones) and the
//! objective's slacks. Outputs on the samples and on the intersample grid are
//! `y = u_s (c Φ(τ) T⁻¹ ξ_k + c Γ(τ) v_k)`, so every row has at most `n + 1` entries and the
//! KKT system is banded. (Measured against writing the outputs as Toeplitz rows in the inputs
//! alone: optmrff on a 125-sample window took 27-38 ms there and 10 ms here; with bounds on the
//! output over the grid, 2.7-6.9 s and a numerical failure there, 15-50 ms here.) Where the
//! solver stops short on it (a chain of `N` dynamics rows whose residuals add up: seen on
//! order-9 plants with four modes at ζ = 0.005), the dense input formulation is tried next:
//! the inputs alone, the outputs as Toeplitz rows of Markov parameters, the end state as the
//! orthonormal rows `Vᵀ v = ξ_N`. The bounds on
//! `y` and `e` start on the samples; the grid points that a solution violates or nearly meets
//! are added and the program is solved again (constraint generation), so a solution counts only
//! once it meets every grid point, and a certificate for a subset of the rows proves the whole
//! problem infeasible.
//!
//! **Verdicts.** A solution counts only after its inputs are brought onto the end state by
//! iterative refinement (`v += V δξ`, with the miss `δξ` of the state that stepping the model
//! from rest actually reaches) and every bound holds within [`VERIFY_TOL`] (relative to the
//! input bound or the move), evaluated from the Markov parameters of the unequilibrated model,
//! not from the program's rows. Infeasibility counts only when proven: a Farkas certificate `z`
//! of the solver (`z ≥ 0` on the inequalities), recomputed on our own rows with the *original*
//! bounds relaxed by [`VERIFY_TOL`], must satisfy `zᵀb + Σ_j |(Aᵀz)_j| M_j < 0`, with `M_j` a
//! bound every feasible point meets (the input bound for `v`, `√N` for `ξ`): then for any
//! feasible point `zᵀb ≥ (Aᵀz)ᵀw ≥ -Σ_j|(Aᵀz)_j| M_j`, a contradiction. The certificate's
//! residual `Aᵀz` is accounted for, not assumed zero, and so is a bound on the rounding of the
//! check's own sums. What is proven is the infeasibility of the program as built in floating
//! point: the realization and its equilibration carry the rounding of the model itself. Two a-priori arguments need no solver: the
//! least-norm input that reaches the end state already has an RMS above the bound
//! (`‖Vᵀ v‖₂ ≤ ‖v‖₂ ≤ √N ‖v‖∞`), or a constant row (the output at the window's first sample is
//! that of rest) violates its bound. A solver that stops for any other reason leaves the window
//! [`Verdict::Undecided`], with what happened: the next attempt (other bound margin, other
//! solver settings) is tried, and the caller never turns it into "infeasible".

use crate::ff::constraints::{Constraints, Objective};
use crate::ff::error::FfError;
use crate::lti::c2d::zoh_matrices;
use crate::traj::PiecewisePolynomial;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT,
    SolverStatus, SupportedConeT, ZeroConeT,
};
use nalgebra::{DMatrix, DVector, RowDVector};

/// Relative tolerance within which a solution must meet every bound (relative to the input
/// bound for inputs, to the move for outputs and errors). An infeasibility is proven for the
/// bounds relaxed by the same amount, so that the two verdicts never overlap.
pub const VERIFY_TOL: f64 = 1e-6;

/// Relative margin by which the bounds are tightened in the first attempt, so that the
/// solver's own tolerance cannot carry its solution past them.
pub const BOUND_MARGIN: f64 = 1e-5;

/// Rounds of constraint generation over the intersample grid before a window is left
/// undecided.
const MAX_ROUNDS: usize = 12;

/// The linear maps of the window's sample inputs, grown on demand so that a search over
/// window lengths computes them once.
pub(crate) struct WindowMaps {
    phi: DMatrix<f64>,
    gamma: DVector<f64>,
    /// `(c Φ(τ_q), c Γ(τ_q))` at the intersample offsets `τ_q = q T_u / sub`.
    inter: Vec<(RowDVector<f64>, f64)>,
    /// `Φ^m Γ`, `m = 0..`.
    reach: Vec<DVector<f64>>,
    /// `markov[q][m]`: the output at offset `τ_q` of a sample, `m` samples after a unit input
    /// (`m = 0`: `c Γ(τ_q)`; `m ≥ 1`: `c Φ(τ_q) Φ^{m-1} Γ`).
    markov: Vec<Vec<f64>>,
    sub: usize,
}

impl WindowMaps {
    /// The maps of the ZOH model of `(A, b, c)` at sampling period `ts`, with `sub` points per
    /// sample.
    pub(crate) fn new(
        a: &DMatrix<f64>,
        b: &DVector<f64>,
        c: &RowDVector<f64>,
        ts: f64,
        sub: usize,
    ) -> Self {
        let inter = (0..sub)
            .map(|q| {
                let (p, g) = zoh_matrices(a, b, ts * q as f64 / sub as f64);
                (c * p, (c * g)[0])
            })
            .collect();
        let (phi, gamma) = zoh_matrices(a, b, ts);
        WindowMaps {
            phi,
            gamma,
            inter,
            reach: Vec::new(),
            markov: vec![Vec::new(); sub],
            sub,
        }
    }

    /// The minimum-norm inputs `δu` of a frame of `frame` samples that cancel a state deviation
    /// `δx` at its start by its end: `Φ^N δx + B_N δu = 0`, through a QR factorization of the
    /// row-equilibrated `B_Nᵀ` (backward stable). `None` if the frame cannot reach every state.
    pub(crate) fn frame_correction(&self, dx: &DVector<f64>, frame: usize) -> Option<Vec<f64>> {
        let n = self.gamma.len();
        if frame < n {
            return None;
        }
        let mut b = DMatrix::zeros(n, frame);
        let mut col = self.gamma.clone();
        let mut free = dx.clone();
        for k in (0..frame).rev() {
            b.set_column(k, &col);
            col = &self.phi * &col;
            free = &self.phi * &free;
        }
        let scale = crate::ff::modal_lift::row_equilibration(&b);
        let scaled = DMatrix::from_fn(n, frame, |i, j| b[(i, j)] * scale[i]);
        let qr = scaled.transpose().qr();
        let rhs = DVector::from_iterator(n, free.iter().zip(&scale).map(|(v, s)| -v * s));
        let w = qr.r().transpose().solve_lower_triangular(&rhs)?;
        let du = qr.q() * w;
        du.iter()
            .all(|v| v.is_finite())
            .then(|| du.iter().copied().collect())
    }

    /// The state after one sample from `x` under `u`.
    pub(crate) fn next(&self, x: &DVector<f64>, u: f64) -> DVector<f64> {
        &self.phi * x + &self.gamma * u
    }

    /// The output `c x` at a sample from state `x` (the realization is strictly proper).
    pub(crate) fn output(&self, x: &DVector<f64>) -> f64 {
        (&self.inter[0].0 * x)[0]
    }

    /// `Σ_j |c Φ^{N-1-j} Γ u_j|`: the sum of the absolute terms of the output at the end of
    /// the inputs `u` from rest (the output's rounding floor from the representation of the
    /// inputs is `ε` times it).
    pub(crate) fn output_terms(&self, u: &[f64]) -> f64 {
        let mut col = self.gamma.clone();
        let mut sum = 0.0;
        for uj in u.iter().rev() {
            sum += (self.output(&col) * uj).abs();
            col = &self.phi * &col;
        }
        sum
    }

    /// The order of the realization.
    pub(crate) fn order(&self) -> usize {
        self.gamma.len()
    }

    /// Intersample points per sample.
    pub(crate) fn substeps(&self) -> usize {
        self.sub
    }

    /// The outputs at the `sub` intersample offsets of a sample from balanced state `x` under
    /// input `u`, and the state at the next sample.
    pub(crate) fn step(&self, x: &DVector<f64>, u: f64) -> (Vec<f64>, DVector<f64>) {
        let y = self
            .inter
            .iter()
            .map(|(cp, cg)| (cp * x)[0] + cg * u)
            .collect();
        (y, &self.phi * x + &self.gamma * u)
    }

    /// Makes the maps cover windows of `len` samples.
    pub(crate) fn grow(&mut self, len: usize) {
        while self.reach.len() < len {
            let next = match self.reach.last() {
                None => self.gamma.clone(),
                Some(last) => &self.phi * last,
            };
            self.reach.push(next);
        }
        for (q, (cp, cg)) in self.inter.iter().enumerate() {
            let m = &mut self.markov[q];
            while m.len() < len {
                let k = m.len();
                m.push(if k == 0 {
                    *cg
                } else {
                    (cp * &self.reach[k - 1])[0]
                });
            }
        }
    }
}

/// One window to regenerate.
pub(crate) struct WindowProblem<'a> {
    /// The window's maps, grown to at least `samples`.
    pub maps: &'a WindowMaps,
    /// The reference (for `e = r - y`).
    pub reference: &'a PiecewisePolynomial,
    /// Time of the window's first sample \[s\].
    pub t_from: f64,
    /// Sampling period \[s\].
    pub ts: f64,
    /// Samples in the window.
    pub samples: usize,
    /// The state to reach at the window's end (coordinates of the maps' realization).
    pub target: &'a DVector<f64>,
    /// The input before the window (rest: 0) and right after it, for the `‖u̇‖∞` objective.
    pub u_before: f64,
    /// The first input after the window.
    pub u_after: f64,
    /// The bounds; `umin` and `umax` are both set.
    pub constraints: &'a Constraints,
    /// The objective.
    pub objective: Objective,
    /// The move height, the scale of outputs and errors.
    pub height: f64,
}

/// A verified solution of a window.
#[derive(Debug, Clone)]
pub(crate) struct WindowSolution {
    /// The inputs of the window's samples.
    pub u: Vec<f64>,
    /// Worst violation of a bound, relative to its scale (≤ [`VERIFY_TOL`]).
    pub violation: f64,
    /// Condition number of the window's reachability matrix (the equilibration removed it).
    pub reach_condition: f64,
    /// Which attempt produced it.
    pub attempt: usize,
    /// Which formulation produced it.
    pub formulation: &'static str,
}

/// What is known of a window.
#[derive(Debug, Clone)]
pub(crate) enum Verdict {
    /// A verified solution.
    Feasible(WindowSolution),
    /// A proof that no input meets the bounds, in words.
    Infeasible(String),
    /// Neither could be established: what happened.
    Undecided(String),
}

/// Whether a row is a bound of the problem or belongs to the objective's epigraph.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Equality,
    Bound,
    Objective,
}

/// A row `a·w (=|≤) b` over the variables `w = [v, slacks]`, with the right-hand sides of the
/// original bounds (`exact`) and of the bounds relaxed by [`VERIFY_TOL`] (`relaxed`). The
/// tightening of an attempt is `exact - margin · tighten`.
#[derive(Debug, Clone)]
struct Row {
    entries: Vec<(usize, f64)>,
    exact: f64,
    relaxed: f64,
    tighten: f64,
    kind: Kind,
}

/// The solver settings of each attempt, with the bound margin it uses.
fn attempts() -> Vec<(f64, DefaultSettings<f64>)> {
    let base = |max_iter: u32| {
        let mut b = DefaultSettingsBuilder::default();
        b.verbose(false)
            .max_iter(max_iter)
            .tol_feas(1e-10)
            .tol_gap_abs(1e-10)
            .tol_gap_rel(1e-10)
            .tol_infeas_abs(1e-10)
            .tol_infeas_rel(1e-10);
        b
    };
    let first = base(300).build();
    let second = base(800)
        .presolve_enable(false)
        .iterative_refinement_max_iter(50)
        .static_regularization_constant(1e-9)
        .build();
    let third = base(1500).equilibrate_enable(false).build();
    let fourth = base(300).build();
    [
        (BOUND_MARGIN, first),
        (0.1 * BOUND_MARGIN, second),
        (0.0, third),
        // a solver that stops at reduced accuracy leaves the refinement onto the end state a
        // correction of up to 5e-4 of the bound (orders 9 and up, modes with ζ = 0.005)
        (100.0 * BOUND_MARGIN, fourth),
    ]
    .into_iter()
    .filter_map(|(m, s)| s.ok().map(|s| (m, s)))
    .collect()
}

/// The window's realization equilibrated by its reachability Gramian, per unit of the input
/// bound: `ξ = T x / u_s`, `T = S⁻¹ Uᵀ D` (`D` the diagonal of the Gramian, by powers of two;
/// `D R = U S Vᵀ`), in which `W = I`, `ξ_{k+1} = Φ_T ξ_k + Γ_T v_k` and `|Φ_T| ≈ 1`.
struct Equilibrated {
    phi: DMatrix<f64>,
    gamma: DVector<f64>,
    /// `(u_s/h) c Φ(τ_q) T⁻¹` and `(u_s/h) c Γ(τ_q)`: the output rows in units of the move.
    out: Vec<(RowDVector<f64>, f64)>,
    /// The end state `ξ_N`.
    xi_end: DVector<f64>,
    /// `Vᵀ` of the SVD: the end-state equality in the inputs is `Vᵀ v = ξ_N`.
    vt: DMatrix<f64>,
    /// `T = S⁻¹ Uᵀ D`.
    t: DMatrix<f64>,
    /// `u_s / h`: outputs per unit of normalized input, in units of the move.
    y_scale: f64,
    /// Condition number of the reachability matrix with the Gramian's diagonal scaled to one
    /// (the SVD then removes it).
    condition: f64,
}

impl WindowProblem<'_> {
    /// The verdict on this window.
    pub(crate) fn solve(&self) -> Result<Verdict, FfError> {
        let n_s = self.samples;
        if n_s == 0 {
            return Err(FfError::Internal(
                "a regeneration window of no samples".into(),
            ));
        }
        if self.maps.reach.len() < n_s {
            return Err(FfError::Internal(
                "window maps not grown to the window".into(),
            ));
        }
        let c = self.constraints;
        let (lo, hi) = match (c.umin, c.umax) {
            (Some(lo), Some(hi)) => (lo, hi),
            _ => return Err(FfError::Internal("window without an input bound".into())),
        };
        let u_s = lo.abs().max(hi.abs());
        if u_s == 0.0 {
            return Ok(if self.target.iter().all(|v| *v == 0.0) {
                Verdict::Feasible(WindowSolution {
                    u: vec![0.0; n_s],
                    violation: 0.0,
                    reach_condition: f64::NAN,
                    attempt: 0,
                    formulation: "none (no freedom)",
                })
            } else {
                Verdict::Infeasible(
                    "the input bounds allow only u = 0, and the state to reach is not rest".into(),
                )
            });
        }
        let Some(eq) = self.equilibrate(u_s) else {
            return Ok(Verdict::Undecided(format!(
                "the window of {n_s} samples cannot reach every state (its reachability matrix is numerically rank deficient)"
            )));
        };
        let least_rms = eq.xi_end.norm() / (n_s as f64).sqrt();
        if least_rms > 1.0 + VERIFY_TOL {
            return Ok(Verdict::Infeasible(format!(
                "the least-norm input that reaches the state at the window's end already has an RMS of {:.4e}, above the input bound {:.4e}",
                least_rms * u_s,
                u_s
            )));
        }
        let mut what = Vec::new();
        for form in [Form::States, Form::Inputs] {
            match self.generate(
                &eq,
                Layout::new(form, n_s, self.target.len(), self.objective),
                lo / u_s,
                hi / u_s,
                u_s,
            )? {
                Verdict::Undecided(w) => what.push(format!("{}: {w}", form.name())),
                decided => return Ok(decided),
            }
        }
        Ok(Verdict::Undecided(what.join("; then ")))
    }

    /// Constraint generation over the intersample grid: the bounds on y and e start on the
    /// samples; the grid points a solution violates (or nearly meets) are added and the
    /// program solved again. A certificate for a subset of the rows proves the whole problem
    /// infeasible; a solution counts only once it meets every grid point.
    fn generate(
        &self,
        eq: &Equilibrated,
        layout: Layout,
        lo: f64,
        hi: f64,
        u_s: f64,
    ) -> Result<Verdict, FfError> {
        let n_s = self.samples;
        let sub = self.maps.sub;
        let mut included: Vec<bool> = (0..n_s * sub).map(|p| p % sub == 0).collect();
        for _ in 0..MAX_ROUNDS {
            let rows = match self.rows(eq, &layout, lo, hi, &included) {
                Ok(rows) => rows,
                Err(proof) => return Ok(Verdict::Infeasible(proof)),
            };
            let (sol, excess) = match self.attempts(eq, &layout, &rows, &included, u_s)? {
                (Verdict::Feasible(sol), excess) => (sol, excess),
                (other, _) => return Ok(other),
            };
            let worst = excess.iter().copied().fold(sol.violation, f64::max);
            if worst <= VERIFY_TOL {
                return Ok(Verdict::Feasible(WindowSolution {
                    violation: worst,
                    ..sol
                }));
            }
            let mut added = 0;
            for (p, e) in excess.iter().enumerate() {
                if !included[p] && *e > -0.5 * BOUND_MARGIN {
                    included[p] = true;
                    added += 1;
                }
            }
            if added == 0 {
                return Ok(Verdict::Undecided(format!(
                    "a solution violates a bound on y or e by {worst:.2e} (relative) on a grid point already in the program"
                )));
            }
        }
        Ok(Verdict::Undecided(format!(
            "the bounds on y and e over the intersample grid were still violated after {MAX_ROUNDS} rounds of adding grid points"
        )))
    }

    /// Solves the program of `rows` by each attempt in turn, until a solution is verified (on
    /// the inputs and the `included` grid points) or infeasibility is proven. A feasible verdict
    /// comes with the solution's [`WindowProblem::grid_excess`] over the whole grid.
    fn attempts(
        &self,
        eq: &Equilibrated,
        layout: &Layout,
        rows: &[Row],
        included: &[bool],
        u_s: f64,
    ) -> Result<(Verdict, Vec<f64>), FfError> {
        let n_s = self.samples;
        let (p_upper, q) = self.objective_terms(eq, layout);
        // bounds on every variable for the certificate check: |v| ≤ 1 (relaxed), and
        // |ξ_k|∞ ≤ |ξ_k|₂ ≤ |v|₂ ≤ √N |v|∞ since W_k ≤ W_N = I in these coordinates
        let m_v = 1.0 + VERIFY_TOL;
        let m_xi = (n_s as f64).sqrt() * m_v;
        let mut what = Vec::new();
        for (attempt, (margin, settings)) in attempts().into_iter().enumerate() {
            let (a, b, norms, cones) = assemble(rows, layout.vars, margin);
            let mut solver = match DefaultSolver::new(&p_upper, &q, &a, &b, &cones, settings) {
                Ok(s) => s,
                Err(e) => {
                    what.push(format!(
                        "attempt {}: solver setup failed ({e})",
                        attempt + 1
                    ));
                    continue;
                }
            };
            solver.solve();
            let sol = &solver.solution;
            let status = sol.status;
            if matches!(status, SolverStatus::Solved | SolverStatus::AlmostSolved)
                && sol.x.iter().all(|v| v.is_finite())
            {
                let v = DVector::from_column_slice(&sol.x[..n_s]);
                let (u, eq_miss) = self.onto_end_state(eq, v, u_s);
                let excess = self.grid_excess(&u);
                let violation = excess
                    .iter()
                    .zip(included)
                    .filter(|(_, inc)| **inc)
                    .map(|(e, _)| *e)
                    .fold(self.input_excess(&u), f64::max)
                    .max(0.0);
                // the end state to rounding: the simulated state's rounding, amplified by the
                // equilibration (up to the reachability condition number); whether that is
                // close enough is decided on the design model's frames after the window
                let end_tol = 1e-10f64.max(16.0 * f64::EPSILON * eq.condition);
                if violation <= VERIFY_TOL && eq_miss <= end_tol * eq.xi_end.amax().max(1.0) {
                    let sol = WindowSolution {
                        u,
                        violation,
                        reach_condition: eq.condition,
                        attempt: attempt + 1,
                        formulation: layout.form.name(),
                    };
                    return Ok((Verdict::Feasible(sol), excess));
                }
                what.push(if violation > VERIFY_TOL {
                    format!(
                        "attempt {}: {status:?}, but a bound is violated by {violation:.2e} (relative) after projection onto the end state",
                        attempt + 1
                    )
                } else {
                    format!(
                        "attempt {}: {status:?}, but the end state is missed by {:.2e} (relative, equilibrated coordinates) after projection onto it",
                        attempt + 1,
                        eq_miss / eq.xi_end.amax().max(1.0)
                    )
                });
                continue;
            }
            if matches!(
                status,
                SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible
            ) {
                let bound = |j: usize| if j < n_s { m_v } else { m_xi }; // ξ only in Form::States
                match certificate(rows, &sol.z, &norms, layout.slack_from, bound) {
                    Some(strength) => {
                        let proof = format!(
                            "a Farkas certificate of the solver, checked on the original bounds, proves that no input meets them (strength {strength:.1e})"
                        );
                        return Ok((Verdict::Infeasible(proof), Vec::new()));
                    }
                    None => what.push(format!(
                        "attempt {}: {status:?}, but its certificate does not prove infeasibility of the original bounds",
                        attempt + 1
                    )),
                }
                continue;
            }
            what.push(format!(
                "attempt {}: solver stopped with {status:?}",
                attempt + 1
            ));
        }
        let what = format!(
            "window of {n_s} samples (reachability condition {:.2e}): {}",
            eq.condition,
            what.join("; ")
        );
        Ok((Verdict::Undecided(what), Vec::new()))
    }

    /// Projects the inputs `v` exactly onto the end state: `v += V δξ` with `δξ` the miss of
    /// the end state in the equilibrated coordinates, where the end state is computed the way
    /// the plant and the simulator compute it, by stepping the model from rest (iterative
    /// refinement: summing `Φ^m Γ u_j` instead leaves the stepped state off by up to 2.5e-7 of
    /// a component on plants whose companion realization is far from normal, and the frames
    /// after the window then miss by 1e-8 of the move). Returns the inputs and the remaining
    /// miss in the equilibrated coordinates.
    fn onto_end_state(&self, eq: &Equilibrated, mut v: DVector<f64>, u_s: f64) -> (Vec<f64>, f64) {
        let n = self.target.len();
        let mut miss = f64::INFINITY;
        for _ in 0..4 {
            let mut x = DVector::zeros(n);
            for vk in v.iter() {
                x = self.maps.next(&x, vk * u_s);
            }
            let dxi = &eq.t * (self.target - &x) / u_s;
            miss = dxi.amax();
            if miss <= 1e-15 * eq.xi_end.amax().max(1.0) {
                break;
            }
            v += eq.vt.transpose() * &dxi;
        }
        (v.iter().map(|x| x * u_s).collect(), miss)
    }

    /// The Gramian-equilibrated realization of the window; `None` if it cannot reach every
    /// state.
    fn equilibrate(&self, u_s: f64) -> Option<Equilibrated> {
        let n_s = self.samples;
        let n = self.target.len();
        // the window's reachability matrix: column j is Φ^{N-1-j} Γ
        let r = DMatrix::from_fn(n, n_s, |i, j| self.maps.reach[n_s - 1 - j][i]);
        // first the diagonal of the Gramian (each state component scaled to a unit row, by a
        // power of two, exactly): the SVD's backward error is then relative to each
        // component's own reachable size, not to the largest one
        let d: Vec<f64> = (0..n)
            .map(|i| {
                let norm = r.row(i).norm();
                if norm > 0.0 && norm.is_finite() {
                    2f64.powi(-(norm.log2().round() as i32))
                } else {
                    1.0
                }
            })
            .collect();
        let r = DMatrix::from_fn(n, n_s, |i, j| r[(i, j)] * d[i]);
        let svd = r.svd(true, true);
        let (uu, vt) = (svd.u?, svd.v_t?);
        let sv = svd.singular_values;
        let s_max = sv.iter().copied().fold(0.0, f64::max);
        let s_min = sv.iter().copied().fold(f64::INFINITY, f64::min);
        if sv.len() < n || !(s_min > 1e-15 * s_max && s_max.is_finite()) {
            return None;
        }
        // T = S⁻¹ Uᵀ D, T⁻¹ = D⁻¹ U S
        let t = DMatrix::from_fn(n, n, |i, j| uu[(j, i)] * d[j] / sv[i]);
        let t_inv = DMatrix::from_fn(n, n, |i, j| uu[(i, j)] * sv[j] / d[i]);
        let phi = &t * &self.maps.phi * &t_inv;
        let gamma = &t * &self.maps.gamma;
        let k = u_s / self.height;
        let out = self
            .maps
            .inter
            .iter()
            .map(|(cp, cg)| (cp * &t_inv * k, cg * k))
            .collect();
        let xi_end = &t * self.target / u_s;
        Some(Equilibrated {
            phi,
            gamma,
            out,
            xi_end,
            vt,
            t,
            y_scale: k,
            condition: s_max / s_min,
        })
    }

    /// Every row of the program over [`Layout`]; `Err(proof)` when a constant row violates
    /// its bound.
    fn rows(
        &self,
        eq: &Equilibrated,
        lay: &Layout,
        lo: f64,
        hi: f64,
        included: &[bool],
    ) -> Result<Vec<Row>, String> {
        let n_s = self.samples;
        let n = lay.n;
        let h = self.height;
        let c = self.constraints;
        let mut rows = Vec::new();
        if lay.form == Form::Inputs {
            // the end state (4.3)/(5.3) in the inputs alone: Vᵀ v = ξ_N (orthonormal rows)
            for i in 0..eq.vt.nrows() {
                rows.push(Row {
                    entries: (0..n_s).map(|j| (j, eq.vt[(i, j)])).collect(),
                    exact: eq.xi_end[i],
                    relaxed: eq.xi_end[i],
                    tighten: 0.0,
                    kind: Kind::Equality,
                });
            }
        }
        // the dynamics ξ_{k+1} - Φ_T ξ_k - Γ_T v_k = 0 (ξ_0 = 0), with ξ_N the end state
        // (4.3)/(5.3) on the right-hand side
        for k in (0..n_s).filter(|_| lay.form == Form::States) {
            for i in 0..n {
                let mut entries = Vec::with_capacity(2 * n + 1);
                if k + 1 < n_s {
                    entries.push((lay.xi(k + 1, i), 1.0));
                }
                if k > 0 {
                    for j in 0..n {
                        entries.push((lay.xi(k, j), -eq.phi[(i, j)]));
                    }
                }
                entries.push((k, -eq.gamma[i]));
                let rhs = if k + 1 == n_s { -eq.xi_end[i] } else { 0.0 };
                rows.push(Row {
                    entries,
                    exact: rhs,
                    relaxed: rhs,
                    tighten: 0.0,
                    kind: Kind::Equality,
                });
            }
        }
        // input bounds (4.4)/(5.4), in units of u_s
        for j in 0..n_s {
            for (sign, bound) in [(1.0, hi), (-1.0, -lo)] {
                rows.push(Row {
                    entries: vec![(j, sign)],
                    exact: bound,
                    relaxed: bound + VERIFY_TOL,
                    tighten: 1.0,
                    kind: Kind::Bound,
                });
            }
        }
        // output and error bounds on the samples and the intersample grid, in units of h
        let any_output_bound =
            c.ymax.is_some() || c.ymin.is_some() || c.emax.is_some() || c.emin.is_some();
        let sub = self.maps.sub;
        for k in 0..n_s {
            for q in 0..sub {
                let epigraph = q == 0 && matches!(self.objective, Objective::Einf | Objective::E1);
                let bounded = any_output_bound && included[k * sub + q];
                if !(bounded || epigraph) {
                    continue;
                }
                let t = self.t_from + (k as f64 + q as f64 / sub as f64) * self.ts;
                let r = self.reference.eval(t, 0) / h;
                let y = self.output(eq, lay, k, q);
                // (sign of y in the row, right-hand side): y ≤ ymax ; -y ≤ -ymin ;
                // e = r - y ≤ emax ⇔ -y ≤ emax - r ; e ≥ emin ⇔ y ≤ r - emin
                let output_rows = [
                    (1.0, c.ymax.map(|b| b / h)),
                    (-1.0, c.ymin.map(|b| -b / h)),
                    (-1.0, c.emax.map(|b| b / h - r)),
                    (1.0, c.emin.map(|b| r - b / h)),
                ];
                for (sign, rhs) in output_rows {
                    let Some(rhs) = rhs.filter(|_| bounded) else {
                        continue;
                    };
                    if y.is_empty() {
                        // the output of rest: a constant row
                        if rhs + VERIFY_TOL < 0.0 {
                            return Err(format!(
                                "at t = {t:.6} s the output is that of rest (0), which violates a bound on y or e"
                            ));
                        }
                        continue;
                    }
                    rows.push(Row {
                        entries: y.iter().map(|(j, a)| (*j, sign * a)).collect(),
                        exact: rhs,
                        relaxed: rhs + VERIFY_TOL,
                        tighten: 1.0,
                        kind: Kind::Bound,
                    });
                }
                // the objective's epigraph on the samples: |r - y| ≤ s (units of h)
                if epigraph {
                    let slack = lay.slack_from
                        + if self.objective == Objective::E1 {
                            k
                        } else {
                            0
                        };
                    for sign in [1.0, -1.0] {
                        let mut entries: Vec<(usize, f64)> =
                            y.iter().map(|(j, a)| (*j, sign * a)).collect();
                        entries.push((slack, -1.0));
                        rows.push(Row {
                            entries,
                            exact: sign * r,
                            relaxed: sign * r,
                            tighten: 0.0,
                            kind: Kind::Objective,
                        });
                    }
                }
            }
        }
        if self.objective == Objective::Du {
            self.du_rows(lay, &mut rows);
        }
        Ok(rows)
    }

    /// The epigraph rows of the objective `max |Δu|` ([`Objective::Du`]): `|Δu| ≤ s` (units of
    /// `u_s`), including the steps into and out of the window.
    fn du_rows(&self, lay: &Layout, rows: &mut Vec<Row>) {
        let n_s = self.samples;
        let before = self.u_before / self.constraints_scale();
        let after = self.u_after / self.constraints_scale();
        for k in 0..=n_s {
            let (entries, constant): (Vec<(usize, f64)>, f64) = if k == 0 {
                (vec![(0, 1.0)], -before)
            } else if k == n_s {
                (vec![(n_s - 1, -1.0)], after)
            } else {
                (vec![(k, 1.0), (k - 1, -1.0)], 0.0)
            };
            for sign in [1.0, -1.0] {
                let mut e: Vec<(usize, f64)> =
                    entries.iter().map(|(j, a)| (*j, sign * a)).collect();
                e.push((lay.slack_from, -1.0));
                rows.push(Row {
                    entries: e,
                    exact: -sign * constant,
                    relaxed: -sign * constant,
                    tighten: 0.0,
                    kind: Kind::Objective,
                });
            }
        }
    }

    /// `u_s = max(|u_min|, |u_max|)`.
    fn constraints_scale(&self) -> f64 {
        let c = self.constraints;
        c.umin.unwrap_or(0.0).abs().max(c.umax.unwrap_or(0.0).abs())
    }

    /// `(P upper triangle, q)` of the objective.
    fn objective_terms(&self, eq: &Equilibrated, lay: &Layout) -> (CscMatrix<f64>, Vec<f64>) {
        let nv = lay.vars;
        let mut q = vec![0.0; nv];
        match self.objective {
            Objective::E1 => q[lay.slack_from..]
                .iter_mut()
                .for_each(|v| *v = 1.0 / self.samples as f64),
            Objective::Einf | Objective::Du => q[lay.slack_from] = 1.0,
            Objective::E2 if lay.form == Form::Inputs => {
                // Σ_k ((r_k - y_k)/h)² = vᵀ YᵀY v - 2 (Yᵀ r)ᵀ v + const, Y Toeplitz
                let n_s = self.samples;
                let y = DMatrix::from_fn(n_s, n_s, |k, j| {
                    if j <= k {
                        self.maps.markov[0][k - j] * eq.y_scale
                    } else {
                        0.0
                    }
                });
                let r = DVector::from_iterator(
                    n_s,
                    (0..n_s).map(|k| {
                        self.reference.eval(self.t_from + k as f64 * self.ts, 0) / self.height
                    }),
                );
                let yty = y.transpose() * &y * 2.0;
                let ytr = y.transpose() * r * 2.0;
                let mut cols: Vec<Vec<(usize, f64)>> = vec![Vec::new(); nv];
                for j in 0..n_s {
                    q[j] = -ytr[j];
                    for i in 0..=j {
                        if yty[(i, j)] != 0.0 {
                            cols[j].push((i, yty[(i, j)]));
                        }
                    }
                }
                return (csc_from_columns(&mut cols, nv, nv), q);
            }
            Objective::E2 => {
                // Σ_k ((r_k - y_k)/h)², y_k/h = c_T ξ_k (the sample's own input does not reach
                // its output at τ = 0): block-diagonal in the states
                let (cy, _) = &eq.out[0];
                let mut cols: Vec<Vec<(usize, f64)>> = vec![Vec::new(); nv];
                for k in 1..self.samples {
                    let r = self.reference.eval(self.t_from + k as f64 * self.ts, 0) / self.height;
                    for a in 0..lay.n {
                        q[lay.xi(k, a)] -= 2.0 * r * cy[a];
                        for b in a..lay.n {
                            cols[lay.xi(k, b)].push((lay.xi(k, a), 2.0 * cy[a] * cy[b]));
                        }
                    }
                }
                return (csc_from_columns(&mut cols, nv, nv), q);
            }
        }
        (CscMatrix::zeros((nv, nv)), q)
    }

    /// The largest excess of the inputs `u` over their bounds, relative to the input bound
    /// (negative: the least slack).
    fn input_excess(&self, u: &[f64]) -> f64 {
        let c = self.constraints;
        let u_s = self.constraints_scale();
        u.iter()
            .map(|v| excess(*v, c.umin, c.umax) / u_s)
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// At every point `k · sub + q` of the intersample grid, the largest excess of the output
    /// and the error over their bounds, relative to the move (empty without such bounds):
    /// computed from the Markov parameters of the unequilibrated realization, not from the
    /// program's rows.
    fn grid_excess(&self, u: &[f64]) -> Vec<f64> {
        let c = self.constraints;
        if c.ymax.is_none() && c.ymin.is_none() && c.emax.is_none() && c.emin.is_none() {
            return Vec::new();
        }
        let h = self.height;
        let sub = self.maps.sub;
        let mut out = Vec::with_capacity(u.len() * sub);
        for k in 0..u.len() {
            for q in 0..sub {
                let w = &self.maps.markov[q];
                let y: f64 = (0..=k).map(|j| w[k - j] * u[j]).sum();
                let t = self.t_from + (k as f64 + q as f64 / sub as f64) * self.ts;
                let e = self.reference.eval(t, 0) - y;
                out.push(excess(y, c.ymin, c.ymax).max(excess(e, c.emin, c.emax)) / h);
            }
        }
        out
    }
}

/// How far `v` lies beyond `[lo, hi]` (negative inside: minus the distance to the nearer
/// bound; `-∞` without bounds).
fn excess(v: f64, lo: Option<f64>, hi: Option<f64>) -> f64 {
    let a = lo.map_or(f64::NEG_INFINITY, |lo| lo - v);
    let b = hi.map_or(f64::NEG_INFINITY, |hi| v - hi);
    a.max(b)
}

/// The two formulations of a window, tried in this order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Form {
    /// Inputs and equilibrated states as variables, the dynamics as equality rows: every row
    /// has at most `n + 1` entries and the KKT system is banded (fast).
    States,
    /// The inputs alone, the outputs as Toeplitz rows of Markov parameters and the end state as
    /// `Vᵀ v = ξ_N`: dense, slower, but with no chain of dynamics rows whose residuals add up
    /// over the window (the fallback where the solver stops short on the first).
    Inputs,
}

impl Form {
    fn name(self) -> &'static str {
        match self {
            Form::States => "state formulation",
            Form::Inputs => "input formulation",
        }
    }
}

/// Where the variables sit: the `N` normalized inputs, in [`Form::States`] the states
/// `ξ_1 … ξ_{N-1}` (`ξ_0 = 0`, `ξ_N` fixed), then the objective's slacks.
struct Layout {
    form: Form,
    samples: usize,
    n: usize,
    slack_from: usize,
    vars: usize,
}

impl Layout {
    fn new(form: Form, n_s: usize, n: usize, objective: Objective) -> Self {
        let slack_from = match form {
            Form::States => n_s + (n_s - 1) * n,
            Form::Inputs => n_s,
        };
        let slacks = match objective {
            Objective::E1 => n_s,
            Objective::Einf | Objective::Du => 1,
            Objective::E2 => 0,
        };
        Layout {
            form,
            samples: n_s,
            n,
            slack_from,
            vars: slack_from + slacks,
        }
    }

    /// Index of component `i` of `ξ_k`, `1 ≤ k ≤ N-1` ([`Form::States`]).
    fn xi(&self, k: usize, i: usize) -> usize {
        self.samples + (k - 1) * self.n + i
    }
}

impl WindowProblem<'_> {
    /// The output row `y/h` at offset `q` of sample `k` (`k ≤ N-1`).
    fn output(&self, eq: &Equilibrated, lay: &Layout, k: usize, q: usize) -> Vec<(usize, f64)> {
        if lay.form == Form::Inputs {
            let w = &self.maps.markov[q];
            return (0..=k)
                .map(|j| (j, w[k - j] * eq.y_scale))
                .filter(|(_, a)| *a != 0.0)
                .collect();
        }
        let (cy, d) = &eq.out[q];
        let mut e = Vec::with_capacity(lay.n + 1);
        if k > 0 {
            for i in 0..lay.n {
                if cy[i] != 0.0 {
                    e.push((lay.xi(k, i), cy[i]));
                }
            }
        }
        if *d != 0.0 {
            e.push((k, *d));
        }
        e
    }
}

/// Checks the solver's certificate `z` (for the rows normalized by `norms`) on the original
/// rows with the relaxed bounds, every variable below `slack_from` bounded by `bound(j)` for
/// any feasible point: returns its strength (`-margin / Σ|z_i b_i|`) when
/// `zᵀb + Σ_j |(Aᵀz)_j| M_j` is negative even after adding a bound on the rounding of its own
/// evaluation (`(k + 2) ε` times the sum of the absolute terms of each `k`-term sum). The
/// certificate's weights on the dynamics rows are large and cancel in `Aᵀz` (terms of 1e11
/// summing to 1e-6 on an order-9 plant), so the rounding bound, not a relative threshold, is
/// what decides.
fn certificate(
    rows: &[Row],
    z: &[f64],
    norms: &[f64],
    slack_from: usize,
    bound: impl Fn(usize) -> f64,
) -> Option<f64> {
    if z.len() != rows.len() || z.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let mut r = vec![0.0; slack_from];
    let mut r_abs = vec![0.0; slack_from];
    let mut terms = vec![0usize; slack_from];
    let mut zb = 0.0;
    let mut zb_abs = 0.0;
    let mut zb_terms = 0usize;
    for ((row, zi), norm) in rows.iter().zip(z).zip(norms) {
        let zi = match row.kind {
            Kind::Objective => continue, // a valid certificate has no weight on the epigraph
            Kind::Equality => zi / norm,
            Kind::Bound => zi.max(0.0) / norm,
        };
        if zi == 0.0 {
            continue;
        }
        zb += zi * row.relaxed;
        zb_abs += (zi * row.relaxed).abs();
        zb_terms += 1;
        for (j, a) in &row.entries {
            if *j < slack_from {
                r[*j] += zi * a;
                r_abs[*j] += (zi * a).abs();
                terms[*j] += 1;
            }
        }
    }
    let eps = f64::EPSILON;
    let rounding_b = (zb_terms + 2) as f64 * eps * zb_abs;
    let slack: f64 = (0..slack_from)
        .map(|j| (r[j].abs() + (terms[j] + 2) as f64 * eps * r_abs[j]) * bound(j))
        .sum();
    let margin = zb + rounding_b + slack * (1.0 + 4.0 * eps);
    (zb_abs > 0.0 && margin < 0.0).then(|| -margin / zb_abs)
}

/// The rows as Clarabel's `A`, `b` (tightened by `margin`) and cones, each row normalized by the
/// larger of its largest entry and its right-hand side (the solver's tolerances are relative to
/// those norms); also the normalizations.
#[allow(clippy::type_complexity)]
fn assemble(
    rows: &[Row],
    nv: usize,
    margin: f64,
) -> (CscMatrix<f64>, Vec<f64>, Vec<f64>, Vec<SupportedConeT<f64>>) {
    // `rows` holds the equalities first (the zero cone), then the inequalities
    let neq = rows.iter().filter(|r| r.kind == Kind::Equality).count();
    let mut b = Vec::with_capacity(rows.len());
    let mut norms = Vec::with_capacity(rows.len());
    let mut cols: Vec<Vec<(usize, f64)>> = vec![Vec::new(); nv];
    for (i, row) in rows.iter().enumerate() {
        let rhs = row.exact - margin * row.tighten;
        let amax = row.entries.iter().fold(0.0f64, |m, (_, a)| m.max(a.abs()));
        let norm = amax.max(rhs.abs()).max(f64::MIN_POSITIVE);
        for (j, a) in &row.entries {
            cols[*j].push((i, a / norm));
        }
        b.push(rhs / norm);
        norms.push(norm);
    }
    let a = csc_from_columns(&mut cols, rows.len(), nv);
    let mut cones: Vec<SupportedConeT<f64>> = Vec::new();
    if neq > 0 {
        cones.push(ZeroConeT(neq));
    }
    if rows.len() > neq {
        cones.push(NonnegativeConeT(rows.len() - neq));
    }
    (a, b, norms, cones)
}

/// A CSC matrix from per-column `(row, value)` lists.
fn csc_from_columns(cols: &mut [Vec<(usize, f64)>], m: usize, n: usize) -> CscMatrix<f64> {
    let mut colptr = Vec::with_capacity(n + 1);
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    colptr.push(0);
    for col in cols.iter_mut() {
        col.sort_by_key(|(i, _)| *i);
        for (i, v) in col.iter() {
            rowval.push(*i);
            nzval.push(*v);
        }
        colptr.push(rowval.len());
    }
    CscMatrix::new(m, n, colptr, rowval, nzval)
}
