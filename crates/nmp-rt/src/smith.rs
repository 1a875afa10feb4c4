//! The modified Smith predictor (Fig. 7.6) as one block.
//!
//! The predictor adds `K · HPF_ε(z) · P_n(z) · (1 - z^{-τ_n/T})` of the plant input to the
//! measured output before it is compared with the reference; with `K = 1` and no high-pass
//! filter it is the Smith predictor of Fig. 7.5. The nominal model `P_n` (without its delay) and
//! the high-pass filter `s/(s+ε)` come as biquad cascades; the nominal delay is a fractional
//! [`DelayLine`] read.

use crate::delay::{DelayLine, FractionalDelay};
use crate::{Biquad, RtError, cascade_step};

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

    /// Clears the state.
    pub fn reset(&mut self) {
        self.model.iter_mut().for_each(Biquad::reset);
        if let Some(h) = self.hpf.as_mut() {
            h.reset();
        }
        self.line.reset();
    }
}
