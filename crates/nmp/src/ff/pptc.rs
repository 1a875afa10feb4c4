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
    let lifted = LiftedPlant::new(tf, p.ts)?;
    let tr = n as f64 * p.ts;
    let i_stop = ((p.t_stop / tr) - 1e-9).ceil().max(1.0) as i64;
    let height = p.reference.final_value().abs().max(p.reference.peak_abs());
    let mut notes = Vec::new();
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
                let x0 = lifted.to_balanced(grid.at(0));
                let samples = ((i_stop - i0) as usize) * n;
                let (free, _) = lifted.nominal_output(&vec![0.0; samples], x0);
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
        Kind::Truncated => Method::PptcTruncated,
    };
    Ok(multirate_feedforward(p, &lifted, &grid, method, notes))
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
    let mut x_end = vec![0.0; n];
    x_end[0] = p.reference.final_value();
    let first_eq = (0..grid.len())
        .find(|&i| grid.time(i) >= p.reference.end() - 1e-9 * grid.h)
        .unwrap_or(grid.len());
    let u = lifted.inputs(grid, first_eq, &x_end, p.final_input());
    let (y_nominal, _) = lifted.nominal_output_about(
        &u,
        nalgebra::DVector::zeros(n),
        Some((first_eq, &x_end, p.final_input())),
    );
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
        lifted_condition_number: Some(lifted.condition_number()),
        lifted_condition_number_balanced: Some(lifted.condition_number_balanced()),
        shift: None,
        notes,
    }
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
