//! The pneumatically actuated scan stage of Chapter 7: two-chamber cylinder (7.3)-(7.7),
//! poppet valves with input delay and an orifice flow model with its inverse, pressure loops
//! with the pressure-derivative feedforward (7.8)-(7.9) and the modified Smith predictor, and a
//! position loop; the configurations Conv, Prop and Prop2 of Tables 7.1-7.3 on a scan.
//!
//! # Model
//!
//! Chamber `i` holds `V_1 = A (l_0 + x) + V_d`, `V_2 = A (l_0 - x) + V_d`; isothermal gas
//! (7.3) gives (7.5), `Ṗ_i = (ṁ_i R T - P_i V̇_i)/V_i`, and the stage obeys (7.6),
//! `M ẍ = (P_1 - P_2) A` (air bearings: no friction). Each chamber has a supply and an exhaust
//! poppet valve; the command `o ∈ [-1, 1]` opens the supply valve (`o > 0`) or the exhaust valve
//! (`o < 0`) to `|o|` of its area. The dissertation fits polynomials to measured valve data it
//! does not print (the `NL` block of Fig. 7.8); here the flow is the standard compressible
//! orifice (ISO 6358 form with the ideal critical ratio `b = 0.528`),
//!
//! ```text
//! ṁ = C_d A_v p_u sqrt(2γ/((γ-1) R T)) sqrt(π^{2/γ} - π^{(γ+1)/γ}),  π = p_d/p_u ≥ b,
//! ṁ = C_d A_v p_u sqrt(γ/(R T)) (2/(γ+1))^{(γ+1)/(2(γ-1))},         π < b (choked),
//! ```
//!
//! and `NL⁻¹` divides the mass-flow reference by the full-opening flow at the measured pressure.
//! The valve command passes the input delay and the low-pass of (8.29) (the valves of both
//! chapters are the same poppet valves) before it opens the valve; the pure delay is shortened
//! so that the two together show Fig. 7.4's 10 ms ([`PressurePlant`]; [`valve_step`] reproduces
//! Fig. 7.4 and measures 10.00 ms). `NL⁻¹` sees the pressure at command time, the valve acts
//! 10 ms later, so the compensation is not perfect.
//!
//! # Control (Figs. 7.8, 7.9)
//!
//! Position PI + lead `C_x` gives the force `f_ref`, to which the force feedforward `M ẍ_ref`
//! is added; (7.7) splits it into `P_i^ref = P_set ± f_ref/(2A)`. Each pressure loop runs a
//! PI with a lead on `P_i^ref - P_i` (minus the predictor's correction in Prop and Prop2) plus the
//! feedforward `Ṗ_i^ff = ± M x⃛_ref/(2A)` (7.9; the printed (7.9) reads `ẍ`, but its own text
//! says it comes from the jerk reference, and it is the derivative of (7.6)-(7.7)). The
//! pressure-rate command becomes a mass-flow reference by (7.8) and a valve command by `NL⁻¹`.
//! The predictor of Fig. 7.6 models the pressure plant as the integrator of the text with
//! `τ_n = 10 ms` (`K_1 = 0.3`, `K_2 = 0.4`, `ε = 2π rad/s`).
//!
//! The controllers are designed on the linearised loops with the exact delays
//! ([`crate::delay::smith::design_to_print`]) to the printed targets of Tables 7.1-7.2: the printed
//! phase margin **at the printed gain crossover** (Conv pressure 35° at 6.9 Hz, Prop 35° at
//! 27 Hz; Conv position 22° at 5.9 Hz, Prop2 26° at 10 Hz), with the largest gain margin any
//! PI + lead gives there; Prop keeps Conv's position controller (Case 2). Where the printed
//! figures cannot all be had, [`Configuration::notes`] says what was reached: the gain
//! margins at the printed crossovers fall short (Conv pressure 11.5 dB against 13 dB, Prop
//! 5.3 dB against 6.4 dB, Prop2 position 4.0 dB against 9.6 dB: with 10 ms from command to
//! pressure the phase crosses -180° at 21-40 Hz, not at the printed 32-62 Hz, which suggests
//! less delay inside the hardware's loop than Fig. 7.4 shows), and Conv's position loop cannot
//! have 22° at 5.9 Hz behind its 8 Hz pressure loop at all, so it keeps the printed gain margin
//! at the highest crossover that allows it (2.2 Hz). The rigid model has no structural or
//! acoustic resonance inside these loops' bands (a 0.16 m chamber's first acoustic mode lies
//! near 1.1 kHz), so the notch filters of the dissertation's controllers have nothing to cancel
//! here and are left out.
//!
//! # Parameters the text does not give
//!
//! All in [`StageParams::default`]: a 4 kg moving mass, a 32 mm bore (`A = 8.04 cm²`),
//! 0.16 m chamber length at centre with 5 cm³ dead volume, supply 4 bar (Section 7.2), set
//! pressure 2 bar (7.7), valves of 2 mm² effective area (`C_d = 0.8`), air at 20 °C; control
//! at 2 kHz. The scan ([`ScanSpec::default`]) moves at 0.1 m/s for 1 s after a 0.2 s
//! sin²-shaped acceleration.
//!
//! # Layout
//!
//! The stage is an application of the delay layer, not a part of it: [`crate::delay`] keeps
//! the rational approximations and the Smith and modified Smith predictor structures with the
//! analysis and design of loops around them ([`crate::delay::smith`]), which hold for any
//! plant; this module holds the plant of Chapter 7 and everything fitted to it. The pressure
//! plant of one chamber and its loops (Table 7.1, the disturbance test) are in [`pressure`]
//! (re-exported here); the two-chamber stage, its configurations and scans (Tables 7.2-7.3)
//! in this file. Tables 7.1 and 7.2 stay beside the designs because they are their targets
//! ([`configurations`] designs to them); Table 7.3, which only the studies compare with, is in
//! the study layer's module of printed figures. Chapter 8's wave model, which feeds the same
//! valves into a long chamber, is `nmp::acoustic`.

