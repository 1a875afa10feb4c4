//! Optimal regeneration of the state trajectory under constraints: minimum-time preactuation
//! (Chapter 4, `mintime`) and no preactuation at all (Chapter 5, `optmrff`).
//!
//! On a window of whole frames (`[-t_pa, 0]` for mintime (4.1), `[0, t_traj]` for optmrff
//! (5.1)) the trajectory is regenerated from rest to PPTC's state at the window's end (4.3)/(5.3);
//! outside the window PPTC's own inputs are kept, so the tracking is exact after it. The state to
//! reach is the one PPTC's own table brings the window's realization to (PPTC truncates its
//! preactuation at 1e-12 of the move), so the regeneration works whichever lift PPTC goes
//! through (the balanced CCF, or the modal one where the CCF lift is singular), and the window's
//! departure from PPTC's trajectory is checked at the frames after it on the design model (to
//! 1e-9 of the move) before the result is returned.
//!
//! **What the check measures.** After the window the inputs are PPTC's, so the design model's
//! state minus PPTC's obeys `δ_{k+1} = Φ δ_k + Γ δu_k` from the window's miss of the end state
//! (4.3)/(5.3), `δu` the correction of the first frame after it: that deviation is propagated
//! alone and its output at the frames must stay within 1e-9 of the move (or of the output's
//! swing). Its rounding is relative to the deviation (1e-12 to 1e-16 of the move measured).
//! The frame error against the reference, `r - y`, is not what the window controls: it is
//! PPTC's own (checked by PPTC on its lifted design model), and where PPTC's inputs are 1e6-1e7
//! times the steady input, stepping the table sample by sample rounds it to 1e-9 of the move
//! with or without a window. Measured on two stage-like plants of issue 24 (ζ 0.005-0.09 modes
//! at 10-124 rad/s, three of them at 31.6 rad/s, a 17th-degree step at 400 µs): PPTC's table
//! alone, stepped on the window's realization, misses the frames of its table by 1.8e-9 and
//! 4.0e-9 of the move, and the four frames after it by up to 6.5e-9 and 6.0e-9 (the same table
//! on the same realization evaluated at 50 digits: 5.0e-9 and 5.6e-9; stepped on a cascade of
//! second-order sections 5.4e-9 and 5.2e-9, on the balanced CCF 4.7e-9 and 1.3e-8), where
//! mintime's window departs from PPTC's trajectory by 0 (no window is needed) and 5e-13.
//! Checked against `r`, the window was refused as "missing PPTC's state" for PPTC's frame
//! error; both figures are in the notes. One floor is left to the window itself: its inputs
//! are doubles, so their representation leaves the output at the window's end undetermined by
//! `ε Σ_j |c Φ^{N-1-j} Γ u_j|`, and where that is larger than 1e-9 of the move (or swing) it
//! is the bound (optmrff on two integrators and four modes of 40-91 rad/s, inputs of 8.5e15 for
//! an output swing of 5.4e-3: floor 4.6e-9 of the swing, departure 1.1e-9).
//!
//! **The variables are the window's sample inputs**, normalized by the input bound, with the
//! end-state equality written in the coordinates equilibrated from the window's reachability
//! Gramian (the source of `optimal/window.rs` explains the program). Through the multirate
//! feedforward (4.8)/(4.12) the frame states and the sample inputs determine each other one to
//! one (the lifted input matrix is invertible), so this is the same set of regenerated
//! trajectories as the dissertation's free state trajectory, without its conditioning: the
//! outputs on the samples and on the intersample grid are linear in the inputs, and every
//! objective of (4.2)/(4.5) and (5.2)/(5.5) is an LP or QP (`‖e‖₁`, `‖e‖∞`, `‖u̇‖∞` through
//! slack variables, `‖e‖₂` as a QP), solved by Clarabel.
//!
//! Why not the earlier formulations (measured on `gantry:lm=0.3` at 400 µs, whose current-loop
//! pole at -1e4 rad/s gives the balanced 5 × 5 lifted input matrix a condition number of 9e13):
//!
//! - **Frame states as variables** (balanced CCF): each input row is a row of `B̃⁻¹`, so the
//!   input bounds were rows of size 1e13 in the variables; the solver stopped short, and the
//!   failure was read as infeasibility. `mintime` reported 17 frames where 8 are feasible (the
//!   least peak input in 8 frames is 5.83e-6 against the bound 1.09e-5), and `optmrff` reported
//!   "infeasible" for every bound up to 1.5e-4 where a peak of 9.05e-6 suffices. With the
//!   sample inputs as variables both are right (tested against a plain LP on a modal
//!   realization solved by a simplex method).
//! - **The dissertation's B-spline** (Sections 4.3.2, 5.3.2: `x̃1` a spline of high degree):
//!   it restricts the trajectories to a subspace, so its minimal preactuation is at best the
//!   one found here, and its inputs are `n`-th differences of spline coefficients over
//!   milliseconds (four digits cancel). It is not offered: a deviation from the text, on purpose.
//!
//! **Verdicts.** A feasible window is one whose solution meets every bound within
//! [`VERIFY_TOL`] after its end state is projected onto the equality. "Infeasible" is only
//! reported when proven: by the solver's Farkas certificate checked on the original bounds, or
//! by an argument that needs no solver (the fixed input after the window, PPTC's, already
//! exceeds a bound; the least-norm input that reaches the end state already has an RMS above
//! the bound; the rest before the window violates a bound). Anything else is an internal error
//! ([`FfError::Internal`]) naming what the solver did, never an infeasibility.
//!
//! **Minimum time (4.2.4).** Feasibility is monotone in the window length (an input that works
//! on `k` frames works on `k + 1`, preceded by a frame of rest) and in the bounds. The search
//! doubles the window from one frame until it is feasible, then bisects between the longest
//! proven-infeasible and the shortest feasible window: the answer is exact at frame resolution,
//! with one frame less proven infeasible.
//!
//! The input bounds hold on the whole table (window and fixed part); the output and error
//! bounds on every sample and on the 20-point intersample grid of the window, and on the fixed
//! part where a violation there is a proof of infeasibility. A one-sided input bound is
//! mirrored (`umax` alone means `|u| ≤ umax`); with none, the default is PPTC's peak input
//! (mintime) or ZPETC's (optmrff, Section 5.4).

