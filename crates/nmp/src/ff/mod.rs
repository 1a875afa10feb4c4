//! Feedforward design: the classic single-rate inverses (NPZI, ZPETC, ZMETC, Table 2.1), the
//! continuous-time preactuated inverse (CPMI, (2.16)-(2.22)) and the multirate methods (PTC,
//! PPTC, (2.23)-(2.38)).
//!
//! Every method maps a [`Problem`] (plant, sampling period, reference, window, preactuation
//! budget) to a [`Feedforward`]: the input sequence on the sample grid `t_k = k T_u` (with
//! `t = 0` the start of the motion and a frame boundary), and the nominal output of the design
//! model at the same samples, which the 2-DOF loop of Figs. 2.1/2.4 compares with the measured
//! output.

pub mod cpmi;
pub mod fpptc;
pub mod lifted;
pub mod modal;
pub mod modal_lift;
pub mod optimal;
pub mod pptc;
pub mod refine;
pub mod single_rate;
pub mod stateref;
pub mod table;

pub use lifted::LiftedPlant;
pub use stateref::{DerivativeGrid, StableInverse};

use crate::lti::{Continuous, LtiError, Tf};
use crate::plants::Plant;
use crate::setting::{Message, SettingError, key, text};
use crate::traj::{PiecewisePolynomial, TrajError};
use serde::Serialize;

/// Errors of feedforward design.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FfError {
    /// The LTI layer failed.
    #[error(transparent)]
    Lti(#[from] LtiError),
    /// The reference does not suit the plant.
    #[error(transparent)]
    Traj(#[from] TrajError),
    /// A zero on the imaginary axis has no stable inverse.
    #[error(
        "the plant has a zero on the imaginary axis at {re}{im:+}j: neither a causal nor an anti-causal inverse is bounded (move the zero off the axis)"
    )]
    ZeroOnImaginaryAxis {
        /// Real part.
        re: f64,
        /// Imaginary part.
        im: f64,
    },
    /// Plain PTC cannot invert unstable intrinsic zeros.
    #[error(
        "ptc needs a plant without unstable zeros (this one has {count}); its state trajectory would diverge: use pptc"
    )]
    UnstableZerosForPtc {
        /// How many unstable zeros.
        count: usize,
    },
    /// The lifted input matrix is singular.
    #[error(
        "the lifted input matrix is numerically singular (condition number {}): the full-order multirate inverse, built from the transfer-function coefficients (controllable canonical form), cannot be computed in double precision for this plant and sampling period; pptc then uses the full-order lift in modal coordinates (and refuses with this message only if that misses the frames too); otherwise use a lower-order design model or a longer sampling period, or mrff-modal where exactness of the selected mode alone suffices",
        if condition.is_finite() { format!("{condition:.3e}") } else { "beyond 1e16".to_string() }
    )]
    SingularLiftedMatrix {
        /// Its condition number.
        condition: f64,
    },
    /// No lift of the frame equations meets the frames in double precision.
    #[error(
        "the multirate feedforward cannot meet the frames in double precision: the best lift (frames of {frame_samples} samples, condition number {}) {}; tried: {tried}. The plant (order {order}) {}",
        if condition.is_finite() { format!("{condition:.3e}") } else { "beyond 1e16".to_string() },
        match frame_error { Some(e) => format!("misses them by {e:.1e} of the move"), None => "is numerically singular".to_string() },
        frames_advice(*slowest_mode_of_nyquist, *fastest_mode_of_nyquist)
    )]
    IllConditionedFrames {
        /// The plant's order.
        order: usize,
        /// The frame length of the best lift tried.
        frame_samples: usize,
        /// Its condition number.
        condition: f64,
        /// Its frame error relative to the move, if it could be computed.
        frame_error: Option<f64>,
        /// Every lift tried.
        tried: String,
        /// The slowest pole's modulus relative to the Nyquist frequency `π/T_u` (poles at the
        /// origin left out; infinite if every pole is there).
        slowest_mode_of_nyquist: f64,
        /// The fastest pole's modulus relative to the Nyquist frequency (0 if every pole is at
        /// the origin).
        fastest_mode_of_nyquist: f64,
    },
    /// The modal route could not keep the frame error of the full output within tolerance.
    #[error(
        "pptc-modal: the frame error of the full output on the design model is {error:.3e} ({:.1e} of the move), above the {:.0e} that PPTC promises; the modal route is exact for the selected mode only; {}",
        error / height,
        MODAL_FRAME_TOLERANCE,
        match ccf_condition { Some(c) if c.is_finite() => format!("the full-order lift is solvable (condition number {c:.3e}): use pptc"), _ => "the CCF lift is numerically singular (condition number beyond 1e16): use pptc, which then goes through the full-order lift in modal coordinates".to_string() }
    )]
    InexactModalFrames {
        /// The largest frame error of the full output [output unit].
        error: f64,
        /// The move height it is measured against.
        height: f64,
        /// The condition number of the full-order (CCF) lift, `None` if singular.
        ccf_condition: Option<f64>,
    },
    /// Unknown method name.
    #[error("unknown method '{0}'; methods: {1}")]
    UnknownMethod(String, String),
    /// A parameter out of range.
    #[error("{0}")]
    InvalidArgument(String),
    /// A setting of the request out of range, named as a key ([`crate::setting`]).
    #[error(transparent)]
    Setting(#[from] crate::setting::SettingError),
    /// No trajectory meets the constraints.
    #[error("infeasible: {0}")]
    Infeasible(String),
    /// A table or trace larger than the budget.
    #[error("{}", too_large(what, *points, *budget))]
    TooLarge {
        /// What would be stored (it may name settings).
        what: crate::setting::Message,
        /// How many points.
        points: f64,
        /// The budget.
        budget: usize,
    },
    /// A study whose estimated time, from its first runs, exceeds its time budget
    /// (the robustness study's `max_seconds`), or that has more runs than a
    /// study takes (`runs > max_runs`, its figures kept until the end): the message gives the
    /// estimate and what to change.
    #[error("{}", too_long_text(what, *seconds, *timed, *timed_seconds, *threads, *max_seconds, *runs, *max_runs))]
    TooLong {
        /// What would run ("the robustness study of 500 perturbed plants").
        what: String,
        /// The estimated time \[s\], from the start of the study.
        seconds: f64,
        /// The first runs, timed.
        timed: usize,
        /// The seconds they took.
        timed_seconds: f64,
        /// The threads the runs share.
        threads: usize,
        /// The budget \[s\].
        max_seconds: f64,
        /// The runs of the study.
        runs: usize,
        /// The most runs a study takes.
        max_runs: usize,
    },
    /// A plant whose input delay, in samples, and the feedforward table together exceed the
    /// sample budget ([`Problem::check_delay`]).
    #[error(
        "the plant's input delay of {} s is {} samples at Ts = {} s: with the {} samples of the window the feedforward is designed on, that is beyond the sample budget of {budget} samples (max_samples): check the delay's unit (seconds), sample at a longer period, or raise the budget",
        crate::lti::number_text(*delay),
        crate::lti::count_text(*samples),
        crate::lti::number_text(*ts),
        crate::lti::count_text(*table)
    )]
    DelayBeyondBudget {
        /// The delay \[s\].
        delay: f64,
        /// The sampling period \[s\].
        ts: f64,
        /// The delay in samples.
        samples: f64,
        /// The samples of the window the feedforward is designed on, without the delay
        /// ([`Problem::table_samples`]).
        table: f64,
        /// The budget ([`Problem::sample_budget`]).
        budget: usize,
    },
    /// A method whose windows or modal frames take no fractional input delay (the optimal
    /// regenerations and Chapter 6's modal designs).
    #[error(
        "{method} takes input delays of whole samples only: the plant's input delay of {delay:e} s is {samples:.4} samples of {ts:e} s; {accepted} design on the delayed model, or sample at a period that divides the delay (nmp fit --delay samples --ts T fits it so)"
    )]
    FractionalDelay {
        /// The method.
        method: &'static str,
        /// The delay \[s\].
        delay: f64,
        /// The delay in samples.
        samples: f64,
        /// The sampling period \[s\].
        ts: f64,
        /// The methods that take a fractional delay ([`DelayPolicy`]).
        accepted: String,
    },
    /// Should not happen.
    #[error("internal: {0}")]
    Internal(String),
}

