//! The damped acoustic wave model of a pneumatic chamber and the wave cancellation filter
//! (Chapter 8, Sections 8.3-8.4).
//!
//! A cylinder of length `L` is fed at `x = 0` by a valve; the pressure at the sensor position
//! `x ∈ [0, L]` answers the valve's pressure-rate command through travelling waves reflected at
//! both ends. The undamped model (8.22) is
//!
//! ```text
//! P(s,x)/Ṗ_wv(s) = (L/c0) (e^{-xs/c0} + e^{-(2L-x)s/c0}) / (1 - e^{-2Ls/c0}),
//! ```
//!
//! with resonances at `k c0/(2L)`. The damped model (8.25) introduces the reflection
//! coefficients `0 < k1, k2 < 1` and is scaled so that it is a single integrator at low
//! frequency, `lim s G_wv(s,x) = 1` (8.26):
//!
//! ```text
//! G_wv(s,x) = (2L/c0) k1/(1+k2) · (s + (1-k1)/k1 · c0/(2L))/s
//!             · e^{-xs/c0} (1 + k2 e^{-2(L-x)s/c0}) / (1 - k1 e^{-2Ls/c0}).
//! ```
//!
//! The valve adds two second-order low-pass sections and an input delay (8.29); the plant seen
//! by the pressure loop is (8.30). The wave cancellation filter (8.34) inverts the wave part,
//!
//! ```text
//! C_wcf(s,x) = (c0/(2L)) (1+k2)/k1 · 1/(s + (1-k1)/k1 · c0/(2L))
//!              · (1 - k1 e^{-2Ls/c0}) / (1 + k2 e^{-2(L-x)s/c0}),
//! ```
//!
//! and `C_wcf G_wv = e^{-xs/c0}/s` exactly: every resonance and anti-resonance cancels, and
//! what is left beside the integrator is the transport delay from the valve to the sensor,
//! `x/c0`, which no causal filter can remove. [`WaveModel::shaping_error`] therefore measures
//! the shaped response against `e^{-xs/c0}/s` (for `x = 0`, against `1/s` itself).
//!
//! The poles of (8.25) solve `k1 e^{-2Ls/c0} = 1`: `s_k = (c0/(2L)) (ln k1 + j 2πk)`, so the
//! damped modes keep the undamped frequencies `k c0/(2L)` and have the damping ratio
//! `-ln k1 / sqrt(ln² k1 + 4π²k²)` ([`WaveModel::modes`]).
//!
//! What the filter does to the plant, the figure of Fig. 8.14, is
//! [`WaveModel::peak_removal`]: how far each resonance peak of (8.25) is brought down to `1/s`.
//! The undamped filter (8.33) is [`WaveModel::undamped_wcf`]. The pressure loop of Fig. 8.15
//! ([`WaveModel::pressure_loop`]) runs the PI and phase-lead of the text
//! ([`PiLead::centred`], the delay layer's PI + lead).
//!
//! # Layout
//!
//! The model is an application of the delay layer, not a part of it: [`crate::delay`] keeps
//! what holds for any delay (the rational approximations, the Smith predictors and the loop
//! analysis), and this module the chamber of Chapter 8. Its valves are the poppet valves of
//! Chapter 7, whose low-pass (8.29) lives with the pressure plant in [`crate::pneumatic`]; the
//! hardware's figures it is compared with (Fig. 8.14(d)) are in the study layer's module of
//! printed figures.

use crate::delay::smith::PiLead;
use crate::delay::{DelayError, tustin_biquads, zoh_biquads};
use num_complex::Complex64;
use serde::Serialize;

/// The parameters of Table 8.2.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WaveParams {
    /// Speed of sound `c0` \[m/s\].
    pub c0: f64,
    /// Chamber length `L` \[m\].
    pub length: f64,
    /// Reflection (damping) coefficient at the closed end, `k1` (8.25).
    pub k1: f64,
    /// Reflection (damping) coefficient of the sensor-side path, `k2` (8.25).
    pub k2: f64,
    /// Valve input delay `τ_in` \[s\] (8.29).
    pub input_delay: f64,
    /// Damping ratios `ζ1, ζ2` of the valve dynamics (8.29).
    pub valve_zeta: [f64; 2],
    /// Cut-off frequencies `ω1, ω2` of the valve dynamics \[Hz\] (8.29).
    pub valve_hz: [f64; 2],
}

impl Default for WaveParams {
    /// Table 8.2: `c0 = 343.4 m/s`, `L = 2.2 m`, `k1 = k2 = 0.92`, `τ_in = 1.8 ms`,
    /// `ζ = 0.70, 0.70`, `ω = 90, 170 Hz`.
    fn default() -> Self {
        Self {
            c0: 343.4,
            length: 2.2,
            k1: 0.92,
            k2: 0.92,
            input_delay: 1.8e-3,
            valve_zeta: [0.70, 0.70],
            valve_hz: [90.0, 170.0],
        }
    }
}

/// One mode of the damped wave model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WaveMode {
    /// Natural frequency `|s_k|/(2π)` \[Hz\].
    pub natural_hz: f64,
    /// Damped frequency `Im s_k/(2π) = k c0/(2L)` \[Hz\].
    pub damped_hz: f64,
    /// Damping ratio `-Re s_k/|s_k|`.
    pub zeta: f64,
}

/// The damped acoustic wave model (8.25) at one sensor position.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WaveModel {
    /// The parameters.
    pub params: WaveParams,
    /// Sensor position `x` from the valve end \[m\], `0 ≤ x ≤ L`.
    pub position: f64,
}

/// The worst deviation of a shaped response from its target over a frequency band.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ShapingError {
    /// Largest `|20 log10 |H/H_target||` \[dB\].
    pub max_gain_error_db: f64,
    /// Largest `|∠(H/H_target)|` \[deg\].
    pub max_phase_error_deg: f64,
}

