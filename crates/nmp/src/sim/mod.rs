//! Exact sampled-data simulation of the 2-DOF loops of Figs. 2.1 and 2.4, and the metrics of
//! Table 2.2.
//!
//! Per sample `k`: the plant output `y_k = y(kT)` is measured, the feedback error is
//! `e_k = y_nominal,k - y_k` (the correct 2-DOF error of Figs. 2.1/2.4; with `fb-only`, or as an
//! option the wrong error of Fig. 2.23, `e_k = r_k - y_k`), the feedback input
//! `u_fb,k = C[z] e_k` is computed by the controller's biquads (the loop is stepped by the
//! `nmp-rt` blocks a controller runs: [`nmp_rt::TwoDof`] and [`nmp_rt::StateSpace`]) and `u_k = u_ff,k + u_fb,k` is held over `[kT, (k+1)T)`. The
//! continuous plant is propagated exactly (matrix exponentials), and its output is recorded on
//! an intersample grid too.

use crate::control::PidDesign;
use crate::ff::{Feedforward, FfError, Problem};
use crate::lti::{Continuous, Ss, ZohSimulator};
use crate::plants::Plant;
use nmp_rt::Biquad;
use serde::Serialize;

/// Intersample points per sample by default.
pub const DEFAULT_SUBSTEPS: usize = 20;

/// Which error the feedback acts on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ErrorMode {
    /// `y_nominal - y` (Figs. 2.1, 2.4).
    Nominal,
    /// `r - y` (Fig. 2.23; and the only choice without feedforward).
    Reference,
}

/// Options of a closed-loop simulation.
#[derive(Debug, Clone)]
pub struct SimOptions<'a> {
    /// The feedback controller; `None` runs the feedforward open loop.
    pub feedback: Option<&'a PidDesign>,
    /// The error the feedback acts on.
    pub error_mode: ErrorMode,
    /// The plant actually driven (model mismatch); `None`: the nominal plant.
    pub true_plant: Option<&'a Plant>,
    /// Intersample points per sample.
    pub substeps: usize,
}

impl Default for SimOptions<'_> {
    fn default() -> Self {
        SimOptions {
            feedback: None,
            error_mode: ErrorMode::Nominal,
            true_plant: None,
            substeps: DEFAULT_SUBSTEPS,
        }
    }
}

impl<'a> SimOptions<'a> {
    /// The default options with `fb` closing the 2-DOF loop.
    pub fn with_feedback(fb: &'a PidDesign) -> Self {
        SimOptions {
            feedback: Some(fb),
            ..Default::default()
        }
    }
}

/// A simulated run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Trace {
    /// Sampling period.
    pub ts: f64,
    /// First sample index.
    pub k0: i64,
    /// Samples per frame of the feedforward.
    pub frame_samples: usize,
    /// Reference at the samples.
    pub r: Vec<f64>,
    /// Output at the samples.
    pub y: Vec<f64>,
    /// Nominal output at the samples.
    pub y_nominal: Vec<f64>,
    /// Feedforward input.
    pub u_ff: Vec<f64>,
    /// Feedback input.
    pub u_fb: Vec<f64>,
    /// Intersample points per sample.
    pub substeps: usize,
    /// Output on the intersample grid, `substeps` per sample.
    pub y_fine: Vec<f64>,
    /// Reference on the intersample grid.
    pub r_fine: Vec<f64>,
}

impl Trace {
    /// The largest `|r - y|` on the samples `k ≡ 0 (mod every)` (the frames of a multirate
    /// feedforward with `every`-sample frames, Table 6.1).
    pub fn max_error_every(&self, every: i64) -> f64 {
        self.y
            .iter()
            .zip(&self.r)
            .enumerate()
            .filter(|(i, _)| (self.k0 + *i as i64).rem_euclid(every.max(1)) == 0)
            .map(|(_, (y, r))| (r - y).abs())
            .fold(0.0, f64::max)
    }

    /// Time of sample `i`.
    pub fn time(&self, i: usize) -> f64 {
        (self.k0 + i as i64) as f64 * self.ts
    }
}

/// Capacity of the runtime plant block: plants up to this order are simulated.
pub const RUNTIME_ORDER: usize = 48;
/// Feedback sections the runtime controller holds.
pub const RUNTIME_SECTIONS: usize = 6;

