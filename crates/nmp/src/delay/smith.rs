//! The Smith predictor (Fig. 7.5) and the modified Smith predictor for integrating plants
//! (Fig. 7.6), with loop analysis on the exact delays.
//!
//! What is here holds for any plant with an input delay that the caller gives as a frequency
//! response: the predictor ([`Predictor`]) and its runtime block, the PI + lead controller
//! ([`PiLead`], also the one of Chapter 8's pressure loop, [`PiLead::centred`]), the loop's
//! figures ([`loop_figures`]) and the design of a PI + lead to a printed phase margin,
//! crossover and gain margin ([`design_to_print`]). The pressure plant of
//! Chapter 7 they were written for, its loops and the disturbance test are in `nmp::pneumatic`
//! (its `pressure` module), which applies them.
//!
//! # Structure
//!
//! The plant is `P(s) e^{-τs}`; the controller `C(s)` acts on `r - y - p`, where the predictor
//! signal `p` is computed from the plant input `u`:
//!
//! ```text
//! p = K · HPF_ε(s) · P_n(s) · (1 - e^{-τ_n s}) u,        HPF_ε(s) = s/(s + ε).
//! ```
//!
//! With `K = 1` and no high-pass filter this is the Smith predictor: for `P_n = P`, `τ_n = τ`
//! the closed loop is `C P e^{-τs}/(1 + C P)` (7.2), the delay has left the characteristic
//! equation. In general the closed loop is
//!
//! ```text
//! y/r = C P e^{-τs} / (1 + C G_a),      G_a = K HPF_ε P_n (1 - e^{-τ_n s}) + P e^{-τs},
//! ```
//!
//! so `L_a = C G_a` is the loop the controller sees (broken at its output), and
//! `L_p = C P e^{-τs} / (1 + C K HPF_ε P_n (1 - e^{-τ_n s}))` the loop broken at the plant
//! input. The margins reported are those of `L_a` (the loop the controller is designed on, as
//! in Fig. 7.7); those of `L_p` are reported beside them. Stability is decided by the Nyquist
//! criterion on `L_a` ([`crate::lti::nyquist_stable`]), whose only open-loop poles in the
//! closed right half-plane are the integrators at the origin (`ε > 0`).
//!
//! # Why the high-pass filter removes the offset
//!
//! Let `P = P_n = g/s` (the pressure plant: an integrator) and let a constant disturbance
//! `d0` enter at the plant input. From `y = P e^{-τs}(u + d)` and `u = -C (y + p)`,
//!
//! ```text
//! y = P e^{-τs} M d / (M + C P e^{-τs}),      M = 1 + C K HPF_ε P_n (1 - e^{-τ_n s}).
//! ```
//!
//! For the Smith predictor (`HPF = 1`), `P_n (1 - e^{-τ_n s}) = g (1 - e^{-τ_n s})/s → g τ_n`
//! as `s → 0`: the predictor has a finite static gain. With a PI (`C ≈ k_i/s`), `M ≈ k_i K g
//! τ_n/s` and `C P ≈ k_i g/s²`, and the final value of the step response is
//! `lim s·y(s) = K g τ_n d0`: a steady offset proportional to the delay, whatever the
//! controller's integral gain. The integrator inside `P_n` turns the delay difference into a
//! constant the loop cannot tell from a real output. With the high-pass filter,
//! `HPF_ε P_n (1 - e^{-τ_n s}) = g (1 - e^{-τ_n s})/(s + ε) → 0`, so `M → 1` and
//! `lim s·y(s) = lim s P d0/(s (1 + C P)) = 0`: the offset vanishes.
//! `nmp::pneumatic::disturbance_offset` measures both in discrete time with the runtime blocks.

use super::DelayError;
use crate::lti::freq::{Margins, bandwidth, margins};
use crate::lti::{Tf, logspace, nyquist_stable};
use num_complex::Complex64;
use serde::Serialize;

const TWO_PI: f64 = 2.0 * std::f64::consts::PI;

/// A (modified) Smith predictor: `K · HPF_ε · P_n · (1 - e^{-τ_n s})` with the nominal model of
/// the text, the integrator `P_n = 1/s` ("the nominal plant of the inner loop is an
/// integrator", Section 7.7; `τ_n = 10 ms`, Section 7.6.1). The plant's valve low-pass is not
/// in it: what the predictor does not model is its mismatch.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Predictor {
    /// Gain `K`.
    pub gain: f64,
    /// High-pass cut-off `ε` \[rad/s\]; `None`: no filter (the Smith predictor).
    pub hpf_rad_s: Option<f64>,
    /// Nominal delay `τ_n` \[s\].
    pub delay: f64,
}

