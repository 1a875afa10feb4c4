//! # nmp — high-precision motion control for nonminimum-phase systems
//!
//! A toolkit implementing *High-Precision Motion Control for Nonminimum Phase Systems with
//! Applications to Positioning Stages*: models and numerics for plants with unstable zeros and
//! delays, the dissertation's plant library, and (in later modules) its feedforward methods.
//!
//! Layers look only down, and no file imports one that imports it back but in [`ff`], whose
//! `mod.rs` and method files still close circles (both checked by `tests/layers.rs`, which lists
//! those): [`setting`], [`stats`], [`fmt`], [`linalg`] at the bottom → [`poly`] →
//! [`lti`] → [`delay`], [`plants`] (with [`plants::perturb`], the perturbed plants and their
//! draws), [`traj`], [`ident`] → [`control`] → [`ff`] (with [`ff::table`], the tables that ran)
//! → [`sim`] (with [`sim::compare`] and [`sim::sweep`]) → [`learn`], [`robust`] → [`pneumatic`] →
//! [`acoustic`] → [`printed`] → [`study`]. Each layer holds algorithms of one kind: identification
//! from measured data ([`ident`]: a periodic measurement's frequency response, a model fitted
//! to it with its uncertainty) uses only [`lti`], [`poly`] and [`stats`]; learning from trials
//! ([`learn`]) and the robustness study ([`robust`]) run on the loop of [`sim`]; the pneumatic
//! scan stage of Chapter 7 ([`pneumatic`]) and the damped acoustic wave model of Chapter 8
//! ([`acoustic`]) are applications above the general layers ([`delay`] keeps the rational
//! approximations and the Smith predictors they use). The studies ([`study`]) only turn a
//! request into calls of the layers below and a report, behind one trait
//! ([`study::Study`]).
//!
//! Conventions: SI units; `f64`; continuous and discrete models are distinct types
//! ([`lti::Continuous`], [`lti::Discrete`]); library code returns typed errors and never panics
//! on user input.
//!
//! # PPTC on a plant with two unstable zeros
//!
//! The fine stage `stage-case8` ((2.56): zeros at +250 and +140 rad/s), the dissertation's
//! 1.6 mm step in 50 ms, sampled at 400 µs: PPTC's feedforward is designed from the plant and
//! the reference ([`ff::design`]), then run in the 2-DOF loop with the automatic PID
//! ([`control::design_pid`], [`sim::simulate`]). On the design model it tracks exactly at the
//! frames and to nanometres between them; ZPETC, the single-rate approximate inverse, misses by
//! about a millimetre:
//!
//! ```
//! use nmp::control::{DEFAULT_PHASE_MARGIN_DEG, design_pid};
//! use nmp::ff::{Method, Problem};
//! use nmp::sim::{SimOptions, metrics, simulate};
//!
//! let plant = nmp::plants::from_spec("stage-case8")?;
//! let step = nmp::traj::default_step(); // 1.6e-3 m in 0.05 s, degree 15
//! let problem = Problem::new(&plant, &step, 400e-6, None)?;
//! let pid = design_pid(&plant, problem.ts(), DEFAULT_PHASE_MARGIN_DEG)?;
//! let opts = SimOptions { feedback: Some(&pid), ..SimOptions::default() };
//!
//! let pptc = nmp::ff::design(Method::Pptc, &problem)?;
//! let run = metrics(&problem, &simulate(&problem, &pptc, &opts)?);
//! assert!(run.max_error_frames < 1e-12); // exact at the frames (of a 1.6e-3 m move)
//! assert!(run.max_error_samples < 1e-8); // 4.9 nm between them (Table 2.2: 0.00491 µm)
//!
//! let zpetc = nmp::ff::design(Method::Zpetc, &problem)?;
//! let run = metrics(&problem, &simulate(&problem, &zpetc, &opts)?);
//! assert!(run.max_error_samples > 5e-4); // about 1 mm
//! # Ok::<(), nmp::Error>(())
//! ```
//!
//! # The same through a study's request
//!
//! Each study of the CLI is a typed request with every default in its `Default`, and its
//! `run()` returns a typed record whose `Serialize` is the command's `--json` contract
//! ([`study::request`]; the CLI and the Python package build the same requests). PPTC on the
//! gantry (1.5), whose sensor offset puts an unstable zero near +141 rad/s:
//!
//! ```
//! use nmp::study::request::{DesignRequest, PlantSource, Setup, SimulateRequest};
//!
//! let request = SimulateRequest {
//!     design: DesignRequest {
//!         setup: Setup {
//!             plant: Some(PlantSource::Spec("gantry:lm=0.3".into())),
//!             ..Setup::default()
//!         },
//!         method: "pptc".into(),
//!         ..DesignRequest::default()
//!     },
//!     ..SimulateRequest::default()
//! };
//! let run = request.run()?;
//! assert!(run.metrics.max_error_frames < 1e-12 * 1.6e-3);
//! // the record of `nmp simulate --plant gantry:lm=0.3 --method pptc --json`
//! let record = serde_json::to_value(&run.report).unwrap();
//! assert_eq!(record["method"], "pptc");
//! assert_eq!(record["frame_samples"], 5);
//! # Ok::<(), nmp::Error>(())
//! ```
//!
//! [`sim::compare`] runs every method on one problem; [`robust`], [`study::fit`] (the
//! request of [`ident::fit()`]) and the other studies follow the same pattern.
#![forbid(unsafe_code)]

