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
//!
//! A [`Sensor`] in the options measures the output as a stage's encoder would: white noise
//! and quantization to the encoder step; the feedback acts on the measured output, and the
//! metrics at the samples are those of the measured output (the error a stage reports, as the
//! experiment row of Table 2.2); the intersample grid stays the plant's true output.

pub mod advise;
pub mod compare;
pub mod sweep;

use crate::control::PidDesign;
use crate::ff::{Feedforward, FfError, Problem};
use crate::lti::{Continuous, Ss, ZohSimulator};
use crate::plants::Plant;
use nmp_rt::Biquad;
use serde::Serialize;

pub use crate::lti::sim::DEFAULT_SUBSTEPS;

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
    /// The sensor measuring the output at the samples; `None`: the exact output.
    pub sensor: Option<Sensor>,
}

impl Default for SimOptions<'_> {
    fn default() -> Self {
        SimOptions {
            feedback: None,
            error_mode: ErrorMode::Nominal,
            true_plant: None,
            substeps: DEFAULT_SUBSTEPS,
            sensor: None,
        }
    }
}

/// A position sensor at the samples: white Gaussian noise of RMS `noise_rms` added to the
/// output, then quantized to `quantization` (the encoder step: the reading is a whole number
/// of steps). The noise of sample `k` is the normal draw at counter `k` of stream `stream` of
/// `seed` ([`crate::stats::random::normal`]), so it depends on the time, not on the run: two methods run
/// with the same sensor see the same noise at the same instants.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Sensor {
    /// Quantization step \[output unit\]; 0: none.
    pub quantization: f64,
    /// RMS of the white measurement noise \[output unit\]; 0: none.
    pub noise_rms: f64,
    /// The seed of the noise.
    pub seed: u64,
    /// The stream of the noise (a study's sample index).
    pub stream: u64,
}

/// Keeps the noise of a sensor apart from other draws of the same seed and stream.
const NOISE_KEY: u64 = 0x6e6f_6973_655f_6b31;

impl Sensor {
    /// The reading of output `y` at sample `k`.
    #[inline]
    pub fn measure(&self, k: i64, y: f64) -> f64 {
        let noisy = if self.noise_rms > 0.0 {
            y + self.noise_rms
                * crate::stats::random::normal(self.seed ^ NOISE_KEY, self.stream, k as u64)
        } else {
            y
        };
        if self.quantization > 0.0 {
            self.quantization * (noisy / self.quantization).round()
        } else {
            noisy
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

    /// The row of sample `i` in the columns [`TRACE_COLUMNS`] (what `nmp simulate --out`
    /// writes and the C loop of `nmp export` prints): `u = u_ff + u_fb`, `error = r - y`.
    pub fn row(&self, i: usize) -> [f64; 8] {
        [
            self.time(i),
            self.r[i],
            self.y[i],
            self.y_nominal[i],
            self.u_ff[i],
            self.u_fb[i],
            self.u_ff[i] + self.u_fb[i],
            self.r[i] - self.y[i],
        ]
    }
}

/// The columns of a trace's rows ([`Trace::row`]).
pub const TRACE_COLUMNS: [&str; 8] = ["t", "r", "y", "y_nominal", "u_ff", "u_fb", "u", "error"];

// the loop's capacity and its check live with the feedback design, which samples the same loop
pub use crate::control::{RUNTIME_ORDER, check_loop_states};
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
    p.check_budget(
        "the simulation's trace",
        run_samples(p, ff) * (5 + opts.substeps) as f64,
    )?;
    let mut sink = TraceSink::default();
    simulate_into(p, ff, opts, &mut sink)?;
    let mut tr = sink.trace.expect("the run starts the trace");
    tr.r = sink.r;
    Ok(tr)
}

/// The metrics of the run that [`simulate`] would trace, computed while stepping: no trace is
/// kept (the reference table is the only per-sample storage), so a run of 1e6 samples needs
/// tens of megabytes instead of hundreds. The figures are those of [`metrics`] on the trace,
/// bit for bit.
pub fn simulate_metrics(
    p: &Problem,
    ff: &Feedforward,
    opts: &SimOptions,
) -> Result<Metrics, FfError> {
    Ok(simulate_figures(p, ff, opts)?.metrics)
}

/// The metrics of a run and the RMS of its feedback input.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunFigures {
    /// The metrics, as [`simulate_metrics`] gives them.
    pub metrics: Metrics,
    /// RMS of the feedback input `u_fb` over the samples of the run.
    pub rms_feedback: f64,
}

