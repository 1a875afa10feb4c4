//! Delays: rational approximations of `e^{-τs}` (1.6)-(1.11), the Smith and modified Smith
//! predictors (Chapter 7, [`smith`]), and the damped acoustic wave model with its wave
//! cancellation filter (Chapter 8, [`wave`]).
//!
//! Exact delays in frequency-domain analysis need no approximation: see
//! [`crate::lti::FrequencyResponse::with_delay`].

pub mod approx;
pub mod pneumatic;
pub mod smith;
pub mod wave;

pub use approx::{kautz, laguerre, pade, series_coefficients};

/// Errors of the delay module.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DelayError {
    /// The delay is negative or not finite.
    #[error("delay must be finite and non-negative, got {0} s")]
    InvalidDelay(f64),
    /// The approximation order is not usable.
    #[error("{0}")]
    InvalidOrder(String),
    /// A model parameter out of range.
    #[error("{0}")]
    InvalidParameter(String),
    /// The LTI layer refused the result.
    #[error(transparent)]
    Lti(#[from] crate::lti::LtiError),
}

use crate::lti::sos::to_sections;
use crate::lti::{Continuous, Tf, c2d_zoh_zpk, tustin};
use nmp_rt::Biquad;

/// The ZOH equivalent of `tf` at `ts` as runtime biquads.
pub(crate) fn zoh_biquads(tf: &Tf<Continuous>, ts: f64) -> Result<Vec<Biquad>, DelayError> {
    let d = c2d_zoh_zpk(&tf.to_zpk()?, ts)?;
    Ok(to_sections(&d)?
        .into_iter()
        .map(Biquad::from_array)
        .collect())
}

/// The Tustin equivalent of `tf` at `ts` as runtime biquads.
pub(crate) fn tustin_biquads(tf: &Tf<Continuous>, ts: f64) -> Result<Vec<Biquad>, DelayError> {
    let d = tustin(tf, ts, None)?.to_zpk()?;
    Ok(to_sections(&d)?
        .into_iter()
        .map(Biquad::from_array)
        .collect())
}

/// The valve low-pass `Π ω_i²/(s² + 2ζ_i ω_i s + ω_i²)` of (8.29), `ω_i` in Hz.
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

impl From<nmp_rt::RtError> for DelayError {
    fn from(e: nmp_rt::RtError) -> Self {
        DelayError::InvalidParameter(e.to_string())
    }
}
