//! The pressure plant of one chamber and its loops (Sections 7.5-7.6): the linearised plant
//! behind the valves (Fig. 7.4, with the valve low-pass of (8.29)), the pressure loop's figures
//! and its PI + lead designed to Table 7.1's targets, with or without a (modified) Smith
//! predictor, and the steady offset under a constant input disturbance, measured in discrete
//! time with the runtime blocks.
//!
//! The predictor structures (Figs. 7.5-7.6), the loop analysis on the exact delays and the
//! design of a PI + lead to a printed target are not specific to this plant: they stay in
//! [`crate::delay::smith`] (with the derivation of the offset), and this module applies them to
//! the pressure plant.

use crate::delay::smith::{
    LoopFigures, PiLead, Predictor, PrintedTarget, SMITH_LINE, SmithBlock, TargetDesign,
    design_to_print, loop_figures,
};
use crate::delay::{DelayError, tustin_biquads, zoh_biquads};
use crate::lti::{Continuous, Tf};
use num_complex::Complex64;
use serde::Serialize;

const TWO_PI: f64 = 2.0 * std::f64::consts::PI;

/// The valve low-pass `Π ω_i²/(s² + 2ζ_i ω_i s + ω_i²)` of (8.29), `ω_i` in Hz (the poppet
/// valves of Chapters 7 and 8 are the same).
pub(crate) fn valve_lowpass(zeta: [f64; 2], hz: [f64; 2]) -> Result<Tf<Continuous>, DelayError> {
    let mut num = 1.0;
    let mut den = crate::poly::Poly::constant(1.0);
    for (z, f) in zeta.iter().zip(&hz) {
        let w = 2.0 * std::f64::consts::PI * f;
        num *= w * w;
        den = &den * &crate::poly::Poly::from_descending(&[1.0, 2.0 * z * w, w * w]);
    }
    Ok(Tf::new(crate::poly::Poly::constant(num), den)?)
}

/// The linearised pressure plant of one chamber: pressure-rate command in, pressure out.
///
/// With the nonlinearity compensated (the mass-flow reference (7.8) through the inverse valve
/// model), a chamber is the integrator `1/s` behind the valve: its input delay and the
/// low-pass of (8.29).
///
/// Fig. 7.4 shows about 10 ms from the valve command to the pressure **in all**. The valves of
/// Chapters 7 and 8 are the same poppet valves, whose low-pass (8.29) is measured in Table 8.2
/// (90 and 170 Hz, `ζ = 0.7`); its low-frequency lag is `Σ 2ζ_i/ω_i = 3.79 ms`. The default
/// plant keeps that low-pass and shortens the pure delay to `10 - 3.79 = 6.21 ms`, so that the
/// step response shows 10 ms ([`PressurePlant::apparent_delay`]; measured by
/// `pneumatic::valve_step`): the measured valve dynamics are kept, and the
/// phase they cost above the loop's crossover (where a pure delay and a low-pass differ) is the
/// valves'. (A 10 ms pure delay *and* the low-pass, as earlier versions had, made the plant
/// behave like 13.8 ms.)
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PressurePlant {
    /// Pure input delay `τ` \[s\] (the rest of the apparent delay is the low-pass's lag).
    pub delay: f64,
    /// Damping ratios of the valve low-pass (8.29).
    pub valve_zeta: [f64; 2],
    /// Cut-off frequencies of the valve low-pass \[Hz\] (8.29).
    pub valve_hz: [f64; 2],
}

/// The low-frequency lag `Σ 2ζ_i/ω_i` of the low-pass `(zeta, hz)` \[s\].
fn lowpass_lag(zeta: [f64; 2], hz: [f64; 2]) -> f64 {
    zeta.iter()
        .zip(&hz)
        .map(|(z, f)| 2.0 * z / (TWO_PI * f))
        .sum()
}

/// The delay from valve command to pressure that Fig. 7.4 shows \[s\].
pub const FIG_7_4_DELAY: f64 = 10e-3;

impl Default for PressurePlant {
    /// The valve low-pass of Table 8.2 (90 and 170 Hz, `ζ = 0.7`) behind a pure delay that makes
    /// the apparent delay Fig. 7.4's 10 ms.
    fn default() -> Self {
        Self::with_apparent_delay(FIG_7_4_DELAY, [0.7, 0.7], [90.0, 170.0])
            .expect("10 ms exceeds the low-pass's 3.79 ms lag")
    }
}

