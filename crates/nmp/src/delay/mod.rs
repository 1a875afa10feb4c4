//! Delays: rational approximations of `e^{-τs}` (1.6)-(1.11) ([`approx`]), and the Smith and
//! modified Smith predictors with the analysis and design of loops around them on the exact
//! delays (Figs. 7.5-7.6, [`smith`]).
//!
//! Only what does not depend on a particular plant lives here. The applications of Chapters 7
//! and 8 are modules of their own above this layer: the pneumatic scan stage with its pressure
//! plant, its loops and the modified Smith predictor applied to them (`nmp::pneumatic`), and
//! the damped acoustic wave model of a chamber with its wave cancellation filter
//! (`nmp::acoustic`). They return this module's [`DelayError`].
//!
//! Exact delays in frequency-domain analysis need no approximation: see
//! [`crate::lti::FrequencyResponse::with_delay`].

pub mod approx;
pub mod smith;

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

impl From<nmp_rt::RtError> for DelayError {
    fn from(e: nmp_rt::RtError) -> Self {
        DelayError::InvalidParameter(e.to_string())
    }
}