impl FfError {
    /// Whether the error says the method does not apply to this plant and these settings (a
    /// refusal with its reason: unstable zeros for plain PTC, an ill-conditioned lift, proven
    /// infeasible bounds), so that a comparison reports it beside its table instead of failing;
    /// every other error is the user's input or an internal failure.
    pub fn is_not_applicable(&self) -> bool {
        matches!(
            self,
            FfError::UnstableZerosForPtc { .. }
                | FfError::Infeasible(_)
                | FfError::SingularLiftedMatrix { .. }
                | FfError::InexactModalFrames { .. }
                | FfError::IllConditionedFrames { .. }
                | FfError::FractionalDelay { .. }
        )
    }
}

/// A method that does not apply to the problem, with the reason (the refusal's message,
/// [`FfError::is_not_applicable`]): what a comparison or a robustness study reports beside its
/// table instead of failing.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Skipped {
    /// The method.
    pub method: Method,
    /// Why it does not apply.
    pub reason: String,
}

/// Where the plant's modes lie against the Nyquist frequency, with the changes that help the
/// lift of [`FfError::IllConditionedFrames`] there: modes far below it (a short sampling period
/// for the slowest mode: its columns of the lift barely differ) call for a longer period or
/// longer frames; modes all above it (a period too long for the plant) for a shorter period.
fn frames_advice(slowest: f64, fastest: f64) -> String {
    // below this fraction of the Nyquist frequency a mode counts as slow (the checked range of
    // the README: exact from 1e-3 on)
    const SLOW: f64 = 1e-3;
    if !slowest.is_finite() {
        "has every pole at the origin: use longer frames (frame_samples) or a lower-order design model".into()
    } else if slowest >= 1.0 {
        format!(
            "has every mode above the Nyquist frequency (the slowest at {slowest:.1e} of it): the sampling period is too long for the plant; use a shorter sampling period or a lower-order design model"
        )
    } else if fastest > 1.0 && slowest >= SLOW {
        format!(
            "has modes above the Nyquist frequency (the fastest at {fastest:.1e} of it, the slowest at {slowest:.1e}): use a shorter sampling period, longer frames (frame_samples), or a lower-order design model"
        )
    } else if fastest > 1.0 {
        format!(
            "has modes from {slowest:.1e} to {fastest:.1e} of the Nyquist frequency, far below it and above it: a longer sampling period would help the slow ones and a shorter one the fast ones; use longer frames (frame_samples) or a lower-order design model"
        )
    } else {
        format!(
            "has its slowest mode at {slowest:.1e} of the Nyquist frequency: use a longer sampling period, longer frames (frame_samples), or a lower-order design model"
        )
    }
}

/// The message of [`FfError::TooLong`]: the estimate, then the budget or the most runs it
/// exceeds and what to change (raising the time budget only where that is enough).
#[allow(clippy::too_many_arguments)]
fn too_long_text(
    what: &str,
    seconds: f64,
    timed: usize,
    timed_seconds: f64,
    threads: usize,
    max_seconds: f64,
    runs: usize,
    max_runs: usize,
) -> String {
    let estimate = format!(
        "{what} would take about {} (the first {timed} took {timed_seconds:.2} s on {threads} thread{})",
        duration(seconds),
        if threads == 1 { "" } else { "s" }
    );
    if runs > max_runs {
        format!(
            "{estimate}, and a study takes at most {max_runs} (each keeps its figures until the end): run at most {max_runs}"
        )
    } else {
        format!(
            "{estimate}, beyond the time budget of {} (max_seconds): run fewer, or raise the budget to at least {:.0} s",
            duration(max_seconds),
            seconds.ceil()
        )
    }
}

/// A duration as text: seconds below two minutes, then minutes, hours, days.
pub(crate) fn duration(seconds: f64) -> String {
    if !seconds.is_finite() {
        "forever".into()
    } else if seconds < 120.0 {
        format!("{seconds:.1} s")
    } else if seconds < 7200.0 {
        format!("{:.0} min", seconds / 60.0)
    } else if seconds < 172_800.0 {
        format!("{:.1} h", seconds / 3600.0)
    } else {
        format!("{:.1} days", seconds / 86_400.0)
    }
}

/// The message of [`FfError::TooLarge`], naming the settings that change it as keys.
pub fn too_large(what: &Message, points: f64, budget: usize) -> SettingError {
    SettingError::new(
        "max_samples",
        what.clone()
            + format!(
                " would store {points:.3e} points ({}), beyond the budget of {budget:.2e}: shorten the window (",
                bytes(points)
            )
            + key("until")
            + ", "
            + key("preactuation")
            + ") or raise the budget ("
            + key("max_samples")
            + ")",
    )
}

fn bytes(points: f64) -> String {
    let b = points * 8.0;
    if !b.is_finite() {
        "more memory than exists".into()
    } else if b >= 1e12 {
        format!("{:.1} TB", b / 1e12)
    } else if b >= 1e9 {
        format!("{:.1} GB", b / 1e9)
    } else {
        format!("{:.0} MB", b / 1e6)
    }
}