mod window;

pub use window::{BOUND_MARGIN, VERIFY_TOL};
use window::{Verdict, WindowMaps, WindowProblem, WindowSolution};

pub use super::constraints::{Constraints, Objective};
use super::error::FfError;
use super::feedforward::{Diagnostics, Feedforward};
use super::method::Method;
use super::problem::Problem;
use crate::lti::LtiError;
use nalgebra::DVector;

/// Intersample points per sample in the constraints.
pub const CONSTRAINT_SUBSTEPS: usize = crate::lti::sim::DEFAULT_SUBSTEPS;

/// The largest departure of the design model's output from PPTC's at the frames after the
/// window, relative to the move (or to the output's swing where that is larger), before the
/// regeneration counts as failed: the window's miss of PPTC's state (4.3)/(5.3) propagated
/// alone (see the module documentation; measured 1e-16 to 1e-11, PPTC's truncation is 1e-12),
/// or the rounding floor of the window's inputs where that is larger.
const FRAME_CHECK: f64 = 1e-9;

/// PPTC's design (whichever lift it goes through), whose table outside the window is kept,
/// and the window's realization.
struct Setup {
    pptc: Feedforward,
    maps: WindowMaps,
    /// Samples per frame.
    n: usize,
    /// Frame period.
    tr: f64,
}

fn setup(p: &Problem, what: &'static str) -> Result<Setup, FfError> {
    let tf = p.tf();
    if !tf.is_strictly_proper() {
        return Err(FfError::Lti(LtiError::NotStrictlyProper { what }));
    }
    if p.reference().start() < 0.0 {
        return Err(FfError::InvalidArgument(format!(
            "{what} regenerates the trajectory around t = 0: the motion must start at t ≥ 0"
        )));
    }
    let pptc = super::pptc::design(
        &p.clone().with_preactuation(None)?,
        super::pptc::Kind::Infinite,
    )?;
    let maps = window_realization(p)?;
    let n = pptc.frame_samples;
    Ok(Setup {
        pptc,
        maps,
        n,
        tr: n as f64 * p.ts(),
    })
}

/// The window's realization: the cascade of the plant's real factors
/// ([`crate::lti::cascade`]), whose output is the last section's and does not cancel, so that
/// the window's departure from PPTC's state is measured to rounding of the output itself (on
/// the block-modal realization the simulator runs, the output sums the blocks' terms, up to
/// 1e6 times the output where the relative degree is high, and the departure of a window that
/// meets PPTC's state to rounding measured 2.2e-9 of the move); the plant's own
/// ([`crate::plants::Plant::realization`]) where there is no cascade.
fn window_realization(p: &Problem) -> Result<WindowMaps, FfError> {
    let ss = match crate::lti::cascade::Cascade::new(
        p.plant().zpk(),
        crate::lti::cascade::SectionOrder::SlowestFirst,
    ) {
        Ok(c) => c.ss,
        Err(_) => p.plant().realization()?,
    };
    Ok(WindowMaps::new(
        ss.a(),
        ss.b(),
        ss.c(),
        p.ts(),
        CONSTRAINT_SUBSTEPS,
    ))
}