pub mod pressure;

pub(crate) use pressure::valve_lowpass;
pub use pressure::{
    DisturbanceOffset, FIG_7_4_DELAY, PressurePlant, design_pressure, disturbance_offset,
    pressure_figures,
};

use crate::delay::DelayError;
use crate::delay::smith::{
    Design, LoopFigures, PiLead, Predictor, PrintedTarget, SMITH_LINE, SmithBlock, design_to_print,
    loop_figures,
};
use num_complex::Complex64;
use serde::Serialize;

const TWO_PI: f64 = 2.0 * std::f64::consts::PI;

/// A loop's figures as printed in Tables 7.1-7.2 (measured on the dissertation's hardware).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PrintedLoop {
    /// Configuration (`conv`, `prop`, `prop2`).
    pub name: &'static str,
    /// `-90°` bandwidth \[Hz\].
    pub bandwidth_hz: f64,
    /// Phase margin \[deg\].
    pub phase_margin_deg: f64,
    /// Gain margin \[dB\].
    pub gain_margin_db: f64,
    /// The gain crossover at which the phase margin is read \[Hz\].
    pub phase_margin_hz: f64,
    /// The phase crossover at which the gain margin is read \[Hz\].
    pub gain_margin_hz: f64,
}

impl PrintedLoop {
    /// The design target: this phase margin at this crossover, this gain margin.
    pub fn target(&self) -> PrintedTarget {
        PrintedTarget {
            phase_margin_deg: self.phase_margin_deg,
            crossover_hz: self.phase_margin_hz,
            gain_margin_db: self.gain_margin_db,
        }
    }
}

const fn printed(
    name: &'static str,
    bw: f64,
    (pm, pm_hz): (f64, f64),
    (gm, gm_hz): (f64, f64),
) -> PrintedLoop {
    PrintedLoop {
        name,
        bandwidth_hz: bw,
        phase_margin_deg: pm,
        gain_margin_db: gm,
        phase_margin_hz: pm_hz,
        gain_margin_hz: gm_hz,
    }
}

/// Table 7.1: the pressure loops, Conv and Prop (margins with the frequencies they are read at).
pub const TABLE_7_1: [PrintedLoop; 2] = [
    printed("conv", 9.4, (35.0, 6.9), (13.0, 32.0)),
    printed("prop", 31.0, (35.0, 27.0), (6.4, 62.0)),
];

/// Table 7.2: the position loops, Conv, Prop and Prop2.
pub const TABLE_7_2: [PrintedLoop; 3] = [
    printed("conv", 5.3, (22.0, 5.9), (7.0, 9.0)),
    printed("prop", 7.7, (53.0, 3.2), (17.0, 30.0)),
    printed("prop2", 11.0, (26.0, 10.0), (9.6, 30.0)),
];

/// Physical parameters of the stage (the values the text does not give are documented in the
/// module).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StageParams {
    /// Moving mass `M` \[kg\].
    pub mass: f64,
    /// Pressurized area `A` \[m²\].
    pub area: f64,
    /// Chamber length at the centre position `l_0` \[m\].
    pub half_length: f64,
    /// Dead volume per chamber \[m³\].
    pub dead_volume: f64,
    /// Supply pressure \[Pa\] (Section 7.2: 4e5).
    pub supply: f64,
    /// Ambient pressure \[Pa\].
    pub ambient: f64,
    /// Set pressure `P_set` \[Pa\] (7.7: 2e5).
    pub set_pressure: f64,
    /// Gas temperature `T` \[K\].
    pub temperature: f64,
    /// Gas constant of air `R` \[J/(kg K)\].
    pub gas_constant: f64,
    /// Ratio of specific heats `γ`.
    pub gamma: f64,
    /// Discharge coefficient `C_d`.
    pub discharge: f64,
    /// Full-opening valve area `A_v` \[m²\].
    pub valve_area: f64,
    /// Valve delay and dynamics (the linearised pressure plant).
    pub valve: PressurePlant,
    /// Control sampling period \[s\].
    pub ts: f64,
}