/// [`simulate_metrics`] with the RMS of the feedback input beside the metrics.
pub fn simulate_figures(
    p: &Problem,
    ff: &Feedforward,
    opts: &SimOptions,
) -> Result<RunFigures, FfError> {
    p.check_budget("the simulation's reference table", run_samples(p, ff))?;
    let mut sink = MetricsSink {
        acc: None,
        problem: p,
    };
    simulate_into(p, ff, opts, &mut sink)?;
    let acc = sink.acc.expect("the run starts the metrics");
    let rms_feedback = (acc.sq_fb / acc.samples.max(1) as f64).sqrt();
    Ok(RunFigures {
        metrics: acc.finish(),
        rms_feedback,
    })
}

/// The samples a run of `ff` steps, from its first sample (or `t = 0`) to `t_stop`, counted
/// before anything is allocated.
fn run_samples(p: &Problem, ff: &Feedforward) -> f64 {
    (p.t_stop() / p.ts()).ceil() - (ff.k0.min(0) as f64)
}

/// What a run hands on at each sample: the reference, output, nominal output and inputs, and
/// the output and reference on the intersample grid.
trait Sink {
    /// Whether it keeps the samples (and wants the trace's vectors allocated).
    fn stores(&self) -> bool;
    /// Called once before the first sample.
    fn start(&mut self, header: Trace);
    /// Sample `i` (index `k0 + i`).
    fn sample(&mut self, i: usize, r: f64, y: f64, y_nominal: f64, u_ff: f64, u_fb: f64);
    /// Called once after the last sample, with the reference table.
    fn end(&mut self, r: Vec<f64>);
    /// The intersample grid of sample `i`.
    fn fine(&mut self, i: usize, y: &[f64], r: &[f64]);
}

#[derive(Default)]
struct TraceSink {
    trace: Option<Trace>,
    r: Vec<f64>,
}

impl Sink for TraceSink {
    fn stores(&self) -> bool {
        true
    }
    fn start(&mut self, header: Trace) {
        self.trace = Some(header);
    }
    fn end(&mut self, r: Vec<f64>) {
        self.r = r;
    }
    fn sample(&mut self, _i: usize, _r: f64, y: f64, y_nominal: f64, u_ff: f64, u_fb: f64) {
        let tr = self.trace.as_mut().expect("started");
        tr.y.push(y);
        tr.y_nominal.push(y_nominal);
        tr.u_ff.push(u_ff);
        tr.u_fb.push(u_fb);
    }
    fn fine(&mut self, _i: usize, y: &[f64], r: &[f64]) {
        let tr = self.trace.as_mut().expect("started");
        tr.y_fine.extend_from_slice(y);
        tr.r_fine.extend_from_slice(r);
    }
}

struct MetricsSink<'a, 'p> {
    acc: Option<MetricsAccumulator>,
    problem: &'a Problem<'p>,
}

impl Sink for MetricsSink<'_, '_> {
    fn stores(&self) -> bool {
        false
    }
    fn start(&mut self, header: Trace) {
        self.acc = Some(MetricsAccumulator::new(self.problem, &header));
    }
    fn end(&mut self, _r: Vec<f64>) {}
    fn sample(&mut self, i: usize, r: f64, y: f64, _y_nominal: f64, u_ff: f64, u_fb: f64) {
        if let Some(a) = self.acc.as_mut() {
            a.sample(i, r, y, u_ff, u_fb);
        }
    }
    fn fine(&mut self, _i: usize, y: &[f64], r: &[f64]) {
        if let Some(a) = self.acc.as_mut() {
            for (y, r) in y.iter().zip(r) {
                a.fine(*y, *r);
            }
        }
    }
}