impl From<crate::poly::PolyError> for FfError {
    fn from(e: crate::poly::PolyError) -> Self {
        FfError::Lti(LtiError::Poly(e))
    }
}

impl Serialize for Method {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

/// The feedforward methods (serialized as their [`Method::name`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Method {
    /// No feedforward; the feedback acts on `r - y`.
    FbOnly,
    /// Nonminimum-phase zeros ignored (2.11).
    Npzi,
    /// Zero-phase-error tracking control (2.12)-(2.14).
    Zpetc,
    /// Zero-magnitude-error tracking control (2.15).
    Zmetc,
    /// Continuous-time preactuated model inversion, sampled (2.16)-(2.22).
    Cpmi,
    /// CPMI shifted by the best non-integer number of samples (Fig. 2.22).
    CpmiShifted,
    /// Multirate perfect tracking control, for plants without unstable zeros.
    Ptc,
    /// Preactuation perfect tracking control (2.23)-(2.38).
    Pptc,
    /// PPTC with its input truncated before `-t_pa` (3.2).
    PptcTruncated,
    /// CPMI with its input truncated before `-t_pa`.
    CpmiTruncated,
    /// Truncated series approximation of the unstable zeros (3.1).
    Tsa,
    /// Finite preactuation PTC: the state trajectory regenerated on `[-t_pa, 0]` by a
    /// redundant polynomial (3.3)-(3.12).
    Fpptc,
    /// Minimum-time preactuation under constraints (Chapter 4).
    Mintime,
    /// Optimal regeneration without preactuation (Chapter 5).
    Optmrff,
    /// Full-order multirate feedforward on the CCF (Chapter 6; PPTC's trajectory).
    MrffCcf,
    /// Two-sample multirate feedforward on the slowest mode of the modal form (6.26)-(6.29).
    MrffModal,
    /// The slowest mode alone as the plant (Section 6.3.5).
    Mrff2ndApprox,
    /// PPTC's trajectory through the modal scheme.
    PptcModal,
}

/// What a method is, what it takes and how it is designed: the one table a method is added
/// to (its name, its help line, which shared settings it reads, how it takes a fractional input
/// delay, its design function); [`design`], the CLI's help, `compare`'s finite-preactuation
/// budget and the refusals read it, so no list of methods is written anywhere else.
/// A table of descriptors rather than a trait object per method: the methods share one
/// [`Problem`] and differ only in a few flags and settings, and a `const` table keeps the
/// order of Tables 2.2 and 3.1, the CLI's help and [`Method::ALL`] in one place.
#[derive(Debug, Clone, Copy)]
pub struct MethodInfo {
    /// The method.
    pub method: Method,
    /// Its name in the CLI, the JSON and the Python package.
    pub name: &'static str,
    /// One line: what it is, with the dissertation's equations.
    pub summary: &'static str,
    /// It takes the shared finite preactuation budget ([`Problem::finite_preactuation`]).
    pub finite_preactuation: bool,
    /// It lifts frames ([`Problem::frame_samples`]).
    pub multirate: bool,
    /// It takes the bounds and objective ([`Problem::constraints`], [`Problem::objective`]).
    pub constrained: bool,
    /// The settings of [`MethodSettings`] it reads.
    pub settings: &'static [Setting],
    /// How it takes an input delay that is not a whole number of samples.
    pub delay: DelayPolicy,
    /// Its design on a plant without an input delay, or with one it takes itself
    /// ([`DelayPolicy::OwnDelay`]).
    pub design: fn(&Problem) -> Result<Feedforward, FfError>,
}

/// A setting of [`MethodSettings`], read by the methods whose [`MethodInfo::settings`] name it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Setting {
    /// [`MethodSettings::fpptc_redundancy`] (the CLI's `--redundancy`).
    FpptcRedundancy,
    /// [`MethodSettings::modal_mode`] (the CLI's `--mode`).
    ModalMode,
}

/// How a method designs for a plant whose input delay is `d T + θ` with `0 < θ < T`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DelayPolicy {
    /// The frame lifts take the fraction `θ`, the input is advanced by the `d` whole samples
    /// (the PPTC family, [`LiftedPlant::with_delay`]).
    Lifted,
    /// The method designs on the delayed plant itself (the single-rate inverses invert the
    /// sampled delayed model; the shifted CPMI searches its shift on it).
    OwnDelay,
    /// The continuous inverse sampled the delay early (CPMI).
    SampledEarly,
    /// Whole samples only: a fractional delay is refused ([`FfError::FractionalDelay`]).
    WholeSamples,
}