impl Default for StageParams {
    fn default() -> Self {
        Self {
            mass: 4.0,
            area: std::f64::consts::PI * 0.016 * 0.016,
            half_length: 0.16,
            dead_volume: 5e-6,
            supply: 4e5,
            ambient: 1.013e5,
            set_pressure: 2e5,
            temperature: 293.15,
            gas_constant: 287.05,
            gamma: 1.4,
            discharge: 0.8,
            valve_area: 2e-6,
            valve: PressurePlant::default(),
            ts: 5e-4,
        }
    }
}

impl StageParams {
    fn check(&self) -> Result<(), DelayError> {
        let pos = [
            ("mass", self.mass),
            ("area", self.area),
            ("half_length", self.half_length),
            ("supply", self.supply),
            ("ambient", self.ambient),
            ("set_pressure", self.set_pressure),
            ("temperature", self.temperature),
            ("gas_constant", self.gas_constant),
            ("discharge", self.discharge),
            ("valve_area", self.valve_area),
            ("ts", self.ts),
        ];
        for (name, v) in pos {
            if !(v.is_finite() && v > 0.0) {
                return Err(DelayError::InvalidParameter(format!(
                    "stage parameter {name} must be positive, got {v}"
                )));
            }
        }
        if !(self.dead_volume.is_finite() && self.dead_volume >= 0.0) {
            return Err(DelayError::InvalidParameter(format!(
                "dead volume must be non-negative, got {}",
                self.dead_volume
            )));
        }
        if !(self.gamma > 1.0 && self.gamma.is_finite()) {
            return Err(DelayError::InvalidParameter(format!(
                "γ must exceed 1, got {}",
                self.gamma
            )));
        }
        if !(self.ambient < self.set_pressure && self.set_pressure < self.supply) {
            return Err(DelayError::InvalidParameter(format!(
                "pressures must satisfy ambient < set < supply, got {} < {} < {} Pa",
                self.ambient, self.set_pressure, self.supply
            )));
        }
        Ok(())
    }

    /// Mass flow through a fully open orifice from `p_up` to `p_dn` \[kg/s\] (zero if
    /// `p_up ≤ p_dn`).
    pub fn orifice_flow(&self, p_up: f64, p_dn: f64) -> f64 {
        if p_up <= p_dn {
            return 0.0;
        }
        let g = self.gamma;
        let rt = self.gas_constant * self.temperature;
        let ratio = p_dn / p_up;
        let critical = (2.0 / (g + 1.0)).powf(g / (g - 1.0));
        let psi = if ratio < critical {
            (g / rt).sqrt() * (2.0 / (g + 1.0)).powf((g + 1.0) / (2.0 * (g - 1.0)))
        } else {
            (2.0 * g / ((g - 1.0) * rt)).sqrt()
                * (ratio.powf(2.0 / g) - ratio.powf((g + 1.0) / g))
                    .max(0.0)
                    .sqrt()
        };
        self.discharge * self.valve_area * p_up * psi
    }

    /// `NL`: the mass flow into a chamber at pressure `p` for the valve opening `o ∈ [-1, 1]`.
    pub fn valve_flow(&self, o: f64, p: f64) -> f64 {
        let o = o.clamp(-1.0, 1.0);
        if o >= 0.0 {
            o * self.orifice_flow(self.supply, p)
        } else {
            o * self.orifice_flow(p, self.ambient)
        }
    }

    /// `NL⁻¹`: the opening that gives the mass flow `mdot` at pressure `p`, clipped to
    /// `[-1, 1]` (zero where the valve cannot deliver that sign of flow).
    pub fn valve_command(&self, mdot: f64, p: f64) -> f64 {
        let full = if mdot >= 0.0 {
            self.orifice_flow(self.supply, p)
        } else {
            self.orifice_flow(p, self.ambient)
        };
        if full <= 0.0 {
            return 0.0;
        }
        (mdot / full).clamp(-1.0, 1.0)
    }
}

/// The scan reference: rest, sin²-shaped acceleration, constant velocity, deceleration, rest.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ScanSpec {
    /// Start position \[m\].
    pub start: f64,
    /// Scan velocity \[m/s\].
    pub velocity: f64,
    /// Acceleration (and deceleration) time \[s\].
    pub accel_time: f64,
    /// Constant-velocity time \[s\].
    pub scan_time: f64,
    /// Rest before the move \[s\].
    pub rest_before: f64,
    /// Rest after the move \[s\].
    pub rest_after: f64,
}

impl Default for ScanSpec {
    fn default() -> Self {
        Self {
            start: -0.07,
            velocity: 0.1,
            accel_time: 0.2,
            scan_time: 1.0,
            rest_before: 0.3,
            rest_after: 0.5,
        }
    }
}

impl ScanSpec {
    /// Total duration \[s\].
    pub fn duration(&self) -> f64 {
        self.rest_before + 2.0 * self.accel_time + self.scan_time + self.rest_after
    }

    /// Travel \[m\].
    pub fn travel(&self) -> f64 {
        self.velocity * (self.accel_time + self.scan_time)
    }