impl Predictor {
    /// The Smith predictor of Fig. 7.5 for a nominal delay `tau`.
    pub fn smith(tau: f64) -> Self {
        Self {
            gain: 1.0,
            hpf_rad_s: None,
            delay: tau,
        }
    }

    /// The modified predictor of Fig. 7.6 with Section 7.6.1's `τ_n = 10 ms`,
    /// `ε = 2π rad/s` and gain `gain` (`K_1 = 0.3`, `K_2 = 0.4`).
    pub fn modified(gain: f64) -> Self {
        Self {
            gain,
            hpf_rad_s: Some(TWO_PI),
            delay: 10e-3,
        }
    }

    /// The predictor's response per unit plant input at `s`.
    pub fn response(&self, s: Complex64) -> Complex64 {
        let hpf = match self.hpf_rad_s {
            Some(e) => s / (s + e),
            None => Complex64::new(1.0, 0.0),
        };
        (1.0 - (-s * self.delay).exp()) / s * hpf * self.gain
    }

    /// The nominal model `P_n(s) = 1/s` as a transfer function.
    pub fn nominal_tf() -> Result<Tf<crate::lti::Continuous>, DelayError> {
        Ok(Tf::from_descending(&[1.0], &[1.0, 0.0])?)
    }

    pub(crate) fn check(&self) -> Result<(), DelayError> {
        if !(self.gain.is_finite() && self.gain >= 0.0) {
            return Err(DelayError::InvalidParameter(format!(
                "predictor gain K must be finite and non-negative, got {}",
                self.gain
            )));
        }
        if let Some(e) = self.hpf_rad_s
            && !(e.is_finite() && e > 0.0)
        {
            return Err(DelayError::InvalidParameter(format!(
                "high-pass cut-off ε must be positive, got {e} rad/s"
            )));
        }
        if !(self.delay.is_finite() && self.delay >= 0.0) {
            return Err(DelayError::InvalidDelay(self.delay));
        }
        Ok(())
    }
}

/// A PI with an optional phase lead, the controller of the loops of Chapters 7 and 8:
/// `k (s + ω_i)/s · L(s)` with the lead of ratio `r > 1` centred at `ω_l`
/// `L(s) = (1 + s√r/ω_l)/(1 + s/(√r ω_l))` (phase `asin((r-1)/(r+1))` at `ω_l`), divided by `√r`
/// where its gain is one at its centre ([`LeadGain`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PiLead {
    /// Gain `k`.
    pub gain: f64,
    /// Integral corner `ω_i` \[rad/s\].
    pub integral_rad_s: f64,
    /// Lead centre `ω_l` \[rad/s\] and ratio `r > 1`, if any.
    pub lead: Option<(f64, f64)>,
    /// Where the lead's gain is one (not serialized where it is the default, unit gain at
    /// low frequency).
    #[serde(skip_serializing_if = "LeadGain::is_unit_at_dc")]
    pub lead_gain: LeadGain,
}

/// Where a lead `(1 + s√r/ω_l)/(1 + s/(√r ω_l))` of [`PiLead`] has unit gain.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LeadGain {
    /// At low frequency (`r` at high frequency): the lead as written, the PI + lead designs of
    /// Tables 7.1-7.2 ([`design_to_print`]).
    #[default]
    UnitAtDc,
    /// At its centre `ω_l`: the lead over `√r`, the PI + lead of Fig. 8.15
    /// ([`PiLead::centred`]), whose gain `k` then sets the crossover alone.
    UnitAtCentre,
}

impl LeadGain {
    fn is_unit_at_dc(&self) -> bool {
        *self == LeadGain::UnitAtDc
    }
}

impl PiLead {
    /// The PI + lead of Fig. 8.15 for a crossover `ω_c` \[rad/s\] and a lead ratio `r` (also
    /// the PI of Fig. 7.7's pressure loop, `r = 1`):
    /// `C(s) = ω_c (s + ω_c/4)/s · (1 + s√r/ω_c)/(√r (1 + s/(√r ω_c)))`, a PI whose gain puts
    /// the crossover of the nominal loop `C/s` near `ω_c` and a lead centred there with unit
    /// gain at its centre (none for `r ≤ 1`).
    pub fn centred(wc: f64, ratio: f64) -> Self {
        Self {
            gain: wc,
            integral_rad_s: wc / 4.0,
            lead: (ratio > 1.0).then_some((wc, ratio)),
            lead_gain: LeadGain::UnitAtCentre,
        }
    }

