//! The one-trial amplification of the error by a law, on the loops of the plants and on a
//! measured FRF, and how a law is adjusted until it no longer amplifies (the module docs of
//! [`crate::learn`]: convergence on the plants).

use super::filter::ErrorFilter;
use super::law::{LawKind, NormOptimal};
use super::model::{LoopModel, grid};
use crate::control::PidDesign;
use crate::ff::FfError;

/// The one-trial amplification of the error by `law` on the loop `truth` when it learns on
/// `model`, in the frequency domain of long trials: `max_ω |1 - G_true(ω) L(ω) Q(ω)|` with
/// `L = γ G* / (|G|² + (β_Δ + β_u) g²)` and `Q = |H|²` the zero-phase filter on the error
/// (1 without one) (below 1: every trial shrinks the error at every frequency; the input
/// weight's own term, which pulls the input towards zero, left out).
/// Returns it and the frequency \[rad/sample\] where it is largest.
pub fn contraction(model: &LoopModel, truth: &LoopModel, law: &NormOptimal) -> (f64, f64) {
    contraction_on(
        &model.grid_response(),
        &truth.grid_response(),
        model.gain,
        model.ts,
        law,
    )
}

/// [`contraction`] from the two loops' responses on the grid (`g` the model's, of largest gain
/// `gain`), which a study computes once and tries every law on.
pub fn contraction_on(
    g: &[num_complex::Complex64],
    gt: &[num_complex::Complex64],
    gain: f64,
    ts: f64,
    law: &NormOptimal,
) -> (f64, f64) {
    contraction_at(grid(), g, gt, gain, ts, law)
}

/// [`contraction_on`] at the frequencies `ws` \[rad/sample\] of the responses.
pub(super) fn contraction_at(
    ws: impl Iterator<Item = f64>,
    g: &[num_complex::Complex64],
    gt: &[num_complex::Complex64],
    gain: f64,
    ts: f64,
    law: &NormOptimal,
) -> (f64, f64) {
    let w2 = (law.change_weight + law.input_weight) * gain * gain;
    let filter = law.error_filter_hz.map(|hz| ErrorFilter::new(hz, ts));
    ws.zip(g.iter().zip(gt))
        .map(|(w, (g, gt))| {
            let q = filter.as_ref().map_or(1.0, |f| f.zero_phase_gain(w));
            let l = g.conj() * (law.learning_gain * q) / (g.norm_sqr() + w2);
            ((1.0 - gt * l).norm(), w)
        })
        .fold((0.0, 0.0), |best, c| if c.0 > best.0 { c } else { best })
}

/// The loop from the feedforward to the output as measured: at each line of a measured FRF of
/// the plant `P_m(f)` below the Nyquist frequency, `G_m = P̂ / (1 + C P̂)` with `P̂ = P_m
/// (1 - e^{-jωTs}) / (jωTs)` the sampled plant (the hold's response; aliasing left out, as the
/// plant rolls off) and `C(e^{jωTs})` the discrete feedback (`G_m = P̂` without feedback),
/// beside the model's loop at the same frequencies. The check that frequency-domain ILC
/// practice uses, because it needs no parametric model: [`MeasuredLoop::contraction`].
#[derive(Debug, Clone)]
pub struct MeasuredLoop {
    /// The lines used \[rad/sample\].
    pub w: Vec<f64>,
    /// The model's loop there.
    pub model: Vec<num_complex::Complex64>,
    /// The measured loop there.
    pub measured: Vec<num_complex::Complex64>,
    /// Lines at or above the Nyquist frequency, left out.
    pub above_nyquist: usize,
    gain: f64,
    ts: f64,
}

impl MeasuredLoop {
    /// The loop of the FRF `frf` (frequencies in Hz) closed by `feedback` beside `model`.
    pub fn new(
        frf: &crate::ident::FitData,
        model: &LoopModel,
        feedback: Option<&PidDesign>,
    ) -> Result<Self, FfError> {
        use num_complex::Complex64;
        let ts = model.ts;
        let (mut w, mut mdl, mut measured) = (Vec::new(), Vec::new(), Vec::new());
        let mut above = 0;
        for (&hz, &p) in frf.hz.iter().zip(&frf.response) {
            let wn = std::f64::consts::TAU * hz * ts;
            if !(hz > 0.0 && wn < std::f64::consts::PI) {
                above += usize::from(hz > 0.0);
                continue;
            }
            let jw = Complex64::new(0.0, wn);
            let hold = (1.0 - (-jw).exp()) / jw;
            let ph = p * hold;
            let g = match feedback {
                Some(fb) => {
                    let c = fb.discrete.eval(Complex64::from_polar(1.0, wn));
                    ph / (1.0 + c * ph)
                }
                None => ph,
            };
            if !(g.re.is_finite() && g.im.is_finite()) {
                return Err(FfError::InvalidArgument(format!(
                    "the measured loop is not finite at {hz} Hz"
                )));
            }
            w.push(wn);
            mdl.push(model.frequency_response(wn));
            measured.push(g);
        }
        if w.is_empty() {
            return Err(FfError::InvalidArgument(format!(
                "the FRF has no line between 0 and the Nyquist frequency {} Hz of Ts = {ts} s",
                0.5 / ts
            )));
        }
        Ok(MeasuredLoop {
            w,
            model: mdl,
            measured,
            above_nyquist: above,
            gain: model.gain,
            ts,
        })
    }