/// Every method, in the order of Tables 2.2 and 3.1 (plus the shifted CPMI and plain PTC, and
/// Chapter 6's).
pub const METHODS: [MethodInfo; 18] = [
    MethodInfo {
        method: Method::FbOnly,
        name: "fb-only",
        summary: "no feedforward: the feedback acts on r - y",
        finite_preactuation: false,
        multirate: false,
        constrained: false,
        settings: &[],
        delay: DelayPolicy::OwnDelay,
        design: design_fb_only,
    },
    MethodInfo {
        method: Method::Npzi,
        name: "npzi",
        summary: "nonminimum-phase zeros ignored (2.11)",
        finite_preactuation: false,
        multirate: false,
        constrained: false,
        settings: &[],
        delay: DelayPolicy::OwnDelay,
        design: design_npzi,
    },
    MethodInfo {
        method: Method::Zmetc,
        name: "zmetc",
        summary: "zero-magnitude-error tracking control (2.15)",
        finite_preactuation: false,
        multirate: false,
        constrained: false,
        settings: &[],
        delay: DelayPolicy::OwnDelay,
        design: design_zmetc,
    },
    MethodInfo {
        method: Method::Zpetc,
        name: "zpetc",
        summary: "zero-phase-error tracking control (2.12)-(2.14)",
        finite_preactuation: false,
        multirate: false,
        constrained: false,
        settings: &[],
        delay: DelayPolicy::OwnDelay,
        design: design_zpetc,
    },
    MethodInfo {
        method: Method::Cpmi,
        name: "cpmi",
        summary: "continuous-time preactuated model inversion, sampled (2.16)-(2.22)",
        finite_preactuation: false,
        multirate: false,
        constrained: false,
        settings: &[],
        delay: DelayPolicy::SampledEarly,
        design: design_cpmi,
    },
    MethodInfo {
        method: Method::CpmiShifted,
        name: "cpmi-shifted",
        summary: "CPMI sampled at the best shift (Fig. 2.22)",
        finite_preactuation: false,
        multirate: false,
        constrained: false,
        settings: &[],
        delay: DelayPolicy::OwnDelay,
        design: cpmi::design_best_shift,
    },
    MethodInfo {
        method: Method::Ptc,
        name: "ptc",
        summary: "multirate perfect tracking control, plants without unstable zeros",
        finite_preactuation: false,
        multirate: true,
        constrained: false,
        settings: &[],
        delay: DelayPolicy::Lifted,
        design: design_ptc,
    },
    MethodInfo {
        method: Method::Pptc,
        name: "pptc",
        summary: "preactuation perfect tracking control (2.23)-(2.38)",
        finite_preactuation: false,
        multirate: true,
        constrained: false,
        settings: &[],
        delay: DelayPolicy::Lifted,
        design: design_pptc,
    },
    MethodInfo {
        method: Method::CpmiTruncated,
        name: "cpmi-truncated",
        summary: "CPMI truncated at the finite preactuation",
        finite_preactuation: true,
        multirate: false,
        constrained: false,
        settings: &[],
        delay: DelayPolicy::SampledEarly,
        design: design_cpmi_truncated,
    },
    MethodInfo {
        method: Method::PptcTruncated,
        name: "pptc-truncated",
        summary: "PPTC truncated at the finite preactuation (3.2)",
        finite_preactuation: true,
        multirate: true,
        constrained: false,
        settings: &[],
        delay: DelayPolicy::Lifted,
        design: design_pptc_truncated,
    },
    MethodInfo {
        method: Method::Tsa,
        name: "tsa",
        summary: "truncated series approximation of the unstable zeros (3.1)",
        finite_preactuation: true,
        multirate: false,
        constrained: false,
        settings: &[],
        delay: DelayPolicy::OwnDelay,
        design: design_tsa,
    },
    MethodInfo {
        method: Method::Fpptc,
        name: "fpptc",
        summary: "finite preactuation PTC, trajectory regenerated by a redundant polynomial (3.3)-(3.12)",
        finite_preactuation: true,
        multirate: true,
        constrained: false,
        settings: &[Setting::FpptcRedundancy],
        delay: DelayPolicy::Lifted,
        design: fpptc::design,
    },
    MethodInfo {
        method: Method::Mintime,
        name: "mintime",
        summary: "minimum-time preactuation under input/output bounds (Chapter 4)",
        finite_preactuation: false,
        multirate: true,
        constrained: true,
        settings: &[],
        delay: DelayPolicy::WholeSamples,
        design: optimal::design_mintime,
    },
    MethodInfo {
        method: Method::Optmrff,
        name: "optmrff",
        summary: "optimal regeneration without preactuation (Chapter 5)",
        finite_preactuation: false,
        multirate: true,
        constrained: true,
        settings: &[],
        delay: DelayPolicy::WholeSamples,
        design: optimal::design_optmrff,
    },
    MethodInfo {
        method: Method::MrffCcf,
        name: "mrff-ccf",
        summary: "full-order multirate feedforward on the CCF lift alone (Table 6.1)",
        finite_preactuation: false,
        multirate: false,
        constrained: false,
        settings: &[],
        delay: DelayPolicy::Lifted,
        design: design_mrff_ccf,
    },
    MethodInfo {
        method: Method::MrffModal,
        name: "mrff-modal",
        summary: "two-sample multirate feedforward on one mode of the modal form (6.26)-(6.29)",
        finite_preactuation: false,
        multirate: false,
        constrained: false,
        settings: &[Setting::ModalMode],
        delay: DelayPolicy::WholeSamples,
        design: design_mrff_modal,
    },
    MethodInfo {
        method: Method::Mrff2ndApprox,
        name: "mrff-2nd-approx",
        summary: "the slowest mode alone as the plant (Section 6.3.5)",
        finite_preactuation: false,
        multirate: false,
        constrained: false,
        settings: &[],
        delay: DelayPolicy::WholeSamples,
        design: design_mrff_2nd_approx,
    },
    MethodInfo {
        method: Method::PptcModal,
        name: "pptc-modal",
        summary: "PPTC's trajectory through the modal scheme",
        finite_preactuation: false,
        multirate: false,
        constrained: false,
        settings: &[Setting::ModalMode],
        delay: DelayPolicy::WholeSamples,
        design: design_pptc_modal,
    },
];

/// The names of the methods of [`METHODS`] for which `pred` holds, comma-separated, in the
/// table's order (for help texts and messages).
pub fn method_names(pred: impl Fn(&MethodInfo) -> bool) -> String {
    METHODS
        .iter()
        .filter(|i| pred(i))
        .map(|i| i.name)
        .collect::<Vec<_>>()
        .join(", ")
}

fn design_fb_only(p: &Problem) -> Result<Feedforward, FfError> {
    zero_feedforward(p)
}
fn design_npzi(p: &Problem) -> Result<Feedforward, FfError> {
    single_rate::design(Method::Npzi, p)
}
fn design_zmetc(p: &Problem) -> Result<Feedforward, FfError> {
    single_rate::design(Method::Zmetc, p)
}
fn design_zpetc(p: &Problem) -> Result<Feedforward, FfError> {
    single_rate::design(Method::Zpetc, p)
}
fn design_tsa(p: &Problem) -> Result<Feedforward, FfError> {
    single_rate::design(Method::Tsa, p)
}
fn design_cpmi(p: &Problem) -> Result<Feedforward, FfError> {
    cpmi::design(Method::Cpmi, p, 0.0)
}
fn design_cpmi_truncated(p: &Problem) -> Result<Feedforward, FfError> {
    cpmi::design(Method::CpmiTruncated, &p.with_finite_preactuation(), 0.0)
}
fn design_ptc(p: &Problem) -> Result<Feedforward, FfError> {
    pptc::design(p, pptc::Kind::Plain)
}
fn design_pptc(p: &Problem) -> Result<Feedforward, FfError> {
    pptc::design(p, pptc::Kind::Infinite)
}
fn design_pptc_truncated(p: &Problem) -> Result<Feedforward, FfError> {
    pptc::design(p, pptc::Kind::Truncated)
}
fn design_mrff_ccf(p: &Problem) -> Result<Feedforward, FfError> {
    pptc::design(p, pptc::Kind::CcfOnly)
}
fn design_mrff_modal(p: &Problem) -> Result<Feedforward, FfError> {
    modal::design(p, Method::MrffModal)
}
fn design_mrff_2nd_approx(p: &Problem) -> Result<Feedforward, FfError> {
    modal::design(p, Method::Mrff2ndApprox)
}
fn design_pptc_modal(p: &Problem) -> Result<Feedforward, FfError> {
    modal::design(p, Method::PptcModal)
}

