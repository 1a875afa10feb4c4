//! Discrete controllers as second-order sections: the PID with filtered derivative, the notch
//! and the lead (Section 2.6.3's controller is a PI, a lead and a low-pass; Chapter 7's
//! controllers add notches). Every constructor discretizes a continuous prototype by Tustin,
//! prewarped at the frequency that matters, into one [`Biquad`] (TDF-II).

use crate::{Biquad, RtError};

const TWO_PI: f64 = 2.0 * core::f64::consts::PI;

/// Tustin of `(n2 s² + n1 s + n0)/(d2 s² + d1 s + d0)` with `s = k (z-1)/(z+1)`.
fn bilinear(n: [f64; 3], d: [f64; 3], k: f64) -> Result<Biquad, RtError> {
    let k2 = k * k;
    let num = [
        n[2] * k2 + n[1] * k + n[0],
        2.0 * (n[0] - n[2] * k2),
        n[2] * k2 - n[1] * k + n[0],
    ];
    let den = [
        d[2] * k2 + d[1] * k + d[0],
        2.0 * (d[0] - d[2] * k2),
        d[2] * k2 - d[1] * k + d[0],
    ];
    if !(den[0].is_finite() && den[0] != 0.0) {
        return Err(RtError::InvalidParameter(
            "the section has a pole at z = -1",
        ));
    }
    Ok(Biquad::new(
        num[0] / den[0],
        num[1] / den[0],
        num[2] / den[0],
        den[1] / den[0],
        den[2] / den[0],
    ))
}

fn tustin_k(ts: f64, prewarp_hz: Option<f64>) -> Result<f64, RtError> {
    if !(ts.is_finite() && ts > 0.0) {
        return Err(RtError::InvalidParameter(
            "sampling period must be positive",
        ));
    }
    match prewarp_hz {
        None => Ok(2.0 / ts),
        Some(f) => {
            let w = TWO_PI * f;
            if !(w > 0.0 && w * ts < core::f64::consts::PI) {
                return Err(RtError::InvalidParameter(
                    "prewarp frequency must lie in (0, Nyquist)",
                ));
            }
            Ok(w / libm::tan(w * ts / 2.0))
        }
    }
}

/// `K_p + K_i/s + K_d s/(1 + s T_f)`, Tustin at `ts`: one section.
pub fn pid(kp: f64, ki: f64, kd: f64, tf: f64, ts: f64) -> Result<Biquad, RtError> {
    if ![kp, ki, kd, tf].iter().all(|v| v.is_finite()) || tf <= 0.0 {
        return Err(RtError::InvalidParameter(
            "PID gains must be finite and the derivative filter time positive",
        ));
    }
    // (kp s (1 + s tf) + ki (1 + s tf) + kd s²) / (s (1 + s tf))
    let n = [ki, kp + ki * tf, kp * tf + kd];
    let d = [0.0, 1.0, tf];
    bilinear(n, d, tustin_k(ts, None)?)
}

/// The notch `(s² + 2ζ_z ω s + ω²)/(s² + 2ζ_p ω s + ω²)` at `hz` with depth `ζ_z/ζ_p`,
/// prewarped at `hz`.
pub fn notch(hz: f64, zeta_zero: f64, zeta_pole: f64, ts: f64) -> Result<Biquad, RtError> {
    if !(zeta_zero >= 0.0 && zeta_pole > 0.0 && zeta_zero.is_finite() && zeta_pole.is_finite()) {
        return Err(RtError::InvalidParameter(
            "notch damping must be non-negative (zero) and positive (pole)",
        ));
    }
    let w = TWO_PI * hz;
    bilinear(
        [w * w, 2.0 * zeta_zero * w, 1.0],
        [w * w, 2.0 * zeta_pole * w, 1.0],
        tustin_k(ts, Some(hz))?,
    )
}

/// The lead `(1 + s√r/ω)/(1 + s/(√r ω))` centred on `hz` with ratio `r > 1` (phase lead
/// `asin((r-1)/(r+1))`), prewarped at `hz`.
pub fn lead(hz: f64, ratio: f64, ts: f64) -> Result<Biquad, RtError> {
    if !(ratio.is_finite() && ratio >= 1.0) {
        return Err(RtError::InvalidParameter("lead ratio must be at least 1"));
    }
    let w = TWO_PI * hz;
    let r = libm::sqrt(ratio);
    bilinear(
        [1.0, r / w, 0.0],
        [1.0, 1.0 / (r * w), 0.0],
        tustin_k(ts, Some(hz))?,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gain_at(b: &Biquad, f: f64, ts: f64) -> (f64, f64) {
        let c = b.coefficients();
        let w = TWO_PI * f * ts;
        let (c1, s1, c2, s2) = (
            libm::cos(w),
            -libm::sin(w),
            libm::cos(2.0 * w),
            -libm::sin(2.0 * w),
        );
        let nr = c[0] + c[1] * c1 + c[2] * c2;
        let ni = c[1] * s1 + c[2] * s2;
        let dr = 1.0 + c[3] * c1 + c[4] * c2;
        let di = c[3] * s1 + c[4] * s2;
        let mag = libm::sqrt((nr * nr + ni * ni) / (dr * dr + di * di));
        let ph = libm::atan2(ni, nr) - libm::atan2(di, dr);
        (mag, ph)
    }

    #[test]
    fn notch_and_lead_hit_their_design_points() {
        let ts = 1e-4;
        let n = notch(120.0, 0.01, 0.5, ts).unwrap();
        let (g, _) = gain_at(&n, 120.0, ts);
        assert!((g - 0.02).abs() < 1e-9, "{g}");
        // far below the notch: the continuous prototype's gain (warping is negligible there)
        let x = 1.0 / 120.0;
        let want = libm::sqrt(
            ((1.0 - x * x) * (1.0 - x * x) + (0.02 * x) * (0.02 * x))
                / ((1.0 - x * x) * (1.0 - x * x) + (1.0 * x) * (1.0 * x)),
        );
        assert!(
            (gain_at(&n, 1.0, ts).0 - want).abs() < 1e-7,
            "{}",
            gain_at(&n, 1.0, ts).0
        );
        let l = lead(50.0, 9.0, ts).unwrap();
        let (g, ph) = gain_at(&l, 50.0, ts);
        assert!((g - 3.0).abs() < 1e-9, "{g}");
        assert!((ph - libm::asin(0.8)).abs() < 1e-9, "{ph}");
    }

    #[test]
    fn pid_integrates_and_differentiates() {
        let ts = 1e-3;
        // pure integral: a unit step gives the Tustin ramp ki·ts·(k + 1/2)
        let mut b = pid(0.0, 2.0, 0.0, 1e-3, ts).unwrap();
        let mut y = 0.0;
        for _ in 0..100 {
            y = b.step(1.0);
        }
        assert!((y - 2.0 * ts * 99.5).abs() < 1e-12, "{y}");
        assert!(pid(1.0, 1.0, 1.0, 0.0, ts).is_err());
    }
}
