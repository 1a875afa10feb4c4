//! One regeneration window as a linear or quadratic program in its **sample inputs**, and the
//! verdict on it: a verified solution, a verified proof of infeasibility, or neither.
//!
//! The window has `N` samples, starts from rest and must end on a given state `x_N` of the
//! design model (the balanced companion realization [`crate::lti::Ss::from_tf`], discretized
//! exactly by the ZOH). The variables are the inputs normalized by
//! the input bound, `v_k = u_k / u_s` with `u_s = max(|u_min|, |u_max|)`, so that every input
//! row of the program is `±v_k ≤ 1`-sized whatever the units of the plant.
//!
//! The end-state equality `R u = x_N`, with `R = [Φ^{N-1}Γ, …, ΦΓ, Γ]` the window's
//! reachability matrix, is written in the realization equilibrated from the window's
//! reachability Gramian `W = R Rᵀ = U S² Uᵀ`: in the coordinates `ξ = S⁻¹ Uᵀ x`, `W = I` and the
//! equality reads `Vᵀ v = S⁻¹ Uᵀ x_N / u_s` with `R = U S Vᵀ`, whose rows are orthonormal. Its
//! conditioning no longer depends on the units or on fast, irrelevant poles (the gantry's
//! current-loop pole at -1e4 rad/s made the 5 × 5 lifted input matrix of the frame-state
//! formulation reach a condition number of 9e13). The SVD is computed once per window and the
//! rounding it leaves in the end state is that of the state itself (`ε ‖R‖ ‖u‖`).
//!
//! The outputs on the samples and on the intersample grid are Toeplitz in `u` (the Markov
//! parameters of the ZOH model at each intersample offset), so every bound (4.4)/(5.4) on `y`
//! and `e = r - y` is a row of the program.
//!
//! **Verdicts.** A solution counts only after its end state is projected exactly onto the
//! equality and every bound holds within [`VERIFY_TOL`] (relative to the input bound or the
//! move). Infeasibility counts only when proven: a Farkas certificate `z` of the solver (`z ≥ 0`
//! on the inequalities), recomputed on our own rows with the *original* bounds relaxed by
//! [`VERIFY_TOL`], must satisfy `zᵀb + Σ_j |(Aᵀz)_j| M_j < 0`, `M_j` the input bound: then no
//! input within the bounds can exist, since for any such input `zᵀb ≥ (Aᵀz)ᵀv ≥ -Σ_j|(Aᵀz)_j| M_j`
//! (the residual of the certificate is accounted for, not assumed zero). Two a-priori arguments
//! need no solver: the least-norm input that reaches the end state already has an RMS above the
//! bound (`‖Vᵀ v‖₂ ≤ ‖v‖₂ ≤ √N ‖v‖∞`), or a constant row (the output at the window's first
//! sample is that of rest) violates its bound. A solver that stops for any other reason leaves
//! the window [`Verdict::Undecided`], with what happened: the next attempt (other bound margin,
//! other solver settings) is tried, and the caller never turns it into "infeasible".

use super::{Constraints, Objective};
use crate::ff::FfError;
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