impl WaveModel {
    /// Checks the parameters: positive `c0`, `L`, reflection coefficients in `(0, 1)`,
    /// `0 ≤ x ≤ L`, a non-negative delay and positive valve frequencies and damping.
    pub fn new(params: WaveParams, position: f64) -> Result<Self, DelayError> {
        let bad = |m: String| Err(DelayError::InvalidParameter(m));
        let p = params;
        if !(p.c0.is_finite() && p.c0 > 0.0) {
            return bad(format!("speed of sound must be positive, got {} m/s", p.c0));
        }
        if !(p.length.is_finite() && p.length > 0.0) {
            return bad(format!(
                "chamber length must be positive, got {} m",
                p.length
            ));
        }
        for (name, k) in [("k1", p.k1), ("k2", p.k2)] {
            if !(k > 0.0 && k < 1.0) {
                return bad(format!(
                    "damping coefficient {name} must lie in (0, 1) (8.25), got {k}"
                ));
            }
        }
        if !(position.is_finite() && (0.0..=p.length).contains(&position)) {
            return bad(format!(
                "sensor position must lie in [0, L] = [0, {}] m, got {position} m",
                p.length
            ));
        }
        if !(p.input_delay.is_finite() && p.input_delay >= 0.0) {
            return Err(DelayError::InvalidDelay(p.input_delay));
        }
        for (z, f) in p.valve_zeta.iter().zip(&p.valve_hz) {
            if !(z.is_finite() && *z > 0.0 && f.is_finite() && *f > 0.0) {
                return bad(format!(
                    "valve dynamics need positive damping and cut-off (8.29), got ζ = {z}, ω = {f} Hz"
                ));
            }
        }
        Ok(Self { params, position })
    }

    fn half_period(&self) -> f64 {
        // c0/(2L): the inverse of the round-trip time
        self.params.c0 / (2.0 * self.params.length)
    }

    fn e(&self, s: Complex64, distance: f64) -> Complex64 {
        (-s * distance / self.params.c0).exp()
    }

    /// The undamped model (8.22) at `s`.
    pub fn undamped(&self, s: Complex64) -> Complex64 {
        let (l, x) = (self.params.length, self.position);
        let num = self.e(s, x) + self.e(s, 2.0 * l - x);
        let den = Complex64::new(1.0, 0.0) - self.e(s, 2.0 * l);
        num / den * (l / self.params.c0)
    }

    /// The damped wave model `G_wv(s, x)` (8.25).
    pub fn g_wv(&self, s: Complex64) -> Complex64 {
        let p = &self.params;
        let (l, x) = (p.length, self.position);
        let a = (1.0 - p.k1) / p.k1 * self.half_period();
        let gain = p.k1 / (1.0 + p.k2) / self.half_period();
        let wave = self.e(s, x) * (1.0 + p.k2 * self.e(s, 2.0 * (l - x)))
            / (1.0 - p.k1 * self.e(s, 2.0 * l));
        (s + a) / s * wave * gain
    }

    /// The valve dynamics with its input delay, `G_lpf(s) e^{-τ_in s}` (8.29).
    pub fn valve(&self, s: Complex64) -> Complex64 {
        let p = &self.params;
        let mut g = (-s * p.input_delay).exp();
        for (z, f) in p.valve_zeta.iter().zip(&p.valve_hz) {
            let w = 2.0 * std::f64::consts::PI * f;
            g *= w * w / (s * s + 2.0 * z * w * s + w * w);
        }
        g
    }

    /// The pressure plant seen by the loop, `G_wv(s,x) G_lpf(s) e^{-τ_in s}` (8.30).
    pub fn plant(&self, s: Complex64) -> Complex64 {
        self.g_wv(s) * self.valve(s)
    }

    /// The wave cancellation filter `C_wcf(s, x)` (8.34).
    pub fn wcf(&self, s: Complex64) -> Complex64 {
        let p = &self.params;
        let (l, x) = (p.length, self.position);
        let a = (1.0 - p.k1) / p.k1 * self.half_period();
        let gain = self.half_period() * (1.0 + p.k2) / p.k1;
        (1.0 - p.k1 * self.e(s, 2.0 * l)) / (1.0 + p.k2 * self.e(s, 2.0 * (l - x))) / (s + a) * gain
    }

    /// The undamped wave cancellation filter (8.33) for a sensor at the valve (`x = 0`):
    /// `C_wcf(s, 0) = c0 (1 - e^{-2Ls/c0}) / (L s (1 + e^{-2Ls/c0}))`, the inverse of the
    /// resonant part of the undamped model (8.23), `(L/c0)(1 + e^{-2Ls/c0})/(1 - e^{-2Ls/c0})
    /// = (L/c0) coth(Ls/c0)`, times `1/s`. It does not depend on `k1`, `k2` or the sensor
    /// position of the model it is called on. Its poles lie on the imaginary axis (at the
    /// anti-resonances `(2m+1) c0/(4L)`): it is the limit `k1 = k2 → 1` of (8.34), marginally
    /// stable, which is why the damped filter (8.34) is the one used.
    ///
    /// The expansion of (8.31) is printed as `(L/c0) coth(Ls/c0) ≃ 1/s - L/c0`; the series of
    /// `coth` gives `(L/c0) coth(Ls/c0) = 1/s + L² s/(3 c0²) - …`, so the printed constant
    /// term `-L/c0` is wrong (there is none), while the conclusion `≃ 1/s` at low frequency
    /// holds ([`WaveModel::undamped`] at `x = 0` is tested against the series).
    pub fn undamped_wcf(&self, s: Complex64) -> Complex64 {
        let (l, c0) = (self.params.length, self.params.c0);
        let e = self.e(s, 2.0 * l);
        (1.0 - e) / (1.0 + e) / s * (c0 / l)
    }