/// The bounds with both input bounds set: as given, a one-sided bound mirrored, or `±peak`
/// where none is given (`peak` is then called; the second value says so).
/// How far beyond the problem's own scale (PPTC's peak input, the move's height) a bound may
/// lie: the regenerated window's inputs reach the bound, and the state after it is then
/// computed with a rounding of 1e-16 of the bound, which beyond 1e12 of the scale exceeds
/// 1e-4 of the move (mintime at `--umax 1e50` on stage-case8 missed PPTC's state by 2e15).
pub const MAX_BOUND_RATIO: f64 = 1e12;

/// Refuses bounds more than [`MAX_BOUND_RATIO`] beyond the scale of what they bound (`u` by
/// PPTC's peak input `u_scale`, `y` and `e` by the move's height `y_scale`): a bad input, named,
/// not a numerical failure of the regeneration.
fn check_bound_scale(c: &Constraints, u_scale: f64, y_scale: f64) -> Result<(), FfError> {
    for (name, v, scale, of) in [
        ("umin", c.umin, u_scale, "PPTC's peak input"),
        ("umax", c.umax, u_scale, "PPTC's peak input"),
        ("ymin", c.ymin, y_scale, "the move"),
        ("ymax", c.ymax, y_scale, "the move"),
        ("emin", c.emin, y_scale, "the move"),
        ("emax", c.emax, y_scale, "the move"),
    ] {
        if let Some(v) = v
            && scale > 0.0
            && v.abs() > MAX_BOUND_RATIO * scale
        {
            return Err(crate::setting::SettingError::new(
                name,
                crate::setting::key(name)
                    + format!(
                        " = {v:e} is {:.1e} times {of} ({scale:.4e}): a regeneration with inputs or outputs that large cannot keep the move's digits in double precision; give a bound within {MAX_BOUND_RATIO:e} of it",
                        v.abs() / scale
                    ),
            )
            .into());
        }
    }
    Ok(())
}

fn input_bounded(
    c: &Constraints,
    peak: impl FnOnce() -> Result<f64, FfError>,
) -> Result<(Constraints, bool), FfError> {
    let (umin, umax, defaulted) = match (c.umin, c.umax) {
        (Some(lo), Some(hi)) => (lo, hi, false),
        (None, Some(hi)) => (-hi.abs(), hi, false),
        (Some(lo), None) => (lo, lo.abs(), false),
        (None, None) => {
            let p = peak()?;
            (-p, p, true)
        }
    };
    let out = Constraints {
        umin: Some(umin),
        umax: Some(umax),
        ..*c
    };
    out.validate()?;
    Ok((out, defaulted))
}

/// The value of `values` (with its index) that lies farthest outside `[lo - tol, hi + tol]`:
/// the one that breaks a bound, not the one of the largest magnitude (with bounds [-1, 10] the
/// inputs {-2, 5} break it at -2); `None` where every value is within.
fn worst_violation(
    values: impl Iterator<Item = f64>,
    lo: f64,
    hi: f64,
    tol: f64,
) -> Option<(usize, f64)> {
    values
        .enumerate()
        .map(|(k, v)| (k, v, (lo - v).max(v - hi)))
        .filter(|(_, _, by)| *by > tol)
        .max_by(|a, b| a.2.total_cmp(&b.2))
        .map(|(k, v, _)| (k, v))
}

fn peak_input(ff: &Feedforward) -> f64 {
    ff.u.iter().fold(0.0f64, |m, v| m.max(v.abs()))
}

/// The fixed part from sample `k_from` (the window's end) on: PPTC's inputs and nominal
/// output there, and the state PPTC's table has brought the window's realization to.
struct Fixed {
    k_from: i64,
    u: Vec<f64>,
    y: Vec<f64>,
    x_start: DVector<f64>,
}

