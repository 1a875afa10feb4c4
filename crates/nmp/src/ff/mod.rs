//! Feedforward design: the classic single-rate inverses (NPZI, ZPETC, ZMETC, Table 2.1), the
//! continuous-time preactuated inverse (CPMI, (2.16)-(2.22)) and the multirate methods (PTC,
//! PPTC, (2.23)-(2.38)).
//!
//! Every method maps a [`Problem`] (plant, sampling period, reference, window, preactuation
//! budget) to a [`Feedforward`]: the input sequence on the sample grid `t_k = k T_u` (with
//! `t = 0` the start of the motion and a frame boundary), and the nominal output of the design
//! model at the same samples, which the 2-DOF loop of Figs. 2.1/2.4 compares with the measured
//! output.
//!
//! **Where each thing lives.** This file only declares the files and re-exports what they
//! define, so that every public path (`nmp::ff::Problem`, `nmp::ff::METHODS`, …) stays as it
//! was; inside `ff` a file imports an item from the file that defines it. The files are
//! layered, each using only those below it (no circle between them, `tests/layers.rs`):
//!
//! 1. `error.rs`: [`FfError`] and the texts of its messages ([`too_large`]), with
//!    [`MODAL_FRAME_TOLERANCE`], which a message quotes.
//! 2. `method.rs`: [`Method`] and the table that describes each one ([`METHODS`],
//!    [`MethodInfo`]: name, help line, flags, [`Setting`]s, [`DelayPolicy`]), the settings of
//!    single methods ([`MethodSettings`]) and a refusal reported beside a table ([`Skipped`]);
//!    `constraints.rs`: the bounds and objective of the constrained regenerations
//!    (`optimal::Constraints`, `optimal::Objective`); the building blocks [`stateref`]
//!    (the stable inverse and the reference's derivatives), [`lifted`] and [`refine`].
//! 3. `problem.rs`: [`Problem`], validated when built, and its defaults
//!    ([`DEFAULT_SAMPLE_BUDGET`], [`DEFAULT_PREACTUATION_TAUS`], [`DEFAULT_TRUNCATION`]);
//!    `feedforward.rs`: what a design returns ([`Feedforward`], [`Diagnostics`],
//!    [`TABLE_LABEL`]).
//! 4. The methods, each a file or a directory: [`single_rate`], [`cpmi`], [`modal_lift`]
//!    (below [`pptc`], which lifts through it), [`pptc`], [`fpptc`] (on PPTC's frames),
//!    [`modal`], [`optimal`] (on PPTC's table), and [`table`] (a table read from a file).
//! 5. `registry.rs`: [`design`], the dispatch from a method to its design function
//!    ([`MethodInfo::design`]) with the checks every design shares (budgets, input delay).
//!
//! The table of methods sits below the designs, which name methods, and the designs' dispatch
//! above them: that is why a row of [`METHODS`] holds no design function.

mod constraints;
pub mod cpmi;
mod error;
mod feedforward;
pub mod fpptc;
pub mod lifted;
mod method;
pub mod modal;
pub mod modal_lift;
pub mod optimal;
pub mod pptc;
mod problem;
pub mod refine;
mod registry;
pub mod single_rate;
pub mod stateref;
pub mod table;

pub(crate) use error::duration;
pub use error::{FfError, MODAL_FRAME_TOLERANCE, too_large};
pub use feedforward::{Diagnostics, Feedforward, TABLE_LABEL};
pub use lifted::LiftedPlant;
pub use method::{
    DelayPolicy, METHODS, Method, MethodInfo, MethodSettings, Setting, Skipped, method_names,
};
pub use problem::{DEFAULT_PREACTUATION_TAUS, DEFAULT_SAMPLE_BUDGET, DEFAULT_TRUNCATION, Problem};
pub use registry::design;
pub use stateref::{DerivativeGrid, StableInverse};

#[cfg(test)]
mod registry_tests;
