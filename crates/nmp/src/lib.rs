//! # nmp — high-precision motion control for nonminimum-phase systems
//!
//! A toolkit implementing *High-Precision Motion Control for Nonminimum Phase Systems with
//! Applications to Positioning Stages*: models and numerics for plants with unstable zeros and
//! delays, the dissertation's plant library, and (in later modules) its feedforward methods.
//!
//! Layers look only down: [`poly`] → [`lti`] → [`delay`], [`plants`].
//!
//! Conventions: SI units; `f64`; continuous and discrete models are distinct types
//! ([`lti::Continuous`], [`lti::Discrete`]); library code returns typed errors and never panics
//! on user input.

pub mod control;
pub mod delay;
pub mod ff;
pub mod lti;
pub mod plants;
pub mod poly;
pub mod sim;
pub mod traj;

pub use lti::{Continuous, Discrete, Domain, LtiError, Ss, Tf, Zpk};
pub use plants::{Plant, PlantError};
pub use poly::{Poly, PolyError};

/// Any error of the library, for callers that do not care which layer failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// Polynomial layer.
    #[error(transparent)]
    Poly(#[from] PolyError),
    /// LTI core.
    #[error(transparent)]
    Lti(#[from] LtiError),
    /// Plant library and plant files.
    #[error(transparent)]
    Plant(#[from] PlantError),
    /// Delay approximations and models.
    #[error(transparent)]
    Delay(#[from] delay::DelayError),
}