/// Settings of single methods (the table's `settings` say which method reads which).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MethodSettings {
    /// FPPTC's redundancy `n_r` (3.10), the polynomial's degree above `2n - 1`.
    pub fpptc_redundancy: usize,
    /// The mode of the modal form the modal schemes make exact (0: the slowest).
    pub modal_mode: usize,
}

impl Default for MethodSettings {
    fn default() -> Self {
        Self {
            fpptc_redundancy: fpptc::DEFAULT_REDUNDANCY,
            modal_mode: 0,
        }
    }
}

impl Method {
    /// Every method, in the order of [`METHODS`].
    pub const ALL: [Method; METHODS.len()] = {
        let mut all = [Method::FbOnly; METHODS.len()];
        let mut i = 0;
        while i < METHODS.len() {
            all[i] = METHODS[i].method;
            i += 1;
        }
        all
    };

    /// Its row of [`METHODS`].
    pub fn info(self) -> &'static MethodInfo {
        METHODS
            .iter()
            .find(|i| i.method == self)
            .expect("every method has a row in METHODS")
    }

    /// The CLI name.
    pub fn name(self) -> &'static str {
        self.info().name
    }

    /// Parses a CLI name.
    pub fn parse(s: &str) -> Result<Method, FfError> {
        let s = s.trim().to_ascii_lowercase();
        if s.is_empty() {
            return Err(SettingError::new(
                "method",
                text("no method given: ")
                    + key("method")
                    + format!(" is one of {}", METHODS.map(|i| i.name).join(", ")),
            )
            .into());
        }
        METHODS
            .iter()
            .find(|i| i.name == s)
            .map(|i| i.method)
            .ok_or_else(|| FfError::UnknownMethod(s, METHODS.map(|i| i.name).join(", ")))
    }

    /// Whether the method works with a finite preactuation budget (`--preactuation`, default
    /// 2.4 τ as in Table 3.1).
    pub fn finite_preactuation(self) -> bool {
        self.info().finite_preactuation
    }

    /// Whether the feedback acts on `r - y` (no nominal output to compare with).
    pub fn feedback_on_reference(self) -> bool {
        self == Method::FbOnly
    }
}

/// A feedforward design problem.
#[derive(Debug, Clone)]
pub struct Problem<'a> {
    /// The plant.
    pub plant: &'a Plant,
    /// The reference.
    pub reference: &'a PiecewisePolynomial,
    /// Sampling period `T_u` \[s\].
    pub ts: f64,
    /// Preactuation \[s\]: `None` for each method's default (PPTC: long enough that the
    /// truncation stays below 1e-12 of the move).
    pub preactuation: Option<f64>,
    /// The last time \[s\] the feedforward table covers.
    pub t_stop: f64,
    /// Bounds for the constrained regenerations (mintime, optmrff).
    pub constraints: optimal::Constraints,
    /// Objective of the constrained regenerations.
    pub objective: optimal::Objective,
    /// Settings of single methods.
    pub settings: MethodSettings,
    /// Samples per frame of the multirate methods (PPTC, FPPTC and the constrained
    /// regenerations built on PPTC): `None` for the automatic choice (the plant's order `n`
    /// where that lift is exact, else the smallest well-conditioned `N > n`, see
    /// [`pptc`]); at least `n`.
    pub frame_samples: Option<usize>,
    /// The most samples (and intersample points) a design or a simulation may store:
    /// anything larger is refused before it allocates ([`FfError::TooLarge`]).
    pub sample_budget: usize,
}

/// Refuses a sampling period `ts` that the plant's time scales or the move cannot take, with
/// one message naming the bound and each reason that binds:
/// - the move (the reference from its start to its end) must hold a sample: `Ts` no longer
///   than its duration (a period beyond it samples a step, and the multirate methods' frames,
///   each `n` samples, would not meet the motion at all);
/// - every root with a positive real part `σ` (unstable zeros, unstable poles) must map to a
///   finite `e^{σT}` ([`crate::lti::MAX_EXPONENT`], the bound the sampled model itself
///   checks in [`crate::lti::check_period`]): beyond it the sampled model is not a number
///   (the stable inverse's recursions then do not terminate).
///
/// Checked once, by [`Problem::new`], before anything is sized or designed by `ts`.
pub(crate) fn check_sampling_period(
    plant: &Plant,
    reference: &PiecewisePolynomial,
    ts: f64,
) -> Result<(), FfError> {
    let mut bound = f64::INFINITY;
    let mut reasons = Vec::new();
    let duration = reference.end() - reference.start();
    if duration > 0.0 && ts > duration {
        bound = bound.min(duration);
        reasons.push(format!(
            "the move lasts {} s, and a longer period has no sample within the motion",
            crate::fmt::seconds(duration)
        ));
    }
    let zpk = plant.zpk();
    let unstable = |roots, what| crate::lti::fastest_unstable(roots).map(|s| (s, what));
    let fastest = [unstable(zpk.zeros(), "zero"), unstable(zpk.poles(), "pole")]
        .into_iter()
        .flatten()
        .max_by(|a, b| a.0.total_cmp(&b.0));
    if let Some((sigma, what)) = fastest {
        let limit = crate::lti::MAX_EXPONENT / sigma;
        if ts > limit {
            bound = bound.min(limit);
            reasons.push(format!(
                "the unstable {what} at s = {} rad/s maps to e^(s Ts), which leaves double precision beyond {} s",
                crate::fmt::significant(sigma, 6),
                crate::fmt::significant(limit, 4)
            ));
        }
    }
    if reasons.is_empty() {
        return Ok(());
    }
    Err(SettingError::new(
        "ts",
        text("the sampling period ")
            + key("ts")
            + format!(
                " = {} s is too long for this plant and move: it must be at most {} s ({})",
                crate::fmt::seconds(ts),
                crate::fmt::seconds(bound),
                reasons.join("; ")
            ),
    )
    .into())
}

/// The default [`Problem::sample_budget`]: 5e7 points (400 MB of one `f64` table).
pub const DEFAULT_SAMPLE_BUDGET: usize = 50_000_000;

/// The default finite preactuation in units of τ (Table 3.1: `t_pa = -2.4 τ`).
pub const DEFAULT_PREACTUATION_TAUS: f64 = 2.4;

/// The relative truncation level of the default PPTC preactuation.
pub const DEFAULT_TRUNCATION: f64 = 1e-12;

