//! The damped acoustic wave model of a pneumatic chamber (8.25) and its wave cancellation
//! filter (8.34) in discrete time, with fractional delay lines.
//!
//! With `a = (1-k1)/k1 · c0/(2L)`, `A = (2L/c0) k1/(1+k2)` and the travel times
//! `T_x = x/c0`, `T_b = (2L-x)/c0`, `T_r = 2L/c0`, (8.25) is the chain
//!
//! ```text
//! w = (s+a)/s u,   v(t) = w(t - T_x) + k2 w(t - T_b),   q(t) = v(t) + k1 q(t - T_r),   P = A q,
//! ```
//!
//! and (8.34), with `B = (c0/(2L)) (1+k2)/k1` and `T_2 = 2(L-x)/c0`, is
//!
//! ```text
//! w = B/(s+a) u,   v(t) = w(t) - k1 w(t - T_r),   y(t) = v(t) - k2 y(t - T_2).
//! ```
//!
//! The rational parts are discretized by Tustin, so that the filter's `1/(s+a)` times the
//! model's `(s+a)/s` is exactly the Tustin integrator; the delays are read by Lagrange
//! interpolation ([`crate::delay`]). The recursion `y = v - k2 y(t - T_2)` is solved implicitly
//! when `T_2` is below two samples (the sensor near the closed end), so any `0 ≤ x ≤ L` works.

use crate::Biquad;
use crate::RtError;
use crate::delay::{DelayLine, FractionalDelay};

/// Physical parameters of one chamber and sensor (Table 8.2 gives `c0`, `L`, `k1`, `k2`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Chamber {
    /// Speed of sound \[m/s\].
    pub c0: f64,
    /// Chamber length \[m\].
    pub length: f64,
    /// Sensor position from the valve end \[m\].
    pub position: f64,
    /// Reflection coefficient `k1 ∈ (0, 1)`.
    pub k1: f64,
    /// Reflection coefficient `k2 ∈ (0, 1)`.
    pub k2: f64,
}

impl Chamber {
    fn check(&self, ts: f64) -> Result<(), RtError> {
        let ok = |c: bool, m: &'static str| {
            if c {
                Ok(())
            } else {
                Err(RtError::InvalidParameter(m))
            }
        };
        ok(
            self.c0.is_finite() && self.c0 > 0.0,
            "speed of sound must be positive",
        )?;
        ok(
            self.length.is_finite() && self.length > 0.0,
            "chamber length must be positive",
        )?;
        ok(
            self.position.is_finite() && self.position >= 0.0 && self.position <= self.length,
            "sensor position must lie in [0, L]",
        )?;
        ok(self.k1 > 0.0 && self.k1 < 1.0, "k1 must lie in (0, 1)")?;
        ok(self.k2 > 0.0 && self.k2 < 1.0, "k2 must lie in (0, 1)")?;
        ok(
            ts.is_finite() && ts > 0.0,
            "sampling period must be positive",
        )
    }

    fn a(&self) -> f64 {
        (1.0 - self.k1) / self.k1 * self.c0 / (2.0 * self.length)
    }

    fn delay(
        d_seconds: f64,
        ts: f64,
        order: usize,
        cap: usize,
    ) -> Result<FractionalDelay, RtError> {
        let d = FractionalDelay::lagrange(d_seconds / ts, order).ok_or(
            RtError::InvalidParameter("interpolation order must be odd, 1 to 7"),
        )?;
        if d.reach() >= cap {
            return Err(RtError::CapacityExceeded {
                needed: d.reach() + 1,
                capacity: cap,
            });
        }
        Ok(d)
    }
}

/// The discrete damped wave model (8.25): valve pressure-rate command in, sensor pressure out.
#[derive(Debug, Clone, PartialEq)]
pub struct WaveChamber<const N: usize> {
    integ: Biquad,
    gain: f64,
    k1: f64,
    k2: f64,
    dx: FractionalDelay,
    db: FractionalDelay,
    dr: FractionalDelay,
    w: DelayLine<N>,
    q: DelayLine<N>,
}