    /// `C(s)`.
    pub fn response(&self, s: Complex64) -> Complex64 {
        let mut c = (s + self.integral_rad_s) / s * self.gain;
        if let Some((w, r)) = self.lead {
            let (num, den) = (1.0 + s * r.sqrt() / w, 1.0 + s / (w * r.sqrt()));
            match self.lead_gain {
                LeadGain::UnitAtDc => c *= num / den,
                LeadGain::UnitAtCentre => c = c * num / (den * r.sqrt()),
            }
        }
        c
    }

    /// `C(s)` as a transfer function.
    pub fn tf(&self) -> Result<Tf<crate::lti::Continuous>, DelayError> {
        let p = crate::poly::Poly::from_descending;
        let mut num = p(&[self.gain, self.gain * self.integral_rad_s]);
        let mut den = p(&[1.0, 0.0]);
        if let Some((w, r)) = self.lead {
            num = &num * &p(&[r.sqrt() / w, 1.0]);
            den = &den
                * &match self.lead_gain {
                    LeadGain::UnitAtDc => p(&[1.0 / (w * r.sqrt()), 1.0]),
                    LeadGain::UnitAtCentre => p(&[r.sqrt() / (r.sqrt() * w), r.sqrt()]),
                };
        }
        Ok(Tf::new(num, den)?)
    }
}

/// Frequency-domain figures of a loop (Tables 7.1 and 7.2).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LoopFigures {
    /// Closed-loop stable (Nyquist criterion with the exact delays).
    pub stable: bool,
    /// Phase margin of the loop the controller sees \[deg\].
    pub phase_margin_deg: f64,
    /// Its gain crossover \[Hz\].
    pub phase_margin_hz: f64,
    /// Gain margin \[dB\]: the smallest over the phase crossovers inside the unit circle.
    pub gain_margin_db: f64,
    /// Its phase crossover \[Hz\].
    pub gain_margin_hz: f64,
    /// `-90°` bandwidth of `y/r` (the definition of Table 7.1) \[Hz\].
    pub bandwidth_hz: f64,
    /// `-3 dB` bandwidth of `y/r` \[Hz\].
    pub minus_3db_hz: Option<f64>,
    /// Peak of `|y/r|` \[dB\].
    pub peak_db: f64,
    /// Phase margin of the loop broken at the plant input \[deg\] (equal to the first
    /// without a predictor).
    pub plant_input_phase_margin_deg: Option<f64>,
    /// Gain margin of the loop broken at the plant input \[dB\].
    pub plant_input_gain_margin_db: Option<f64>,
}

/// Frequency band of the analysis \[rad/s\].
const W_LO: f64 = TWO_PI * 1e-3;
const W_HI: f64 = TWO_PI * 3000.0;
const GRID: usize = 6000;

fn at(f: &dyn Fn(Complex64) -> Complex64) -> impl Fn(f64) -> Complex64 + '_ {
    move |w: f64| f(Complex64::new(0.0, w))
}