fn fixed_after(s: &Setup, k_from: i64) -> Fixed {
    let ff = &s.pptc;
    let at = (k_from - ff.k0).max(0) as usize;
    let mut x = DVector::zeros(s.maps.order());
    for k in 0..at {
        x = s.maps.next(&x, ff.u.get(k).copied().unwrap_or(ff.u_final));
    }
    let from = at.min(ff.u.len());
    Fixed {
        k_from,
        u: ff.u[from..].to_vec(),
        y: ff.y_nominal[from..].to_vec(),
        x_start: x,
    }
}

/// The scale of outputs and errors: the move (never zero).
fn height(p: &Problem) -> f64 {
    p.move_height().max(f64::MIN_POSITIVE)
}

/// The a-priori arguments (no solver): the rest before the window and the fixed part after it
/// must meet the bounds, or no regeneration can. `what` names the method.
fn check_rest_and_fixed(
    p: &Problem,
    s: &Setup,
    c: &Constraints,
    fixed: &Fixed,
    what: &str,
) -> Result<(), FfError> {
    let (lo, hi) = (
        c.umin.unwrap_or(f64::NEG_INFINITY),
        c.umax.unwrap_or(f64::INFINITY),
    );
    let u_s = lo.abs().max(hi.abs());
    let h = height(p);
    let tol_u = VERIFY_TOL * u_s;
    let tol_y = VERIFY_TOL * h;
    let outside = |v: f64, lo: Option<f64>, hi: Option<f64>, tol: f64| {
        lo.is_some_and(|lo| v < lo - tol) || hi.is_some_and(|hi| v > hi + tol)
    };
    if outside(0.0, c.umin, c.umax, tol_u)
        || outside(0.0, c.ymin, c.ymax, tol_y)
        || outside(0.0, c.emin, c.emax, tol_y)
    {
        return Err(FfError::Infeasible(format!(
            "{what}: the plant rests (u = 0, y = 0, e = 0) before the window, and the bounds exclude rest"
        )));
    }
    let t0 = fixed.k_from as f64 * p.ts();
    let u_final = s.pptc.u_final;
    if let Some((k, v)) = worst_violation(fixed.u.iter().chain([&u_final]).copied(), lo, hi, tol_u)
    {
        return Err(FfError::Infeasible(format!(
            "{what}: the input after the window (PPTC's, from t = {t0:.6} s on) reaches {v:.4e} at t = {:.6} s, outside the input bounds [{lo:.4e}, {hi:.4e}]: no regeneration of the window can change it",
            t0 + k as f64 * p.ts()
        )));
    }
    if c.ymin.is_none() && c.ymax.is_none() && c.emin.is_none() && c.emax.is_none() {
        return Ok(());
    }
    // the design model from PPTC's state at the window's end, on the samples and the grid
    let sub = s.maps.substeps();
    let mut x = fixed.x_start.clone();
    for (k, uk) in fixed.u.iter().enumerate() {
        let (ys, next) = s.maps.step(&x, *uk);
        for (q, y) in ys.iter().enumerate() {
            let t = t0 + (k as f64 + q as f64 / sub as f64) * p.ts();
            let e = p.reference().eval(t, 0) - y;
            if outside(*y, c.ymin, c.ymax, tol_y) || outside(e, c.emin, c.emax, tol_y) {
                return Err(FfError::Infeasible(format!(
                    "{what}: after the window the output is fixed (PPTC's), and at t = {t:.6} s it is {y:.4e} (error {e:.4e}), outside the bounds on y or e"
                )));
            }
        }
        x = next;
    }
    let r_end = p.reference().final_value();
    if outside(r_end, c.ymin, c.ymax, tol_y) {
        return Err(FfError::Infeasible(format!(
            "{what}: the move ends at {r_end:.4e}, outside the output bounds"
        )));
    }
    Ok(())
}

/// The verdict on the window of `frames` frames that ends where `fixed` begins.
fn window_verdict(
    p: &Problem,
    s: &mut Setup,
    c: &Constraints,
    fixed: &Fixed,
    frames: usize,
) -> Result<Verdict, FfError> {
    let target = &fixed.x_start;
    if frames == 0 {
        // no window: feasible exactly when the state to reach is rest
        return Ok(if target.iter().all(|v| *v == 0.0) {
            Verdict::Feasible(WindowSolution {
                u: Vec::new(),
                violation: 0.0,
                reach_condition: f64::NAN,
                attempt: 0,
                formulation: "none (no window)",
            })
        } else {
            Verdict::Infeasible(
                "the state to reach is not rest, and no window leaves no time to reach it".into(),
            )
        });
    }
    let samples = frames * s.n;
    s.maps.grow(samples);
    WindowProblem {
        maps: &s.maps,
        reference: p.reference(),
        t_from: (fixed.k_from - samples as i64) as f64 * p.ts(),
        ts: p.ts(),
        samples,
        target,
        u_before: 0.0,
        u_after: fixed.u.first().copied().unwrap_or(s.pptc.u_final),
        constraints: c,
        objective: p.objective(),
        height: height(p),
    }
    .solve()
}

