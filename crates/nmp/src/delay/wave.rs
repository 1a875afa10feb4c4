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

use super::DelayError;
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

fn check_band(f_lo: f64, f_hi: f64, points: usize) -> Result<(), DelayError> {
    if !(f_lo.is_finite() && f_lo > 0.0 && f_hi.is_finite() && f_hi > f_lo) || points < 2 {
        return Err(DelayError::InvalidParameter(format!(
            "the band must satisfy 0 < f_lo < f_hi with at least 2 points, got [{f_lo}, {f_hi}] Hz and {points} points"
        )));
    }
    Ok(())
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
}