/// How strongly (relative to the size of its terms) a certificate must prove infeasibility:
/// far above the rounding of its evaluation (about `N ε`).
const CERTIFICATE_STRENGTH: f64 = 1e-9;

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

    /// The state after one sample from `x` under `u`.
    pub(crate) fn next(&self, x: &DVector<f64>, u: f64) -> DVector<f64> {
        &self.phi * x + &self.gamma * u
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
    [
        (BOUND_MARGIN, first),
        (0.1 * BOUND_MARGIN, second),
        (0.0, third),
    ]
    .into_iter()
    .filter_map(|(m, s)| s.ok().map(|s| (m, s)))
    .collect()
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
        let target_zero = self.target.iter().all(|v| *v == 0.0);
        if u_s == 0.0 {
            return Ok(if target_zero {
                Verdict::Feasible(WindowSolution {
                    u: vec![0.0; n_s],
                    violation: 0.0,
                    reach_condition: f64::NAN,
                    attempt: 0,
                })
            } else {
                Verdict::Infeasible(
                    "the input bounds allow only u = 0, and the state to reach is not rest".into(),
                )
            });
        }
        let n = self.target.len();
        // the window's reachability matrix: column j is Φ^{N-1-j} Γ
        let r = DMatrix::from_fn(n, n_s, |i, j| self.maps.reach[n_s - 1 - j][i]);
        // first the diagonal of the Gramian (each state component scaled to a unit row, by a
        // power of two, exactly): the SVD's backward error is then relative to each
        // component's own reachable size, not to the largest one
        let row_scale: Vec<f64> = (0..n)
            .map(|i| {
                let norm = r.row(i).norm();
                if norm > 0.0 && norm.is_finite() {
                    2f64.powi(-(norm.log2().round() as i32))
                } else {
                    1.0
                }
            })
            .collect();
        let r = DMatrix::from_fn(n, n_s, |i, j| r[(i, j)] * row_scale[i]);
        let target =
            DVector::from_iterator(n, self.target.iter().zip(&row_scale).map(|(x, d)| x * d));
        let svd = r.svd(true, true);
        let (Some(uu), Some(vt)) = (svd.u.as_ref(), svd.v_t.as_ref()) else {
            return Ok(Verdict::Undecided(
                "the SVD of the window's reachability matrix failed".into(),
            ));
        };
        let sv = &svd.singular_values;
        let s_max = sv.iter().copied().fold(0.0, f64::max);
        let s_min = sv.iter().copied().fold(f64::INFINITY, f64::min);
        if !(s_min > 0.0 && s_max.is_finite()) || sv.len() < n {
            return Ok(Verdict::Undecided(format!(
                "the window of {n_s} samples cannot reach every state (its reachability matrix has rank below {n})"
            )));
        }
        let reach_condition = s_max / s_min;
        // the end state in the equilibrated coordinates, per unit of the input bound
        let xi = DVector::from_iterator(
            n,
            (0..n).map(|i| (uu.column(i).dot(&target)) / (sv[i] * u_s)),
        );
        let v_box = lo.abs().max(hi.abs()) / u_s; // = 1
        let least_rms = xi.norm() / (n_s as f64).sqrt();
        if least_rms > v_box * (1.0 + VERIFY_TOL) {
            return Ok(Verdict::Infeasible(format!(
                "the least-norm input that reaches the state at the window's end already has an RMS of {:.4e}, above the input bound {:.4e}",
                least_rms * u_s,
                u_s
            )));
        }
        let rows = match self.rows(&xi, vt, u_s, lo, hi) {
            Ok(rows) => rows,
            Err(proof) => return Ok(Verdict::Infeasible(proof)),
        };
        let slacks = match self.objective {
            Objective::E1 => n_s,
            Objective::Einf | Objective::Du => 1,
            Objective::E2 => 0,
        };
        let nv = n_s + slacks;
        let (p_upper, q) = self.objective_terms(nv, u_s);
        let mut what = Vec::new();
        for (attempt, (margin, settings)) in attempts().into_iter().enumerate() {
            let (a, b, norms, cones) = assemble(&rows, nv, margin);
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
                let mut v = DVector::from_column_slice(&sol.x[..n_s]);
                // project onto the end-state equality: v += V (ξ - Vᵀ v)
                let resid = &xi - vt * &v;
                v += vt.transpose() * &resid;
                let violation = worst_violation(&rows, v.as_slice());
                let eq_miss = (&xi - vt * &v).amax();
                if violation <= VERIFY_TOL && eq_miss <= 1e-10 * xi.amax().max(1.0) {
                    return Ok(Verdict::Feasible(WindowSolution {
                        u: v.iter().map(|x| x * u_s).collect(),
                        violation,
                        reach_condition,
                        attempt: attempt + 1,
                    }));
                }
                what.push(format!(
                    "attempt {}: {status:?} with a bound violated by {violation:.2e} (relative) after projection",
                    attempt + 1
                ));
                continue;
            }
            if matches!(
                status,
                SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible
            ) {
                match certificate(&rows, &sol.z, &norms, n_s, v_box * (1.0 + VERIFY_TOL)) {
                    Some(strength) => {
                        return Ok(Verdict::Infeasible(format!(
                            "a Farkas certificate of the solver, checked on the original bounds, proves that no input meets them (strength {strength:.1e})"
                        )));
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
        Ok(Verdict::Undecided(format!(
            "window of {n_s} samples (reachability condition {reach_condition:.2e}): {}",
            what.join("; ")
        )))
    }

    /// Every row of the program; `Err(proof)` when a constant row violates its bound.
    fn rows(
        &self,
        xi: &DVector<f64>,
        vt: &DMatrix<f64>,
        u_s: f64,
        lo: f64,
        hi: f64,
    ) -> Result<Vec<Row>, String> {
        let n_s = self.samples;
        let h = self.height;
        let c = self.constraints;
        let mut rows = Vec::new();
        // the end state (4.3)/(5.3), equilibrated: Vᵀ v = ξ
        for i in 0..vt.nrows() {
            rows.push(Row {
                entries: (0..n_s).map(|j| (j, vt[(i, j)])).collect(),
                exact: xi[i],
                relaxed: xi[i],
                tighten: 0.0,
                kind: Kind::Equality,
            });
        }
        // input bounds (4.4)/(5.4), in units of u_s
        for j in 0..n_s {
            for (sign, bound) in [(1.0, hi / u_s), (-1.0, -lo / u_s)] {
                rows.push(Row {
                    entries: vec![(j, sign)],
                    exact: bound,
                    relaxed: bound + VERIFY_TOL,
                    tighten: 1.0,
                    kind: Kind::Bound,
                });
            }
        }
        // output and error bounds on the samples and the intersample grid, in units of h:
        // y/h = Σ_j w_q[k-j] (u_s/h) v_j
        let any_output_bound =
            c.ymax.is_some() || c.ymin.is_some() || c.emax.is_some() || c.emin.is_some();
        let sub = self.maps.sub;
        for k in 0..n_s {
            for q in 0..sub {
                let needed = any_output_bound
                    || q == 0 && matches!(self.objective, Objective::Einf | Objective::E1);
                if !needed {
                    continue;
                }
                let t = self.t_from + (k as f64 + q as f64 / sub as f64) * self.ts;
                let r = self.reference.eval(t, 0) / h;
                let w = &self.maps.markov[q];
                let y: Vec<(usize, f64)> = (0..=k)
                    .map(|j| (j, w[k - j] * u_s / h))
                    .filter(|(_, a)| *a != 0.0)
                    .collect();
                // (bound, sign of y in the row, right-hand side):
                // y ≤ ymax ; -y ≤ -ymin ; e = r - y ≤ emax ⇔ -y ≤ emax - r ;
                // e ≥ emin ⇔ y ≤ r - emin
                let output_rows = [
                    (c.ymax, 1.0, c.ymax.map(|b| b / h)),
                    (c.ymin, -1.0, c.ymin.map(|b| -b / h)),
                    (c.emax, -1.0, c.emax.map(|b| b / h - r)),
                    (c.emin, 1.0, c.emin.map(|b| r - b / h)),
                ];
                for (_, sign, rhs) in output_rows {
                    let Some(rhs) = rhs else { continue };
                    let entries: Vec<(usize, f64)> =
                        y.iter().map(|(j, a)| (*j, sign * a)).collect();
                    if entries.is_empty() {
                        // the output of rest: a constant row
                        if rhs + VERIFY_TOL < 0.0 {
                            return Err(format!(
                                "at t = {t:.6} s the output is that of rest (0), which violates a bound on y or e"
                            ));
                        }
                        continue;
                    }
                    rows.push(Row {
                        entries,
                        exact: rhs,
                        relaxed: rhs + VERIFY_TOL,
                        tighten: 1.0,
                        kind: Kind::Bound,
                    });
                }
                // the objective's epigraph on the samples: |r - y| ≤ s (units of h)
                if q == 0 && matches!(self.objective, Objective::Einf | Objective::E1) {
                    let slack = if self.objective == Objective::E1 {
                        n_s + k
                    } else {
                        n_s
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
            // |Δu| ≤ s (units of u_s), including the steps into and out of the window
            let before = self.u_before / u_s;
            let after = self.u_after / u_s;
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
                    e.push((n_s, -1.0));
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
        Ok(rows)
    }

    /// `(P upper triangle, q)` of the objective over `nv` variables.
    fn objective_terms(&self, nv: usize, u_s: f64) -> (CscMatrix<f64>, Vec<f64>) {
        let n_s = self.samples;
        let mut q = vec![0.0; nv];
        match self.objective {
            Objective::E1 => q[n_s..].iter_mut().for_each(|v| *v = 1.0 / n_s as f64),
            Objective::Einf | Objective::Du => q[n_s] = 1.0,
            Objective::E2 => {
                // Σ_k ((r_k - y_k)/h)² = vᵀ YᵀY v - 2 (Yᵀ r)ᵀ v + const
                let h = self.height;
                let w = &self.maps.markov[0];
                let y = DMatrix::from_fn(
                    n_s,
                    n_s,
                    |k, j| {
                        if j <= k { w[k - j] * u_s / h } else { 0.0 }
                    },
                );
                let r = DVector::from_iterator(
                    n_s,
                    (0..n_s).map(|k| self.reference.eval(self.t_from + k as f64 * self.ts, 0) / h),
                );
                let yty = y.transpose() * &y * 2.0;
                let ytr = y.transpose() * r * 2.0;
                for (qj, v) in q.iter_mut().zip(ytr.iter()) {
                    *qj = -v;
                }
                return (dense_upper_to_csc(&yty, nv), q);
            }
        }
        (CscMatrix::zeros((nv, nv)), q)
    }
}

/// The largest violation of the original bounds by `v` (relative units).
fn worst_violation(rows: &[Row], v: &[f64]) -> f64 {
    rows.iter()
        .filter(|r| r.kind == Kind::Bound)
        .map(|r| {
            let lhs: f64 = r.entries.iter().map(|(j, a)| a * v[*j]).sum();
            (lhs - r.exact).max(0.0)
        })
        .fold(0.0, f64::max)
}

/// Checks the solver's certificate `z` (for the rows normalized by `norms`) on the original
/// rows with the relaxed bounds: returns its strength when `zᵀb + Σ_j |(Aᵀz)_j| M < 0`.
fn certificate(rows: &[Row], z: &[f64], norms: &[f64], n_s: usize, m_box: f64) -> Option<f64> {
    if z.len() != rows.len() || z.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let mut r = vec![0.0; n_s];
    let mut r_abs = vec![0.0; n_s];
    let mut zb = 0.0;
    let mut zb_abs = 0.0;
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
        for (j, a) in &row.entries {
            if *j < n_s {
                r[*j] += zi * a;
                r_abs[*j] += (zi * a).abs();
            }
        }
    }
    let slack: f64 = r.iter().map(|v| v.abs() * m_box).sum();
    let size = zb_abs + r_abs.iter().map(|v| v * m_box).sum::<f64>();
    let margin = zb + slack;
    (size > 0.0 && margin < -CERTIFICATE_STRENGTH * size).then(|| -margin / size)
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
    let mut colptr = Vec::with_capacity(nv + 1);
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    colptr.push(0);
    for col in &mut cols {
        col.sort_by_key(|(i, _)| *i);
        for (i, v) in col.iter() {
            rowval.push(*i);
            nzval.push(*v);
        }
        colptr.push(rowval.len());
    }
    let a = CscMatrix::new(rows.len(), nv, colptr, rowval, nzval);
    let mut cones: Vec<SupportedConeT<f64>> = Vec::new();
    if neq > 0 {
        cones.push(ZeroConeT(neq));
    }
    if rows.len() > neq {
        cones.push(NonnegativeConeT(rows.len() - neq));
    }
    (a, b, norms, cones)
}

/// The upper triangle of a dense symmetric `m × m` block as an `nv × nv` CSC matrix.
fn dense_upper_to_csc(m: &DMatrix<f64>, nv: usize) -> CscMatrix<f64> {
    let mut colptr = vec![0usize];
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    for j in 0..nv {
        if j < m.ncols() {
            for i in 0..=j {
                let v = m[(i, j)];
                if v != 0.0 {
                    rowval.push(i);
                    nzval.push(v);
                }
            }
        }
        colptr.push(rowval.len());
    }
    CscMatrix::new(nv, nv, colptr, rowval, nzval)
}
