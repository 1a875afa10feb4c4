//! Delays: rational approximations of `e^{-τs}` (1.6)-(1.11), and the damped acoustic wave
//! model with its wave cancellation filter (Chapter 8, [`wave`]).
//!
//! Exact delays in frequency-domain analysis need no approximation: see
//! [`crate::lti::FrequencyResponse::with_delay`].

pub mod approx;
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