/// Margins, bandwidths and stability of a loop: `open(s)` is the loop the controller sees and
/// `closed(s)` the reference-to-output response; `plant_input(s)` the loop broken at the plant
/// input; `origin_poles` the integrators of `open`.
pub fn loop_figures(
    open: &impl Fn(Complex64) -> Complex64,
    closed: &impl Fn(Complex64) -> Complex64,
    plant_input: &impl Fn(Complex64) -> Complex64,
    origin_poles: usize,
) -> Result<LoopFigures, DelayError> {
    let l = at(open);
    let stable = nyquist_stable(&l, origin_poles, W_LO, W_HI)?;
    let m: Margins = margins(&l, W_LO, W_HI, GRID);
    let gms = crate::lti::phase_crossings(&l, W_LO, W_HI, GRID);
    // the gain-increase margins: crossings inside the unit circle (a crossing outside it, as
    // a type-3 position loop has at low frequency, is a gain-reduction margin; stability is the
    // Nyquist test's business)
    let worst = gms
        .iter()
        .filter(|&&(_, g)| g < 1.0)
        .map(|&(w, g)| (w, -20.0 * g.log10()))
        .min_by(|a, b| a.1.total_cmp(&b.1));
    let t = at(closed);
    let bw = bandwidth(&t, W_LO, W_HI, GRID);
    let peak = logspace(W_LO, W_HI, GRID)
        .iter()
        .map(|&w| t(w).norm())
        .fold(0.0, f64::max);
    let mp = margins(&at(plant_input), W_LO, W_HI, GRID);
    let gp = crate::lti::phase_crossings(&at(plant_input), W_LO, W_HI, GRID)
        .iter()
        .filter(|&&(_, g)| g < 1.0)
        .map(|&(_, g)| -20.0 * g.log10())
        .fold(f64::INFINITY, f64::min);
    let none = |what: &str| DelayError::InvalidParameter(format!("the loop has no {what}"));
    Ok(LoopFigures {
        stable,
        phase_margin_deg: m.phase_margin_deg.ok_or_else(|| none("gain crossover"))?,
        phase_margin_hz: m.gain_crossover_rad_s.unwrap_or(0.0) / TWO_PI,
        gain_margin_db: worst.map(|w| w.1).unwrap_or(f64::INFINITY),
        gain_margin_hz: worst.map(|w| w.0 / TWO_PI).unwrap_or(f64::NAN),
        bandwidth_hz: bw.minus_90deg_rad_s.ok_or_else(|| none("-90° crossing"))? / TWO_PI,
        minus_3db_hz: bw.minus_3db_rad_s.map(|w| w / TWO_PI),
        peak_db: 20.0 * peak.log10(),
        plant_input_phase_margin_deg: mp.phase_margin_deg,
        plant_input_gain_margin_db: gp.is_finite().then_some(gp),
    })
}

/// A design: the controller and its figures.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Design {
    /// The controller.
    pub controller: PiLead,
    /// Its loop figures.
    pub figures: LoopFigures,
}

/// Integral corners tried, as fractions of the crossover.
const RHO: [f64; 12] = [
    0.02, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.5, 0.7, 1.0, 1.5, 2.0,
];

/// Phase-lead ratios tried by [`design_to_print`] (1: none), each centred at these multiples
/// of the crossover. Large ratios are there for the position loops, whose double integrator
/// behind the pressure loop needs most of a lead's 90° at crossover.
const LEAD_RATIOS: [f64; 8] = [1.0, 2.0, 3.0, 5.0, 8.0, 12.0, 20.0, 30.0];
const LEAD_CENTRES: [f64; 5] = [0.7, 1.0, 1.4, 2.0, 3.0];

fn leads() -> Vec<(f64, f64)> {
    let mut v = vec![(1.0, 1.0)];
    for &r in &LEAD_RATIOS[1..] {
        for &c in &LEAD_CENTRES {
            v.push((r, c));
        }
    }
    v
}