    /// Position, velocity, acceleration and jerk at `t`.
    pub fn at(&self, t: f64) -> [f64; 4] {
        let ta = self.accel_time;
        let am = 2.0 * self.velocity / ta;
        let w = TWO_PI / ta;
        // the acceleration phase from rest, τ ∈ [0, ta]
        let acc = |tau: f64| -> [f64; 4] {
            let tau = tau.clamp(0.0, ta);
            [
                am * (tau * tau / 4.0 + ((w * tau).cos() - 1.0) / (2.0 * w * w)),
                am * (tau / 2.0 - (w * tau).sin() / (2.0 * w)),
                am * (1.0 - (w * tau).cos()) / 2.0,
                am * w * (w * tau).sin() / 2.0,
            ]
        };
        let t1 = self.rest_before;
        let t2 = t1 + ta;
        let t3 = t2 + self.scan_time;
        let t4 = t3 + ta;
        let x_acc = acc(ta)[0];
        if t < t1 {
            [self.start, 0.0, 0.0, 0.0]
        } else if t < t2 {
            let a = acc(t - t1);
            [self.start + a[0], a[1], a[2], a[3]]
        } else if t < t3 {
            [
                self.start + x_acc + self.velocity * (t - t2),
                self.velocity,
                0.0,
                0.0,
            ]
        } else if t < t4 {
            // deceleration mirrors the acceleration
            let a = acc(t - t3);
            let x3 = self.start + x_acc + self.velocity * self.scan_time;
            [
                x3 + self.velocity * (t - t3) - a[0],
                self.velocity - a[1],
                -a[2],
                -a[3],
            ]
        } else {
            [self.start + self.travel(), 0.0, 0.0, 0.0]
        }
    }

    /// Refuses a scan the stage cannot run: negative or non-finite times or velocity, no
    /// acceleration time, a travel beyond the stroke, more than 60 s.
    pub fn check(&self, p: &StageParams) -> Result<(), DelayError> {
        let vals = [
            self.velocity,
            self.accel_time,
            self.scan_time,
            self.rest_before,
            self.rest_after,
        ];
        if !self.start.is_finite()
            || vals.iter().any(|v| !(v.is_finite() && *v >= 0.0))
            || self.accel_time <= 0.0
        {
            return Err(DelayError::InvalidParameter(
                "scan needs finite, non-negative times and velocity and a positive acceleration time".into(),
            ));
        }
        let reach = self.start.abs().max((self.start + self.travel()).abs());
        if reach > 0.9 * p.half_length {
            return Err(DelayError::InvalidParameter(format!(
                "the scan reaches {reach:.3} m from the centre; the stroke allows ±{:.3} m",
                0.9 * p.half_length
            )));
        }
        if self.duration() > 60.0 {
            return Err(DelayError::InvalidParameter(format!(
                "scan lasts {} s; at most 60 s",
                self.duration()
            )));
        }
        Ok(())
    }
}

/// The step response of Fig. 7.4: valve command to chamber pressure.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ValveStep {
    /// The valve opening stepped to at `t = 0` (supply side).
    pub opening: f64,
    /// The delay the response shows \[s\]: where the asymptotic ramp of the pressure crosses
    /// its initial value (what one reads off Fig. 7.4).
    pub apparent_delay_s: f64,
    /// Slope of that ramp \[Pa/s\].
    pub ramp_pa_per_s: f64,
    /// Sample times \[s\].
    pub t: Vec<f64>,
    /// Chamber pressure \[Pa\].
    pub p: Vec<f64>,
}

/// Reproduces Fig. 7.4: chamber 1 at the set pressure with the stage held at the centre, the
/// supply valve command stepped to `opening` at `t = 0`, the pressure over `duration` seconds.
/// The plant runs in continuous time (RK4 at 0.05 ms): the command reaches the valve's low-pass
/// (8.29) exactly `p.valve.delay` later, and the orifice flow (choked from 4 bar into 2 bar)
/// fills the chamber, (7.5). The apparent delay is the intercept of a straight line fitted to the
/// last 40 % of the response.
pub fn valve_step(p: &StageParams, opening: f64, duration: f64) -> Result<ValveStep, DelayError> {
    p.check()?;
    if !(opening > 0.0
        && opening <= 1.0
        && duration.is_finite()
        && duration > 0.0
        && duration <= 1.0)
    {
        return Err(DelayError::InvalidParameter(format!(
            "valve step needs an opening in (0, 1] and a duration in (0, 1] s, got {opening} and {duration} s"
        )));
    }
    let vol = p.area * p.half_length + p.dead_volume;
    let rt = p.gas_constant * p.temperature;
    let wz = valve_sections(p);
    // state: P, then the two low-pass sections (value, rate)
    let deriv = |s: &[f64; 5], cmd: f64| -> [f64; 5] {
        let o = s[3].clamp(-1.0, 1.0);
        let [a, b, c, d] = lowpass_rates(&wz, cmd, &s[1..5]);
        [p.valve_flow(o, s[0]) * rt / vol, a, b, c, d]
    };
    let h = 5e-5;
    let steps = (duration / h).round() as usize;
    let mut st = [p.set_pressure, 0.0, 0.0, 0.0, 0.0];
    let mut out_t = Vec::with_capacity(steps + 1);
    let mut out_p = Vec::with_capacity(steps + 1);
    let tau = p.valve.delay;
    let mut t = 0.0;
    out_t.push(t);
    out_p.push(st[0]);
    for _ in 0..steps {
        // the step reaches the low-pass at t = τ: integrate the two sides of it separately
        let mut pieces = vec![(t, t + h)];
        if t < tau && tau < t + h {
            pieces = vec![(t, tau), (tau, t + h)];
        }
        for (a, b) in pieces {
            let dt = b - a;
            let cmd = if a >= tau - 1e-15 { opening } else { 0.0 };
            rk4(&mut st, dt, |s| deriv(s, cmd));
        }
        t += h;
        out_t.push(t);
        out_p.push(st[0]);
    }
    // the asymptotic ramp: least squares on the last 40 %
    let from = out_t.len() * 3 / 5;
    let (ts, ps) = (&out_t[from..], &out_p[from..]);
    let m = ts.len() as f64;
    let (mt, mp) = (ts.iter().sum::<f64>() / m, ps.iter().sum::<f64>() / m);
    let sxy: f64 = ts.iter().zip(ps).map(|(t, p)| (t - mt) * (p - mp)).sum();
    let sxx: f64 = ts.iter().map(|t| (t - mt) * (t - mt)).sum();
    let slope = sxy / sxx;
    if !(slope.is_finite() && slope > 0.0) {
        return Err(DelayError::InvalidParameter(
            "the pressure does not rise under the valve step".into(),
        ));
    }
    let apparent = mt - (mp - p.set_pressure) / slope;
    Ok(ValveStep {
        opening,
        apparent_delay_s: apparent,
        ramp_pa_per_s: slope,
        t: out_t,
        p: out_p,
    })
}