impl<'a> Problem<'a> {
    /// A problem with the default window: the motion plus four times its duration, or the time
    /// the postactuation of stable zeros needs to settle to 1e-12, whichever is longer.
    pub fn new(
        plant: &'a Plant,
        reference: &'a PiecewisePolynomial,
        ts: f64,
        preactuation: Option<f64>,
    ) -> Result<Self, FfError> {
        let ts = crate::lti::Discrete::new(ts)?.period();
        check_sampling_period(plant, reference, ts)?;
        if let Some(p) = preactuation.filter(|p| !(p.is_finite() && *p >= 0.0)) {
            return Err(FfError::InvalidArgument(format!(
                "preactuation must be a non-negative number of seconds, got {p}"
            )));
        }
        let duration = reference.end() - reference.start();
        let mut post = 4.0 * duration;
        let num = plant.tf().num();
        if num.coeff(0) != 0.0 {
            let inv = StableInverse::new(plant.tf(), 1)?;
            if let Some(rate) = inv.postactuation_rate() {
                post = post.max(1.2 * (1.0 / DEFAULT_TRUNCATION).ln() / rate);
            }
        }
        Ok(Problem {
            plant,
            reference,
            ts,
            preactuation,
            t_stop: reference.end() + post,
            constraints: optimal::Constraints::default(),
            objective: optimal::Objective::default(),
            settings: MethodSettings::default(),
            frame_samples: None,
            sample_budget: DEFAULT_SAMPLE_BUDGET,
        })
    }

    /// The problem as `method` takes it in a comparison: the finite-preactuation methods
    /// ([`Method::finite_preactuation`]) share `budget` (`None`: 2.4 τ), every other method
    /// takes its own default preactuation.
    pub fn for_method(&self, method: Method, budget: Option<f64>) -> Problem<'a> {
        Problem {
            preactuation: if method.finite_preactuation() {
                budget
            } else {
                None
            },
            ..self.clone()
        }
    }

    /// The plant's transfer function.
    pub fn tf(&self) -> &Tf<Continuous> {
        self.plant.tf()
    }

    /// Refuses to store `points` values (samples or intersample points) of `what` beyond the
    /// budget, naming the count and the memory (8 bytes a point) it would need.
    pub fn check_budget(
        &self,
        what: impl Into<crate::setting::Message>,
        points: f64,
    ) -> Result<(), FfError> {
        if !(points.is_finite() && points <= self.sample_budget as f64) {
            return Err(FfError::TooLarge {
                what: what.into(),
                points,
                budget: self.sample_budget,
            });
        }
        Ok(())
    }

    /// Refuses a plant whose input delay, in samples, and the feedforward table together
    /// exceed [`Problem::sample_budget`] ([`FfError::DelayBeyondBudget`]): a design advances its
    /// table by the delay's whole samples, which the table and the simulation's trace then
    /// hold. Checked by [`design`] before anything is sized by the delay.
    pub fn check_delay(&self) -> Result<(), FfError> {
        let delay = self.plant.delay();
        if delay == 0.0 {
            return Ok(());
        }
        let samples = delay / self.ts;
        let table = self.table_samples();
        // a NaN count (it cannot be: delay and ts are checked) is refused too
        let fits = samples + table <= self.sample_budget as f64;
        if !fits {
            return Err(FfError::DelayBeyondBudget {
                delay,
                ts: self.ts,
                samples,
                table,
                budget: self.sample_budget,
            });
        }
        Ok(())
    }

    /// The number of samples of the feedforward table from `-preactuation` (as given, or 0)
    /// to the end of the window.
    pub fn table_samples(&self) -> f64 {
        (self.t_stop + self.preactuation.unwrap_or(0.0)) / self.ts
    }

    /// The size of the move, the scale of output errors: the larger of `|r_end|` and the
    /// reference's peak.
    pub fn move_height(&self) -> f64 {
        self.reference
            .final_value()
            .abs()
            .max(self.reference.peak_abs())
    }

    /// Sample index of `t` rounded up.
    pub fn sample_ceil(&self, t: f64) -> i64 {
        (t / self.ts - 1e-9).ceil() as i64
    }

    /// The time constant `τ = 1/σ` of the dominant (slowest) unstable zero, `σ = min Re ζ`.
    pub fn dominant_time_constant(&self) -> Option<f64> {
        self.plant
            .zpk()
            .zeros()
            .iter()
            .filter(|z| z.re > 0.0)
            .map(|z| 1.0 / z.re)
            .max_by(|a, b| a.total_cmp(b))
    }

    /// The preactuation budget of the finite-preactuation methods: `--preactuation`, or
    /// `2.4 τ` (Table 3.1), or four frames without unstable zeros.
    pub fn finite_preactuation(&self) -> f64 {
        self.preactuation
            .unwrap_or_else(|| match self.dominant_time_constant() {
                Some(tau) => DEFAULT_PREACTUATION_TAUS * tau,
                None => 4.0 * self.plant.order() as f64 * self.ts,
            })
    }

    /// The finite preactuation budget rounded to the nearest whole number of frames
    /// `T_r = n T_u`: every finite-preactuation method uses exactly this time, so that their
    /// comparison is fair.
    pub fn finite_preactuation_frames(&self) -> usize {
        self.finite_preactuation_frames_of(self.plant.order())
    }

    /// This problem with the preactuation set to the finite budget in whole frames of `n`
    /// samples ([`Problem::finite_preactuation_frames`]): the single-rate finite-preactuation
    /// methods (CPMI truncated) take exactly the time the multirate ones do.
    pub fn with_finite_preactuation(&self) -> Problem<'a> {
        Problem {
            preactuation: Some(
                self.finite_preactuation_frames() as f64 * self.plant.order() as f64 * self.ts,
            ),
            ..self.clone()
        }
    }

    /// The finite preactuation budget rounded to whole frames of `frame` samples.
    pub fn finite_preactuation_frames_of(&self, frame: usize) -> usize {
        let tr = frame as f64 * self.ts;
        (self.finite_preactuation() / tr).round().max(0.0) as usize
    }

    /// The steady-state input holding the final value: `r_end · A(0)/B(0)` (0 with integrators).
    pub fn final_input(&self) -> f64 {
        let tf = self.tf();
        self.reference.final_value() * tf.den().coeff(0) / tf.num().coeff(0)
    }
}