    /// How far the filter brings each of the first `count` resonance peaks of the wave model
    /// down to the integrator `1/s` (the shaped model of Fig. 8.14(b)): at the peak of
    /// `|G_wv(jω)| ω` within ±10 % of each mode, its height above `1/s` before and after the
    /// filter, in dB. The hardware's figure of Fig. 8.14(d) is this removal measured on the
    /// real chamber: 19, 23 and 16 dB.
    pub fn peak_removal(&self, count: usize) -> Vec<PeakRemoval> {
        self.modes(count)
            .iter()
            .enumerate()
            .map(|(i, m)| {
                let above = |h: Complex64, w: f64| 20.0 * (h.norm() * w).log10();
                let (w, raw) = (0..=400)
                    .map(|j| {
                        let w = 2.0
                            * std::f64::consts::PI
                            * m.damped_hz
                            * (0.9 + 0.2 * j as f64 / 400.0);
                        (w, above(self.g_wv(Complex64::new(0.0, w)), w))
                    })
                    .fold(
                        (0.0, f64::NEG_INFINITY),
                        |a, b| if b.1 > a.1 { b } else { a },
                    );
                let s = Complex64::new(0.0, w);
                let shaped = above(self.wcf(s) * self.g_wv(s), w);
                PeakRemoval {
                    mode: i + 1,
                    hz: w / (2.0 * std::f64::consts::PI),
                    plant_db: raw,
                    shaped_db: shaped,
                    removal_db: raw - shaped,
                }
            })
            .collect()
    }

    /// The transport delay from the valve to the sensor, `x/c0` \[s\]: what the filter leaves.
    pub fn transport_delay(&self) -> f64 {
        self.position / self.params.c0
    }

    /// The first `count` modes: the poles `s_k = (c0/(2L)) (ln k1 + j 2πk)`, `k = 1, 2, …`, of
    /// (8.25).
    pub fn modes(&self, count: usize) -> Vec<WaveMode> {
        let h = self.half_period();
        let re = h * self.params.k1.ln();
        (1..=count)
            .map(|k| {
                let im = h * 2.0 * std::f64::consts::PI * k as f64;
                let mag = re.hypot(im);
                WaveMode {
                    natural_hz: mag / (2.0 * std::f64::consts::PI),
                    damped_hz: im / (2.0 * std::f64::consts::PI),
                    zeta: -re / mag,
                }
            })
            .collect()
    }

    /// The frequency responses of Figs. 8.5-8.14 on `points` logarithmically spaced frequencies
    /// of `[f_lo, f_hi]` Hz: the wave model (8.25), the plant with the valve (8.30), the filter
    /// (8.34) and the shaped model `C_wcf G_wv`, as gain \[dB\] and phase \[deg\].
    pub fn response(
        &self,
        f_lo: f64,
        f_hi: f64,
        points: usize,
    ) -> Result<Vec<WaveResponse>, DelayError> {
        check_band(f_lo, f_hi, points)?;
        let ratio = (f_hi / f_lo).ln();
        let db_deg = |g: Complex64| (20.0 * g.norm().log10(), g.arg().to_degrees());
        Ok((0..points)
            .map(|i| {
                let f = f_lo * (ratio * i as f64 / (points - 1) as f64).exp();
                let s = Complex64::new(0.0, 2.0 * std::f64::consts::PI * f);
                let (g_wv_db, g_wv_deg) = db_deg(self.g_wv(s));
                let (plant_db, plant_deg) = db_deg(self.plant(s));
                let (wcf_db, wcf_deg) = db_deg(self.wcf(s));
                let (shaped_db, shaped_deg) = db_deg(self.wcf(s) * self.g_wv(s));
                WaveResponse {
                    hz: f,
                    g_wv_db,
                    g_wv_deg,
                    plant_db,
                    plant_deg,
                    wcf_db,
                    wcf_deg,
                    shaped_db,
                    shaped_deg,
                }
            })
            .collect())
    }

    /// The worst deviation of `C_wcf(jω) G_wv(jω)` from `e^{-jωx/c0}/(jω)` over `[f_lo, f_hi]`
    /// Hz, on `points` logarithmically spaced frequencies (Section 8.4).
    pub fn shaping_error(
        &self,
        f_lo: f64,
        f_hi: f64,
        points: usize,
    ) -> Result<ShapingError, DelayError> {
        check_band(f_lo, f_hi, points)?;
        let mut out = ShapingError {
            max_gain_error_db: 0.0,
            max_phase_error_deg: 0.0,
        };
        let ratio = (f_hi / f_lo).ln();
        for i in 0..points {
            let f = f_lo * (ratio * i as f64 / (points - 1) as f64).exp();
            let s = Complex64::new(0.0, 2.0 * std::f64::consts::PI * f);
            let target = (-s * self.transport_delay()).exp() / s;
            let q = self.wcf(s) * self.g_wv(s) / target;
            out.max_gain_error_db = out.max_gain_error_db.max((20.0 * q.norm().log10()).abs());
            out.max_phase_error_deg = out.max_phase_error_deg.max(q.arg().to_degrees().abs());
        }
        Ok(out)
    }
}

/// Capacity of the runtime delay lines used by [`WaveModel::pressure_loop`] \[samples\].
pub const LOOP_LINE_CAPACITY: usize = 4096;

/// Options of the discrete-time pressure loop of Fig. 8.15.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LoopOptions {
    /// Sampling period of controller and simulated plant \[s\].
    pub ts: f64,
    /// Length of the run \[s\].
    pub duration: f64,
    /// Height of the pressure step \[Pa\].
    pub step_pa: f64,
    /// Pole `α` of the first-order reference `r = step (1 - e^{-αt})` \[rad/s\].
    pub alpha: f64,
    /// PI crossover \[Hz\]; `None`: the highest at which the loop without the filter keeps
    /// 6 dB of gain margin at every phase crossover.
    pub crossover_hz: Option<f64>,
    /// Ratio of the phase lead centred at the crossover (Fig. 8.15: "PI and phase-lead"); 1:
    /// none.
    pub lead_ratio: f64,
}