/// The valve's two low-pass sections (8.29) as `(ζ, ω [rad/s])`.
fn valve_sections(p: &StageParams) -> [(f64, f64); 2] {
    let v = &p.valve;
    [0, 1].map(|i| (v.valve_zeta[i], TWO_PI * v.valve_hz[i]))
}

/// The rates of the valve low-pass's states `[x1, ẋ1, x2, ẋ2]` under the command `cmd`: two
/// second-order sections in series (8.29).
fn lowpass_rates(wz: &[(f64, f64); 2], cmd: f64, s: &[f64]) -> [f64; 4] {
    let ((z1, w1), (z2, w2)) = (wz[0], wz[1]);
    [
        s[1],
        w1 * w1 * (cmd - s[0]) - 2.0 * z1 * w1 * s[1],
        s[3],
        w2 * w2 * (s[0] - s[2]) - 2.0 * z2 * w2 * s[3],
    ]
}

/// One classical Runge-Kutta step of `ṡ = f(s)` over `h`.
fn rk4<const N: usize>(st: &mut [f64; N], h: f64, f: impl Fn(&[f64; N]) -> [f64; N]) {
    let add = |s: &[f64; N], d: &[f64; N], h: f64| {
        let mut o = *s;
        for j in 0..N {
            o[j] += h * d[j];
        }
        o
    };
    let k1 = f(st);
    let k2 = f(&add(st, &k1, h / 2.0));
    let k3 = f(&add(st, &k2, h / 2.0));
    let k4 = f(&add(st, &k3, h));
    for j in 0..N {
        st[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
    }
}

/// One configuration of Tables 7.1-7.3.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Configuration {
    /// `conv`, `prop` or `prop2`.
    pub name: &'static str,
    /// Pressure controllers of chambers 1 and 2.
    pub pressure: [Design; 2],
    /// Predictors of chambers 1 and 2 (none in Conv).
    pub predictors: Option<[Predictor; 2]>,
    /// The pressure loop `f̂/f_ref = (T_1 + T_2)/2` (7.10): the worse margins of the two
    /// chambers and the `-90°` bandwidth of the combined response.
    pub pressure_loop: LoopFigures,
    /// Position controller.
    pub position: PiLead,
    /// The position loop (Table 7.2).
    pub position_loop: LoopFigures,
    /// How each loop's design met its printed target (pressure loops, then the position loop).
    pub notes: Vec<String>,
}

/// The scan run of one configuration (Table 7.3, Fig. 7.12).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ScanRun {
    /// Configuration name.
    pub name: &'static str,
    /// Largest `|x_ref - x|` \[m\].
    pub max_error: f64,
    /// RMS of `x_ref - x` \[m\].
    pub rms_error: f64,
    /// Standard deviation of `x_ref - x` \[m\] (Table 7.3's figure).
    pub std_error: f64,
    /// Largest `|o|` commanded (1: a valve saturated).
    pub peak_valve_command: f64,
    /// Sample times \[s\].
    pub t: Vec<f64>,
    /// Reference \[m\].
    pub x_ref: Vec<f64>,
    /// Position \[m\].
    pub x: Vec<f64>,
    /// Chamber pressures \[Pa\].
    pub p1: Vec<f64>,
    /// Chamber pressures \[Pa\].
    pub p2: Vec<f64>,
}

fn combine(a: &LoopFigures, b: &LoopFigures, bandwidth_hz: f64) -> LoopFigures {
    let worse = if a.phase_margin_deg <= b.phase_margin_deg {
        a
    } else {
        b
    };
    let gm = if a.gain_margin_db <= b.gain_margin_db {
        a
    } else {
        b
    };
    LoopFigures {
        stable: a.stable && b.stable,
        gain_margin_db: gm.gain_margin_db,
        gain_margin_hz: gm.gain_margin_hz,
        bandwidth_hz,
        ..*worse
    }
}

