//! Preactuation perfect tracking control (PPTC, Section 2.4) and plain multirate PTC.
//!
//! The state trajectory `x_d` (2.23)-(2.34) is sampled at the frames `t_i = i T_r`,
//! `T_r = N T_u`, and the multirate feedforward (2.38) maps consecutive frame states to the `N`
//! inputs of each frame. The output then equals the reference exactly at every frame.
//!
//! The default preactuation is the shortest whole number of frames for which truncating the
//! input before it changes the output by at most [`DEFAULT_TRUNCATION`] of the move: the
//! truncation error is the free response of the plant from `-x_d(-t_pa)`, computed exactly on
//! the design model, and the window is lengthened by the decay rate of the slowest unstable
//! zero until it is small enough.
//!
//! # Frames of `N ≥ n` samples
//!
//! The dissertation's frame has `N = n` samples, one per state, and (2.38) inverts the square
//! lifted matrix `B = [Φ^{n-1}Γ … Γ]`. That matrix is the reachability matrix of the discrete
//! plant: where the plant's modes are slow against the sampling rate its columns are nearly
//! parallel (a Vandermonde matrix in clustered discrete poles), and at order 12 with modes of
//! 3-40 Hz at 400 µs it is singular in double precision in every coordinate system. A longer
//! frame spreads the columns: `B_N = [Φ^{N-1}Γ … Γ]` is `n × N`, and the frame equations
//! `x_{i+1} = Φ^N x_i + B_N u_i` are under-determined but solvable exactly, with a condition
//! number that falls steeply with `N` (on that plant, in equilibrated modal coordinates:
//! 5.7e14 at 32 samples, 4.4e9 at 96, 1.9e8 at 128, 4.9e4 at 256). Of the solutions each frame
//! takes the one nearest (in the 2-norm) to the frame's samples of the continuous inverse
//! `u_o = A(ρ)/B(ρ) r` (2.16)-(2.19), each sample the mean of `u_o` at its two ends:
//! `u_i = ū_i + B_N⁺ (x_d[i+1] - Φ^N x̂_i - B_N ū_i)`. For `N = n` this is (2.38) itself; for
//! `N > n` it keeps the output between the frames as close to the reference as the continuous
//! inverse's, where the plain minimum-norm solution (`ū = 0`) would let each frame wander.
//! `B_N⁺` is applied through a QR factorization of `(R B_N)ᵀ` (`R` the row equilibration),
//! which is backward stable: the state reached misses the target by rounding of the size of
//! the operands, whatever the condition number, and the next frame corrects it
//! (error feedback on the design model, see [`LiftedPlant::inputs`]).
//!
//! # Which lift
//!
//! In turn, until one meets every frame on its own design model within [`FRAME_TOLERANCE`] of
//! the move (or of the output's own swing where that is larger): the balanced CCF lift (2.36)
//! of `n` samples; the `n`-sample lift in modal coordinates ([`super::modal_lift`]); then the
//! smallest `N > n` whose modal lift has a condition number of at most 1e8 ("well conditioned": rounding amplified at most 1e8 times), then 1e6, 1e4 and 1e2
//! ([`FRAME_CONDITION_TARGETS`]). `--frame-samples N` ([`Problem::frame_samples`]) fixes `N`.
//! If none meets the frames, the refusal ([`FfError::IllConditionedFrames`]) names the best
//! lift's frame length, condition number and frame error, and what to change. `mrff-ccf`
//! ([`Method::MrffCcf`]) is the CCF lift alone (Table 6.1).
//!
//! # Frames checked in double-double
//!
//! Each lift's frames are checked on the block-modal model's ZOH in double-double
//! ([`super::refine`]; in double precision only behind a fractional input delay or without a
//! block-modal form): where the relative degree is high the block-modal output cancels (its
//! partial fractions' terms up to 1e6-1e8 times the plant above the slowest pole), and a
//! double-precision check of a table that missed the plant by 3.7e-9 of the move said
//! 4.4e-10. A modal lift's table that misses there is refined once, its residuals in
//! double-double and the corrections through the lift's own solve (order 9, all poles,
//! 167-sample frames: 6.4e-9 before, 2.6e-14 after, against the tests' independent
//! double-double reference of a cascade realization). The check steps double-double up to the
//! end of the motion and the small deviation from rest after it in double, so that it costs
//! about what the double-precision check did.