/// The lead ratio of the Fig. 8.15 controller: 3, 30° of phase at the crossover.
pub const DEFAULT_LEAD_RATIO: f64 = 3.0;

/// The response at `s` of the Fig. 8.15 controller of crossover `wc` and lead ratio `r`
/// ([`PiLead::centred`]).
pub(crate) fn pi_lead(wc: f64, r: f64, s: Complex64) -> Complex64 {
    PiLead::centred(wc, r).response(s)
}

impl Default for LoopOptions {
    /// 10 kHz, 2 s, a 10 kPa step with `α = 2π · 50 rad/s`, automatic crossover, a lead of
    /// ratio 3.
    fn default() -> Self {
        Self {
            ts: 1e-4,
            duration: 2.0,
            step_pa: 1e4,
            alpha: 2.0 * std::f64::consts::PI * 50.0,
            crossover_hz: None,
            lead_ratio: DEFAULT_LEAD_RATIO,
        }
    }
}

/// One mode's peak in the spectrum of the pressure error, with and without the filter.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ModeAttenuation {
    /// Mode number `k` (frequency `k c0/(2L)`).
    pub mode: usize,
    /// Frequency of the mode \[Hz\].
    pub hz: f64,
    /// Peak of `|E(f)|` within ±10 % of the mode, loop without the filter \[dB re 1 Pa\].
    pub without_wcf_db: f64,
    /// The same with the filter \[dB re 1 Pa\].
    pub with_wcf_db: f64,
    /// `without - with` \[dB\].
    pub attenuation_db: f64,
}

/// One frequency of the pressure-error spectrum.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SpectrumPoint {
    /// Frequency \[Hz\].
    pub hz: f64,
    /// `|E(f)|` without the filter \[dB re 1 Pa\].
    pub without_wcf_db: f64,
    /// `|E(f)|` with the filter \[dB re 1 Pa\].
    pub with_wcf_db: f64,
}

/// The step responses of Fig. 8.16 and what the filter does to the modes.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PressureLoop {
    /// The options used.
    pub options: LoopOptions,
    /// PI crossover used \[Hz\].
    pub crossover_hz: f64,
    /// The gain `k = ω_c` of the PI `k (s + ω_c/4)/s` (before the lead) \[1/s\].
    pub pi_gain: f64,
    /// Smallest gain margin over all phase crossovers of the loop without the filter \[dB\].
    pub without_wcf_gain_margin_db: f64,
    /// Highest PI crossover with 6 dB gain margin without the filter \[Hz\] (Fig. 8.17).
    pub max_crossover_without_wcf_hz: Option<f64>,
    /// The same with the filter \[Hz\].
    pub max_crossover_with_wcf_hz: Option<f64>,
    /// The first three modes.
    pub modes: Vec<ModeAttenuation>,
    /// Sample times \[s\].
    pub t: Vec<f64>,
    /// Reference \[Pa\].
    pub reference: Vec<f64>,
    /// Pressure with the filter \[Pa\].
    pub with_wcf: Vec<f64>,
    /// Pressure without the filter \[Pa\].
    pub without_wcf: Vec<f64>,
    /// Spectrum of the pressure error, 1 Hz steps up to 500 Hz (Fig. 8.16(c)).
    pub spectrum: Vec<SpectrumPoint>,
}

impl WaveModel {
    fn chamber(&self) -> nmp_rt::Chamber {
        nmp_rt::Chamber {
            c0: self.params.c0,
            length: self.params.length,
            position: self.position,
            k1: self.params.k1,
            k2: self.params.k2,
        }
    }

    /// The loop `C(s) · [C_wcf] · G_wv G_lpf e^{-τ_in s}` with the PI + lead
    /// [`PiLead::centred`] of crossover `ω_c` (rad/s) and lead ratio `lead_ratio`: `None` if the
    /// closed loop is unstable (Nyquist criterion on the exact delays), else the smallest gain
    /// margin over all its phase crossovers \[dB\].
    pub fn pi_loop_margin(
        &self,
        wc: f64,
        lead_ratio: f64,
        with_wcf: bool,
    ) -> Result<Option<f64>, DelayError> {
        let two_pi = 2.0 * std::f64::consts::PI;
        let (w_lo, w_hi) = (two_pi * 1e-3, two_pi * 5000.0);
        let c = PiLead::centred(wc, lead_ratio);
        let l = |w: f64| {
            let s = Complex64::new(0.0, w);
            let pi = c.response(s);
            if with_wcf {
                pi * self.wcf(s) * self.plant(s)
            } else {
                pi * self.plant(s)
            }
        };
        if !crate::lti::nyquist_stable(&l, 2, w_lo, w_hi)? {
            return Ok(None);
        }
        Ok(Some(
            crate::lti::phase_crossings(&l, w_lo, w_hi, 20_000)
                .iter()
                .map(|&(_, g)| -20.0 * g.log10())
                .fold(f64::INFINITY, f64::min),
        ))
    }

    /// The highest PI crossover (Hz, on a grid of 0.1-100 Hz) at which the loop stays stable
    /// with at least `gm_db` of gain margin at every phase crossover, with or without the
    /// filter (Fig. 8.17: without it, the resonance peaks cap the bandwidth).
    pub fn max_pi_crossover_hz(
        &self,
        lead_ratio: f64,
        with_wcf: bool,
        gm_db: f64,
    ) -> Result<Option<f64>, DelayError> {
        let mut best = None;
        for f in crate::lti::logspace(0.1, 100.0, 90) {
            match self.pi_loop_margin(2.0 * std::f64::consts::PI * f, lead_ratio, with_wcf)? {
                Some(g) if g >= gm_db => best = Some(f),
                _ => break,
            }
        }
        Ok(best)
    }