/// Runs the loop over the feedforward's window (from its first sample, or `t = 0` if later, to
/// the problem's `t_stop`).
///
/// The loop is stepped by the `nmp-rt` blocks a controller runs: the sampled plant as an
/// [`nmp_rt::StateSpace`], the controller as an [`nmp_rt::TwoDof`] (feedforward playback from
/// the design's table, the nominal output from its table, the feedback sections). With
/// `substeps = 0` only the outputs at the samples are computed (no intersample grid).
pub fn simulate(p: &Problem, ff: &Feedforward, opts: &SimOptions) -> Result<Trace, FfError> {
    // the trace: five values a sample and the intersample grid, checked before allocating
    let samples = (p.t_stop / p.ts).ceil() - (ff.k0.min(0) as f64);
    p.check_budget(
        "the simulation's trace",
        samples * (5 + opts.substeps) as f64,
    )?;
    let plant = opts.true_plant.unwrap_or(p.plant);
    let ss: Ss<Continuous> = Ss::from_tf(plant.tf())?;
    let sim = ZohSimulator::new(&ss, p.ts, opts.substeps.max(1))?;
    // a plant block sized to the order (its loops unroll), up to order 12; larger ones share
    // the capacity-48 block
    macro_rules! sized {
        ($($n:literal)*) => {
            match sim.order() {
                $($n => run(p, ff, opts, &sim, sim.runtime::<$n>()?),)*
                _ => run(p, ff, opts, &sim, sim.runtime::<RUNTIME_ORDER>()?),
            }
        };
    }
    sized!(1 2 3 4 5 6 7 8 9 10 11 12)
}

fn run<const N: usize>(
    p: &Problem,
    ff: &Feedforward,
    opts: &SimOptions,
    sim: &ZohSimulator,
    mut block: nmp_rt::StateSpace<N>,
) -> Result<Trace, FfError> {
    let fine = opts.substeps > 0;
    let substeps = if fine { sim.substeps() } else { 0 };
    let k0 = ff.k0.min(0);
    let k1 = p.sample_ceil(p.t_stop);
    let len = (k1 - k0).max(1) as usize;
    // the feedback sections, padded with identity sections; none at all: a zero gain
    let mut sections = [Biquad::new(1.0, 0.0, 0.0, 0.0, 0.0); RUNTIME_SECTIONS];
    match opts.feedback {
        Some(d) => {
            if d.sections.len() > RUNTIME_SECTIONS {
                return Err(FfError::InvalidArgument(format!(
                    "the feedback controller has {} sections; the runtime controller holds {RUNTIME_SECTIONS}",
                    d.sections.len()
                )));
            }
            for (slot, c) in sections.iter_mut().zip(&d.sections) {
                *slot = Biquad::from_array(*c);
            }
        }
        None => sections[0] = Biquad::new(0.0, 0.0, 0.0, 0.0, 0.0),
    }
    let mode = if ff.method.feedback_on_reference() {
        ErrorMode::Reference
    } else {
        opts.error_mode
    };
    let r: Vec<f64> = (0..len)
        .map(|i| p.reference.eval((k0 + i as i64) as f64 * p.ts, 0))
        .collect();
    let y_nom_final = ff.y_nominal.last().copied().unwrap_or(0.0);
    let nominal_table = nmp_rt::TablePlayback::new(&ff.y_nominal, ff.k0, y_nom_final, k0);
    let nominal = match mode {
        ErrorMode::Nominal => nominal_table.clone(),
        ErrorMode::Reference => nmp_rt::TablePlayback::new(&r, k0, 0.0, k0),
    };
    let mut ctrl = nmp_rt::TwoDof::<RUNTIME_SECTIONS, 1>::new(
        nmp_rt::TablePlayback::new(&ff.u, ff.k0, ff.u_final, k0),
        nmp_rt::Nominal::Table(nominal),
        sections,
    );
    let mut tr = Trace {
        ts: p.ts,
        k0,
        frame_samples: ff.frame_samples,
        // the reference table itself, moved in after the loop
        r: Vec::new(),
        y: Vec::with_capacity(len),
        y_nominal: Vec::with_capacity(len),
        u_ff: Vec::with_capacity(len),
        u_fb: Vec::with_capacity(len),
        substeps,
        y_fine: Vec::with_capacity(len * substeps),
        r_fine: Vec::with_capacity(len * substeps),
    };
    let d = block.feedthrough();
    for i in 0..len {
        let k = k0 + i as i64;
        let y = block.output();
        let u = ctrl.step(y);
        let (uff, ufb) = ctrl.last_parts();
        tr.y.push(y + d * u);
        tr.y_nominal.push(nominal_table.at(k));
        tr.u_ff.push(uff);
        tr.u_fb.push(ufb);
        if fine {
            sim.intersample_from(block.state(), u, &mut tr.y_fine);
            let t = k as f64 * p.ts;
            for j in 0..substeps {
                tr.r_fine
                    .push(p.reference.eval(t + p.ts * j as f64 / substeps as f64, 0));
            }
        }
        block.advance(u);
    }
    tr.r = r;
    Ok(tr)
}