impl<const N: usize> WaveChamber<N> {
    /// The model of `chamber` sampled at `ts`, delays read by order-`order` Lagrange
    /// interpolation. Fails when a parameter is out of range or a delay line needs more than
    /// `N` samples.
    pub fn new(chamber: Chamber, ts: f64, order: usize) -> Result<Self, RtError> {
        chamber.check(ts)?;
        let c = chamber;
        let a = c.a();
        let integ = Biquad::new(1.0 + a * ts / 2.0, a * ts / 2.0 - 1.0, 0.0, -1.0, 0.0);
        Ok(Self {
            integ,
            gain: 2.0 * c.length / c.c0 * c.k1 / (1.0 + c.k2),
            k1: c.k1,
            k2: c.k2,
            dx: Chamber::delay(c.position / c.c0, ts, order, N)?,
            db: Chamber::delay((2.0 * c.length - c.position) / c.c0, ts, order, N)?,
            dr: Chamber::delay(2.0 * c.length / c.c0, ts, order, N)?,
            w: DelayLine::new(),
            q: DelayLine::new(),
        })
    }

    /// One sample: pressure-rate command in \[Pa/s\], pressure out \[Pa\].
    #[inline]
    pub fn step(&mut self, u: f64) -> f64 {
        let w = self.integ.step(u);
        self.w.push(w);
        let v = self.w.read(&self.dx) + self.k2 * self.w.read(&self.db);
        let (known, h0) = self.q.read_before_push(&self.dr);
        let q = (v + self.k1 * known) / (1.0 - self.k1 * h0);
        self.q.push(q);
        self.gain * q
    }

    /// [`WaveChamber::step`] when the pressure and the new state are finite (the same
    /// arithmetic): `None`, and the model as it was, when one would not be (a NaN or infinite
    /// `u`, a state that overflowed; the sensor may not see it yet, the delay lines do).
    #[inline]
    pub fn try_step(&mut self, u: f64) -> Option<f64> {
        let integ = self.integ.state();
        let (w, q) = (self.w.before_push(), self.q.before_push());
        let p = self.step(u);
        if p.is_finite()
            & self.integ.finite_state()
            & self.w.tap(0).is_finite()
            & self.q.tap(0).is_finite()
        {
            return Some(p);
        }
        self.integ.set_state(integ);
        self.q.undo_push(q);
        self.w.undo_push(w);
        None
    }

    /// Whether every coefficient is finite: parameters within their ranges can still overflow
    /// one (a `k1` near zero, a `ts` near the smallest double), and such a model's outputs are
    /// NaN.
    pub fn is_finite(&self) -> bool {
        self.integ.is_finite() && self.gain.is_finite()
    }

    /// Clears the state.
    pub fn reset(&mut self) {
        self.integ.reset();
        self.w.reset();
        self.q.reset();
    }
}

/// The discrete wave cancellation filter (8.34).
#[derive(Debug, Clone, PartialEq)]
pub struct WaveCancellation<const N: usize> {
    low: Biquad,
    k1: f64,
    k2: f64,
    dr: FractionalDelay,
    d2: FractionalDelay,
    w: DelayLine<N>,
    y: DelayLine<N>,
}

impl<const N: usize> WaveCancellation<N> {
    /// The filter for `chamber` at `ts` (same conventions as [`WaveChamber::new`]).
    pub fn new(chamber: Chamber, ts: f64, order: usize) -> Result<Self, RtError> {
        chamber.check(ts)?;
        let c = chamber;
        let a = c.a();
        let b = c.c0 / (2.0 * c.length) * (1.0 + c.k2) / c.k1;
        let k = 2.0 / ts;
        let low = Biquad::new(b / (k + a), b / (k + a), 0.0, (a - k) / (k + a), 0.0);
        Ok(Self {
            low,
            k1: c.k1,
            k2: c.k2,
            dr: Chamber::delay(2.0 * c.length / c.c0, ts, order, N)?,
            d2: Chamber::delay(2.0 * (c.length - c.position) / c.c0, ts, order, N)?,
            w: DelayLine::new(),
            y: DelayLine::new(),
        })
    }

    /// One sample of the filter.
    #[inline]
    pub fn step(&mut self, u: f64) -> f64 {
        let w = self.low.step(u);
        self.w.push(w);
        let v = w - self.k1 * self.w.read(&self.dr);
        let (known, h0) = self.y.read_before_push(&self.d2);
        let y = (v - self.k2 * known) / (1.0 + self.k2 * h0);
        self.y.push(y);
        y
    }