    /// The PI crossover \[rad/s\] of [`WaveModel::pressure_loop`] and the unfiltered loop's
    /// worst gain margin there \[dB\]: `opts.crossover_hz` where given (refused where either
    /// loop is unstable), else the highest on a log grid from 0.1 to 20 Hz that keeps 6 dB.
    fn loop_crossover(&self, opts: &LoopOptions) -> Result<(f64, f64), DelayError> {
        let bad = |m: String| Err(DelayError::InvalidParameter(m));
        let two_pi = 2.0 * std::f64::consts::PI;
        let worst_gm = |wc: f64| -> Result<Option<f64>, DelayError> {
            // the filtered loop must be stable too; the margin is the unfiltered loop's
            if self.pi_loop_margin(wc, opts.lead_ratio, true)?.is_none() {
                return Ok(None);
            }
            self.pi_loop_margin(wc, opts.lead_ratio, false)
        };
        let (wc, gm) = match opts.crossover_hz {
            Some(f) => {
                if !(f.is_finite() && f > 0.0 && f < 0.1 / opts.ts) {
                    return bad(format!(
                        "PI crossover must lie in (0, {}) Hz, got {f}",
                        0.1 / opts.ts
                    ));
                }
                let gm = worst_gm(two_pi * f)?.ok_or_else(|| {
                    DelayError::InvalidParameter(format!(
                        "the pressure loop with a {f} Hz PI crossover is unstable"
                    ))
                })?;
                (two_pi * f, gm)
            }
            None => {
                let mut best = None;
                for f in crate::lti::logspace(0.1, 20.0, 60) {
                    match worst_gm(two_pi * f)? {
                        Some(gm) if gm >= 6.0 => best = Some((two_pi * f, gm)),
                        _ => break,
                    }
                }
                best.ok_or_else(|| {
                    DelayError::InvalidParameter(
                        "no PI crossover above 0.1 Hz keeps 6 dB gain margin without the filter"
                            .into(),
                    )
                })?
            }
        };
        Ok((wc, gm))
    }

    /// The pressure loop of Fig. 8.15 in discrete time: PI + lead feedback [`PiLead::centred`]
    /// (Tustin),
    /// the nominal feedforward `s · r` (the nominal model is `1/s`), optionally the wave
    /// cancellation filter (8.34), the valve (8.29) (ZOH sections and an input delay line) and
    /// the wave model (8.25), both of the latter as `nmp-rt` blocks with fractional delay
    /// lines ([`nmp_rt::WaveChamber`] with 5th-order, [`nmp_rt::WaveCancellation`] with
    /// 3rd-order Lagrange read-out, so the filter is not a bit-exact inverse of the simulated
    /// plant). The same PI runs with and without the filter; its crossover is chosen so that
    /// the loop without the filter stays stable with 6 dB of gain margin at every phase
    /// crossover (checked by the Nyquist criterion with the exact delays), which is what
    /// limits the bandwidth without the filter (Section 8.5).
    ///
    /// The mode attenuation compares the peaks of the Hann-windowed spectrum of the pressure
    /// error `r - P` near each mode `k c0/(2L)` (Fig. 8.16(c)).
    pub fn pressure_loop(&self, opts: &LoopOptions) -> Result<PressureLoop, DelayError> {
        check_loop_options(opts)?;
        let two_pi = 2.0 * std::f64::consts::PI;
        let (wc, gm) = self.loop_crossover(opts)?;
        let ts = opts.ts;
        let pi_tf = PiLead::centred(wc, opts.lead_ratio).tf()?;
        let pi_sections = tustin_biquads(&pi_tf, ts)?;
        let valve_sections = zoh_biquads(
            &crate::pneumatic::valve_lowpass(self.params.valve_zeta, self.params.valve_hz)?,
            ts,
        )?;
        let delay = nmp_rt::FractionalDelay::lagrange(self.params.input_delay / ts, 3)
            .ok_or(DelayError::InvalidDelay(self.params.input_delay))?;
        if delay.reach() >= LOOP_LINE_CAPACITY {
            return Err(DelayError::InvalidParameter(format!(
                "valve delay of {} s needs more than {LOOP_LINE_CAPACITY} samples at {ts} s",
                self.params.input_delay
            )));
        }
        let n = (opts.duration / ts).round() as usize;
        // the reference and its nominal feedforward `s·r`, once for both runs
        let t: Vec<f64> = (0..n).map(|k| k as f64 * ts).collect();
        let decay: Vec<f64> = t.iter().map(|&t| (-opts.alpha * t).exp()).collect();
        let reference: Vec<f64> = decay.iter().map(|d| opts.step_pa * (1.0 - d)).collect();
        let feedforward: Vec<f64> = decay
            .iter()
            .map(|d| opts.step_pa * opts.alpha * d)
            .collect();
        let run = |with_wcf: bool| -> Result<Vec<f64>, DelayError> {
            let mut c = pi_sections.clone();
            let mut valve = valve_sections.clone();
            let mut line = Box::new(nmp_rt::DelayLine::<LOOP_LINE_CAPACITY>::new());
            let mut plant = Box::new(nmp_rt::WaveChamber::<LOOP_LINE_CAPACITY>::new(
                self.chamber(),
                ts,
                5,
            )?);
            let mut wcf = Box::new(nmp_rt::WaveCancellation::<LOOP_LINE_CAPACITY>::new(
                self.chamber(),
                ts,
                3,
            )?);
            let mut p = 0.0;
            let mut out = Vec::with_capacity(n);
            for (&r, &ff) in reference.iter().zip(&feedforward) {
                out.push(p);
                let u = nmp_rt::cascade_step(&mut c, r - p) + ff;
                let v = if with_wcf { wcf.step(u) } else { u };
                line.push(nmp_rt::cascade_step(&mut valve, v));
                p = plant.step(line.read(&delay));
            }
            Ok(out)
        };
        let with_wcf = run(true)?;
        let without_wcf = run(false)?;
        let err = |p: &[f64]| -> Vec<f64> { reference.iter().zip(p).map(|(r, p)| r - p).collect() };
        let (e1, e0) = (err(&with_wcf), err(&without_wcf));
        let db = |e: &[f64], f: f64| 20.0 * hann_dft(e, f, ts).log10();
        let modes = self
            .modes(3)
            .iter()
            .enumerate()
            .map(|(i, m)| {
                let peak = |e: &[f64]| {
                    (0..=100)
                        .map(|j| db(e, m.damped_hz * (0.9 + 0.2 * j as f64 / 100.0)))
                        .fold(f64::NEG_INFINITY, f64::max)
                };
                let (a, b) = (peak(&e0), peak(&e1));
                ModeAttenuation {
                    mode: i + 1,
                    hz: m.damped_hz,
                    without_wcf_db: a,
                    with_wcf_db: b,
                    attenuation_db: a - b,
                }
            })
            .collect();
        let spectrum = (1..=500)
            .map(|f| SpectrumPoint {
                hz: f as f64,
                without_wcf_db: db(&e0, f as f64),
                with_wcf_db: db(&e1, f as f64),
            })
            .collect();
        Ok(PressureLoop {
            options: *opts,
            crossover_hz: wc / two_pi,
            pi_gain: wc,
            without_wcf_gain_margin_db: gm,
            max_crossover_without_wcf_hz: self.max_pi_crossover_hz(opts.lead_ratio, false, 6.0)?,
            max_crossover_with_wcf_hz: self.max_pi_crossover_hz(opts.lead_ratio, true, 6.0)?,
            modes,
            t,
            reference,
            with_wcf,
            without_wcf,
            spectrum,
        })
    }
}