/// The feedforward: rest, the regenerated window's inputs, then PPTC's; the window's departure
/// from PPTC's trajectory checked on the design model at every frame after it (and four frames
/// past PPTC's table).
fn assemble(
    p: &Problem,
    s: &Setup,
    method: Method,
    window: &WindowSolution,
    fixed: &Fixed,
    notes: Vec<String>,
) -> Result<Feedforward, FfError> {
    let n = s.n;
    let k0 = fixed.k_from - window.u.len() as i64;
    let mut u = window.u.clone();
    u.extend_from_slice(&fixed.u);
    // the window meets PPTC's state to rounding, which the equilibration amplifies up to the
    // window's reachability condition number (1e-9 of a state component at 1e8): the first
    // frame after it takes the remaining deviation back by its minimum-norm correction (of the
    // size of that rounding, far inside the bounds' margin), as PPTC's error feedback does
    let mut x = DVector::zeros(s.maps.order());
    for uk in &window.u {
        x = s.maps.next(&x, *uk);
    }
    let dx = &x - &fixed.x_start;
    let mut correction = Vec::new();
    if fixed.u.len() >= n
        && dx.amax() > 0.0
        && let Some(du) = s.maps.frame_correction(&dx, n)
    {
        for (v, d) in u[window.u.len()..window.u.len() + n].iter_mut().zip(&du) {
            *v += d;
        }
        correction = du;
    }
    // the design model over the whole table: its output in the window, and its frames after
    let mut x = DVector::zeros(s.maps.order());
    let mut y_model = Vec::with_capacity(u.len());
    for uk in &u {
        y_model.push(s.maps.output(&x));
        x = s.maps.next(&x, *uk);
    }
    // relative to the move, or to the output's own swing where the preactuation makes that
    // larger (double precision is relative to it), as PPTC's own frame check; the inputs after
    // the window are PPTC's, accurate relative to PPTC's swing
    let h = y_model
        .iter()
        .chain(&s.pptc.y_nominal)
        .fold(
            height(p),
            |m, v| if v.is_finite() { m.max(v.abs()) } else { m },
        );
    let r_at = |k: i64| p.reference().eval(k as f64 * p.ts(), 0);
    // the window's own miss: after it the inputs are PPTC's (plus the correction), so the design
    // model's state minus PPTC's obeys `δ_{k+1} = Φ δ_k + Γ δu_k` from `δ = dx` at the window's
    // end. Propagated alone, its output at the frames is exact to rounding relative to the
    // deviation itself; the difference of two outputs of the move is not: where PPTC's inputs
    // are 1e6-1e7 times the steady input (a fast move on modes of 10-80 rad/s), stepping the
    // whole table rounds its frame outputs by 1e-9 of the move (measured against an exact
    // evaluation at 50 digits), with or without a window
    let span = fixed.u.len() + 4 * n;
    let mut d = dx.clone();
    let mut miss = 0.0f64;
    for i in 0..span {
        if i % n == 0 {
            miss = nan_max(miss, s.maps.output(&d).abs());
        }
        d = s.maps.next(&d, correction.get(i).copied().unwrap_or(0.0));
    }
    // the window's inputs are doubles: their representation alone leaves its output at the
    // window's end undetermined by ε Σ_j |c Φ^{N-1-j} Γ u_j| (the sum of the inputs' terms),
    // which no table reaches below; where the move's inputs are 1e15 times the output's units
    // (two integrators, modes of 40-90 rad/s) that is 4.6e-9 of the move and the departure
    // measured is 1.1e-9
    let floor = f64::EPSILON * s.maps.output_terms(&window.u);
    let allowed = (FRAME_CHECK * h).max(floor);
    if miss.is_nan() || miss > allowed || y_model.iter().any(|y| !y.is_finite()) {
        return Err(FfError::Internal(format!(
            "{}: the regenerated window misses PPTC's state: the design model's output at the frames after it departs from PPTC's by {miss:.3e} ({:.1e} of the move or the output's swing; the rounding floor of the window's inputs is {:.1e} of it)",
            method.name(),
            miss / h,
            floor / h
        )));
    }
    // what is left of the frame error after the window is PPTC's own (its check, on its design
    // model, is PPTC's promise): both on the stepped design model, for the notes
    let frame_error = |y: &[f64], k_first: i64| {
        y.iter()
            .enumerate()
            .map(|(i, y)| (k_first + i as i64, y))
            .filter(|(k, _)| *k >= fixed.k_from && (k - fixed.k_from) % n as i64 == 0)
            .map(|(k, y)| (r_at(k) - y).abs())
            .fold(0.0, nan_max)
    };
    let worst = frame_error(&y_model, k0);
    let pptc_worst = {
        let mut x = DVector::zeros(s.maps.order());
        let mut y = Vec::with_capacity(s.pptc.u.len());
        for uk in &s.pptc.u {
            y.push(s.maps.output(&x));
            x = s.maps.next(&x, *uk);
        }
        frame_error(&y, s.pptc.k0)
    };
    let mut notes = notes;
    notes.push(format!(
        "the frames after the window on the design model: error {:.1e} of the move or the output's swing, PPTC's own table {:.1e}; the window's departure from PPTC's trajectory {:.1e} (its inputs' rounding floor {:.1e})",
        worst / h,
        pptc_worst / h,
        miss / h,
        floor / h
    ));
    let mut y_nominal = y_model[..window.u.len()].to_vec();
    y_nominal.extend_from_slice(&fixed.y);
    let diagnostics = Diagnostics {
        lifted_condition_number: s.pptc.lifted_condition_number,
        lifted_condition_number_balanced: s.pptc.lifted_condition_number_balanced,
        ..Diagnostics::frames(n, (-k0).max(0) as f64 * p.ts(), s.pptc.preview_samples)
            .with_notes(notes)
    };
    Feedforward::new(
        method,
        p.ts(),
        k0,
        u,
        s.pptc.u_final,
        y_nominal,
        diagnostics,
    )
}