pub mod acoustic;
pub mod control;
pub mod delay;
pub mod ff;
pub mod fmt;
pub mod ident;
pub mod learn;
pub mod linalg;
pub mod lti;
pub mod plants;
pub mod pneumatic;
pub mod poly;
pub mod printed;
pub mod robust;
pub mod setting;
pub mod sim;
pub mod stats;
pub mod study;
pub mod traj;

pub use lti::{Continuous, Discrete, Domain, LtiError, Ss, Tf, Zpk};
pub use plants::{Plant, PlantError};
pub use poly::{Poly, PolyError};

/// Any error of the library, for callers that do not care which layer failed.
///
/// An error about a request's settings carries them as typed keys ([`setting::SettingError`]):
/// the library's message writes them between backticks, as the field is spelled
/// (`` `max_samples` ``); the CLI renders them as its flags (`--max-samples`), the Python
/// package as its keywords (`max_samples`) ([`Error::with_settings_as`]).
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
    /// Delay approximations and predictors, and the models of Chapters 7-8 ([`pneumatic`],
    /// [`acoustic`]).
    #[error(transparent)]
    Delay(#[from] delay::DelayError),
    /// References.
    #[error(transparent)]
    Traj(#[from] traj::TrajError),
    /// Feedback design and users' controllers.
    #[error(transparent)]
    Control(#[from] control::ControlError),
    /// Feedforward design and simulation.
    #[error(transparent)]
    Ff(#[from] ff::FfError),
    /// Measured data and identification.
    #[error(transparent)]
    Ident(#[from] ident::IdentError),
    /// A request's setting that cannot be run.
    #[error(transparent)]
    Setting(#[from] setting::SettingError),
}

impl Error {
    /// The error about a request's settings, with its keys, where it is one.
    pub fn setting(&self) -> Option<setting::SettingError> {
        match self {
            Error::Setting(s)
            | Error::Ff(ff::FfError::Setting(s))
            | Error::Ident(ident::IdentError::Setting(s)) => Some(s.clone()),
            Error::Ff(ff::FfError::TooLarge {
                what,
                points,
                budget,
            }) => Some(ff::too_large(what, *points, *budget)),
            _ => None,
        }
    }

    /// The message with every setting it names written as `render` spells it (the CLI:
    /// `--max-samples`; Python: `max_samples`), from the keys of [`Error::setting`]; any other
    /// error's message as it is.
    pub fn with_settings_as(&self, render: impl Fn(&str) -> String) -> String {
        match self.setting() {
            Some(s) => s.render(&render),
            None => self.to_string(),
        }
    }

    /// Whether the error is an internal failure (a numerical method that stopped without an
    /// answer), not a verdict on the user's input: exit code 1 in the CLI, 2 for the rest.
    pub fn is_internal(&self) -> bool {
        matches!(
            self,
            Error::Ff(ff::FfError::Internal(_))
                | Error::Ident(ident::IdentError::Internal(_))
                | Error::Control(control::ControlError::Internal(_))
        )
    }
}