/// `|Σ e_n w_n e^{-j2πf n T}|` with the Hann window `w_n`, scaled by `2/Σ w_n` (a sinusoid of
/// amplitude `A` reads `A`).
fn hann_dft(e: &[f64], f: f64, ts: f64) -> f64 {
    let n = e.len();
    let step = Complex64::from_polar(1.0, -2.0 * std::f64::consts::PI * f * ts);
    let mut rot = Complex64::new(1.0, 0.0);
    let mut acc = Complex64::new(0.0, 0.0);
    let mut wsum = 0.0;
    for (k, v) in e.iter().enumerate() {
        let w = 0.5 - 0.5 * (2.0 * std::f64::consts::PI * k as f64 / (n - 1).max(1) as f64).cos();
        acc += rot * (v * w);
        wsum += w;
        rot *= step;
        if k % 1024 == 1023 {
            rot /= rot.norm();
        }
    }
    2.0 * acc.norm() / wsum.max(f64::MIN_POSITIVE)
}

fn check_band(f_lo: f64, f_hi: f64, points: usize) -> Result<(), DelayError> {
    if !(f_lo.is_finite() && f_lo > 0.0 && f_hi.is_finite() && f_hi > f_lo) || points < 2 {
        return Err(DelayError::InvalidParameter(format!(
            "the band must satisfy 0 < f_lo < f_hi with at least 2 points, got [{f_lo}, {f_hi}] Hz and {points} points"
        )));
    }
    Ok(())
}

/// One resonance peak of the wave model before and after the filter ([`WaveModel::peak_removal`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PeakRemoval {
    /// Mode number.
    pub mode: usize,
    /// Frequency of the peak \[Hz\].
    pub hz: f64,
    /// Height of the peak of `|G_wv|` above `1/s` \[dB\].
    pub plant_db: f64,
    /// Height of `|C_wcf G_wv|` above `1/s` at the same frequency \[dB\].
    pub shaped_db: f64,
    /// `plant - shaped` \[dB\]: how far the filter brings the peak down.
    pub removal_db: f64,
}

/// One frequency of [`WaveModel::response`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WaveResponse {
    /// Frequency \[Hz\].
    pub hz: f64,
    /// `|G_wv|` \[dB\] (8.25).
    pub g_wv_db: f64,
    /// `∠G_wv` \[deg\], wrapped to (-180, 180].
    pub g_wv_deg: f64,
    /// `|G_wv G_lpf e^{-τ_in s}|` \[dB\] (8.30).
    pub plant_db: f64,
    /// Its phase \[deg\], wrapped.
    pub plant_deg: f64,
    /// `|C_wcf|` \[dB\] (8.34).
    pub wcf_db: f64,
    /// Its phase \[deg\], wrapped.
    pub wcf_deg: f64,
    /// `|C_wcf G_wv|` \[dB\]: an integrator (with the transport delay `x/c0`).
    pub shaped_db: f64,
    /// Its phase \[deg\], wrapped.
    pub shaped_deg: f64,
}