/// A designed feedforward: built by [`Feedforward::new`], which checks the table (finite,
/// lengths, whole frames), and read through its accessors, so that a caller cannot break those
/// invariants (the fields are the crate's).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Feedforward {
    /// The method.
    pub(crate) method: Method,
    /// Sampling period.
    pub(crate) ts: f64,
    /// Index of the first sample: `u[0]` acts on `[k0 T, (k0+1) T)`.
    pub(crate) k0: i64,
    /// Inputs.
    pub(crate) u: Vec<f64>,
    /// The input held after the table.
    pub(crate) u_final: f64,
    /// Nominal output of the design model at the same samples.
    pub(crate) y_nominal: Vec<f64>,
    /// Samples per frame (1 for single-rate methods).
    pub(crate) frame_samples: usize,
    /// Preactuation before `t = 0` \[s\] (positive).
    pub(crate) preactuation_time: f64,
    /// Preview of the reference \[samples\] beyond what preactuation implies.
    pub(crate) preview_samples: usize,
    /// Condition number of the CCF lifted input matrix, where a lifted model is used.
    pub(crate) lifted_condition_number: Option<f64>,
    /// Condition number of the matrix actually factorized (balanced coordinates).
    pub(crate) lifted_condition_number_balanced: Option<f64>,
    /// Shift of the CPMI input \[s\] (cpmi-shifted).
    pub(crate) shift: Option<f64>,
    /// Remarks on the design (defaults taken, truncation).
    pub(crate) notes: Vec<String>,
    /// Where the table was read from, for a table run as it is (`simulate --ff`, `export
    /// --ff`): the run is then labelled [`TABLE_LABEL`], not by `method`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(crate) table: Option<String>,
}

/// The label of a feedforward table run as it is ([`Feedforward::label`]).
pub const TABLE_LABEL: &str = "table";

/// What a design reports beside its input table ([`Feedforward::new`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Diagnostics {
    /// Samples per frame (1 for single-rate methods).
    pub frame_samples: usize,
    /// Preactuation before `t = 0` \[s\] (positive).
    pub preactuation_time: f64,
    /// Preview of the reference \[samples\] beyond what preactuation implies.
    pub preview_samples: usize,
    /// Condition number of the CCF lifted input matrix, where a lifted model is used.
    pub lifted_condition_number: Option<f64>,
    /// Condition number of the matrix actually factorized (balanced coordinates).
    pub lifted_condition_number_balanced: Option<f64>,
    /// Shift of the CPMI input \[s\] (cpmi-shifted).
    pub shift: Option<f64>,
    /// Remarks on the design (defaults taken, truncation).
    pub notes: Vec<String>,
}

impl Diagnostics {
    /// A single-rate design's: frames of one sample, `preactuation_time` and `preview_samples`
    /// as given, no lift, no notes.
    pub fn single_rate(preactuation_time: f64, preview_samples: usize) -> Self {
        Self::frames(1, preactuation_time, preview_samples)
    }

    /// A multirate design's on frames of `frame_samples` samples (no condition numbers yet).
    pub fn frames(frame_samples: usize, preactuation_time: f64, preview_samples: usize) -> Self {
        Self {
            frame_samples,
            preactuation_time,
            preview_samples,
            lifted_condition_number: None,
            lifted_condition_number_balanced: None,
            shift: None,
            notes: Vec::new(),
        }
    }

    /// The same with `notes`.
    pub fn with_notes(mut self, notes: Vec<String>) -> Self {
        self.notes = notes;
        self
    }
}

impl Feedforward {
    // accessors: the fields are the crate's, so that the table's invariants hold

    /// The method.
    pub fn method(&self) -> Method {
        self.method
    }

    /// What the run is called: the method's name, or [`TABLE_LABEL`] for a table read from a
    /// file ([`Feedforward::table_source`]).
    pub fn label(&self) -> &'static str {
        if self.table.is_some() {
            TABLE_LABEL
        } else {
            self.method.name()
        }
    }

    /// The file a table run as it is was read from.
    pub fn table_source(&self) -> Option<&str> {
        self.table.as_deref()
    }

    /// The same feedforward marked as a table read from `source` (labelled [`TABLE_LABEL`]).
    pub fn as_table(mut self, source: impl Into<String>) -> Self {
        self.table = Some(source.into());
        self
    }

    /// The sampling period \\[s\\].
    pub fn ts(&self) -> f64 {
        self.ts
    }

    /// The index of the first sample: `u()[0]` acts on `[k0 T, (k0+1) T)`.
    pub fn k0(&self) -> i64 {
        self.k0
    }

    /// The input held after the table.
    pub fn u_final(&self) -> f64 {
        self.u_final
    }

    /// Samples per frame (1 for single-rate methods).
    pub fn frame_samples(&self) -> usize {
        self.frame_samples
    }

    /// Preactuation before `t = 0` \\[s\\] (positive).
    pub fn preactuation_time(&self) -> f64 {
        self.preactuation_time
    }

    /// Preview of the reference \\[samples\\] beyond what preactuation implies.
    pub fn preview_samples(&self) -> usize {
        self.preview_samples
    }

    /// Condition number of the CCF lifted input matrix, where a lifted model is used.
    pub fn lifted_condition_number(&self) -> Option<f64> {
        self.lifted_condition_number
    }

    /// Condition number of the matrix actually factorized (balanced coordinates).
    pub fn lifted_condition_number_balanced(&self) -> Option<f64> {
        self.lifted_condition_number_balanced
    }

    /// Shift of the CPMI input \\[s\\] (cpmi-shifted).
    pub fn shift(&self) -> Option<f64> {
        self.shift
    }

    /// The inputs, one a sample from `k0()`.
    pub fn u(&self) -> &[f64] {
        &self.u
    }

    /// The design model's output at the same samples.
    pub fn y_nominal(&self) -> &[f64] {
        &self.y_nominal
    }

    /// Remarks on the design (defaults taken, truncation).
    pub fn notes(&self) -> &[String] {
        &self.notes
    }

    /// The input table, by value.
    pub fn into_u(self) -> Vec<f64> {
        self.u
    }

    /// A design's result: the input table `u` from sample `k0` on (then `u_final`), the design
    /// model's nominal output at the same samples, and its diagnostics. Every design goes through
    /// here, which checks what the simulator and the runtime rely on: a table of at least one
    /// sample, finite inputs and outputs of the same length, frames of at least one sample. A
    /// violation is an internal failure of the method ([`FfError::Internal`]), not a verdict.
    pub fn new(
        method: Method,
        ts: f64,
        k0: i64,
        u: Vec<f64>,
        u_final: f64,
        y_nominal: Vec<f64>,
        diagnostics: Diagnostics,
    ) -> Result<Self, FfError> {
        let bad = |what: String| FfError::Internal(format!("{}: {what}", method.name()));
        if u.is_empty() {
            return Err(bad("the design gave an empty input table".into()));
        }
        if y_nominal.len() != u.len() {
            return Err(bad(format!(
                "{} nominal outputs for {} inputs",
                y_nominal.len(),
                u.len()
            )));
        }
        if let Some(i) = crate::linalg::first_non_finite(&u) {
            return Err(bad(format!(
                "the input is not finite at sample {} (t = {:.6e} s)",
                k0 + i as i64,
                (k0 + i as i64) as f64 * ts
            )));
        }
        if !u_final.is_finite() {
            return Err(bad(format!("the final input {u_final} is not finite")));
        }
        if diagnostics.frame_samples == 0 {
            return Err(bad("frames of zero samples".into()));
        }
        let Diagnostics {
            frame_samples,
            preactuation_time,
            preview_samples,
            lifted_condition_number,
            lifted_condition_number_balanced,
            shift,
            notes,
        } = diagnostics;
        Ok(Self {
            method,
            ts,
            k0,
            u,
            u_final,
            y_nominal,
            frame_samples,
            preactuation_time,
            preview_samples,
            lifted_condition_number,
            lifted_condition_number_balanced,
            shift,
            notes,
            table: None,
        })
    }

    /// Time of table entry `i`.
    pub fn time(&self, i: usize) -> f64 {
        (self.k0 + i as i64) as f64 * self.ts
    }

    /// The input at sample index `k` (0 before the table, `u_final` after).
    pub fn input_at(&self, k: i64) -> f64 {
        if k < self.k0 {
            0.0
        } else {
            self.u
                .get((k - self.k0) as usize)
                .copied()
                .unwrap_or(self.u_final)
        }
    }
}