impl PressurePlant {
    /// The plant whose step response shows `apparent` seconds of delay: the low-pass
    /// `(zeta, hz)` behind a pure delay of `apparent - Σ 2ζ_i/ω_i`. Refused when `apparent` is
    /// shorter than the low-pass's own lag.
    pub fn with_apparent_delay(
        apparent: f64,
        zeta: [f64; 2],
        hz: [f64; 2],
    ) -> Result<Self, DelayError> {
        let lag = lowpass_lag(zeta, hz);
        if !(apparent.is_finite() && apparent >= lag) {
            return Err(DelayError::InvalidParameter(format!(
                "the valve delay (command to pressure) must be at least the valve low-pass's own lag of {:.2} ms, got {} s",
                lag * 1e3,
                apparent
            )));
        }
        let p = Self {
            delay: apparent - lag,
            valve_zeta: zeta,
            valve_hz: hz,
        };
        p.check()?;
        Ok(p)
    }

    /// The delay the step response shows: the pure delay plus the low-pass's low-frequency lag
    /// `Σ 2ζ_i/ω_i` (the asymptote of the ramp response `t - τ_a`).
    pub fn apparent_delay(&self) -> f64 {
        self.delay + lowpass_lag(self.valve_zeta, self.valve_hz)
    }

    fn lowpass(&self, s: Complex64) -> Complex64 {
        let mut g = Complex64::new(1.0, 0.0);
        for (z, f) in self.valve_zeta.iter().zip(&self.valve_hz) {
            let w = TWO_PI * f;
            g *= w * w / (s * s + 2.0 * z * w * s + w * w);
        }
        g
    }

    /// The delay-free part `G_lpf(s)/s` of the plant.
    pub fn nominal(&self, s: Complex64) -> Complex64 {
        self.lowpass(s) / s
    }

    /// The plant `P(s) e^{-τs}`.
    pub fn response(&self, s: Complex64) -> Complex64 {
        self.nominal(s) * (-s * self.delay).exp()
    }

    /// `G_lpf(s)/s` as a transfer function.
    pub fn nominal_tf(&self) -> Result<Tf<Continuous>, DelayError> {
        let lp = valve_lowpass(self.valve_zeta, self.valve_hz)?;
        Ok(Tf::new(
            lp.num().clone(),
            &lp.den().clone() * &crate::poly::Poly::from_descending(&[1.0, 0.0]),
        )?)
    }

    fn check(&self) -> Result<(), DelayError> {
        if !(self.delay.is_finite() && self.delay >= 0.0) {
            return Err(DelayError::InvalidDelay(self.delay));
        }
        for (z, f) in self.valve_zeta.iter().zip(&self.valve_hz) {
            if !(z.is_finite() && *z > 0.0 && f.is_finite() && *f > 0.0) {
                return Err(DelayError::InvalidParameter(format!(
                    "valve low-pass needs positive damping and cut-off, got ζ = {z}, {f} Hz"
                )));
            }
        }
        Ok(())
    }
}

/// The pressure loop's figures with controller `c` and predictor `pred` (`None`: none).
pub fn pressure_figures(
    plant: &PressurePlant,
    c: &PiLead,
    pred: Option<&Predictor>,
) -> Result<LoopFigures, DelayError> {
    plant.check()?;
    if let Some(p) = pred {
        p.check()?;
    }
    let pr = |s: Complex64| pred.map_or(Complex64::new(0.0, 0.0), |p| p.response(s));
    let open = |s: Complex64| c.response(s) * (pr(s) + plant.response(s));
    let closed = |s: Complex64| {
        c.response(s) * plant.response(s) / (1.0 + c.response(s) * (pr(s) + plant.response(s)))
    };
    let plant_input =
        |s: Complex64| c.response(s) * plant.response(s) / (1.0 + c.response(s) * pr(s));
    loop_figures(&open, &closed, &plant_input, 2)
}