/// Refuses the options [`WaveModel::pressure_loop`] cannot run: a sampling period beyond 1 ms, a
/// duration outside [0.2, 60] s, a zero pressure step, a lead ratio outside [1, 100], a
/// reference pole that is not positive.
fn check_loop_options(opts: &LoopOptions) -> Result<(), DelayError> {
    let bad = |m: String| Err(DelayError::InvalidParameter(m));
    if !(opts.ts.is_finite() && opts.ts > 0.0 && opts.ts <= 1e-3) {
        return bad(format!(
            "loop sampling period must lie in (0, 1 ms] to resolve the waves, got {} s",
            opts.ts
        ));
    }
    if !(opts.duration.is_finite() && opts.duration >= 0.2 && opts.duration <= 60.0) {
        return bad(format!(
            "loop duration must lie in [0.2, 60] s, got {} s",
            opts.duration
        ));
    }
    if !(opts.step_pa.is_finite() && opts.step_pa != 0.0) {
        return bad(format!(
            "pressure step must be finite and non-zero, got {}",
            opts.step_pa
        ));
    }
    if !(opts.lead_ratio.is_finite() && (1.0..=100.0).contains(&opts.lead_ratio)) {
        return bad(format!(
            "lead ratio must lie in [1, 100], got {}",
            opts.lead_ratio
        ));
    }
    if !(opts.alpha.is_finite() && opts.alpha > 0.0) {
        return bad(format!(
            "reference pole α must be positive, got {} rad/s",
            opts.alpha
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model(l: f64, x: f64) -> WaveModel {
        WaveModel::new(
            WaveParams {
                length: l,
                ..WaveParams::default()
            },
            x,
        )
        .unwrap()
    }

    #[test]
    fn low_frequency_integrator_8_26() {
        for l in [1.2, 2.2] {
            for x in [0.0, 0.1 * l, 0.5 * l, l] {
                let m = model(l, x);
                let s = Complex64::new(0.0, 1e-6);
                let v = s * m.g_wv(s);
                assert!((v - 1.0).norm() < 1e-6, "L {l} x {x}: {v}");
            }
        }
    }

    #[test]
    fn undamped_resonances_at_k_c0_over_2l() {
        let m = model(2.2, 0.0);
        let f1 = 343.4 / (2.0 * 2.2);
        for k in 1..=3 {
            // (8.23) has poles where e^{-2Ls/c0} = 1: the gain blows up approaching k c0/(2L)
            let near = |f: f64| m.undamped(Complex64::new(0.0, 2.0 * std::f64::consts::PI * f));
            let g_close = near(k as f64 * f1 * (1.0 + 1e-7)).norm();
            let g_away = near((k as f64 + 0.5) * f1).norm();
            assert!(g_close > 1e5 * g_away, "mode {k}: {g_close} vs {g_away}");
        }
        let modes = m.modes(3);
        for (k, md) in modes.iter().enumerate() {
            assert!((md.damped_hz - (k + 1) as f64 * f1).abs() < 1e-9);
            assert!(md.zeta > 0.0 && md.zeta < 0.02, "{md:?}");
        }
        // the damped model peaks at the first mode, finite, well above the integrator
        let s1 = Complex64::new(0.0, 2.0 * std::f64::consts::PI * f1);
        let peak = (s1 * m.g_wv(s1)).norm();
        assert!(peak.is_finite() && peak > 5.0, "{peak}");
    }

    #[test]
    fn wcf_cancels_the_waves_within_0_1_db_and_1_deg() {
        for l in [1.2, 2.2] {
            for x in [0.0, 0.1 * l, 0.5 * l, l] {
                let e = model(l, x).shaping_error(1.0, 500.0, 4000).unwrap();
                assert!(e.max_gain_error_db < 0.1, "L {l} x {x}: {e:?}");
                assert!(e.max_phase_error_deg < 1.0, "L {l} x {x}: {e:?}");
            }
        }
        // without the filter the shaped response is far from an integrator
        let m = model(2.2, 0.22);
        let s = Complex64::new(0.0, 2.0 * std::f64::consts::PI * 343.4 / 4.4);
        assert!((m.g_wv(s) * s).norm() > 5.0);
    }

    #[test]
    fn ends_match_8_27_and_8_28() {
        let (c0, l, k1, k2) = (343.4, 2.2, 0.92, 0.92);
        let pre = |s: Complex64| {
            (s + (1.0 - k1) / k1 * c0 / (2.0 * l)) / s * (2.0 * l / c0 * k1 / (1.0 + k2))
        };
        for f in [1.0, 37.0, 78.04, 117.0, 499.0] {
            let s = Complex64::new(0.0, 2.0 * std::f64::consts::PI * f);
            let e2 = (-s * 2.0 * l / c0).exp();
            let g0 = pre(s) * (1.0 + k2 * e2) / (1.0 - k1 * e2);
            let gl = pre(s) * (-s * l / c0).exp() * (1.0 + k2) / (1.0 - k1 * e2);
            assert!(
                (model(l, 0.0).g_wv(s) - g0).norm() <= 1e-12 * g0.norm(),
                "{f}"
            );
            assert!(
                (model(l, l).g_wv(s) - gl).norm() <= 1e-12 * gl.norm(),
                "{f}"
            );
            // (8.33): the undamped filter at x = 0 inverts (8.23) to 1/s
            let c33 = (1.0 - e2) * c0 / ((1.0 + e2) * l * s);
            assert!(
                (c33 * model(l, 0.0).undamped(s) * s - 1.0).norm() < 1e-9,
                "{f}"
            );
        }
    }

    #[test]
    fn the_shaped_response_is_an_integrator() {
        let r = model(2.2, 0.0).response(1.0, 500.0, 200).unwrap();
        assert_eq!(r.len(), 200);
        for p in &r {
            // 1/(jω): -20 log10(2π f) dB, -90°
            let want = -20.0 * (2.0 * std::f64::consts::PI * p.hz).log10();
            assert!((p.shaped_db - want).abs() < 1e-9, "{p:?}");
            assert!((p.shaped_deg + 90.0).abs() < 1e-9, "{p:?}");
        }
        // the raw model swings by tens of dB around the integrator (resonances, anti-resonances)
        let swing = r
            .iter()
            .map(|p| p.g_wv_db - p.shaped_db)
            .fold((f64::MAX, f64::MIN), |(lo, hi), v| (lo.min(v), hi.max(v)));
        assert!(swing.1 - swing.0 > 30.0, "{swing:?}");
    }

    #[test]
    fn bad_parameters_are_refused() {
        let p = WaveParams::default();
        assert!(WaveModel::new(p, 3.0).is_err());
        assert!(WaveModel::new(WaveParams { k1: 1.0, ..p }, 0.0).is_err());
        assert!(WaveModel::new(WaveParams { c0: 0.0, ..p }, 0.0).is_err());
        assert!(
            WaveModel::new(p, 0.0)
                .unwrap()
                .shaping_error(5.0, 1.0, 10)
                .is_err()
        );
    }

    #[test]
    fn wcf_attenuates_the_first_three_modes_by_20_db() {
        for l in [1.2, 2.2] {
            for x in [0.0, 0.1 * l, l] {
                let r = model(l, x).pressure_loop(&LoopOptions::default()).unwrap();
                for m in &r.modes {
                    assert!(m.attenuation_db >= 20.0, "L {l} x {x}: {m:?}");
                }
                assert!(r.without_wcf_gain_margin_db >= 6.0);
                // both loops settle on the step
                let last = |p: &[f64]| p[p.len() - 1];
                assert!(
                    (last(&r.with_wcf) - 1e4).abs() < 50.0,
                    "{}",
                    last(&r.with_wcf)
                );
                assert!((last(&r.without_wcf) - 1e4).abs() < 50.0);
            }
        }
    }

    #[test]
    fn hann_dft_reads_a_sinusoid_amplitude() {
        let ts = 1e-4;
        let e: Vec<f64> = (0..20000)
            .map(|k| 3.0 * (2.0 * std::f64::consts::PI * 78.0 * k as f64 * ts).sin())
            .collect();
        assert!((hann_dft(&e, 78.0, ts) - 3.0).abs() < 1e-3);
        assert!(hann_dft(&e, 150.0, ts) < 1e-3);
    }

    #[test]
    fn the_filter_lifts_the_crossover_cap_of_in_band_modes() {
        // where the modes lie inside the valve's band (L = 2.2 m, sensor up to mid-chamber)
        // the resonance peaks cap the unfiltered loop below 4 Hz; the filter lifts the cap to
        // what the delays allow (measured with the PI + lead of ratio 3: 0.37 -> 16.8 Hz at
        // x = 0, 0.40 -> 14.4 Hz at 0.1 L, 1.77 -> 10.5 Hz at L/2)
        let caps = |m: &WaveModel, lead: f64| {
            let cap = |with_wcf| m.max_pi_crossover_hz(lead, with_wcf, 6.0).unwrap().unwrap();
            (cap(false), cap(true))
        };
        for x in [0.0, 0.22, 1.1] {
            let (without, with) = caps(&model(2.2, x), DEFAULT_LEAD_RATIO);
            assert!(with > 4.0 * without, "x {x}: {without} -> {with} Hz");
        }
        // where the first mode lies beyond the valve (L = 1.2 m, x = 0) the unfiltered loop
        // is capped by the delays rather than by the peaks, and the filter lifts it less
        // (measured with the PI + lead: 12.3 -> 16.8 Hz; without the lead the unfiltered loop
        // reached further, 24.7 against 19.6 Hz)
        let m = model(1.2, 0.0);
        let (without, with) = caps(&m, DEFAULT_LEAD_RATIO);
        assert!(
            with > without && with < 2.0 * without,
            "{without} vs {with}"
        );
        let (without, with) = caps(&m, 1.0);
        assert!(without > with);
    }

    #[test]
    fn the_undamped_filter_8_33_inverts_8_23_and_8_31_has_no_constant_term() {
        let m = WaveModel::new(WaveParams::default(), 0.0).unwrap();
        let (l, c0) = (m.params.length, m.params.c0);
        for f in [0.7, 13.0, 55.0, 101.0, 333.0] {
            let s = Complex64::new(0.0, 2.0 * std::f64::consts::PI * f);
            let shaped = m.undamped_wcf(s) * m.undamped(s) * s;
            assert!((shaped - 1.0).norm() < 1e-9, "{f} Hz: {shaped}");
        }
        // (L/c0) coth(Ls/c0) - 1/s → L² s/(3 c0²) at low frequency: no constant -L/c0
        let s = Complex64::new(0.0, 2.0 * std::f64::consts::PI * 0.05);
        let rest = m.undamped(s) - 1.0 / s;
        let series = s * (l * l / (3.0 * c0 * c0));
        assert!(
            (rest - series).norm() < 1e-3 * series.norm(),
            "{rest} vs {series}"
        );
        assert!(rest.norm() < 1e-3 * l / c0);
    }

    #[test]
    fn peak_removal_at_a_tenth_of_the_length() {
        // L = 2.2 m, x = 0.22 m: the peaks stand 37, 41 and 42 dB above 1/s (an independent
        // evaluation of (8.25) at k c0/(2L)), and the filter brings them to 1/s
        let m = WaveModel::new(WaveParams::default(), 0.22).unwrap();
        let r = m.peak_removal(3);
        for (p, want) in r.iter().zip([37.0, 41.0, 42.0]) {
            assert!((p.removal_db - want).abs() < 1.5, "{p:?}");
            assert!(p.shaped_db.abs() < 1e-6, "{p:?}");
            assert!(
                (p.hz / (p.mode as f64 * 343.4 / 4.4) - 1.0).abs() < 0.02,
                "{p:?}"
            );
        }
    }

    #[test]
    fn default_parameters_are_table_8_2() {
        let p = WaveParams::default();
        assert_eq!((p.c0, p.length, p.k1, p.k2), (343.4, 2.2, 0.92, 0.92));
        assert_eq!(p.input_delay, 1.8e-3);
        assert_eq!((p.valve_zeta, p.valve_hz), ([0.70, 0.70], [90.0, 170.0]));
    }
}