    /// `max |1 - G_m L Q|` over the lines ([`contraction`]'s bound on the measured loop) and
    /// the line \[rad/sample\] where it is largest.
    pub fn contraction(&self, law: &NormOptimal) -> (f64, f64) {
        contraction_at(
            self.w.iter().copied(),
            &self.model,
            &self.measured,
            self.gain,
            self.ts,
            law,
        )
    }
}

/// How far above 1 the one-trial amplification may lie and still count as not amplifying: at
/// frequencies that the error filter stops (or that the loop does not pass) a trial leaves the
/// error as it was, an amplification of 1 to rounding.
pub const CONTRACTION_SLACK: f64 = 1e-9;

/// The learning gains tried, in turn, where a trial would amplify the error with the gain 1.
pub const LOWER_GAINS: [f64; 5] = [0.9, 0.8, 0.7, 0.5, 0.3];

/// The largest change weight the study raises `β_Δ` to where a trial would amplify the error.
pub const MAX_CHANGE_WEIGHT: f64 = 1e-2;

/// Adjusts `law` until `worst` (its largest one-trial amplification, and where) no longer
/// exceeds 1: the gain lowered in turn ([`LOWER_GAINS`]) unless the user gave one
/// (`gain_given`), then (norm-optimal) the change weight raised up to [`MAX_CHANGE_WEIGHT`]
/// unless the user gave one (`change_weight_given`); what was done goes to `notes`. Returns the
/// amplification reached and where \[rad/sample\] (`ts` for the notes' hertz).
pub fn settle(
    kind: LawKind,
    law: &mut NormOptimal,
    worst: &dyn Fn(&NormOptimal) -> (f64, f64),
    ts: f64,
    given: Given,
    notes: &mut Vec<String>,
) -> (f64, f64) {
    let mut amplification = worst(law);
    let default_gain = law.learning_gain;
    if amplification.0 > 1.0 + CONTRACTION_SLACK && !given.learning_gain {
        let asked = amplification.0;
        for g in LOWER_GAINS.iter().map(|g| g * default_gain) {
            law.learning_gain = g;
            amplification = worst(law);
            if amplification.0 <= 1.0 + CONTRACTION_SLACK {
                break;
            }
        }
        notes.push(format!(
            "with the learning gain {default_gain} a trial could amplify the error on some plant by {asked:.4}; lowered to {}, where the largest one-trial amplification is {:.4}",
            law.learning_gain, amplification.0
        ));
    }
    // the inverse's regularization only cuts unreachable directions: raising it would make
    // the law norm-optimal
    if amplification.0 > 1.0 + CONTRACTION_SLACK
        && !given.change_weight
        && kind == LawKind::NormOptimal
    {
        let asked = law.change_weight;
        while amplification.0 > 1.0 + CONTRACTION_SLACK && law.change_weight < MAX_CHANGE_WEIGHT {
            law.change_weight *= 10.0;
            amplification = worst(law);
        }
        notes.push(format!(
            "the change weight {asked:e} let a trial amplify the error on some plant; raised to {:e}, where the largest one-trial amplification is {:.4}",
            law.change_weight, amplification.0
        ));
    }
    if amplification.0 > 1.0 + CONTRACTION_SLACK {
        notes.push(format!(
            "on some plant a trial amplifies the error by {:.4} at {:.1} Hz: the true loop's phase is more than 90° from the model's there (or its gain far larger), which no weight of the law removes; the frequency-domain bound is sufficient, not necessary, and the trials show what happens",
            amplification.0,
            amplification.1 / (std::f64::consts::TAU * ts)
        ));
    }
    amplification
}

/// Which of the law's settings the user gave (and [`settle`] therefore keeps).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Given {
    /// `γ` was given.
    pub learning_gain: bool,
    /// `β_Δ` was given.
    pub change_weight: bool,
}
