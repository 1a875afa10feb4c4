//! Preactuation perfect tracking control (PPTC, Section 2.4) and plain multirate PTC.
//!
//! The state trajectory `x_d` (2.23)-(2.34) is sampled at the frames `t_i = i T_r`,
//! `T_r = n T_u`, and the multirate feedforward (2.38) maps consecutive frame states to the `n`
//! inputs of each frame. The output then equals the reference exactly at every frame.
//!
//! The default preactuation is the shortest whole number of frames for which truncating the
//! input before it changes the output by at most [`super::DEFAULT_TRUNCATION`] of the move: the
//! truncation error is the free response of the plant from `-x_d(-t_pa)`, computed exactly on
//! the design model, and the window is lengthened by the decay rate of the slowest unstable
//! zero until it is small enough.
//!
//! The lift is the balanced CCF one (2.36) where it is solvable. Where it is numerically
//! singular (plants of order 10 and more at 400 µs), PPTC goes through the full-order lift in
//! modal coordinates ([`super::modal_lift`]) and checks the design model at every frame; it
//! refuses, naming the CCF lift's condition number, only if that route misses a frame by more
//! than [`super::MODAL_FRAME_TOLERANCE`] of the move. `mrff-ccf` ([`Kind::CcfOnly`]) never
//! falls back.

use super::modal_lift::ModalLift;
use super::{
    DEFAULT_TRUNCATION, Feedforward, FfError, LiftedPlant, Method, Problem, StableInverse,
};
use crate::lti::LtiError;