use super::error::FfError;
use super::feedforward::{Diagnostics, Feedforward};
use super::lifted::LiftedPlant;
use super::method::Method;
use super::modal_lift::{FrameConditioning, ModalLift};
use super::problem::{DEFAULT_TRUNCATION, Problem, frame_delay};
use super::stateref::{DerivativeGrid, StableInverse};
use crate::lti::LtiError;

/// The frame error on the design model, relative to the move (or to the output's own swing
/// where that is larger), up to which a lift's feedforward counts as exact at the frames. PPTC
/// promises 1e-9 of the move on the plant; half of it is left for the difference between the
/// design model's realization and the plant's.
pub const FRAME_TOLERANCE: f64 = 5e-10;

/// The condition numbers the automatic frame length aims for, in turn, where the `n`-sample
/// lifts miss the frames.
pub const FRAME_CONDITION_TARGETS: [f64; 4] = [1e8, 1e6, 1e4, 1e2];

/// The longest frame the automatic choice considers \[samples\].
pub const MAX_FRAME_SAMPLES: usize = 16384;

/// Which variant of the multirate state-trajectory feedforward.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Kind {
    /// Plain PTC: refuses unstable zeros.
    Plain,
    /// PPTC with the default (or given) preactuation.
    Infinite,
    /// PPTC truncated at the finite preactuation budget (3.2).
    Truncated,
    /// PPTC through the CCF lift only (`mrff-ccf`, Table 6.1): no modal fallback.
    CcfOnly,
}

/// PPTC, plain PTC or truncated PPTC.
pub(crate) fn design(p: &Problem, kind: Kind) -> Result<Feedforward, FfError> {
    let plain = kind == Kind::Plain;
    let truncated = kind == Kind::Truncated;
    let tf = p.tf();
    if !tf.is_strictly_proper() {
        return Err(FfError::Lti(LtiError::NotStrictlyProper {
            what: "the multirate feedforward",
        }));
    }
    let n = tf.order();
    p.reference().check_smooth(n, n)?;
    let inv = StableInverse::with_zeros(tf, p.plant().zpk().zeros(), n)?;
    let unstable = inv.zeros().iter().filter(|z| z.re > 0.0).count();
    if plain && unstable > 0 {
        return Err(FfError::UnstableZerosForPtc { count: unstable });
    }
    let method = match kind {
        Kind::Plain => Method::Ptc,
        Kind::Infinite => Method::Pptc,
        Kind::CcfOnly => Method::MrffCcf,
        Kind::Truncated => Method::PptcTruncated,
    };
    let height = p.move_height();
    let rate = inv.preactuation_rate();
    // the budget in time: the finite-preactuation methods' common whole number of n-sample
    // frames (rounded again to this lift's frames below)
    let budget = if truncated {
        Some(p.finite_preactuation_frames() as f64 * n as f64 * p.ts())
    } else {
        p.preactuation()
    };
    on_frames(p, kind == Kind::CcfOnly, |lift| {
        let nf = lift.frame_samples();
        let tr = nf as f64 * p.ts();
        let i_stop = ((p.t_stop() / tr) - 1e-9).ceil().max(1.0) as i64;
        let frames_for = |t: f64| ((t / tr) - 1e-9).ceil().max(0.0) as i64;
        let mut notes = Vec::new();
        let mut n_pa = match (budget, rate) {
            // a given budget: the nearest whole number of frames
            (Some(t), _) => (t / tr).round().max(0.0) as i64,
            (None, None) => 0,
            (None, Some(sigma)) => frames_for((10.0 / DEFAULT_TRUNCATION).ln() / sigma),
        };
        let build = |n_pa: i64| -> Result<(DerivativeGrid, i64), FfError> {
            let i0 = -n_pa.max(0);
            let len = (i_stop - i0 + 1) as usize;
            Ok((inv.evaluate(p.reference(), i0 as f64 * tr, tr, len, n)?, i0))
        };
        let (mut grid, mut i0) = build(n_pa)?;
        if budget.is_none() {
            if let Some(sigma) = rate {
                for _ in 0..8 {
                    let samples = ((i_stop - i0) as usize) * nf;
                    let free = lift.free_output(grid.at(0), samples);
                    let peak = free.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                    if peak <= DEFAULT_TRUNCATION * height {
                        notes.push(format!(
                            "preactuation {n_pa} frames ({:.6} s): truncation error {peak:.2e} ≤ {DEFAULT_TRUNCATION:e} of the move",
                            n_pa as f64 * tr
                        ));
                        break;
                    }
                    n_pa += frames_for((peak / (DEFAULT_TRUNCATION * height)).ln() / sigma) + 1;
                    (grid, i0) = build(n_pa)?;
                }
            }
        } else if unstable > 0 {
            notes.push(format!(
                "preactuation truncated to {n_pa} frames ({:.6} s)",
                n_pa as f64 * tr
            ));
        }
        let u_ref = if nf > n {
            let samples = (grid.len() - 1) * nf;
            p.check_budget("the continuous inverse", (samples * (n + 1)) as f64)?;
            let inv1 = StableInverse::with_zeros(tf, p.plant().zpk().zeros(), n + 1)?;
            // behind a fractional delay θ the plant holds sample k's input over
            // [kT + θ, (k+1)T + θ): the means over those intervals, from a grid a sample
            // earlier (which starts before the motion)
            let theta = frame_delay(p)?;
            if theta > 0.0 {
                let at = inv1.evaluate(
                    p.reference(),
                    grid.t0 - p.ts() + theta,
                    p.ts(),
                    samples + 2,
                    n + 1,
                )?;
                Some(super::cpmi::held_means(tf, &at)[1..].to_vec())
            } else {
                let at = inv1.evaluate(p.reference(), grid.t0, p.ts(), samples + 1, n + 1)?;
                Some(super::cpmi::held_means(tf, &at))
            }
        } else {
            None
        };
        frames_feedforward(
            p,
            lift,
            &grid,
            method,
            notes,
            u_ref.as_deref(),
            f64::NEG_INFINITY,
        )
    })
}