/// `*m = max(*m, v)`, a NaN `v` included (it sticks, as it should in an error figure): the
/// plain comparison is cheaper than `f64::max` in the per-sample loop.
#[inline(always)]
fn up(m: &mut f64, v: f64) {
    if v > *m || v.is_nan() {
        *m = v;
    }
}

/// The metrics of a run accumulated sample by sample, in the order [`metrics`] reads a trace.
struct MetricsAccumulator {
    m: Metrics,
    k0: i64,
    n: i64,
    ts: f64,
    substeps: usize,
    sign: f64,
    end: f64,
    sq: f64,
    sq_fb: f64,
    samples: usize,
    fine_index: usize,
    /// `k mod n` of the last sample, and that sample's index.
    phase: i64,
    phase_of: usize,
}

impl MetricsAccumulator {
    fn new(p: &Problem, header: &Trace) -> Self {
        MetricsAccumulator {
            m: Metrics {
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
            },
            k0: header.k0,
            n: header.frame_samples.max(1) as i64,
            ts: header.ts,
            substeps: header.substeps,
            // the move's direction: a step's final value, a scan's stroke (a scan ends at
            // rest, where the final value's sign is rounding); no motion, no undershoot
            sign: match p.reference().extreme() {
                0.0 => 0.0,
                x => x.signum(),
            },
            end: p.reference().end(),
            sq: 0.0,
            sq_fb: 0.0,
            samples: 0,
            fine_index: 0,
            phase: 0,
            phase_of: 0,
        }
    }

    fn sample(&mut self, i: usize, r: f64, y: f64, u_ff: f64, u_fb: f64) {
        let m = &mut self.m;
        let n = self.n;
        let k = self.k0 + i as i64;
        // the position within the frame, counted rather than divided (samples come in order)
        if i == 0 || self.phase_of != i - 1 {
            self.phase = k.rem_euclid(n);
        } else {
            self.phase += 1;
            if self.phase == n {
                self.phase = 0;
            }
        }
        self.phase_of = i;
        let e = (r - y).abs();
        self.sq += e * e;
        self.sq_fb += u_fb * u_fb;
        self.samples += 1;
        up(&mut m.max_error_samples, e);
        if self.phase == 0 {
            up(&mut m.max_error_frames, e);
            if k >= 0 {
                up(&mut m.max_error_after_preactuation, e);
            }
        }
        if n == 1 || self.phase != 0 {
            up(&mut m.max_error_between_frames, e);
        }
        let u = u_ff + u_fb;
        up(&mut m.max_abs_input, u.abs());
        up(&mut m.max_abs_feedback, u_fb.abs());
    }

    fn fine(&mut self, y: f64, r: f64) {
        let m = &mut self.m;
        let e = (r - y).abs();
        m.max_error_intersample = m.max_error_intersample.max(e);
        let t = self.k0 as f64 * self.ts + self.fine_index as f64 * self.ts / self.substeps as f64;
        if t >= self.end {
            m.max_error_after_motion = m.max_error_after_motion.max(e);
        }
        m.undershoot = m.undershoot.max(-self.sign * y);
        self.fine_index += 1;
    }

    fn finish(mut self) -> Metrics {
        self.m.rms_error_samples = (self.sq / self.samples.max(1) as f64).sqrt();
        self.m
    }
}