/// Designs the pressure PI + lead for `plant` with predictor `pred` to a printed target of
/// Table 7.1 (Conv: 35° at 6.9 Hz, 13 dB; Prop: 35° at 27 Hz, 6.4 dB).
pub fn design_pressure(
    plant: &PressurePlant,
    pred: Option<&Predictor>,
    target: &PrintedTarget,
) -> Result<TargetDesign, DelayError> {
    plant.check()?;
    if let Some(p) = pred {
        p.check()?;
    }
    let open = |c: &PiLead, s: Complex64| {
        c.response(s)
            * (pred.map_or(Complex64::new(0.0, 0.0), |p| p.response(s)) + plant.response(s))
    };
    design_to_print(
        &open,
        &|c| pressure_figures(plant, c, pred),
        target,
        (0.3, 100.0),
    )
}

/// Steady offsets of the pressure under a constant input disturbance.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DisturbanceOffset {
    /// The disturbance `d0` \[Pa/s\].
    pub disturbance: f64,
    /// Measured steady offset of `y` \[Pa\] (mean over the last second of the run).
    pub offset: f64,
    /// The final-value prediction `K g τ_n d0` (Smith) or 0 (with the high-pass filter) \[Pa\].
    pub predicted: f64,
    /// Largest `|y|` over the last second (how settled the run is) \[Pa\].
    pub last_second_spread: f64,
}

/// Runs the pressure loop in discrete time (`ts`) with the runtime blocks
/// ([`nmp_rt::SmithPredictor`], biquads, a delay line): reference zero, a constant
/// disturbance `d0` entering at the plant input from `t = 0.5 s`, for `duration` seconds.
pub fn disturbance_offset(
    plant: &PressurePlant,
    c: &PiLead,
    pred: &Predictor,
    d0: f64,
    ts: f64,
    duration: f64,
) -> Result<DisturbanceOffset, DelayError> {
    plant.check()?;
    pred.check()?;
    if !(ts.is_finite() && ts > 0.0 && duration.is_finite() && duration >= 2.0 && d0.is_finite()) {
        return Err(DelayError::InvalidParameter(format!(
            "disturbance run needs ts > 0, a duration of at least 2 s and a finite disturbance, got {ts} s, {duration} s, {d0}"
        )));
    }
    let y = pressure_run(plant, c, pred, ts, duration, &|_| 0.0, &|t| {
        if t >= 0.5 { d0 } else { 0.0 }
    })?;
    let last = (1.0 / ts).round() as usize;
    let tail = &y[y.len() - last..];
    let offset = tail.iter().sum::<f64>() / tail.len() as f64;
    let spread = tail.iter().fold(0.0f64, |m, v| m.max((v - offset).abs()));
    let predicted = match pred.hpf_rad_s {
        Some(_) => 0.0,
        None => pred.gain * pred.delay * d0,
    };
    Ok(DisturbanceOffset {
        disturbance: d0,
        offset,
        predicted,
        last_second_spread: spread,
    })
}