/// A lift of the frame equations (2.35)-(2.38): the balanced CCF one of `n` samples, or the
/// modal one of `N ≥ n` samples.
pub(crate) enum FrameLift {
    /// The balanced CCF lift (2.36), and the block-modal model its frames are checked on.
    Ccf(Box<LiftedPlant>, Option<Box<FrameConditioning>>),
    /// The lift in modal coordinates ([`super::modal_lift`]).
    Modal(Box<ModalLift>),
}

impl FrameLift {
    /// Samples per frame.
    pub fn frame_samples(&self) -> usize {
        match self {
            FrameLift::Ccf(l, _) => l.frame_samples(),
            FrameLift::Modal(m) => m.frame_samples(),
        }
    }

    /// The condition number reported for it: the CCF lifted matrix's as Table 6.2 defines it,
    /// or the row-equilibrated modal lift's.
    pub fn condition_number(&self) -> f64 {
        match self {
            FrameLift::Ccf(l, _) => l.condition_number(),
            FrameLift::Modal(m) => m.condition_number(),
        }
    }

    /// Behind a fractional input delay, the per-frame factor of the inputs' own mode
    /// ([`LiftedPlant::carried_input_gain`]); `None` without a delay.
    pub fn carried_input_gain(&self) -> Option<f64> {
        match self {
            FrameLift::Ccf(l, _) => l.carried_input_gain(),
            FrameLift::Modal(m) => m.carried_input_gain(),
        }
    }

    /// Whether the inputs' own mode behind a fractional delay decays (`|κ| < 1`), else the
    /// miss that says it does not.
    fn carried_miss(&self, route: &'static str) -> Option<Miss> {
        let k = self.carried_input_gain()?;
        (k.abs() >= 1.0 || !k.is_finite()).then(|| Miss {
            route,
            frame: self.frame_samples(),
            condition: self.condition_number(),
            error: None,
            carried: Some(k),
        })
    }

    /// The design model's output under `u` from the CCF state `x0`.
    fn output_from(&self, u: &[f64], x0: &[f64]) -> Vec<f64> {
        match self {
            FrameLift::Ccf(l, _) => l.nominal_output(u, l.to_balanced(x0)).0,
            FrameLift::Modal(m) => m.nominal_output(u, m.to_modal(x0)).0,
        }
    }

