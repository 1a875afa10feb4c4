//! Continuous-time preactuated model inversion (CPMI, (2.16)-(2.22)), sampled by the ZOH.
//!
//! The continuous inverse is `u_o = A(ρ)/B(ρ) r = (1/b0) [a0 … a_{n-1} 1] [x1, ρx1, …, ρⁿx1]`
//! with `x1 = r/B(ρ)` from the same stable inversion as PPTC (2.19). Sampling it,
//! `u[k] = u_o(k T_u)`, ignores the hold: the output lags by about half a sample. `cpmi-shifted`
//! samples `u_o(k T_u + δ)` with the `δ` that minimizes the largest intersample error (Fig. 2.22).

use super::error::FfError;
use super::feedforward::{Diagnostics, Feedforward, nominal_output};
use super::method::Method;
use super::problem::{DEFAULT_TRUNCATION, Problem};
use super::stateref::{DerivativeGrid, StableInverse};
use crate::lti::{LtiError, Ss, ZohSimulator};

/// CPMI sampled at `t_k = k T_u + shift` (2.16)-(2.22), labelled `method` (`cpmi`,
/// `cpmi-truncated`, or `cpmi-shifted`, which reports its shift).
pub fn design(method: Method, p: &Problem, shift: f64) -> Result<Feedforward, FfError> {
    let tf = p.tf();
    if !tf.is_strictly_proper() {
        return Err(FfError::Lti(LtiError::NotStrictlyProper { what: "CPMI" }));
    }
    let n = tf.order();
    p.reference().check_smooth(n, n)?;
    let inv = StableInverse::with_zeros(tf, p.plant().zpk().zeros(), n + 1)?;
    let t_pa = match (p.preactuation(), inv.preactuation_rate()) {
        (Some(t), _) => t,
        (None, Some(sigma)) => (10.0 / DEFAULT_TRUNCATION).ln() / sigma,
        (None, None) => 0.0,
    };
    let k0 = -((t_pa + shift.max(0.0)) / p.ts() - 1e-9).ceil() as i64;
    let k1 = p.sample_ceil(p.t_stop());
    let len = (k1 - k0) as usize;
    let grid = inv.evaluate(
        p.reference(),
        k0 as f64 * p.ts() + shift,
        p.ts(),
        len,
        n + 1,
    )?;
    let inverse = ContinuousInverse::new(tf);
    let u: Vec<f64> = (0..len).map(|k| inverse.input(grid.at(k))).collect();
    let y_nominal = nominal_output(p.plant(), p.ts(), &u)?;
    let diagnostics = Diagnostics {
        shift: (method == Method::CpmiShifted).then_some(shift),
        ..Diagnostics::single_rate(-(k0 as f64) * p.ts(), 0)
    };
    Feedforward::new(
        method,
        p.ts(),
        k0,
        u,
        p.final_input(),
        y_nominal,
        diagnostics,
    )
}

/// The continuous inverse's input `u_o = (1/b0) [a0 … a_{n-1} 1] [x1, ρx1, …, ρⁿx1]` (2.19)
/// from the derivatives of `x1`.
pub(crate) struct ContinuousInverse {
    den: crate::poly::Poly,
    b0: f64,
}

impl ContinuousInverse {
    pub(crate) fn new(tf: &crate::lti::Tf<crate::lti::Continuous>) -> Self {
        Self {
            den: tf.den().monic(),
            b0: tf.num().coeff(0) / tf.den().leading(),
        }
    }

    /// `u_o` from `x1 … x1^{(n)}`.
    pub(crate) fn input(&self, x: &[f64]) -> f64 {
        (0..=self.den.degree())
            .map(|i| self.den.coeff(i) * x[i])
            .sum::<f64>()
            / self.b0
    }
}

/// The mean of `u_o` at the two ends of every sample of a grid of `n + 1` derivatives at the
/// sample boundaries (`len + 1` points give `len` values): the reference inputs of the long
/// frames of `pptc`, which uses this file's inverse.
pub(crate) fn held_means(
    tf: &crate::lti::Tf<crate::lti::Continuous>,
    grid: &DerivativeGrid,
) -> Vec<f64> {
    let inverse = ContinuousInverse::new(tf);
    means_of_ends((0..grid.len()).map(|k| inverse.input(grid.at(k))))
}

