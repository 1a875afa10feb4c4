//! Frequency responses, gain and phase margins, and closed-loop bandwidths.
//!
//! Everything here works on a response function `ω ↦ L(jω)` ([`FrequencyResponse`]), so a pure
//! delay `e^{-jωτ}` (exact, no approximation) or any interconnection can be analysed as well as
//! a plain model. Crossings are bracketed on a dense logarithmic grid and then refined by
//! bisection to machine precision.

use super::{Domain, Ss, Tf, Zpk};
use num_complex::Complex64;
use serde::Serialize;

/// Something with a frequency response `ω [rad/s] ↦ G(jω)` (or `G(e^{jωT})`).
pub trait FrequencyResponse {
    /// The response at `omega` [rad/s].
    fn response(&self, omega: f64) -> Complex64;

    /// The same response followed by a pure delay `e^{-jωτ}`.
    fn with_delay(self, tau: f64) -> Delayed<Self>
    where
        Self: Sized,
    {
        Delayed { inner: self, tau }
    }
}

impl<D: Domain> FrequencyResponse for Tf<D> {
    fn response(&self, omega: f64) -> Complex64 {
        self.freq_response(omega)
    }
}
impl<D: Domain> FrequencyResponse for Zpk<D> {
    fn response(&self, omega: f64) -> Complex64 {
        self.freq_response(omega)
    }
}
impl<D: Domain> FrequencyResponse for Ss<D> {
    fn response(&self, omega: f64) -> Complex64 {
        self.freq_response(omega)
    }
}
impl<F: Fn(f64) -> Complex64> FrequencyResponse for F {
    fn response(&self, omega: f64) -> Complex64 {
        self(omega)
    }
}

/// A response followed by the exact delay `e^{-jωτ}`.
#[derive(Debug, Clone)]
pub struct Delayed<R> {
    inner: R,
    tau: f64,
}

impl<R: FrequencyResponse> FrequencyResponse for Delayed<R> {
    fn response(&self, omega: f64) -> Complex64 {
        self.inner.response(omega) * Complex64::from_polar(1.0, -omega * self.tau)
    }
}

/// `count` logarithmically spaced points from `lo` to `hi` (both included).
pub fn logspace(lo: f64, hi: f64, count: usize) -> Vec<f64> {
    if count == 1 {
        return vec![lo];
    }
    let (a, b) = (lo.ln(), hi.ln());
    (0..count)
        .map(|k| (a + (b - a) * k as f64 / (count - 1) as f64).exp())
        .collect()
}

/// Phase in degrees, unwrapped along a frequency grid.
pub fn unwrapped_phase_deg(values: &[Complex64]) -> Vec<f64> {
    let deg: Vec<f64> = values.iter().map(|v| v.arg().to_degrees()).collect();
    unwrap_deg(&deg)
}

/// Phases in degrees unwrapped along a grid: each shifted by a multiple of 360° to within 180°
/// of the one before.
pub fn unwrap_deg(phases: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(phases.len());
    let mut prev = 0.0;
    for (k, &p) in phases.iter().enumerate() {
        let mut p = p;
        if k > 0 {
            while p - prev > 180.0 {
                p -= 360.0;
            }
            while p - prev < -180.0 {
                p += 360.0;
            }
        }
        out.push(p);
        prev = p;
    }
    out
}

/// Stability margins of a loop transfer function.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Margins {
    /// Gain margin \[dB\]: the smallest positive one over all phase crossovers, or the one
    /// closest to 0 dB if there is no positive one; `None` if the phase never crosses -180°.
    pub gain_margin_db: Option<f64>,
    /// Frequency of that phase crossover [rad/s].
    pub phase_crossover_rad_s: Option<f64>,
    /// Phase margin \[deg\]: the smallest over all gain crossovers of the angle between `L(jω_c)`
    /// and `-1`, `180° - |∠L|` with `∠L ∈ (-180°, 180°]` (so a loop whose phase has been lifted
    /// above 0° by a lead is not reported as negative); `None` if `|L|` never crosses 1.
    /// Whether the closed loop is stable is a separate question (encirclements, or the
    /// closed-loop poles).
    pub phase_margin_deg: Option<f64>,
    /// Frequency of that gain crossover [rad/s].
    pub gain_crossover_rad_s: Option<f64>,
    /// Delay margin \[s\] at that gain crossover: the phase lag `∠L + 180°` that would bring
    /// `L(jω_c)` onto `-1`, over the crossover frequency.
    pub delay_margin_s: Option<f64>,
}