/// The larger of two values, NaN if either is (`f64::max` would skip a NaN).
fn nan_max(m: f64, v: f64) -> f64 {
    if m.is_nan() || v.is_nan() {
        f64::NAN
    } else {
        m.max(v)
    }
}

/// The note on what was computed.
fn formulation_note(p: &Problem, sol: &WindowSolution) -> String {
    format!(
        "objective {:?} over the {} sample inputs of the window (normalized by the input bound), from rest to the state PPTC's table reaches at the window's end, equilibrated by the window's reachability Gramian (condition number {:.2e} with its diagonal scaled to one); bounds on u on the samples, on y and e also on the {}-point intersample grid, verified on the solution (worst {:.1e} relative; {}, attempt {})",
        p.objective(),
        sol.u.len(),
        sol.reach_condition,
        CONSTRAINT_SUBSTEPS,
        sol.violation,
        sol.formulation,
        sol.attempt
    )
}

fn bounds_text(c: &Constraints, defaulted: Option<&str>) -> String {
    format!(
        "u from {:.4e} to {:.4e}{}",
        c.umin.unwrap_or(f64::NEG_INFINITY),
        c.umax.unwrap_or(f64::INFINITY),
        defaulted.map_or(String::new(), |d| format!(" ({d} by default)"))
    )
}