    /// The outputs at the frame boundaries the frames are checked on: the block-modal model's
    /// (independent of the CCF lift's companion coefficients, which lose slow modes at high
    /// order), or the lift's own where that is the block-modal one.
    fn checked_frame_outputs(&self, u: &[f64], x0: &[f64]) -> Vec<f64> {
        match self {
            FrameLift::Ccf(l, Some(fc)) => fc.frame_outputs(u, x0, l.frame_samples()),
            FrameLift::Ccf(l, None) => self
                .output_from(u, x0)
                .into_iter()
                .step_by(l.frame_samples())
                .collect(),
            FrameLift::Modal(m) => m.frame_outputs(u, x0),
        }
    }

    /// The block-modal realization its frames are checked on, if any.
    fn conditioning(&self) -> Option<&FrameConditioning> {
        match self {
            FrameLift::Ccf(_, fc) => fc.as_deref(),
            FrameLift::Modal(m) => Some(m.conditioning()),
        }
    }

    /// The design model's free response from the CCF state `x0` over `samples` samples.
    fn free_output(&self, x0: &[f64], samples: usize) -> Vec<f64> {
        self.output_from(&vec![0.0; samples], x0)
    }
}

/// Tries the lifts in the order of the module documentation, `attempt` designing on each and
/// returning its feedforward with the frame error relative to the move (or swing), until one
/// is within [`FRAME_TOLERANCE`]. Shared by PPTC and FPPTC (whose table the constrained
/// regenerations start from).
pub(crate) fn on_frames(
    p: &Problem,
    ccf_only: bool,
    mut attempt: impl FnMut(&FrameLift) -> Result<(Feedforward, f64), FfError>,
) -> Result<Feedforward, FfError> {
    let n = p.plant().order();
    if let Some(nf) = p.frame_samples() {
        if nf < n {
            return Err(FfError::InvalidArgument(format!(
                "frame_samples = {nf} is shorter than the plant's order {n}: a frame needs at least one sample per state"
            )));
        }
        if ccf_only && nf != n {
            return Err(FfError::InvalidArgument(format!(
                "mrff-ccf lifts frames of n = {n} samples (Table 6.1); frame_samples = {nf} needs pptc"
            )));
        }
        if nf > MAX_FRAME_SAMPLES * 4 {
            return Err(FfError::InvalidArgument(format!(
                "frame_samples = {nf} is beyond the longest frame of {} samples",
                MAX_FRAME_SAMPLES * 4
            )));
        }
    }
    let mut misses: Vec<Miss> = Vec::new();
    let fc = FrameConditioning::new(p);
    let theta = frame_delay(p)?;
    if p.frame_samples().is_none_or(|nf| nf == n) {
        match LiftedPlant::with_delay(p.tf(), p.ts(), theta) {
            Ok(l) => {
                let cond = l.condition_number_balanced();
                let lift = FrameLift::Ccf(Box::new(l), fc.as_ref().ok().cloned().map(Box::new));
                if let Some(miss) = lift.carried_miss("CCF") {
                    misses.push(miss);
                } else {
                    let (ff, err) = attempt(&lift)?;
                    if err <= FRAME_TOLERANCE {
                        return Ok(ff);
                    }
                    misses.push(Miss {
                        route: "CCF",
                        frame: n,
                        condition: cond,
                        error: Some(err),
                        carried: None,
                    });
                }
            }
            Err(FfError::SingularLiftedMatrix { condition }) => {
                if ccf_only {
                    return Err(FfError::SingularLiftedMatrix { condition });
                }
                misses.push(Miss {
                    route: "CCF",
                    frame: n,
                    condition,
                    error: None,
                    carried: None,
                });
            }
            Err(e) => return Err(e),
        }
        if ccf_only {
            return Err(refusal(p, &misses));
        }
    }
    let fc = match fc {
        Ok(fc) => fc,
        // no modal form (e.g. a repeated complex pole): the CCF lift's verdict stands
        Err(_) if !misses.is_empty() => return Err(refusal(p, &misses)),
        Err(e) => return Err(e),
    };
    let mut next = match p.frame_samples() {
        Some(nf) => vec![nf],
        None => vec![n],
    };
    let mut targets = FRAME_CONDITION_TARGETS.iter();
    while let Some(nf) = next.pop() {
        match ModalLift::with_frame(&fc, nf) {
            Ok(m) => {
                let cond = m.condition_number();
                let lift = FrameLift::Modal(Box::new(m));
                let attempted = match lift.carried_miss("modal") {
                    Some(miss) => {
                        misses.push(miss);
                        None
                    }
                    None => Some(attempt(&lift)?),
                };
                let err = attempted.as_ref().map(|(_, e)| *e);
                if let Some((mut ff, _)) = attempted.filter(|(_, e)| *e <= FRAME_TOLERANCE) {
                    let before: String = misses
                        .iter()
                        .map(|m| {
                            format!("the {}-sample {} lift {}; ", m.frame, m.route, m.describe())
                        })
                        .collect();
                    let note = if nf == n {
                        format!(
                            "{before}full-order lift in modal coordinates (condition {cond:.3e})"
                        )
                    } else {
                        format!(
                            "{before}frames of {nf} samples ({:.6} s) in modal coordinates (condition {cond:.3e}), each frame's inputs nearest the continuous inverse's",
                            nf as f64 * p.ts()
                        )
                    };
                    ff.notes.insert(0, note);
                    return Ok(ff);
                }
                if let Some(err) = err {
                    misses.push(Miss {
                        route: "modal",
                        frame: nf,
                        condition: cond,
                        error: Some(err),
                        carried: None,
                    });
                }
            }
            Err(FfError::SingularLiftedMatrix { condition }) => misses.push(Miss {
                route: "modal",
                frame: nf,
                condition,
                error: None,
                carried: None,
            }),
            Err(e) => return Err(e),
        }
        if p.frame_samples().is_none() {
            for &target in targets.by_ref() {
                if let Some((f, _)) = fc.smallest_frame(nf + 1, MAX_FRAME_SAMPLES, target) {
                    next.push(f);
                    break;
                }
            }
        }
    }
    Err(refusal(p, &misses))
}