/// Which variant of the multirate state-trajectory feedforward.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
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
pub fn design(p: &Problem, kind: Kind) -> Result<Feedforward, FfError> {
    let plain = kind == Kind::Plain;
    let truncated = kind == Kind::Truncated;
    let tf = p.tf();
    if !tf.is_strictly_proper() {
        return Err(FfError::Lti(LtiError::NotStrictlyProper {
            what: "the multirate feedforward",
        }));
    }
    let n = tf.order();
    p.reference.check_smooth(n, n)?;
    let inv = StableInverse::with_zeros(tf, p.plant.zpk().zeros(), n)?;
    let unstable = inv.zeros().iter().filter(|z| z.re > 0.0).count();
    if plain && unstable > 0 {
        return Err(FfError::UnstableZerosForPtc { count: unstable });
    }
    let mut notes = Vec::new();
    // the balanced CCF lift where it is solvable; the full-order lift in modal coordinates
    // where it is not (orders 10-24 at 400 µs; see `super::modal_lift`)
    let route = match LiftedPlant::new(tf, p.ts) {
        Ok(l) => Route::Ccf(l),
        Err(FfError::SingularLiftedMatrix { condition }) if kind == Kind::CcfOnly => {
            return Err(FfError::SingularLiftedMatrix { condition });
        }
        Err(FfError::SingularLiftedMatrix { condition }) => match ModalLift::new(p) {
            Ok(m) => {
                notes.push(format!(
                    "the CCF lift is numerically singular (condition {condition:.2e}): full-order lift in modal coordinates (condition {:.3e})",
                    m.condition_number()
                ));
                Route::Modal(m, condition)
            }
            Err(_) => return Err(FfError::SingularLiftedMatrix { condition }),
        },
        Err(e) => return Err(e),
    };
    let tr = n as f64 * p.ts;
    let i_stop = ((p.t_stop / tr) - 1e-9).ceil().max(1.0) as i64;
    let height = p.move_height();
    let frames_for = |t: f64| ((t / tr) - 1e-9).ceil().max(0.0) as i64;
    let rate = inv.preactuation_rate();
    let budget = if truncated {
        Some(p.finite_preactuation_frames() as f64 * n as f64 * p.ts)
    } else {
        p.preactuation
    };
    let mut n_pa = match (budget, rate) {
        // a given budget: the nearest whole number of frames
        (Some(t), _) => (t / tr).round().max(0.0) as i64,
        (None, None) => 0,
        (None, Some(sigma)) => frames_for((10.0 / DEFAULT_TRUNCATION).ln() / sigma),
    };
    let build = |n_pa: i64| -> Result<(super::DerivativeGrid, i64), FfError> {
        let i0 = -n_pa.max(0);
        let len = (i_stop - i0 + 1) as usize;
        Ok((inv.evaluate(p.reference, i0 as f64 * tr, tr, len, n)?, i0))
    };
    let (mut grid, mut i0) = build(n_pa)?;
    if budget.is_none() {
        if let Some(sigma) = rate {
            for _ in 0..8 {
                let samples = ((i_stop - i0) as usize) * n;
                let free = route.free_output(grid.at(0), samples);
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
    let method = match kind {
        Kind::Plain => Method::Ptc,
        Kind::Infinite => Method::Pptc,
        Kind::CcfOnly => Method::MrffCcf,
        Kind::Truncated => Method::PptcTruncated,
    };
    match &route {
        Route::Ccf(lifted) => Ok(multirate_feedforward(p, lifted, &grid, method, notes)),
        Route::Modal(m, ccf_condition) => {
            modal_feedforward(p, m, *ccf_condition, &grid, method, notes)
        }
    }
}

/// The lift PPTC runs through.
enum Route {
    /// The balanced CCF lift (2.36).
    Ccf(LiftedPlant),
    /// The full-order lift in modal coordinates, and the CCF lift's condition number.
    Modal(ModalLift, f64),
}

impl Route {
    /// The design model's free response from the CCF state `x0` over `samples` samples.
    fn free_output(&self, x0: &[f64], samples: usize) -> Vec<f64> {
        match self {
            Route::Ccf(l) => l.nominal_output(&vec![0.0; samples], l.to_balanced(x0)).0,
            Route::Modal(m, _) => m.nominal_output(&vec![0.0; samples], m.to_modal(x0)).0,
        }
    }
}

/// [`multirate_feedforward`] through the modal lift, with the frame check that keeps it from
/// ever returning a silently wrong answer: the design model started on the desired state must
/// meet the reference at every frame within [`super::MODAL_FRAME_TOLERANCE`] of the move, or
/// the CCF lift's refusal stands.
fn modal_feedforward(
    p: &Problem,
    m: &ModalLift,
    ccf_condition: f64,
    grid: &super::DerivativeGrid,
    method: Method,
    notes: Vec<String>,
) -> Result<Feedforward, FfError> {
    let n = m.frame_samples();
    let (x_end, first_eq) = rest_of(p, grid, n);
    let u = m.inputs(grid, first_eq, &x_end, p.final_input())?;
    let first_frame = (grid.t0 / grid.h).round() as i64;
    let height = p.move_height();
    let (y_check, _) = m.nominal_output(&u, m.to_modal(grid.at(0)));
    let worst = y_check
        .iter()
        .enumerate()
        .step_by(n)
        .map(|(i, y)| {
            let t = (first_frame * n as i64 + i as i64) as f64 * p.ts;
            (p.reference.eval(t, 0) - y).abs()
        })
        .fold(0.0, f64::max);
    if !worst.is_finite() || worst > super::MODAL_FRAME_TOLERANCE * height {
        return Err(FfError::SingularLiftedMatrix {
            condition: ccf_condition,
        });
    }
    let (y_nominal, _) = m.nominal_output(&u, nalgebra::DVector::zeros(n));
    let mut ff = framed(p, grid, method, n, u, y_nominal, notes);
    ff.lifted_condition_number = Some(m.condition_number());
    Ok(ff)
}

/// The CCF rest state after the motion and the first frame at which the trajectory is there.
pub(crate) fn rest_of(p: &Problem, grid: &super::DerivativeGrid, n: usize) -> (Vec<f64>, usize) {
    let mut x_end = vec![0.0; n];
    x_end[0] = p.reference.final_value();
    let first_eq = (0..grid.len())
        .find(|&i| grid.time(i) >= p.reference.end() - 1e-9 * grid.h)
        .unwrap_or(grid.len());
    (x_end, first_eq)
}

/// The feedforward of `n`-sample frames starting at the grid's first frame.
fn framed(
    p: &Problem,
    grid: &super::DerivativeGrid,
    method: Method,
    n: usize,
    u: Vec<f64>,
    y_nominal: Vec<f64>,
    notes: Vec<String>,
) -> Feedforward {
    let first_frame = (grid.t0 / grid.h).round() as i64;
    Feedforward {
        method,
        ts: p.ts,
        k0: first_frame * n as i64,
        u,
        u_final: p.final_input(),
        y_nominal,
        frame_samples: n,
        preactuation_time: (-first_frame).max(0) as f64 * grid.h,
        preview_samples: n,
        lifted_condition_number: None,
        lifted_condition_number_balanced: None,
        shift: None,
        notes,
    }
}

/// The multirate feedforward (2.38) of a state trajectory given at the frames of `grid` (which
/// starts at a frame boundary `grid.t0 ≤ 0`), with the inputs after the motion written about
/// the final equilibrium `x1 = r_end`, `u = u_end`, and the nominal output of the design
/// model from rest. Shared by PPTC, FPPTC and the constrained regenerations.
pub(crate) fn multirate_feedforward(
    p: &Problem,
    lifted: &LiftedPlant,
    grid: &super::DerivativeGrid,
    method: Method,
    notes: Vec<String>,
) -> Feedforward {
    let n = lifted.frame_samples();
    let (x_end, first_eq) = rest_of(p, grid, n);
    let u = lifted.inputs(grid, first_eq, &x_end, p.final_input());
    let (y_nominal, _) = lifted.nominal_output_about(
        &u,
        nalgebra::DVector::zeros(n),
        Some((first_eq, &x_end, p.final_input())),
    );
    let mut ff = framed(p, grid, method, n, u, y_nominal, notes);
    ff.lifted_condition_number = Some(lifted.condition_number());
    ff.lifted_condition_number_balanced = Some(lifted.condition_number_balanced());
    ff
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
        let sim = ZohSimulator::new(&Ss::from_tf(plant.tf()).unwrap(), p.ts, 1).unwrap();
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