/// Minimum-time preactuation PPTC (Chapter 4): with a given preactuation the regeneration on
/// that many frames, else the search (4.2.4) for the shortest feasible window, with one frame
/// less proven infeasible (both stated in the notes).
pub fn design_mintime(p: &Problem) -> Result<Feedforward, FfError> {
    let mut s = setup(p, "mintime")?;
    // without an input bound the shortest preactuation is a single frame with huge inputs: the
    // default input bound is PPTC's own peak input
    check_bound_scale(p.constraints(), peak_input(&s.pptc), p.move_height())?;
    let (c, defaulted) = input_bounded(p.constraints(), || Ok(peak_input(&s.pptc)))?;
    let default_name = defaulted.then_some("PPTC's peak input");
    let fixed = fixed_after(&s, 0);
    check_rest_and_fixed(p, &s, &c, &fixed, "mintime")?;
    let pptc_frames = (s.pptc.preactuation_time / s.tr).round() as usize;
    let tr = s.tr;
    let mut verdict = |frames: usize| window_verdict(p, &mut s, &c, &fixed, frames);
    let undecided = |frames: usize, what: String| {
        FfError::Internal(format!(
            "mintime: the solver could neither verify a solution nor prove infeasibility with {frames} frames ({:.6} s) of preactuation: {what}",
            frames as f64 * tr
        ))
    };
    let mut notes = Vec::new();
    let (frames, sol) = match p.preactuation() {
        Some(t) => {
            let frames = (t / tr).round().max(0.0) as usize;
            match verdict(frames)? {
                Verdict::Feasible(sol) => (frames, sol),
                Verdict::Infeasible(why) => {
                    return Err(FfError::Infeasible(format!(
                        "no trajectory meets the constraints ({}) with {frames} frames ({:.6} s) of preactuation: {why}",
                        bounds_text(&c, default_name),
                        frames as f64 * s.tr
                    )));
                }
                Verdict::Undecided(what) => return Err(undecided(frames, what)),
            }
        }
        None => {
            let cap = (2 * pptc_frames).max(16);
            // the longest window proven infeasible, with its proof
            let mut lo: Option<(usize, String)> = None;
            let mut hi: Option<(usize, WindowSolution)> = None;
            let mut open: Vec<(usize, String)> = Vec::new();
            let mut k = 0;
            loop {
                match verdict(k)? {
                    Verdict::Feasible(sol) => {
                        hi = Some((k, sol));
                        break;
                    }
                    Verdict::Infeasible(why) => lo = Some((k, why)),
                    Verdict::Undecided(what) => open.push((k, what)),
                }
                if k >= cap {
                    break;
                }
                k = (2 * k).clamp(1, cap);
            }
            let Some((mut hi_k, mut hi_sol)) = hi else {
                if let Some((k, what)) = open
                    .into_iter()
                    .find(|(k, _)| lo.as_ref().is_none_or(|(l, _)| k > l))
                {
                    return Err(undecided(k, what));
                }
                let (k, why) = lo.expect("the loop decided every window");
                return Err(FfError::Infeasible(format!(
                    "no trajectory meets the constraints ({}) with up to {k} frames ({:.4} s) of preactuation (PPTC's own is {pptc_frames} frames): {why}",
                    bounds_text(&c, default_name),
                    k as f64 * s.tr
                )));
            };
            let mut lo_k = lo.as_ref().map(|(k, _)| *k);
            let mut lo_why = lo.map(|(_, w)| w);
            // bisection between the longest proven-infeasible and the shortest feasible window
            // (monotone), skipping windows the solver could not decide
            loop {
                let from = lo_k.map_or(0, |l| l + 1);
                if from >= hi_k {
                    break;
                }
                let mid = (from + hi_k - 1) / 2;
                let candidates = (from..hi_k).filter(|k| open.iter().all(|(o, _)| o != k));
                let Some(mid) = candidates.min_by_key(|k| k.abs_diff(mid)) else {
                    let (k, what) = open
                        .into_iter()
                        .find(|(k, _)| (from..hi_k).contains(k))
                        .expect("an undecided window in the interval");
                    return Err(undecided(k, what));
                };
                match verdict(mid)? {
                    Verdict::Feasible(sol) => {
                        hi_k = mid;
                        hi_sol = sol;
                    }
                    Verdict::Infeasible(why) => {
                        lo_k = Some(mid);
                        lo_why = Some(why);
                    }
                    Verdict::Undecided(what) => open.push((mid, what)),
                }
            }
            match (lo_k, lo_why) {
                (Some(l), Some(why)) => notes.push(format!(
                    "minimal preactuation {hi_k} frames ({:.6} s); {l} frames ({:.6} s) is infeasible: {why}",
                    hi_k as f64 * s.tr,
                    l as f64 * s.tr
                )),
                _ => notes.push(format!(
                    "minimal preactuation {hi_k} frames ({:.6} s): the state at t = 0 is rest",
                    hi_k as f64 * s.tr
                )),
            }
            (hi_k, hi_sol)
        }
    };
    let _ = frames;
    notes.push(formulation_note(p, &sol));
    notes.push(bounds_text(&c, default_name));
    assemble(p, &s, Method::Mintime, &sol, &fixed, notes)
}