/// The means of consecutive values (`len + 1` values at the sample boundaries give the `len`
/// held inputs).
pub(crate) fn means_of_ends(ends: impl IntoIterator<Item = f64>) -> Vec<f64> {
    let mut ends = ends.into_iter();
    let Some(mut prev) = ends.next() else {
        return Vec::new();
    };
    ends.map(|next| {
        let mean = 0.5 * (prev + next);
        prev = next;
        mean
    })
    .collect()
}

/// Largest intersample error `|r - y|` of the feedforward alone on the nominal plant.
pub(crate) fn open_loop_intersample_error(
    p: &Problem,
    ff: &Feedforward,
    substeps: usize,
) -> Result<f64, FfError> {
    let sim = ZohSimulator::with_delay(&Ss::from_tf(p.tf())?, p.ts(), substeps, p.plant().delay())?;
    let resp = sim.simulate(&ff.u, None)?;
    let mut worst: f64 = 0.0;
    for (j, y) in resp.intersample.iter().enumerate() {
        let t = (ff.k0 as f64 + j as f64 / substeps as f64) * p.ts();
        worst = worst.max((p.reference().eval(t, 0) - y).abs());
    }
    Ok(worst)
}

/// CPMI with the shift `δ ∈ [0, 1.5 T_u]` minimizing the largest intersample error: a scan of
/// 31 shifts, then golden-section refinement around the best. On a plant with an input delay
/// `τ` the inverse is sampled `τ + δ` early, the error measured on the delayed plant.
pub fn design_best_shift(p: &Problem) -> Result<Feedforward, FfError> {
    let tau = p.plant().delay();
    let cost = |d: f64| -> Result<f64, FfError> {
        open_loop_intersample_error(p, &design(Method::CpmiShifted, p, tau + d)?, 20)
    };
    let span = 1.5 * p.ts();
    let count = 31;
    let mut best = (0.0, f64::INFINITY);
    for i in 0..count {
        let d = span * i as f64 / (count - 1) as f64;
        let c = cost(d)?;
        if c < best.1 {
            best = (d, c);
        }
    }
    let step = span / (count - 1) as f64;
    let (mut a, mut b) = ((best.0 - step).max(0.0), best.0 + step);
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let mut x1 = b - g * (b - a);
    let mut x2 = a + g * (b - a);
    let (mut f1, mut f2) = (cost(x1)?, cost(x2)?);
    for _ in 0..30 {
        if f1 < f2 {
            b = x2;
            x2 = x1;
            f2 = f1;
            x1 = b - g * (b - a);
            f1 = cost(x1)?;
        } else {
            a = x1;
            x1 = x2;
            f1 = f2;
            x2 = a + g * (b - a);
            f2 = cost(x2)?;
        }
    }
    let (d, c) = if f1 < f2 { (x1, f1) } else { (x2, f2) };
    let d = if c < best.1 { d } else { best.0 };
    let mut ff = design(Method::CpmiShifted, p, tau + d.max(f64::MIN_POSITIVE))?;
    ff.shift = Some(d);
    ff.notes.push(format!(
        "best shift {:.4} samples ({:.3e} s) of the CPMI input",
        d / p.ts(),
        d
    ));
    Ok(ff)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plants::from_spec;
    use crate::traj::default_step;

    /// CPMI samples the continuous inverse and holds it: the design model's output follows the
    /// reference half a sample late (the hold), so its error against `r(t - T/2)` is an order
    /// of `T` below its error against `r(t)`, with and without unstable zeros.
    #[test]
    fn the_held_inverse_tracks_the_reference_half_a_sample_late() {
        for spec in ["stage-case8", "stage-case1", "ch6"] {
            let plant = from_spec(spec).unwrap();
            let r = default_step();
            let p = Problem::new(&plant, &r, 400e-6, None).unwrap();
            let ff = design(Method::Cpmi, &p, 0.0).unwrap();
            let (mut on_time, mut late) = (0.0f64, 0.0f64);
            for (i, y) in ff.y_nominal.iter().enumerate() {
                let t = ff.time(i);
                on_time = on_time.max((y - r.eval(t, 0)).abs());
                late = late.max((y - r.eval(t - 0.5 * p.ts(), 0)).abs());
            }
            assert!(late < 0.1 * on_time, "{spec}: {late:e} against {on_time:e}");
            assert!(ff.preactuation_time >= 0.0 && ff.shift.is_none());
        }
    }
}