/// The linear pressure loop in discrete time: returns `y` at every sample.
pub(crate) fn pressure_run(
    plant: &PressurePlant,
    c: &PiLead,
    pred: &Predictor,
    ts: f64,
    duration: f64,
    reference: &dyn Fn(f64) -> f64,
    disturbance: &dyn Fn(f64) -> f64,
) -> Result<Vec<f64>, DelayError> {
    let n = (duration / ts).round() as usize;
    let mut ctrl = tustin_biquads(&c.tf()?, ts)?;
    let mut model = zoh_biquads(&plant.nominal_tf()?, ts)?;
    let mut predictor = SmithBlock::new(pred, ts)?;
    let delay = nmp_rt::FractionalDelay::lagrange(plant.delay / ts, 3)
        .ok_or(DelayError::InvalidDelay(plant.delay))?;
    let mut line = Box::new(nmp_rt::DelayLine::<SMITH_LINE>::new());
    if delay.reach() >= SMITH_LINE {
        return Err(DelayError::InvalidParameter(format!(
            "plant delay {} s needs more than {SMITH_LINE} samples at {ts} s",
            plant.delay
        )));
    }
    let mut y = 0.0;
    let mut u_prev = 0.0;
    let mut out = Vec::with_capacity(n);
    for k in 0..n {
        let t = k as f64 * ts;
        out.push(y);
        let p = predictor.step(u_prev);
        let u = nmp_rt::cascade_step(&mut ctrl, reference(t) - y - p);
        // plant: ZOH model of G_lpf/s behind the input delay line
        line.push(u + disturbance(t));
        y = nmp_rt::cascade_step(&mut model, line.read(&delay));
        u_prev = u;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::delay::smith::LeadGain;
    use crate::lti::logspace;

    #[test]
    fn modified_predictor_widens_the_pressure_loop_2_5_times_at_35_deg() {
        let plant = PressurePlant::default();
        let t = crate::pneumatic::TABLE_7_1;
        let conv = design_pressure(&plant, None, &t[0].target())
            .unwrap()
            .design;
        let prop = design_pressure(&plant, Some(&Predictor::modified(0.4)), &t[1].target())
            .unwrap()
            .design;
        assert!((conv.figures.phase_margin_deg - 35.0).abs() <= 3.0);
        assert!((prop.figures.phase_margin_deg - 35.0).abs() <= 3.0);
        assert!(conv.figures.stable && prop.figures.stable);
        let ratio = prop.figures.bandwidth_hz / conv.figures.bandwidth_hz;
        assert!(
            ratio >= 2.5,
            "{} -> {} Hz",
            conv.figures.bandwidth_hz,
            prop.figures.bandwidth_hz
        );
    }

    #[test]
    fn the_smith_offset_is_k_g_tau_d0_and_the_hpf_removes_it() {
        let plant = PressurePlant::default();
        let smith = Predictor::smith(FIG_7_4_DELAY);
        let t = crate::pneumatic::TABLE_7_1[1].target();
        let cs = design_pressure(&plant, Some(&smith), &t).unwrap().design;
        let d0 = 1e4;
        let o = disturbance_offset(&plant, &cs.controller, &smith, d0, 1e-3, 20.0).unwrap();
        assert!(
            (o.offset - FIG_7_4_DELAY * d0).abs() < 1e-3 * FIG_7_4_DELAY * d0,
            "{o:?}"
        );
        assert!(o.last_second_spread < 1e-3 * o.offset.abs());
        let m = Predictor::modified(0.4);
        let cm = design_pressure(&plant, Some(&m), &t).unwrap().design;
        let o = disturbance_offset(&plant, &cm.controller, &m, d0, 1e-3, 20.0).unwrap();
        assert!(o.offset.abs() < 1e-6 * FIG_7_4_DELAY * d0, "{o:?}");
    }

    #[test]
    fn fig_7_7_the_modified_predictor_keeps_the_nyquist_curve_further_from_minus_one() {
        // the pressure loop with a PI of 14 Hz nominal bandwidth (the report's Fig. 7.7): the
        // closest approach of L to -1, without and with the modified Smith predictor (K = 0.4)
        let plant = PressurePlant::default();
        let wc = TWO_PI * 14.0;
        let pred = Predictor::modified(0.4);
        let closest = |with: bool| {
            logspace(TWO_PI * 2.0, TWO_PI * 300.0, 4000)
                .iter()
                .map(|&w| {
                    let s = Complex64::new(0.0, w);
                    let p = if with {
                        pred.response(s)
                    } else {
                        Complex64::new(0.0, 0.0)
                    };
                    (1.0 + PiLead::centred(wc, 1.0).response(s) * (plant.response(s) + p)).norm()
                })
                .fold(f64::INFINITY, f64::min)
        };
        let (without, with) = (closest(false), closest(true));
        assert!(
            with > without,
            "|1 + L| ≥ {without} without, {with} with the predictor"
        );
    }

    #[test]
    fn without_predictor_the_plant_input_loop_is_the_loop() {
        let plant = PressurePlant::default();
        let c = PiLead {
            gain: 20.0,
            integral_rad_s: 5.0,
            lead: None,
            lead_gain: LeadGain::UnitAtDc,
        };
        let f = pressure_figures(&plant, &c, None).unwrap();
        assert!((f.plant_input_phase_margin_deg.unwrap() - f.phase_margin_deg).abs() < 1e-9);
        // L = 20 (s+5) e^{-0.01 s} G_lpf / s²: crossover near 20 rad/s, stable
        assert!(f.stable);
        assert!((f.phase_margin_hz * TWO_PI - 20.0).abs() < 2.0, "{f:?}");
        // far too much gain: unstable, and said so
        let c = PiLead { gain: 400.0, ..c };
        assert!(!pressure_figures(&plant, &c, None).unwrap().stable);
    }
}