/// Optimal regeneration without preactuation (Chapter 5): the trajectory on `[0, t_traj]`
/// (whole frames) regenerated from rest under the constraints, PPTC's after it.
pub fn design_optmrff(p: &Problem) -> Result<Feedforward, FfError> {
    let mut s = setup(p, "optmrff")?;
    // default input bound, where none is given: the peak input of ZPETC (Section 5.4)
    check_bound_scale(p.constraints(), peak_input(&s.pptc), p.move_height())?;
    let (c, defaulted) = input_bounded(p.constraints(), || {
        Ok(peak_input(&super::single_rate::design(Method::Zpetc, p)?))
    })?;
    let default_name = defaulted.then_some("ZPETC's peak input");
    let frames = ((p.reference().end() / s.tr) - 1e-9).ceil().max(1.0) as usize;
    let t_end = frames as f64 * s.tr;
    let fixed = fixed_after(&s, (frames * s.n) as i64);
    check_rest_and_fixed(p, &s, &c, &fixed, "optmrff")?;
    let sol = match window_verdict(p, &mut s, &c, &fixed, frames)? {
        Verdict::Feasible(sol) => sol,
        Verdict::Infeasible(why) => {
            return Err(FfError::Infeasible(format!(
                "no trajectory without preactuation meets the constraints ({}); relax them, e.g. a larger input bound: {why}",
                bounds_text(&c, default_name)
            )));
        }
        Verdict::Undecided(what) => {
            return Err(FfError::Internal(format!(
                "optmrff: the solver could neither verify a solution nor prove infeasibility: {what}"
            )));
        }
    };
    let notes = vec![
        format!("regenerated on [0, {t_end:.6}] s ({frames} frames) from rest to PPTC's state"),
        formulation_note(p, &sol),
        bounds_text(&c, default_name),
    ];
    assemble(p, &s, Method::Optmrff, &sol, &fixed, notes)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The input named as outside the bounds is the one that breaks them: with bounds
    /// [-1, 10] and inputs {-2, 5} it is -2 (the largest |u|, 5, is within).
    #[test]
    fn the_input_that_breaks_the_bound_is_named() {
        assert_eq!(
            worst_violation([-2.0, 5.0].into_iter(), -1.0, 10.0, 0.0),
            Some((0, -2.0))
        );
        assert_eq!(
            worst_violation([0.5, 12.0, -3.0].into_iter(), -1.0, 10.0, 0.0),
            Some((2, -3.0))
        );
        assert_eq!(
            worst_violation([-1.0, 10.0].into_iter(), -1.0, 10.0, 1e-9),
            None
        );
    }
    use crate::plants::from_spec;
    use crate::traj::default_step;

    /// Minimum-time preactuation (Chapter 4) under PPTC's own peak input: shorter than PPTC's
    /// preactuation, within the bound, and exact at every frame from `t = 0` on the design model
    /// (checked on the nominal output the design reports, not on its window solution).
    #[test]
    fn mintime_is_shorter_than_pptc_within_its_bound_and_exact_from_t0() {
        let plant = from_spec("stage-case8").unwrap();
        let r = default_step();
        let p = Problem::new(&plant, &r, 400e-6, None).unwrap();
        let pptc = crate::ff::design(Method::Pptc, &p).unwrap();
        let peak = pptc.u.iter().fold(0.0f64, |m, u| m.max(u.abs()));
        let ff = design_mintime(&p).unwrap();
        assert!(ff.preactuation_time < pptc.preactuation_time);
        assert!(ff.u.iter().all(|u| u.abs() <= peak * (1.0 + 1e-9)));
        let n = ff.frame_samples as i64;
        let mut worst: f64 = 0.0;
        for (i, y) in ff.y_nominal.iter().enumerate() {
            let k = ff.k0 + i as i64;
            if k >= 0 && k % n == 0 {
                worst = worst.max((y - r.eval(k as f64 * p.ts(), 0)).abs());
            }
        }
        assert!(worst <= 1e-9 * r.final_value(), "{worst:e}");
    }

    /// Optimal regeneration without preactuation (Chapter 5): nothing before `t = 0`, and
    /// exact at the frames once the motion is over.
    #[test]
    fn optmrff_starts_at_zero_and_is_exact_after_the_motion() {
        let plant = from_spec("stage-case8").unwrap();
        let r = default_step();
        let p = Problem::new(&plant, &r, 400e-6, None).unwrap();
        let ff = design_optmrff(&p).unwrap();
        assert!(ff.k0 >= 0 && ff.preactuation_time == 0.0);
        let n = ff.frame_samples as i64;
        let mut worst: f64 = 0.0;
        for (i, y) in ff.y_nominal.iter().enumerate() {
            let k = ff.k0 + i as i64;
            if k % n == 0 && k as f64 * p.ts() >= r.end() {
                worst = worst.max((y - r.final_value()).abs());
            }
        }
        assert!(worst <= 1e-9 * r.final_value(), "{worst:e}");
    }
}