/// The plant block of the loop: `plant` (its delay included) sampled exactly at `ts` with
/// `substeps` intersample points (at least one), its order checked against the runtime
/// block's capacity. `nmp::study::export` writes the same matrices for a C loop.
pub fn sampled_plant(plant: &Plant, ts: f64, substeps: usize) -> Result<ZohSimulator, FfError> {
    check_loop_states(plant, ts)?;
    let ss: Ss<Continuous> = plant.realization()?;
    Ok(ZohSimulator::with_delay(
        &ss,
        ts,
        substeps.max(1),
        plant.delay(),
    )?)
}

/// The samples the loop runs over: the first sample index (the feedforward's first sample, or
/// `t = 0` if later) and the count, to the problem's `t_stop`.
pub fn loop_window(p: &Problem, ff: &Feedforward) -> (i64, usize) {
    let k0 = ff.k0.min(0);
    let k1 = p.sample_ceil(p.t_stop());
    (k0, (k1 - k0).max(1) as usize)
}

/// Runs the loop, handing every sample to `sink`.
fn simulate_into(
    p: &Problem,
    ff: &Feedforward,
    opts: &SimOptions,
    sink: &mut impl Sink,
) -> Result<(), FfError> {
    let plant = opts.true_plant.unwrap_or(p.plant());
    let sim = sampled_plant(plant, p.ts(), opts.substeps)?;
    // a plant block sized to the order (its loops unroll), up to order 12; larger ones share
    // the capacity-48 block
    // and a controller block sized to the feedback's sections (2: the automatic PID; 3: with
    // a second lead; up to 6 for a user's controller): identity pads cost a fifth of a step
    let sections = opts.feedback.map_or(1, |d| d.sections.len());
    macro_rules! sized {
        ($s:literal; $($n:literal)*) => {
            match sim.order() {
                $($n => run::<$n, $s>(p, ff, opts, &sim, sim.runtime::<$n>()?, sink),)*
                _ => run::<RUNTIME_ORDER, $s>(p, ff, opts, &sim, sim.runtime::<RUNTIME_ORDER>()?, sink),
            }
        };
    }
    match sections {
        0..=2 => sized!(2; 1 2 3 4 5 6 7 8 9 10 11 12),
        3 => sized!(3; 1 2 3 4 5 6 7 8 9 10 11 12),
        _ => sized!(6; 1 2 3 4 5 6 7 8 9 10 11 12),
    }
}

