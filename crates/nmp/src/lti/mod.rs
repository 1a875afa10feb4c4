//! Linear time-invariant models: transfer functions ([`Tf`]), zero-pole-gain form ([`Zpk`]) and
//! state space ([`Ss`]), kept apart by their time domain ([`Continuous`] in `s`, [`Discrete`] in
//! `z` with its sampling period) at the type level, so that a continuous model can never be fed
//! where a discrete one is expected.
//!
//! Submodules, one concept each (after python-control's layout):
//! - [`tf`], [`zpk`], [`ss`]: the three representations and their conversions, including the
//!   controllable canonical form (2.3)-(2.4) of the dissertation;
//! - [`block_modal`]: the accurate realization of a ZPK model at any order (blocks of close
//!   poles), the one simulations run;
//! - [`c2d`]: exact zero-order-hold discretization, Tustin, classification of discrete zeros
//!   into intrinsic and discretization zeros, and the Euler-Frobenius limit (Table 1.1);
//! - [`freq`]: frequency responses (with an optional pure delay), gain and phase margins and
//!   closed-loop bandwidths;
//! - [`sim`]: exact simulation of a continuous plant under a ZOH input, at the samples and on an
//!   intersample grid.

pub mod block_modal;
pub mod c2d;
pub mod cascade;
mod delay_states;
pub mod freq;
mod sampled_zeros;
pub mod sim;
pub mod sos;
pub mod ss;
pub mod tf;
pub mod zpk;

pub use c2d::{
    DiscreteZero, MAX_EXPONENT, MIN_EXPONENT, ZeroKind, c2d_zoh, c2d_zoh_zpk, c2d_zoh_zpk_delayed,
    check_period, classify_discrete_zeros, euler_frobenius, fastest_unstable, tustin, tustin_zpk,
};
pub use freq::{
    Bandwidth, FrequencyResponse, Margins, bandwidth, logspace, margins, nyquist_stable,
    phase_crossings,
};
pub use sim::{MAX_DELAY_STATES, ZohSimulator, check_delay_states};
pub use ss::Ss;
pub use tf::Tf;
pub use zpk::Zpk;

use crate::poly::PolyError;
use num_complex::Complex64;
use std::fmt::Debug;

/// Errors of the LTI core.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LtiError {
    /// A polynomial operation failed.
    #[error(transparent)]
    Poly(#[from] PolyError),
    /// A number that must be finite is NaN or infinite.
    #[error("{what} is not finite ({value})")]
    NonFinite {
        /// What the number is.
        what: &'static str,
        /// The value.
        value: f64,
    },
    /// Numerator empty or identically zero.
    #[error("the numerator is empty or identically zero: a plant needs a nonzero numerator")]
    ZeroNumerator,
    /// Denominator empty or identically zero.
    #[error("the denominator is empty or identically zero")]
    ZeroDenominator,
    /// More zeros than poles.
    #[error(
        "improper transfer function: numerator degree {num_degree} exceeds denominator degree {den_degree}"
    )]
    Improper {
        /// Numerator degree.
        num_degree: usize,
        /// Denominator degree.
        den_degree: usize,
    },
    /// The ZPK gain is zero.
    #[error("the gain is zero")]
    ZeroGain,
    /// Sampling period not strictly positive (or not finite).
    #[error("sampling period must be positive and finite, got {0}")]
    InvalidSamplingTime(f64),
    /// A sampling period at which `e^{σT}` of an unstable root overflows.
    #[error(
        "the sampling period {} s is too long for this plant: its unstable {what} at s = {} rad/s maps to e^(s Ts), which leaves double precision beyond {} s",
        crate::fmt::seconds(*.ts),
        crate::fmt::significant(*.sigma, 6),
        crate::fmt::significant(*.limit, 4)
    )]
    SamplingPeriodTooLong {
        /// The period.
        ts: f64,
        /// `pole` or `zero`.
        what: &'static str,
        /// The root's real part \[rad/s\].
        sigma: f64,
        /// The longest period it allows \[s\].
        limit: f64,
    },
    /// A sampling period so short that every root's image lies within 1e-7 of 1.
    #[error(
        "the sampling period {} s is too short for this plant: even its fastest {what} (|s| = {} rad/s) maps to e^(s Ts) within 1e-7 of 1, where the sampled model keeps too few digits of the dynamics; sample at {} s or longer",
        crate::fmt::seconds(*.ts),
        crate::fmt::significant(*.omega, 6),
        crate::fmt::significant(*.limit, 4)
    )]
    SamplingPeriodTooShort {
        /// The period.
        ts: f64,
        /// `pole` or `root`.
        what: &'static str,
        /// The fastest root's magnitude \[rad/s\].
        omega: f64,
        /// The shortest period it allows \[s\].
        limit: f64,
    },
    /// The controllable canonical form (2.4) divides by `b0 = B(0)`.
    #[error(
        "the controllable canonical form (2.4) normalizes by b0 = B(0), but this plant has a zero at s = 0 (b0 = 0); remove the zero at the origin (e.g. model the differentiator separately)"
    )]
    CcfZeroAtOrigin,
    /// A realization or method needs a strictly proper model.
    #[error("{what} needs a strictly proper model (relative degree at least 1)")]
    NotStrictlyProper {
        /// What needed it.
        what: &'static str,
    },
    /// A matrix that must be invertible is singular.
    #[error("{what} is singular")]
    Singular {
        /// Which matrix.
        what: &'static str,
    },
    /// Matrices of inconsistent sizes.
    #[error("dimension mismatch: {0}")]
    Dimension(String),
    /// A parameter out of its range.
    #[error("{0}")]
    InvalidArgument(String),
    /// An input delay longer, in samples, than a sampled model or loop that carries it as
    /// states (one a sample) can hold.
    #[error(
        "the input delay of {} s is {} samples at Ts = {} s, beyond the {limit} samples {holder}: check the delay's unit (seconds) or sample at a longer period",
        number_text(*delay),
        count_text(*samples),
        number_text(*ts)
    )]
    DelayTooLong {
        /// The delay \[s\].
        delay: f64,
        /// The sampling period \[s\].
        ts: f64,
        /// The delay in samples.
        samples: f64,
        /// The most samples of delay it can hold.
        limit: usize,
        /// What holds the delay, as the end of the sentence.
        holder: String,
    },
}