/// A lift that missed the frames.
struct Miss {
    route: &'static str,
    frame: usize,
    condition: f64,
    /// The frame error relative to the move, `None` where the lift was not even factorized.
    error: Option<f64>,
    /// Behind a fractional delay, the inputs' own per-frame factor where it is `|κ| ≥ 1`
    /// (the lift not tried).
    carried: Option<f64>,
}

impl Miss {
    fn describe(&self) -> String {
        let c = if self.condition.is_finite() {
            format!("{:.3e}", self.condition)
        } else {
            "beyond 1e16".into()
        };
        match (self.error, self.carried) {
            (Some(e), _) => format!("(condition {c}) misses the frames by {e:.1e} of the move"),
            (None, Some(k)) => format!(
                "(condition {c}) carries each frame's last input into the next with a factor {k:.4} behind the fractional delay: its inputs would grow without bound"
            ),
            (None, None) => format!("is numerically singular (condition {c})"),
        }
    }
}

fn refusal(p: &Problem, misses: &[Miss]) -> FfError {
    // the best: the smallest error among those computed, else the smallest condition
    let best = misses
        .iter()
        .filter(|m| m.error.is_some())
        .min_by(|a, b| a.error.unwrap().total_cmp(&b.error.unwrap()))
        .or_else(|| {
            misses
                .iter()
                .min_by(|a, b| a.condition.total_cmp(&b.condition))
        });
    let moduli = p
        .plant()
        .zpk()
        .poles()
        .iter()
        .map(|q| q.norm())
        .filter(|w| *w > 0.0);
    let slowest = moduli.clone().fold(f64::INFINITY, f64::min);
    let fastest = moduli.fold(0.0, f64::max);
    FfError::IllConditionedFrames {
        order: p.plant().order(),
        frame_samples: best.map_or(p.plant().order(), |m| m.frame),
        condition: best.map_or(f64::INFINITY, |m| m.condition),
        frame_error: best.and_then(|m| m.error),
        tried: misses
            .iter()
            .map(|m| format!("{} {} samples {}", m.route, m.frame, m.describe()))
            .collect::<Vec<_>>()
            .join("; "),
        slowest_mode_of_nyquist: slowest * p.ts() / std::f64::consts::PI,
        fastest_mode_of_nyquist: fastest * p.ts() / std::f64::consts::PI,
    }
}

