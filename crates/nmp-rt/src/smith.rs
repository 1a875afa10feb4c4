//! The modified Smith predictor (Fig. 7.6) as one block.
//!
//! The predictor adds `K · HPF_ε(z) · P_n(z) · (1 - z^{-τ_n/T})` of the plant input to the
//! measured output before it is compared with the reference; with `K = 1` and no high-pass
//! filter it is the Smith predictor of Fig. 7.5. The nominal model `P_n` (without its delay) and
//! the high-pass filter `s/(s+ε)` come as biquad cascades; the nominal delay is a fractional
//! [`DelayLine`] read.

use crate::delay::{DelayLine, FractionalDelay};
use crate::{Biquad, RtError, cascade_finite, cascade_state, cascade_step, set_cascade_state};

/// The predictor's correction signal, `N` samples of delay line, `S` sections of nominal model.
#[derive(Debug, Clone, PartialEq)]
pub struct SmithPredictor<const N: usize, const S: usize> {
    model: [Biquad; S],
    hpf: Option<Biquad>,
    gain: f64,
    delay: FractionalDelay,
    line: DelayLine<N>,
}

impl<const N: usize, const S: usize> SmithPredictor<N, S> {
    /// A predictor with nominal model `model` (delay-free, as sections), nominal delay
    /// `delay_samples`, gain `gain` and optional high-pass section `hpf`.
    pub fn new(
        model: [Biquad; S],
        delay_samples: f64,
        gain: f64,
        hpf: Option<Biquad>,
    ) -> Result<Self, RtError> {
        if !gain.is_finite() {
            return Err(RtError::InvalidParameter("predictor gain must be finite"));
        }
        let delay = FractionalDelay::lagrange(delay_samples, 3).ok_or(
            RtError::InvalidParameter("nominal delay must be finite and non-negative"),
        )?;
        if delay.reach() >= N {
            return Err(RtError::CapacityExceeded {
                needed: delay.reach() + 1,
                capacity: N,
            });
        }
        Ok(Self {
            model,
            hpf,
            gain,
            delay,
            line: DelayLine::new(),
        })
    }

    /// Feeds the plant input of this sample; returns the correction to add to the measured
    /// output: `K · HPF · (ŷ - ŷ(t - τ_n))`, `ŷ = P_n u`.
    #[inline]
    pub fn step(&mut self, u: f64) -> f64 {
        let yhat = cascade_step(&mut self.model, u);
        self.line.push(yhat);
        let d = yhat - self.line.read(&self.delay);
        let d = match self.hpf.as_mut() {
            Some(h) => h.step(d),
            None => d,
        };
        self.gain * d
    }

    /// [`SmithPredictor::step`] when the correction and the new state are finite (the same
    /// arithmetic): `None`, and the predictor as it was, when one would not be (a NaN or
    /// infinite `u`, a state that overflowed).
    #[inline]
    pub fn try_step(&mut self, u: f64) -> Option<f64> {
        let model = cascade_state(&self.model);
        let hpf = self.hpf.as_ref().map(Biquad::state);
        let line = self.line.before_push();
        let c = self.step(u);
        let hpf_ok = self.hpf.as_ref().is_none_or(Biquad::finite_state);
        if c.is_finite() & self.line.tap(0).is_finite() & cascade_finite(&self.model) & hpf_ok {
            return Some(c);
        }
        set_cascade_state(&mut self.model, model);
        if let (Some(h), Some(s)) = (self.hpf.as_mut(), hpf) {
            h.set_state(s);
        }
        self.line.undo_push(line);
        None
    }

    /// Clears the state.
    pub fn reset(&mut self) {
        self.model.iter_mut().for_each(Biquad::reset);
        if let Some(h) = self.hpf.as_mut() {
            h.reset();
        }
        self.line.reset();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn try_step_is_step_until_the_correction_would_overflow() {
        let model = [
            Biquad::new(2.0, 0.0, 0.0, 0.0, 0.0),
            Biquad::new(0.0, 0.1, 0.0, -0.9, 0.0),
            Biquad::new(1.0, 0.0, 0.0, 0.0, 0.0),
        ];
        let hpf = Some(Biquad::new(0.99, -0.99, 0.0, -0.98, 0.0));
        let mut a = SmithPredictor::<16, 3>::new(model, 3.5, 0.7, hpf).unwrap();
        let mut b = a.clone();
        for k in 0..100 {
            let u = (k % 7) as f64 - 3.0;
            assert_eq!(b.try_step(u).map(f64::to_bits), Some(a.step(u).to_bits()));
        }
        for u in [f64::NAN, f64::INFINITY, f64::MAX] {
            assert_eq!(b.try_step(u), None, "{u}");
            assert_eq!(a, b);
        }
        assert_eq!(
            b.try_step(1.0).map(f64::to_bits),
            Some(a.step(1.0).to_bits())
        );
    }
}