/// The largest frame error of the full output, relative to the move, that `pptc-modal` accepts
/// before refusing with [`FfError::InexactModalFrames`].
pub const MODAL_FRAME_TOLERANCE: f64 = 1e-8;

/// Designs the feedforward of `method` for `problem`. The table's length, and with it the
/// plant's input delay in samples ([`Problem::check_delay`]), are checked against
/// [`Problem::sample_budget`] first.
pub fn design(method: Method, problem: &Problem) -> Result<Feedforward, FfError> {
    problem.check_budget(
        format!("the {} feedforward table", method.name()),
        problem.table_samples(),
    )?;
    problem.check_delay()?;
    let delay = problem.plant.delay();
    if delay == 0.0 {
        return design_delay_free(method, problem);
    }
    let (_, theta) = crate::lti::sim::split_delay(delay, problem.ts);
    if theta == 0.0 {
        return design_delayed(method, problem);
    }
    // a fractional delay: as the method's row says
    match method.info().delay {
        DelayPolicy::Lifted => design_delayed(method, problem),
        DelayPolicy::OwnDelay => design_delay_free(method, problem),
        DelayPolicy::SampledEarly => {
            let p = if method.finite_preactuation() {
                problem.with_finite_preactuation()
            } else {
                problem.clone()
            };
            let mut ff = cpmi::design(method, &p, delay)?;
            ff.notes.push(format!(
                "the continuous inverse sampled {delay:e} s early, the plant's input delay"
            ));
            Ok(ff)
        }
        DelayPolicy::WholeSamples => Err(FfError::FractionalDelay {
            method: method.name(),
            delay,
            samples: delay / problem.ts,
            ts: problem.ts,
            accepted: method_names(|i| i.delay != DelayPolicy::WholeSamples),
        }),
    }
}

/// A plant behind an input delay `d T + θ` (`0 ≤ θ < T`): the method designs on the plant
/// behind the fraction `θ` alone (the delay-free plant where `θ = 0`; the PPTC family lifts
/// the delayed frames, [`LiftedPlant::with_delay`]), and its input table is advanced by `d`
/// samples (the final input held `d` samples longer), so that the plant, which sees the input
/// `d` samples late, gets exactly that design's input and gives its output at the same
/// samples. The nominal output is that design's at the same samples (rest for the `d`
/// samples the table now starts earlier).
fn design_delayed(method: Method, problem: &Problem) -> Result<Feedforward, FfError> {
    let (d, theta) = crate::lti::sim::split_delay(problem.plant.delay(), problem.ts);
    let free = problem
        .plant
        .clone()
        .with_delay(theta)
        .map_err(|e| FfError::Internal(e.to_string()))?;
    let p = Problem {
        plant: &free,
        ..problem.clone()
    };
    let mut ff = design_delay_free(method, &p)?;
    if d == 0 || method == Method::FbOnly {
        return Ok(ff);
    }
    ff.u.extend(std::iter::repeat_n(ff.u_final, d));
    let mut y = vec![0.0; d];
    y.extend_from_slice(&ff.y_nominal);
    ff.y_nominal = y;
    ff.k0 -= d as i64;
    ff.preactuation_time += d as f64 * ff.ts;
    ff.notes.push(if theta > 0.0 {
        format!(
            "designed on the plant behind the delay's fraction of a sample, {theta:e} s; the input advanced by its whole samples, {d}"
        )
    } else {
        format!("designed on the delay-free plant; the input advanced by the delay, {d} samples")
    });
    Ok(ff)
}

/// The fractional input delay `0 ≤ θ < T` the frame lifts take ([`LiftedPlant::with_delay`]):
/// the plant's delay, which [`design_delayed`] has reduced to less than a sample.
pub(crate) fn frame_delay(p: &Problem) -> Result<f64, FfError> {
    let delay = p.plant.delay();
    if delay == 0.0 {
        return Ok(0.0);
    }
    match crate::lti::sim::split_delay(delay, p.ts) {
        (0, theta) => Ok(theta),
        (d, _) => Err(FfError::Internal(format!(
            "a frame lift was asked for a delay of {d} whole samples, which the design advances"
        ))),
    }
}

fn design_delay_free(method: Method, problem: &Problem) -> Result<Feedforward, FfError> {
    (method.info().design)(problem)
}

fn zero_feedforward(p: &Problem) -> Result<Feedforward, FfError> {
    let len = p.sample_ceil(p.t_stop).max(1) as usize;
    Feedforward::new(
        Method::FbOnly,
        p.ts,
        0,
        vec![0.0; len],
        0.0,
        vec![0.0; len],
        Diagnostics::single_rate(0.0, 0)
            .with_notes(vec!["no feedforward: the feedback acts on r - y".into()]),
    )
}

/// The design-side discrete model (the plant's realization, [`Plant::realization`], under the
/// ZOH) and its nominal output from rest.
pub(crate) fn nominal_output(plant: &Plant, ts: f64, u: &[f64]) -> Result<Vec<f64>, FfError> {
    if plant.delay() > 0.0 {
        let sim =
            crate::lti::ZohSimulator::with_delay(&plant.realization()?, ts, 1, plant.delay())?;
        return Ok(sim.simulate(u, None)?.samples);
    }
    let d = plant.realization()?.c2d_zoh(ts)?;
    let mut x = nalgebra::DVector::zeros(d.order());
    let mut y = Vec::with_capacity(u.len());
    for &uk in u {
        y.push((d.c() * &x)[0] + d.d() * uk);
        x = d.a() * &x + d.b() * uk;
    }
    Ok(y)
}

#[cfg(test)]
mod registry_tests;