fn bisect(mut lo: f64, mut hi: f64, f: impl Fn(f64) -> f64) -> f64 {
    let flo = f(lo);
    for _ in 0..80 {
        let mid = (lo * hi).sqrt();
        if mid <= lo || mid >= hi {
            break;
        }
        if (f(mid) > 0.0) == (flo > 0.0) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    (lo * hi).sqrt()
}

/// Gain and phase margins of the loop `l` on `[w_lo, w_hi]` rad/s, bracketed on `points`
/// log-spaced frequencies (use a few thousand; more for very lightly damped loops).
pub fn margins(l: &impl FrequencyResponse, w_lo: f64, w_hi: f64, points: usize) -> Margins {
    let grid = logspace(w_lo, w_hi, points.max(2));
    let vals: Vec<Complex64> = grid.iter().map(|&w| l.response(w)).collect();
    let mut pm: Option<(f64, f64, f64)> = None;
    let mut gms: Vec<(f64, f64)> = Vec::new();
    for k in 0..grid.len() - 1 {
        let (a, b) = (vals[k], vals[k + 1]);
        let (ga, gb) = (a.norm().ln(), b.norm().ln());
        if ga.is_finite() && gb.is_finite() && (ga > 0.0) != (gb > 0.0) {
            let w = bisect(grid[k], grid[k + 1], |w| l.response(w).norm().ln());
            let arg = l.response(w).arg().to_degrees();
            let p = 180.0 - arg.abs();
            if pm.is_none_or(|(best, _, _)| p < best) {
                pm = Some((p, w, arg + 180.0));
            }
        }
        if (a.im > 0.0) != (b.im > 0.0) && a.re < 0.0 && b.re < 0.0 {
            let w = bisect(grid[k], grid[k + 1], |w| l.response(w).im);
            let v = l.response(w);
            if v.re < 0.0 {
                gms.push((-20.0 * v.norm().log10(), w));
            }
        }
    }
    let gm = gms
        .iter()
        .copied()
        .filter(|(g, _)| *g > 0.0)
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .or_else(|| {
            gms.iter()
                .copied()
                .min_by(|a, b| a.0.abs().total_cmp(&b.0.abs()))
        });
    Margins {
        gain_margin_db: gm.map(|g| g.0),
        phase_crossover_rad_s: gm.map(|g| g.1),
        phase_margin_deg: pm.map(|p| p.0),
        gain_crossover_rad_s: pm.map(|p| p.1),
        delay_margin_s: pm.map(|(_, w, lag)| lag.to_radians() / w),
    }
}

/// Every crossing of the negative real axis by `L(jω)` on `[w_lo, w_hi]`: `(ω, |L(jω)|)`.
///
/// [`Margins`] keeps one gain margin; a loop with several phase crossovers (resonances, delays)
/// is only safe if every crossing lies inside the unit circle, which this list shows.
pub fn phase_crossings(
    l: &impl FrequencyResponse,
    w_lo: f64,
    w_hi: f64,
    points: usize,
) -> Vec<(f64, f64)> {
    let grid = logspace(w_lo, w_hi, points.max(2));
    let vals: Vec<Complex64> = grid.iter().map(|&w| l.response(w)).collect();
    let mut out = Vec::new();
    for k in 0..grid.len() - 1 {
        let (a, b) = (vals[k], vals[k + 1]);
        if (a.im > 0.0) != (b.im > 0.0) && a.re < 0.0 && b.re < 0.0 {
            let w = bisect(grid[k], grid[k + 1], |w| l.response(w).im);
            out.push((w, l.response(w).norm()));
        }
    }
    out
}

/// The Nyquist criterion for a loop `L` whose only open-loop poles in the closed right
/// half-plane are `origin_poles` poles at `s = 0` (integrators; delays allowed anywhere):
/// `Ok(true)` if the closed loop `1/(1+L)` is stable.
///
/// Along the indented imaginary axis the argument of `1 + L(jω)` must rise by
/// `origin_poles · 90°` from `ω → 0⁺` (where `1 + L ≈ L ≈ K/(jω)^m`) to the frequency where
/// `|L|` has fallen below one half for good: the winding number is zero. The argument is
/// followed on a grid refined until successive samples differ by less than 10°, so the fast
/// phase rotation of a delay is not missed. `w_lo` must lie where the integrators dominate and
/// `w_hi` where `|L| < 1/2`; an `Err` names what was wrong.
pub fn nyquist_stable(
    l: &impl FrequencyResponse,
    origin_poles: usize,
    w_lo: f64,
    w_hi: f64,
) -> Result<bool, super::LtiError> {
    if !(w_lo > 0.0 && w_hi > w_lo && w_hi.is_finite()) {
        return Err(super::LtiError::InvalidArgument(format!(
            "Nyquist band must satisfy 0 < w_lo < w_hi, got [{w_lo}, {w_hi}] rad/s"
        )));
    }
    if l.response(w_hi).norm() >= 0.5 {
        return Err(super::LtiError::InvalidArgument(format!(
            "|L| is still {:.3} at the top of the Nyquist band ({w_hi:.4e} rad/s)",
            l.response(w_hi).norm()
        )));
    }
    let f = |w: f64| Complex64::new(1.0, 0.0) + l.response(w);
    // the argument at the start, taken on the branch nearest the integrators' -m·90°
    let target = -(origin_poles as f64) * std::f64::consts::FRAC_PI_2;
    let mut arg = f(w_lo).arg();
    arg += (((target - arg) / std::f64::consts::TAU).round()) * std::f64::consts::TAU;
    let start = arg;
    let mut w = w_lo;
    let mut prev = f(w_lo).arg();
    let max_step = 10f64.to_radians();
    let mut ratio: f64 = 1.01;
    let mut evaluations = 0usize;
    while w < w_hi {
        let next = (w * ratio).min(w_hi);
        let v = f(next).arg();
        let mut d = v - prev;
        d -= (d / std::f64::consts::TAU).round() * std::f64::consts::TAU;
        evaluations += 1;
        if evaluations > 50_000_000 {
            return Err(super::LtiError::InvalidArgument(
                "Nyquist argument could not be followed (too fast a phase rotation)".into(),
            ));
        }
        if d.abs() > max_step && ratio > 1.0 + 1e-9 {
            ratio = 1.0 + (ratio - 1.0) / 4.0;
            continue;
        }
        arg += d;
        prev = v;
        w = next;
        if d.abs() < max_step / 4.0 {
            ratio = (1.0 + (ratio - 1.0) * 2.0).min(1.05);
        }
    }
    let rise = arg - start;
    let winding =
        (rise - (origin_poles as f64) * std::f64::consts::FRAC_PI_2) / std::f64::consts::TAU;
    Ok(winding.abs() < 0.25)
}

/// Closed-loop bandwidths of a complementary sensitivity `T`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Bandwidth {
    /// First frequency where `|T|` falls 3 dB below its static value (or, where `T(0)` cannot be
    /// evaluated, its value at the lowest frequency analysed) [rad/s].
    pub minus_3db_rad_s: Option<f64>,
    /// First frequency where the phase of `T` reaches -90° (the definition of Table 7.1) [rad/s].
    pub minus_90deg_rad_s: Option<f64>,
}