/// The CCF rest state after the motion (`n` states) and the first frame at which the trajectory
/// is there.
pub(crate) fn rest_of(p: &Problem, grid: &DerivativeGrid, n: usize) -> (Vec<f64>, usize) {
    let mut x_end = vec![0.0; n];
    x_end[0] = p.reference().final_value();
    let first_eq = (0..grid.len())
        .find(|&i| grid.time(i) >= p.reference().end() - 1e-9 * grid.h)
        .unwrap_or(grid.len());
    (x_end, first_eq)
}

/// The feedforward of `frame`-sample frames starting at the grid's first frame.
fn framed(
    p: &Problem,
    grid: &DerivativeGrid,
    method: Method,
    frame: usize,
    u: Vec<f64>,
    y_nominal: Vec<f64>,
    notes: Vec<String>,
) -> Result<Feedforward, FfError> {
    let first_frame = (grid.t0 / grid.h).round() as i64;
    Feedforward::new(
        method,
        p.ts(),
        first_frame * frame as i64,
        u,
        p.final_input(),
        y_nominal,
        Diagnostics::frames(frame, (-first_frame).max(0) as f64 * grid.h, frame).with_notes(notes),
    )
}

/// The multirate feedforward (2.38) of a state trajectory given at the frames of `grid` (which
/// starts at a frame boundary `grid.t0 ≤ 0`) on `lift`, with the inputs after the motion written
/// about the final equilibrium `x1 = r_end`, `u = u_end`, and the nominal output of the design
/// model from rest; also returns the frame error on the design model started on `x_d[0]`,
/// relative to the move or to the output's own swing where that is larger. `u_ref` (for
/// `N > n`): the reference inputs of every sample, see the module documentation. Shared by
/// PPTC and FPPTC.
#[allow(clippy::too_many_arguments)]
pub(crate) fn frames_feedforward(
    p: &Problem,
    lift: &FrameLift,
    grid: &DerivativeGrid,
    method: Method,
    notes: Vec<String>,
    u_ref: Option<&[f64]>,
    regenerated_until: f64,
) -> Result<(Feedforward, f64), FfError> {
    let n = p.plant().order();
    let nf = lift.frame_samples();
    let (x_end, first_eq) = rest_of(p, grid, n);
    let u_eq = p.final_input();
    let (mut u, mut y_nominal) = match lift {
        FrameLift::Ccf(l, _) => {
            let u = l.inputs(grid, first_eq, &x_end, u_eq);
            let (y, _) = l.nominal_output_about(
                &u,
                nalgebra::DVector::zeros(n),
                Some((first_eq, &x_end, u_eq)),
            );
            (u, y)
        }
        FrameLift::Modal(m) => {
            let u = m.inputs(grid, first_eq, &x_end, u_eq, u_ref)?;
            let (y, _) = m.nominal_output(&u, nalgebra::DVector::zeros(n));
            (u, y)
        }
    };
    // the design model from x_d[0] must give the desired trajectory's output at every frame:
    // the reference, and before `regenerated_until` (FPPTC's regenerated trajectory) its output
    // B(ρ) x1 (B(0) = 1, (2.2)); the reference itself where it is the target, since B(ρ) x1
    // sums terms far larger than r where the zeros are slow
    let b = p.tf().num();
    let b_norm: Vec<f64> = (0..=b.degree()).map(|k| b.coeff(k) / b.coeff(0)).collect();
    let first_frame = (grid.t0 / grid.h).round() as i64;
    let time = |i: usize| (first_frame + i as i64) as f64 * grid.h;
    // frame by frame up to the end of the motion (and of the regenerated trajectory), then
    // against the final value
    let frames = (u.len() / nf + 1).min(grid.len());
    let settled = (0..frames)
        .find(|&i| time(i) >= p.reference().end() && time(i) >= regenerated_until - 1e-9 * grid.h)
        .unwrap_or(frames);
    let relative = |misses: &[f64], swing: f64| {
        let m = misses.iter().fold(0.0f64, |w, e| w.max(e.abs()));
        if m.is_finite() {
            m / swing
        } else {
            f64::INFINITY
        }
    };
    // on the block-modal model's ZOH in double-double (see `super::refine`): a check in double
    // precision cannot see what that model's cancelling output loses; in double precision
    // only behind a fractional input delay, or without a block-modal form
    let mut err = match lift
        .conditioning()
        .and_then(|fc| fc.dd_frame_misses(&u, grid, nf, settled, (&x_end, u_eq)))
    {
        Some(miss) => {
            let swing = crate::linalg::max_abs(&y_nominal, p.move_height());
            if miss.is_finite() {
                miss / swing
            } else {
                f64::INFINITY
            }
        }
        None => {
            let y_check = lift.checked_frame_outputs(&u, grid.at(0));
            let swing = crate::linalg::max_abs(
                &y_nominal,
                crate::linalg::max_abs(&y_check, p.move_height()),
            );
            let frames = frames.min(y_check.len());
            let settled = settled.min(frames);
            let worst = y_check[..settled]
                .iter()
                .enumerate()
                .map(|(i, y)| {
                    let t = time(i);
                    let desired = if t < regenerated_until - 1e-9 * grid.h {
                        b_norm.iter().zip(grid.at(i)).map(|(c, v)| c * v).sum()
                    } else {
                        p.reference().eval(t, 0)
                    };
                    (desired - y).abs()
                })
                .fold(0.0, f64::max);
            let worst = crate::linalg::max_abs_deviation(
                &y_check[settled..frames],
                p.reference().final_value(),
                worst,
            );
            if worst.is_finite() && crate::linalg::first_non_finite(&y_check).is_none() {
                worst / swing
            } else {
                f64::INFINITY
            }
        }
    };
    // a modal lift's table that misses the frames is refined once
    let mut notes = notes;
    if err > FRAME_TOLERANCE
        && let FrameLift::Modal(m) = lift
        && let Some(r) = m.refine(grid, &u)
    {
        let (y, _) = m.nominal_output(&r.u, nalgebra::DVector::zeros(n));
        let swing = crate::linalg::max_abs(&y, p.move_height());
        let refined = if crate::linalg::first_non_finite(&y).is_none() {
            relative(&r.output_miss, swing)
        } else {
            f64::INFINITY
        };
        if refined < err {
            notes.push(format!(
                "frames refined in double-double: {err:.1e} of the move before, {refined:.1e} after"
            ));
            (u, y_nominal, err) = (r.u, y, refined);
        }
    }
    let mut ff = framed(p, grid, method, nf, u, y_nominal, notes)?;
    ff.lifted_condition_number = Some(lift.condition_number());
    if let FrameLift::Ccf(l, _) = lift {
        ff.lifted_condition_number_balanced = Some(l.condition_number_balanced());
    }
    Ok((ff, err))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lti::{Ss, ZohSimulator};
    use crate::plants::from_spec;
    use crate::traj::default_step;

    /// Open-loop frame error of PPTC on the nominal plant, relative to the step height.
    fn frame_error(spec: &str) -> (f64, Feedforward) {
        let plant = from_spec(spec).unwrap();
        let r = default_step();
        let p = Problem::new(&plant, &r, 400e-6, None).unwrap();
        let ff = design(&p, Kind::Infinite).unwrap();
        let sim = ZohSimulator::new(&Ss::from_tf(plant.tf()).unwrap(), p.ts(), 1).unwrap();
        let y = sim.simulate(&ff.u, None).unwrap().samples;
        let n = ff.frame_samples;
        let mut worst: f64 = 0.0;
        for (i, yk) in y.iter().enumerate().step_by(n) {
            let t = ff.time(i);
            worst = worst.max((r.eval(t, 0) - yk).abs());
        }
        (worst / 1.6e-3, ff)
    }

    #[test]
    fn pptc_is_exact_at_frames_on_the_eight_cases_and_the_gantry() {
        for spec in [
            "stage-case1",
            "stage-case2",
            "stage-case3",
            "stage-case4",
            "stage-case5",
            "stage-case6",
            "stage-case7",
            "stage-case8",
            "gantry:lm=0.3",
        ] {
            let (e, ff) = frame_error(spec);
            assert!(e <= 1e-10, "{spec}: frame error {e:e} of the height");
            eprintln!(
                "{spec}: {e:e}, preactuation {} s, cond {:e}",
                ff.preactuation_time,
                ff.lifted_condition_number.unwrap()
            );
        }
    }
}