/// The closed pressure loop `T_i(s)` of one chamber.
fn pressure_t(
    plant: &PressurePlant,
    c: &PiLead,
    pred: Option<&Predictor>,
    s: Complex64,
) -> Complex64 {
    let pr = pred.map_or(Complex64::new(0.0, 0.0), |p| p.response(s));
    let cs = c.response(s);
    cs * plant.response(s) / (1.0 + cs * (pr + plant.response(s)))
}

impl Configuration {
    /// The pressure loop's response `f̂/f_ref = (T_1 + T_2)/2` (7.10) at `s` on the linearised
    /// plant `plant` (Fig. 7.10).
    pub fn pressure_response(&self, plant: &PressurePlant, s: Complex64) -> Complex64 {
        force_t(plant, &self.pressure, self.predictors.as_ref(), s)
    }
}

/// `f̂/f_ref = (T_1 + T_2)/2` (7.10) of the two chambers' pressure loops.
fn force_t(
    plant: &PressurePlant,
    d: &[Design; 2],
    pr: Option<&[Predictor; 2]>,
    s: Complex64,
) -> Complex64 {
    (pressure_t(plant, &d[0].controller, pr.map(|x| &x[0]), s)
        + pressure_t(plant, &d[1].controller, pr.map(|x| &x[1]), s))
        / 2.0
}

/// Builds the three configurations of Tables 7.1-7.3.
pub fn configurations(p: &StageParams) -> Result<[Configuration; 3], DelayError> {
    p.check()?;
    let plant = p.valve;
    let conv_t = design_pressure(&plant, None, &TABLE_7_1[0].target())?;
    let conv_p = conv_t.design;
    let preds = [Predictor::modified(0.3), Predictor::modified(0.4)];
    let prop_t = [
        design_pressure(&plant, Some(&preds[0]), &TABLE_7_1[1].target())?,
        design_pressure(&plant, Some(&preds[1]), &TABLE_7_1[1].target())?,
    ];
    let prop_p = [prop_t[0].design, prop_t[1].design];
    let pressure_loop = |d: &[Design; 2],
                         pr: Option<&[Predictor; 2]>|
     -> Result<LoopFigures, DelayError> {
        let bw = crate::lti::bandwidth(
            &|w: f64| force_t(&plant, d, pr, Complex64::new(0.0, w)),
            TWO_PI * 1e-3,
            TWO_PI * 3000.0,
            6000,
        )
        .minus_90deg_rad_s
        .ok_or_else(|| DelayError::InvalidParameter("pressure loop never reaches -90°".into()))?;
        let f0 = pressure_figures(&plant, &d[0].controller, pr.map(|x| &x[0]))?;
        let f1 = pressure_figures(&plant, &d[1].controller, pr.map(|x| &x[1]))?;
        Ok(combine(&f0, &f1, bw / TWO_PI))
    };
    let mass = p.mass;
    let position_open =
        move |c: &PiLead, d: &[Design; 2], pr: Option<&[Predictor; 2]>, s: Complex64| {
            c.response(s) * force_t(&plant, d, pr, s) / (s * s * mass)
        };
    let position_figures = |c: &PiLead, d: &[Design; 2], pr: Option<&[Predictor; 2]>| {
        let open = |s: Complex64| position_open(c, d, pr, s);
        let closed = |s: Complex64| {
            let l = position_open(c, d, pr, s);
            l / (1.0 + l)
        };
        loop_figures(&open, &closed, &open, 3)
    };
    let design_position = |d: &[Design; 2], pr: Option<&[Predictor; 2]>, t: &PrintedTarget| {
        design_to_print(
            &|c: &PiLead, s: Complex64| position_open(c, d, pr, s),
            &|c: &PiLead| position_figures(c, d, pr),
            t,
            (0.1, 30.0),
        )
    };
    let conv_pair = [conv_p, conv_p];
    let conv_x = design_position(&conv_pair, None, &TABLE_7_2[0].target())?;
    let prop2_x = design_position(&prop_p, Some(&preds), &TABLE_7_2[2].target())?;
    let conv_notes = vec![
        format!("pressure: {}", conv_t.note),
        format!("position: {}", conv_x.note),
    ];
    let prop_pressure_notes = prop_t
        .iter()
        .enumerate()
        .map(|(i, t)| format!("pressure, chamber {}: {}", i + 1, t.note))
        .collect::<Vec<_>>();
    let (conv_x, prop2_notes, prop2_x) = (
        conv_x.design,
        {
            let mut n = prop_pressure_notes.clone();
            n.push(format!("position: {}", prop2_x.note));
            n
        },
        prop2_x.design,
    );
    let conv_loop = pressure_loop(&conv_pair, None)?;
    let prop_loop = pressure_loop(&prop_p, Some(&preds))?;
    Ok([
        Configuration {
            name: "conv",
            pressure: conv_pair,
            predictors: None,
            pressure_loop: conv_loop,
            position: conv_x.controller,
            position_loop: conv_x.figures,
            notes: conv_notes,
        },
        Configuration {
            name: "prop",
            pressure: prop_p,
            predictors: Some(preds),
            pressure_loop: prop_loop,
            position: conv_x.controller,
            position_loop: position_figures(&conv_x.controller, &prop_p, Some(&preds))?,
            notes: {
                let mut n = prop_pressure_notes;
                n.push("position: Conv's controller, kept (Case 2)".into());
                n
            },
        },
        Configuration {
            name: "prop2",
            pressure: prop_p,
            predictors: Some(preds),
            pressure_loop: prop_loop,
            position: prop2_x.controller,
            position_loop: prop2_x.figures,
            notes: prop2_notes,
        },
    ])
}