/// Bandwidths of the closed loop `t` on `[w_lo, w_hi]` rad/s.
pub fn bandwidth(t: &impl FrequencyResponse, w_lo: f64, w_hi: f64, points: usize) -> Bandwidth {
    let grid = logspace(w_lo, w_hi, points.max(2));
    let vals: Vec<Complex64> = grid.iter().map(|&w| t.response(w)).collect();
    // the static gain where it can be evaluated, else the lowest grid frequency's
    let at0 = t.response(0.0).norm();
    let g0 = if at0.is_finite() && at0 > 0.0 {
        at0
    } else {
        vals[0].norm()
    };
    let target = g0 / std::f64::consts::SQRT_2;
    let bw3 = (0..grid.len() - 1)
        .find(|&k| vals[k + 1].norm() < target)
        .map(|k| bisect(grid[k], grid[k + 1], |w| t.response(w).norm() - target));
    let phase = unwrapped_phase_deg(&vals);
    let bw90 = (0..grid.len() - 1)
        .find(|&k| phase[k + 1] <= -90.0)
        .map(|k| {
            let base = phase[k];
            let rel = move |w: f64| {
                let mut p = t.response(w).arg().to_degrees();
                while p - base > 180.0 {
                    p -= 360.0;
                }
                while p - base < -180.0 {
                    p += 360.0;
                }
                p + 90.0
            };
            bisect(grid[k], grid[k + 1], rel)
        });
    Bandwidth {
        minus_3db_rad_s: bw3,
        minus_90deg_rad_s: bw90,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lti::Tf;

    #[test]
    fn margins_of_textbook_loop() {
        // L = 2/(s(s+1)) (Fig. 1.1): crossover where w²·sqrt(w²+1) = 2 → w² = 1 → w = 1... exact:
        // |L| = 2/(w sqrt(1+w²)) = 1 → w⁴ + w² - 4 = 0 → w² = (-1+√17)/2.
        let l = Tf::from_descending(&[2.0], &[1.0, 1.0, 0.0]).unwrap();
        let m = margins(&l, 1e-3, 1e3, 2000);
        let wc = ((-1.0 + 17f64.sqrt()) / 2.0).sqrt();
        assert!((m.gain_crossover_rad_s.unwrap() - wc).abs() < 1e-10);
        let pm = 180.0 - 90.0 - wc.atan().to_degrees();
        assert!((m.phase_margin_deg.unwrap() - pm).abs() < 1e-8);
        assert!(m.gain_margin_db.is_none());
        // L = K/(s+1)^3: phase crossover at √3 rad/s, |L| there = K/8 → GM = 8/K
        let l3 = Tf::from_descending(&[4.0], &[1.0, 3.0, 3.0, 1.0]).unwrap();
        let m3 = margins(&l3, 1e-3, 1e3, 2000);
        assert!((m3.phase_crossover_rad_s.unwrap() - 3f64.sqrt()).abs() < 1e-9);
        assert!((m3.gain_margin_db.unwrap() - 20.0 * 2f64.log10()).abs() < 1e-9);
        // with a delay the phase margin drops by w_c·τ
        let tau = 0.1;
        let md = margins(&l.clone().with_delay(tau), 1e-3, 1e3, 2000);
        assert!((md.phase_margin_deg.unwrap() - (pm - (wc * tau).to_degrees())).abs() < 1e-8);
        assert!((m.delay_margin_s.unwrap() - pm.to_radians() / wc).abs() < 1e-10);
    }

    #[test]
    fn bandwidth_of_first_and_second_order() {
        let t = Tf::from_descending(&[10.0], &[1.0, 10.0]).unwrap();
        let b = bandwidth(&t, 1e-3, 1e4, 2000);
        assert!((b.minus_3db_rad_s.unwrap() - 10.0).abs() < 1e-9);
        assert!(b.minus_90deg_rad_s.is_none()); // a first-order lag never reaches -90°
        let wn: f64 = 30.0;
        let t2 = Tf::from_descending(&[wn * wn], &[1.0, 2.0 * 0.5 * wn, wn * wn]).unwrap();
        let b2 = bandwidth(&t2, 1e-3, 1e4, 2000);
        assert!((b2.minus_90deg_rad_s.unwrap() - wn).abs() < 1e-9);
    }

    #[test]
    fn nyquist_with_delay() {
        // L = k e^{-τs}/s: stable iff k τ < π/2
        let tau = 0.01;
        for (k, want) in [(100.0, true), (150.0, true), (160.0, false), (400.0, false)] {
            let l = move |w: f64| {
                Complex64::new(k, 0.0) / Complex64::new(0.0, w)
                    * Complex64::from_polar(1.0, -w * tau)
            };
            // |L| falls below 1/2 at ω = 2k
            let got = nyquist_stable(&l, 1, 1e-3, 4.0 * k).unwrap();
            assert_eq!(got, want, "k {k}");
        }
        // PI on an integrator with delay: L = k (s + wi) e^{-τs}/s², the example whose phase at
        // crossover (-215°) a wrapped margin reads as +35°
        let wc = 2.0 * std::f64::consts::PI * 38.0;
        let l = move |w: f64| {
            let s = Complex64::new(0.0, w);
            (s + 0.5 * wc) * (0.5 * wc) / (s * s) * (-s * 0.01).exp()
        };
        assert!(!nyquist_stable(&l, 2, 1e-2, 1e5).unwrap());
        let l2 = move |w: f64| {
            let s = Complex64::new(0.0, w);
            (s + 5.0) * 20.0 / (s * s) * (-s * 0.01).exp()
        };
        assert!(nyquist_stable(&l2, 2, 1e-2, 1e4).unwrap());
        // the stable one crosses the negative real axis inside the unit circle only
        let crossings = phase_crossings(&l2, 1e-2, 1e4, 4000);
        assert!(!crossings.is_empty());
        assert!(crossings.iter().all(|&(_, g)| g < 0.5), "{crossings:?}");
        assert!(nyquist_stable(&l2, 2, 1e-2, 10.0).is_err());
    }
}