/// The time domain of a model: continuous (`s`) or discrete (`z`, with a sampling period).
pub trait Domain: Copy + PartialEq + Debug {
    /// The complex point at which the frequency response at `omega` [rad/s] is evaluated:
    /// `jω` or `e^{jωT}`.
    fn point(&self, omega: f64) -> Complex64;
    /// Whether a pole or zero at `r` is stable (open left half-plane, open unit disc).
    fn is_stable(&self, r: Complex64) -> bool;
    /// The sampling period, if discrete.
    fn ts(&self) -> Option<f64>;
    /// The name of the transform variable, `'s'` or `'z'`.
    fn variable(&self) -> char;
    /// Whether `r` lies on the stability boundary within `rel_tol`.
    fn is_marginal(&self, r: Complex64, rel_tol: f64) -> bool;
}

/// Continuous time, Laplace variable `s`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Continuous;

/// Discrete time with sampling period `ts` \[s\], variable `z = e^{s ts}`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Discrete {
    ts: f64,
}

impl Discrete {
    /// A discrete domain; `ts` must be positive and finite.
    pub fn new(ts: f64) -> Result<Self, LtiError> {
        if ts.is_finite() && ts > 0.0 {
            Ok(Discrete { ts })
        } else {
            Err(LtiError::InvalidSamplingTime(ts))
        }
    }
    /// The sampling period \[s\].
    pub fn period(&self) -> f64 {
        self.ts
    }
}

impl Domain for Continuous {
    fn point(&self, omega: f64) -> Complex64 {
        Complex64::new(0.0, omega)
    }
    fn is_stable(&self, r: Complex64) -> bool {
        r.re < 0.0
    }
    fn ts(&self) -> Option<f64> {
        None
    }
    fn variable(&self) -> char {
        's'
    }
    fn is_marginal(&self, r: Complex64, rel_tol: f64) -> bool {
        r.re.abs() <= rel_tol * r.norm().max(f64::MIN_POSITIVE)
    }
}

impl Domain for Discrete {
    fn point(&self, omega: f64) -> Complex64 {
        Complex64::from_polar(1.0, omega * self.ts)
    }
    fn is_stable(&self, r: Complex64) -> bool {
        r.norm() < 1.0
    }
    fn ts(&self) -> Option<f64> {
        Some(self.ts)
    }
    fn variable(&self) -> char {
        'z'
    }
    fn is_marginal(&self, r: Complex64, rel_tol: f64) -> bool {
        (r.norm() - 1.0).abs() <= rel_tol
    }
}

/// Checks a scalar for finiteness.
pub(crate) fn finite(what: &'static str, value: f64) -> Result<f64, LtiError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(LtiError::NonFinite { what, value })
    }
}
/// A number as the messages write it: plain from 1e-4 to 1e6, else in exponent form (a
/// delay of 1e300 s is not written out in 301 digits, a noise of 1e-9 not in ten).
pub(crate) fn number_text(x: f64) -> String {
    if x == 0.0 || (1e-4..1e6).contains(&x.abs()) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// A count of samples as text: the whole number below 1e12, else in exponent form.
pub(crate) fn count_text(x: f64) -> String {
    if x.is_finite() && x.abs() < 1e12 {
        format!("{x:.0}")
    } else {
        format!("{x:.3e}")
    }
}