/// Runs the scan with the nonlinear stage (RK4, four steps per control period) under the
/// configuration's controllers in discrete time (Tustin biquads and the runtime predictor).
pub fn scan(p: &StageParams, cfg: &Configuration, spec: &ScanSpec) -> Result<ScanRun, DelayError> {
    p.check()?;
    spec.check(p)?;
    let ts = p.ts;
    let n = (spec.duration() / ts).round() as usize;
    let mut cx = crate::delay::tustin_biquads(&cfg.position.tf()?, ts)?;
    let mut cp = [
        crate::delay::tustin_biquads(&cfg.pressure[0].controller.tf()?, ts)?,
        crate::delay::tustin_biquads(&cfg.pressure[1].controller.tf()?, ts)?,
    ];
    let mut preds = match &cfg.predictors {
        Some(pr) => Some([SmithBlock::new(&pr[0], ts)?, SmithBlock::new(&pr[1], ts)?]),
        None => None,
    };
    let delay = nmp_rt::FractionalDelay::lagrange(p.valve.delay / ts, 3)
        .ok_or(DelayError::InvalidDelay(p.valve.delay))?;
    if delay.reach() >= SMITH_LINE {
        return Err(DelayError::InvalidParameter(format!(
            "valve delay {} s needs more than {SMITH_LINE} samples at {ts} s",
            p.valve.delay
        )));
    }
    let mut lines = [
        Box::new(nmp_rt::DelayLine::<SMITH_LINE>::new()),
        Box::new(nmp_rt::DelayLine::<SMITH_LINE>::new()),
    ];
    let a = p.area;
    let rt = p.gas_constant * p.temperature;
    let wz = valve_sections(p);
    // state: x, v, P1, P2, then per chamber the two valve sections (value, rate) ×2
    let mut st = [0.0f64; 12];
    st[0] = spec.start;
    st[2] = p.set_pressure;
    st[3] = p.set_pressure;
    let volumes = |x: f64| {
        [
            a * (p.half_length + x) + p.dead_volume,
            a * (p.half_length - x) + p.dead_volume,
        ]
    };
    let deriv = |s: &[f64; 12], cmd: [f64; 2]| -> [f64; 12] {
        let (x, v) = (s[0], s[1]);
        let vol = volumes(x);
        let dvol = [a * v, -a * v];
        let mut d = [0.0; 12];
        d[0] = v;
        d[1] = (s[2] - s[3]) * a / p.mass;
        for i in 0..2 {
            let b = 4 + 4 * i;
            let o = s[b + 2].clamp(-1.0, 1.0);
            let mdot = p.valve_flow(o, s[2 + i]);
            d[2 + i] = (mdot * rt - s[2 + i] * dvol[i]) / vol[i];
            d[b..b + 4].copy_from_slice(&lowpass_rates(&wz, cmd[i], &s[b..b + 4]));
        }
        d
    };
    let mut u_prev = [0.0f64; 2];
    let mut out = ScanRun {
        name: cfg.name,
        max_error: 0.0,
        rms_error: 0.0,
        std_error: 0.0,
        peak_valve_command: 0.0,
        t: Vec::with_capacity(n),
        x_ref: Vec::with_capacity(n),
        x: Vec::with_capacity(n),
        p1: Vec::with_capacity(n),
        p2: Vec::with_capacity(n),
    };
    let sub = 4;
    let h = ts / sub as f64;
    for k in 0..n {
        let t = k as f64 * ts;
        let [xr, _vr, ar, jr] = spec.at(t);
        let (x, v, p1, p2) = (st[0], st[1], st[2], st[3]);
        if !(x.is_finite() && p1.is_finite() && p2.is_finite()) || x.abs() > p.half_length {
            return Err(DelayError::InvalidParameter(format!(
                "{}: the stage left its stroke or diverged at t = {t:.3} s",
                cfg.name
            )));
        }
        out.t.push(t);
        out.x_ref.push(xr);
        out.x.push(x);
        out.p1.push(p1);
        out.p2.push(p2);
        let f_ref = nmp_rt::cascade_step(&mut cx, xr - x) + p.mass * ar;
        let p_ref = [
            p.set_pressure + f_ref / (2.0 * a),
            p.set_pressure - f_ref / (2.0 * a),
        ];
        let pdot_ff = [p.mass * jr / (2.0 * a), -p.mass * jr / (2.0 * a)];
        let vol = volumes(x);
        let dvol = [a * v, -a * v];
        let mut cmd = [0.0; 2];
        for i in 0..2 {
            let meas = [p1, p2][i];
            let corr = preds.as_mut().map_or(0.0, |b| b[i].step(u_prev[i]));
            let u = nmp_rt::cascade_step(&mut cp[i], p_ref[i] - meas - corr) + pdot_ff[i];
            u_prev[i] = u;
            // (7.8) and NL⁻¹
            let mdot = (u * vol[i] + meas * dvol[i]) / rt;
            let o = p.valve_command(mdot, meas);
            out.peak_valve_command = out.peak_valve_command.max(o.abs());
            lines[i].push(o);
            cmd[i] = lines[i].read(&delay);
        }
        for _ in 0..sub {
            rk4(&mut st, h, |s| deriv(s, cmd));
        }
    }
    let e: Vec<f64> = out.x_ref.iter().zip(&out.x).map(|(r, x)| r - x).collect();
    let m = e.iter().sum::<f64>() / e.len() as f64;
    out.max_error = e.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    out.rms_error = (e.iter().map(|v| v * v).sum::<f64>() / e.len() as f64).sqrt();
    out.std_error = (e.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / e.len() as f64).sqrt();
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn orifice_flow_and_its_inverse() {
        let p = StageParams::default();
        // choked from 4 bar into 1 bar: the textbook 0.0404 C_d A p/√T
        let m = p.orifice_flow(4e5, 1e5);
        let want = 0.0404 * 0.8 * 2e-6 * 4e5 / 293.15f64.sqrt();
        assert!((m - want).abs() < 0.01 * want, "{m} vs {want}");
        assert_eq!(p.orifice_flow(1e5, 2e5), 0.0);
        for mdot in [-3e-4, -1e-5, 0.0, 2e-5, 4e-4] {
            let o = p.valve_command(mdot, 2e5);
            assert!((p.valve_flow(o, 2e5) - mdot).abs() < 1e-12, "{mdot}");
        }
        // beyond the valve's capacity the command saturates
        assert_eq!(p.valve_command(1.0, 2e5), 1.0);
    }

    #[test]
    fn fig_7_4_shows_10_ms_from_valve_command_to_pressure() {
        let p = StageParams::default();
        let v = valve_step(&p, 0.2, 0.06).unwrap();
        assert!(
            (v.apparent_delay_s - 10e-3).abs() <= 0.5e-3,
            "{} ms",
            v.apparent_delay_s * 1e3
        );
        // nothing moves before the pure delay
        let before = v.t.iter().position(|t| *t >= p.valve.delay).unwrap();
        assert!(v.p[..before].iter().all(|x| *x == p.set_pressure));
        assert!((p.valve.apparent_delay() - 10e-3).abs() < 1e-12);
    }

    #[test]
    fn scan_reference_is_continuous_and_reaches_its_end() {
        let s = ScanSpec::default();
        let end = s.at(s.duration());
        assert!((end[0] - (s.start + s.travel())).abs() < 1e-12);
        let dt = 1e-6;
        for k in 1..2000 {
            let t = k as f64 * s.duration() / 2000.0;
            let (a, b) = (s.at(t), s.at(t + dt));
            assert!((b[0] - a[0] - a[1] * dt).abs() < 1e-9, "t {t}");
            assert!((b[1] - a[1] - a[2] * dt).abs() < 1e-8, "t {t}");
        }
    }

    #[test]
    fn table_7_3_ordering_conv_prop_prop2() {
        let p = StageParams::default();
        let cfgs = configurations(&p).unwrap();
        let runs: Vec<ScanRun> = cfgs
            .iter()
            .map(|c| scan(&p, c, &ScanSpec::default()).unwrap())
            .collect();
        assert!(
            runs[0].max_error > runs[1].max_error,
            "{} {}",
            runs[0].max_error,
            runs[1].max_error
        );
        assert!(
            runs[1].max_error > runs[2].max_error,
            "{} {}",
            runs[1].max_error,
            runs[2].max_error
        );
        // Table 7.1: Conv 35° at 6.9 Hz with at least 11 dB; the predictor widens the
        // pressure loop 2.9 times and more at the same phase margin
        let (c, pr) = (&cfgs[0].pressure_loop, &cfgs[1].pressure_loop);
        assert!((c.phase_margin_deg - 35.0).abs() <= 1.0, "{c:?}");
        assert!((c.phase_margin_hz / 6.9 - 1.0).abs() <= 0.15, "{c:?}");
        assert!(c.gain_margin_db >= 11.0 && c.bandwidth_hz >= 7.5, "{c:?}");
        assert!((pr.phase_margin_deg - 35.0).abs() <= 1.0, "{pr:?}");
        assert!(pr.bandwidth_hz >= 22.0 && pr.bandwidth_hz >= 2.9 * c.bandwidth_hz);
        // Table 7.2: Prop2's position loop reaches 8 Hz (printed 11 Hz)
        assert!(
            cfgs[2].position_loop.bandwidth_hz >= 8.0,
            "{:?}",
            cfgs[2].position_loop
        );
        assert!(
            cfgs.iter()
                .all(|c| c.position_loop.stable && c.pressure_loop.stable)
        );
    }
}