/// Every PI (+ lead) whose loop has the phase margin `pm_deg` (within 0.5°) and is stable:
/// over integral corners `ω_i = ρ ω_c` (`ρ` from 0.1 to 2) and the leads `(ratio, centre
/// factor)`, the crossover `ω_c` (with `|L_open(jω_c)| = 1` setting the gain) is found by
/// bisection wherever the phase margin crosses `pm_deg` in `band_hz`.
fn candidates(
    open_unit: &impl Fn(&PiLead, Complex64) -> Complex64,
    figures: &impl Fn(&PiLead) -> Result<LoopFigures, DelayError>,
    pm_deg: f64,
    leads: &[(f64, f64)],
    band_hz: (f64, f64),
) -> Vec<Design> {
    let make = |wc: f64, rho: f64, (ratio, centre): (f64, f64)| {
        let mut c = PiLead {
            gain: 1.0,
            integral_rad_s: rho * wc,
            lead: (ratio > 1.0).then_some((centre * wc, ratio)),
            lead_gain: LeadGain::UnitAtDc,
        };
        let g = open_unit(&c, Complex64::new(0.0, wc)).norm();
        c.gain = 1.0 / g;
        c
    };
    // the phase margin at the crossover the gain was set for (|L(jω_c)| = 1 by construction):
    // one evaluation; the full analysis of the loop ([`loop_figures`]) checks every candidate
    let pm_at = |wc: f64, rho: f64, lead: (f64, f64)| -> Option<f64> {
        let c = make(wc, rho, lead);
        let l = open_unit(&c, Complex64::new(0.0, wc));
        // in (-180°, 180°]: the phase of L is wrapped around -180°
        l.is_finite().then(|| {
            let pm = 180.0 + l.arg().to_degrees();
            if pm > 180.0 { pm - 360.0 } else { pm }
        })
    };
    let mut out = Vec::new();
    for &rho in &RHO {
        for &lead in leads {
            let grid = logspace(TWO_PI * band_hz.0, TWO_PI * band_hz.1, 48);
            let mut prev: Option<(f64, f64)> = None;
            for &wc in &grid {
                let Some(pm) = pm_at(wc, rho, lead) else {
                    prev = None;
                    continue;
                };
                if let Some((w0, p0)) = prev
                    && (p0 - pm_deg) * (pm - pm_deg) <= 0.0
                {
                    // bisection on the crossover for the target margin
                    let (mut lo, mut hi) = (w0, wc);
                    let rising = pm > p0;
                    for _ in 0..40 {
                        let mid = (lo * hi).sqrt();
                        let Some(p) = pm_at(mid, rho, lead) else {
                            break;
                        };
                        if (p > pm_deg) != rising {
                            lo = mid;
                        } else {
                            hi = mid;
                        }
                    }
                    let c = make((lo * hi).sqrt(), rho, lead);
                    if let Ok(f) = figures(&c)
                        && f.stable
                        && (f.phase_margin_deg - pm_deg).abs() < 0.5
                    {
                        out.push(Design {
                            controller: c,
                            figures: f,
                        });
                    }
                }
                prev = Some((wc, pm));
            }
        }
    }
    out
}

/// What a loop of Tables 7.1-7.2 is designed to: the printed phase margin at the printed gain
/// crossover, and the printed gain margin.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PrintedTarget {
    /// Phase margin \[deg\].
    pub phase_margin_deg: f64,
    /// Its gain crossover \[Hz\].
    pub crossover_hz: f64,
    /// Gain margin \[dB\].
    pub gain_margin_db: f64,
}

/// A design to a printed target, and how close it came.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TargetDesign {
    /// The design.
    pub design: Design,
    /// The printed crossover was reached within ±15 % at the printed phase margin.
    pub crossover_reached: bool,
    /// The printed gain margin was reached.
    pub gain_margin_reached: bool,
    /// What was reached and, where the print is out of reach, why.
    pub note: String,
}