/// The figures of Table 2.2 and the JSON contract of `nmp simulate`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Metrics {
    /// Largest `|r - y|` at the frames `t = i T_r` (every sample for single-rate methods).
    pub max_error_frames: f64,
    /// Largest `|r - y|` at the samples.
    pub max_error_samples: f64,
    /// Largest `|r - y|` on the samples that are not frames (PPTC's ripple between frames);
    /// equals `max_error_samples` for single-rate methods.
    pub max_error_between_frames: f64,
    /// Largest `|r - y|` on the intersample grid.
    pub max_error_intersample: f64,
    /// Largest `|r - y|` at the frames with `t ≥ 0`.
    pub max_error_after_preactuation: f64,
    /// Largest `|r - y|` on the intersample grid after the motion ends.
    pub max_error_after_motion: f64,
    /// Largest `|u|`.
    pub max_abs_input: f64,
    /// Largest `|u_fb|`.
    pub max_abs_feedback: f64,
    /// Largest excursion of `y` opposite to the move (on the intersample grid).
    pub undershoot: f64,
    /// RMS of `r - y` at the samples.
    pub rms_error_samples: f64,
}

/// Largest `|r - y|` on the intersample grid within `[t_from, t_to]` (Table 3.1 reports
/// `0.04 s ≤ t ≤ 0.06 s`).
pub fn max_error_within(tr: &Trace, t_from: f64, t_to: f64) -> f64 {
    let dt = tr.ts / tr.substeps as f64;
    tr.y_fine
        .iter()
        .zip(&tr.r_fine)
        .enumerate()
        .filter(|(j, _)| {
            let t = tr.k0 as f64 * tr.ts + *j as f64 * dt;
            t >= t_from - 1e-12 && t <= t_to + 1e-12
        })
        .map(|(_, (y, r))| (r - y).abs())
        .fold(0.0, f64::max)
}

/// Computes the metrics of a trace for the reference `p.reference`.
pub fn metrics(p: &Problem, tr: &Trace) -> Metrics {
    let n = tr.frame_samples.max(1) as i64;
    let mut m = Metrics {
        max_error_frames: 0.0,
        max_error_samples: 0.0,
        max_error_between_frames: 0.0,
        max_error_intersample: 0.0,
        max_error_after_preactuation: 0.0,
        max_error_after_motion: 0.0,
        max_abs_input: 0.0,
        max_abs_feedback: 0.0,
        undershoot: 0.0,
        rms_error_samples: 0.0,
    };
    let mut sq = 0.0;
    for i in 0..tr.y.len() {
        let k = tr.k0 + i as i64;
        let e = (tr.r[i] - tr.y[i]).abs();
        sq += e * e;
        m.max_error_samples = m.max_error_samples.max(e);
        if k.rem_euclid(n) == 0 {
            m.max_error_frames = m.max_error_frames.max(e);
            if k >= 0 {
                m.max_error_after_preactuation = m.max_error_after_preactuation.max(e);
            }
        }
        if n == 1 || k.rem_euclid(n) != 0 {
            m.max_error_between_frames = m.max_error_between_frames.max(e);
        }
        let u = tr.u_ff[i] + tr.u_fb[i];
        m.max_abs_input = m.max_abs_input.max(u.abs());
        m.max_abs_feedback = m.max_abs_feedback.max(tr.u_fb[i].abs());
    }
    m.rms_error_samples = (sq / tr.y.len().max(1) as f64).sqrt();
    let sign = p.reference.final_value().signum();
    let end = p.reference.end();
    for (j, (y, r)) in tr.y_fine.iter().zip(&tr.r_fine).enumerate() {
        let e = (r - y).abs();
        m.max_error_intersample = m.max_error_intersample.max(e);
        let t = tr.k0 as f64 * tr.ts + j as f64 * tr.ts / tr.substeps as f64;
        if t >= end {
            m.max_error_after_motion = m.max_error_after_motion.max(e);
        }
        m.undershoot = m.undershoot.max(-sign * y);
    }
    m
}

#[cfg(test)]
mod tests;