    /// [`WaveCancellation::step`] when its output and its new state are finite (the same
    /// arithmetic): `None`, and the filter as it was, when one would not be (a NaN or infinite
    /// `u`, a state that overflowed).
    #[inline]
    pub fn try_step(&mut self, u: f64) -> Option<f64> {
        let low = self.low.state();
        let (w, y) = (self.w.before_push(), self.y.before_push());
        let out = self.step(u);
        if out.is_finite() & self.low.finite_state() & self.w.tap(0).is_finite() {
            return Some(out);
        }
        self.low.set_state(low);
        self.y.undo_push(y);
        self.w.undo_push(w);
        None
    }

    /// Whether every coefficient is finite (as [`WaveChamber::is_finite`]).
    pub fn is_finite(&self) -> bool {
        self.low.is_finite()
    }

    /// Clears the state.
    pub fn reset(&mut self) {
        self.low.reset();
        self.w.reset();
        self.y.reset();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chamber(x: f64) -> Chamber {
        Chamber {
            c0: 343.4,
            length: 2.2,
            position: x,
            k1: 0.92,
            k2: 0.92,
        }
    }

    #[test]
    fn filter_then_model_is_a_delayed_integrator() {
        // C_wcf G_wv = e^{-x s/c0}/s: a unit step of the rate gives a ramp of slope one
        // (Tustin integrator), delayed by the transport time, once the waves have cancelled
        let ts = 1e-4;
        for x in [0.0, 0.22, 1.1, 2.2] {
            let mut f = WaveCancellation::<512>::new(chamber(x), ts, 3).unwrap();
            let mut g = WaveChamber::<512>::new(chamber(x), ts, 5).unwrap();
            let n = 4000;
            let mut y = 0.0;
            for _ in 0..n {
                y = g.step(f.step(1.0));
            }
            let want = n as f64 * ts - x / 343.4 - ts / 2.0;
            assert!((y - want).abs() < 2e-3 * want, "x {x}: {y} vs {want}");
        }
    }

    #[test]
    fn try_step_is_step_until_the_output_would_overflow() {
        let ts = 1e-4;
        let mut f = WaveCancellation::<512>::new(chamber(0.5), ts, 3).unwrap();
        let mut g = WaveChamber::<512>::new(chamber(0.5), ts, 5).unwrap();
        let (mut f2, mut g2) = (f.clone(), g.clone());
        assert!(f.is_finite() && g.is_finite());
        for k in 0..3000 {
            let u = if k < 1000 { 1.0 } else { -0.5 };
            let v = f.step(u);
            assert_eq!(f2.try_step(u).map(f64::to_bits), Some(v.to_bits()));
            let p = g.step(v);
            assert_eq!(g2.try_step(v).map(f64::to_bits), Some(p.to_bits()));
        }
        assert_eq!((&f, &g), (&f2, &g2));
        for u in [f64::NAN, f64::INFINITY] {
            assert_eq!(f2.try_step(u), None, "{u}");
            assert_eq!(g2.try_step(u), None, "{u}");
            assert_eq!((&f, &g), (&f2, &g2));
        }
        assert_eq!(
            f2.try_step(0.5).map(f64::to_bits),
            Some(f.step(0.5).to_bits())
        );
        // a command of MAX, held, overflows a state (the model's integrator, the filter's DC
        // gain of 24) within a few samples: refused, the block as it was
        fn overflow<B: Clone + PartialEq + core::fmt::Debug>(
            b: &mut B,
            step: fn(&mut B, f64) -> Option<f64>,
        ) {
            for _ in 0..1000 {
                let before = b.clone();
                match step(b, f64::MAX) {
                    Some(v) => assert!(v.is_finite()),
                    None => {
                        assert_eq!(*b, before);
                        return;
                    }
                }
            }
            panic!("no overflow");
        }
        overflow(&mut f2, WaveCancellation::try_step);
        overflow(&mut g2, WaveChamber::try_step);
        // parameters within their ranges whose coefficients overflow
        let tiny = Chamber {
            c0: 1.0,
            length: 1e-300,
            position: 0.0,
            k1: 1e-10,
            k2: 0.5,
        };
        assert!(!WaveChamber::<64>::new(tiny, 1e-300, 3).unwrap().is_finite());
    }

    #[test]
    fn capacity_and_parameters_are_checked() {
        assert!(matches!(
            WaveChamber::<64>::new(chamber(0.0), 1e-4, 3),
            Err(RtError::CapacityExceeded { .. })
        ));
        assert!(WaveChamber::<512>::new(chamber(3.0), 1e-4, 3).is_err());
        assert!(WaveCancellation::<512>::new(chamber(0.0), 1e-4, 4).is_err());
    }
}