/// The PI + lead designs with their crossover at `wc` \[rad/s\] and phase margin `pm_deg`
/// there: for each lead, the integral corner `ρ ω_c` that gives the margin, by bisection
/// (the PI's lag grows with `ρ`); kept where the full analysis confirms a stable loop with that
/// margin.
fn at_crossover(
    open_unit: &impl Fn(&PiLead, Complex64) -> Complex64,
    figures: &impl Fn(&PiLead) -> Result<LoopFigures, DelayError>,
    wc: f64,
    pm_deg: f64,
) -> Vec<Design> {
    let make = |rho: f64, (ratio, centre): (f64, f64)| {
        let mut c = PiLead {
            gain: 1.0,
            integral_rad_s: rho * wc,
            lead: (ratio > 1.0).then_some((centre * wc, ratio)),
            lead_gain: LeadGain::UnitAtDc,
        };
        let l = open_unit(&c, Complex64::new(0.0, wc));
        c.gain = 1.0 / l.norm();
        let pm = 180.0 + l.arg().to_degrees();
        (c, if pm > 180.0 { pm - 360.0 } else { pm })
    };
    let mut out = Vec::new();
    for lead in leads() {
        let (lo_c, lo_pm) = make(1e-3, lead);
        let (_, hi_pm) = make(3.0, lead);
        if !(lo_pm >= pm_deg && hi_pm <= pm_deg) {
            continue;
        }
        let (mut lo, mut hi) = (1e-3f64, 3.0f64);
        let mut c = lo_c;
        for _ in 0..50 {
            let mid = (lo * hi).sqrt();
            let (cm, pm) = make(mid, lead);
            c = cm;
            if pm > pm_deg {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        if let Ok(f) = figures(&c)
            && f.stable
            && (f.phase_margin_deg - pm_deg).abs() < 0.5
            && (f.phase_margin_hz * TWO_PI / wc - 1.0).abs() < 1e-3
        {
            out.push(Design {
                controller: c,
                figures: f,
            });
        }
    }
    out
}

/// Designs a PI + lead to a printed target (Tables 7.1-7.2): the printed phase margin at the
/// printed gain crossover, with the largest gain margin any lead gives there (the integral
/// corner solved for the margin). Where the printed crossover cannot have that phase margin
/// at all, the highest crossover in `band_hz` that can and keeps the printed gain margin (or,
/// failing that, the largest gain margin), and the note says so.
pub fn design_to_print(
    open_unit: &impl Fn(&PiLead, Complex64) -> Complex64,
    figures: &impl Fn(&PiLead) -> Result<LoopFigures, DelayError>,
    target: &PrintedTarget,
    band_hz: (f64, f64),
) -> Result<TargetDesign, DelayError> {
    let at = at_crossover(
        open_unit,
        figures,
        TWO_PI * target.crossover_hz,
        target.phase_margin_deg,
    );
    if let Some(d) = at.iter().max_by(|a, b| {
        a.figures
            .gain_margin_db
            .total_cmp(&b.figures.gain_margin_db)
    }) {
        let gm_reached = d.figures.gain_margin_db >= target.gain_margin_db;
        return Ok(TargetDesign {
            design: *d,
            crossover_reached: true,
            gain_margin_reached: gm_reached,
            note: format!(
                "{:.1}° at the printed {:.1} Hz; gain margin {:.1} dB at {:.1} Hz (printed {:.1} dB{})",
                d.figures.phase_margin_deg,
                target.crossover_hz,
                d.figures.gain_margin_db,
                d.figures.gain_margin_hz,
                target.gain_margin_db,
                if gm_reached {
                    ""
                } else {
                    ": the most any PI + lead gives at this crossover"
                }
            ),
        });
    }
    let all = candidates(
        open_unit,
        figures,
        target.phase_margin_deg,
        &leads(),
        band_hz,
    );
    let best = all
        .iter()
        .filter(|d| d.figures.gain_margin_db >= target.gain_margin_db)
        .max_by(|a, b| {
            a.figures
                .phase_margin_hz
                .total_cmp(&b.figures.phase_margin_hz)
        });
    let (d, gm_reached) = match best {
        Some(d) => (d, true),
        None => match all.iter().max_by(|a, b| {
            a.figures
                .gain_margin_db
                .total_cmp(&b.figures.gain_margin_db)
        }) {
            Some(d) => (d, false),
            None => {
                return Err(DelayError::InvalidParameter(format!(
                    "no stable PI/lead design between {} and {} Hz reaches {}° phase margin",
                    band_hz.0, band_hz.1, target.phase_margin_deg
                )));
            }
        },
    };
    Ok(TargetDesign {
        design: *d,
        crossover_reached: false,
        gain_margin_reached: gm_reached,
        note: format!(
            "no PI + lead has {:.0}° at the printed {:.1} Hz; the highest crossover with it{} is {:.2} Hz, gain margin {:.1} dB (printed {:.1} dB)",
            target.phase_margin_deg,
            target.crossover_hz,
            if gm_reached {
                " and the printed gain margin"
            } else {
                ""
            },
            d.figures.phase_margin_hz,
            d.figures.gain_margin_db,
            target.gain_margin_db
        ),
    })
}

/// Delay-line capacity of the predictor and plant blocks \[samples\].
pub const SMITH_LINE: usize = 1024;

/// The runtime predictor fed with the previous sample's input: its nominal model is the ZOH
/// model advanced by one sample (`z · P_n(z)`, proper because `P_n(z)` has no feedthrough), so
/// the correction for sample `k` is known before `u_k` is computed.
pub(crate) struct SmithBlock {
    inner: Box<nmp_rt::SmithPredictor<SMITH_LINE, 3>>,
}

impl SmithBlock {
    pub(crate) fn new(pred: &Predictor, ts: f64) -> Result<Self, DelayError> {
        let mut sections = super::zoh_biquads(&Predictor::nominal_tf()?, ts)?
            .into_iter()
            .map(|b| b.coefficients())
            .collect::<Vec<_>>();
        if sections.len() > 3 || sections.is_empty() {
            return Err(DelayError::InvalidParameter(format!(
                "the predictor holds up to 3 sections, the nominal model has {}",
                sections.len()
            )));
        }
        // advance: find a section with b0 = 0 and shift its numerator
        let i = sections
            .iter()
            .position(|s| s[0].abs() <= 1e-14 * (s[1].abs() + s[2].abs()))
            .ok_or_else(|| {
                DelayError::InvalidParameter("nominal ZOH model has a feedthrough".into())
            })?;
        sections[i] = [
            sections[i][1],
            sections[i][2],
            0.0,
            sections[i][3],
            sections[i][4],
        ];
        let mut arr = [nmp_rt::Biquad::new(1.0, 0.0, 0.0, 0.0, 0.0); 3];
        for (slot, s) in arr.iter_mut().zip(&sections) {
            *slot = nmp_rt::Biquad::from_array(*s);
        }
        let hpf = match pred.hpf_rad_s {
            Some(e) => {
                let tf = Tf::from_descending(&[1.0, 0.0], &[1.0, e])?;
                Some(super::tustin_biquads(&tf, ts)?[0])
            }
            None => None,
        };
        Ok(Self {
            inner: Box::new(nmp_rt::SmithPredictor::new(
                arr,
                pred.delay / ts,
                pred.gain,
                hpf,
            )?),
        })
    }

    pub(crate) fn step(&mut self, u_prev: f64) -> f64 {
        self.inner.step(u_prev)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::poly::Poly;

    /// [`PiLead::centred`] is the controller of Fig. 8.15 as the text writes it,
    /// `ω_c (s + ω_c/4)/s · (1 + s√r/ω_c)/((1 + s/(√r ω_c)) √r)`, evaluated in that order: the
    /// same bits in its response and its transfer function.
    #[test]
    fn the_centred_pi_lead_is_fig_8_15_bit_for_bit() {
        let bits = |c: Complex64| (c.re.to_bits(), c.im.to_bits());
        for wc in [0.3, TWO_PI * 6.9, 123.456, TWO_PI * 16.8] {
            for r in [0.5f64, 1.0, 1.000_000_1, 3.0, 12.0, 100.0] {
                for w in logspace(1e-3, 1e5, 97) {
                    let s = Complex64::new(0.0, w);
                    let pi = (s + wc / 4.0) / s * wc;
                    let written = if r > 1.0 {
                        pi * (1.0 + s * r.sqrt() / wc) / ((1.0 + s / (r.sqrt() * wc)) * r.sqrt())
                    } else {
                        pi
                    };
                    assert_eq!(bits(PiLead::centred(wc, r).response(s)), bits(written));
                }
                let p = Poly::from_descending;
                let written = if r > 1.0 {
                    Tf::new(
                        &p(&[wc, wc * wc / 4.0]) * &p(&[r.sqrt() / wc, 1.0]),
                        &p(&[1.0, 0.0]) * &p(&[r.sqrt() / (r.sqrt() * wc), r.sqrt()]),
                    )
                } else {
                    Tf::from_descending(&[wc, wc * wc / 4.0], &[1.0, 0.0])
                };
                assert_eq!(PiLead::centred(wc, r).tf().unwrap(), written.unwrap());
            }
        }
    }

    /// The lead of the Tables 7.1-7.2 designs has unit gain at low frequency and `r` at high
    /// frequency; Fig. 8.15's has unit gain at its centre; both give `asin((r-1)/(r+1))` of
    /// phase there.
    #[test]
    fn the_two_lead_gains() {
        let (wc, r) = (TWO_PI * 10.0, 3.0f64);
        let centred = PiLead::centred(wc, r);
        let dc = PiLead {
            lead_gain: LeadGain::UnitAtDc,
            ..centred
        };
        let pi = PiLead {
            lead: None,
            ..centred
        };
        let lead = |c: &PiLead, w: f64| {
            let s = Complex64::new(0.0, w);
            c.response(s) / pi.response(s)
        };
        assert!((lead(&centred, wc).norm() - 1.0).abs() < 1e-12);
        assert!((lead(&dc, wc).norm() - r.sqrt()).abs() < 1e-12);
        assert!((lead(&dc, wc * 1e-6).norm() - 1.0).abs() < 1e-9);
        let phase = ((r - 1.0) / (r + 1.0)).asin();
        for c in [&centred, &dc] {
            assert!((lead(c, wc).arg() - phase).abs() < 1e-12);
        }
        // serialized as before where the lead is the designs' (no `lead_gain` key)
        let json = serde_json::to_value(dc).unwrap();
        assert!(json.get("lead_gain").is_none(), "{json}");
        let json = serde_json::to_value(centred).unwrap();
        assert_eq!(json["lead_gain"], "unit_at_centre");
    }
}