fn run<const N: usize, const S: usize>(
    p: &Problem,
    ff: &Feedforward,
    opts: &SimOptions,
    sim: &ZohSimulator,
    mut block: nmp_rt::StateSpace<N>,
    sink: &mut impl Sink,
) -> Result<(), FfError> {
    let fine = opts.substeps > 0;
    let substeps = if fine { sim.substeps() } else { 0 };
    let (k0, len) = loop_window(p, ff);
    // the feedback sections, padded with identity sections; none at all: a zero gain
    let mut sections = [Biquad::new(1.0, 0.0, 0.0, 0.0, 0.0); S];
    match opts.feedback {
        Some(d) => {
            if d.sections.len() > S.min(RUNTIME_SECTIONS) {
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
    // the reference at the samples: the whole table where it is kept or fed back, else only
    // the samples of the motion (rest before it, the final value after it)
    let full = sink.stores() || mode == ErrorMode::Reference;
    let at = |i: usize| p.reference().eval((k0 + i as i64) as f64 * p.ts(), 0);
    let (r_from, r_to) = if full {
        (0, len)
    } else {
        let first = ((p.reference().start() / p.ts()).floor() as i64 - 1 - k0).clamp(0, len as i64);
        let last = ((p.reference().end() / p.ts()).ceil() as i64 + 1 - k0).clamp(first, len as i64);
        (first as usize, last as usize)
    };
    let r: Vec<f64> = (r_from..r_to).map(at).collect();
    let r_final = p.reference().final_value();
    let r_at = |i: usize| {
        if i < r_from {
            0.0
        } else if i >= r_to {
            r_final
        } else {
            r[i - r_from]
        }
    };
    let y_nom_final = ff.y_nominal.last().copied().unwrap_or(0.0);
    let nominal_table = nmp_rt::TablePlayback::new(&ff.y_nominal, ff.k0, y_nom_final, k0);
    let nominal = match mode {
        ErrorMode::Nominal => nominal_table.clone(),
        ErrorMode::Reference => nmp_rt::TablePlayback::new(&r, k0, 0.0, k0),
    };
    let mut ctrl = nmp_rt::TwoDof::<S, 1>::new(
        nmp_rt::TablePlayback::new(&ff.u, ff.k0, ff.u_final, k0),
        nmp_rt::Nominal::Table(nominal),
        sections,
    );
    let keep = sink.stores();
    let cap = if keep { len } else { 0 };
    let header = Trace {
        ts: p.ts(),
        k0,
        frame_samples: ff.frame_samples,
        // the reference table itself, moved in after the loop
        r: Vec::new(),
        y: Vec::with_capacity(cap),
        y_nominal: Vec::with_capacity(cap),
        u_ff: Vec::with_capacity(cap),
        u_fb: Vec::with_capacity(cap),
        substeps,
        y_fine: Vec::with_capacity(cap * substeps),
        r_fine: Vec::with_capacity(cap * substeps),
    };
    sink.start(header);
    let d = block.feedthrough();
    let mut y_fine = Vec::with_capacity(substeps);
    let mut r_fine = Vec::with_capacity(substeps);
    for i in 0..len {
        let k = k0 + i as i64;
        let y = match &opts.sensor {
            Some(s) => s.measure(k, block.output()),
            None => block.output(),
        };
        let u = ctrl.step(y);
        let (uff, ufb) = ctrl.last_parts();
        let y_nom = if keep { nominal_table.at(k) } else { 0.0 };
        sink.sample(i, r_at(i), y + d * u, y_nom, uff, ufb);
        if fine {
            y_fine.clear();
            r_fine.clear();
            sim.intersample_from(block.state(), u, &mut y_fine);
            let t = k as f64 * p.ts();
            for j in 0..substeps {
                r_fine.push(
                    p.reference()
                        .eval(t + p.ts() * j as f64 / substeps as f64, 0),
                );
            }
            sink.fine(i, &y_fine, &r_fine);
        }
        block.advance(u);
        if i % nmp_rt::FLUSH_EVERY == 0 {
            block.flush_tiny();
            ctrl.flush_tiny();
        }
    }
    sink.end(r);
    Ok(())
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
    /// Largest excursion of `y` beyond the rest (0) opposite to the move (on the intersample
    /// grid), the move's direction being that of the reference's largest excursion
    /// ([`crate::traj::PiecewisePolynomial::extreme`]): a step's final value, a scan's stroke.
    /// A scan's return to rest is not undershoot; its overshoot beyond the stroke is not
    /// counted here either.
    pub undershoot: f64,
    /// RMS of `r - y` at the samples.
    pub rms_error_samples: f64,
}

impl Metrics {
    /// The figure the dissertation's tables (2.2, 9.1-9.3) give for `method`: PPTC's is its
    /// error between the frames (it is exact at them), every other method's the largest error
    /// at the samples.
    pub fn table_error(&self, method: crate::ff::Method) -> f64 {
        if method == crate::ff::Method::Pptc {
            self.max_error_between_frames
        } else {
            self.max_error_samples
        }
    }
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

/// Computes the metrics of a trace for the reference `p.reference()`.
pub fn metrics(p: &Problem, tr: &Trace) -> Metrics {
    let mut acc = MetricsAccumulator::new(p, tr);
    for i in 0..tr.y.len() {
        acc.sample(i, tr.r[i], tr.y[i], tr.u_ff[i], tr.u_fb[i]);
    }
    for (y, r) in tr.y_fine.iter().zip(&tr.r_fine) {
        acc.fine(*y, *r);
    }
    acc.finish()
}

#[cfg(test)]
mod tests;
