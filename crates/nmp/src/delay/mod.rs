//! Delays: rational approximations of `e^{-τs}` (1.6)-(1.11).
//!
//! Exact delays in frequency-domain analysis need no approximation: see
//! [`crate::lti::FrequencyResponse::with_delay`].

pub mod approx;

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
    /// The LTI layer refused the result.
    #[error(transparent)]
    Lti(#[from] crate::lti::LtiError),
}
