//! The errors of feedforward design ([`FfError`]) and the texts of their messages: the lowest
//! file of `ff`, which every other one uses and which uses none of them.

use crate::lti::LtiError;
use crate::setting::{Message, SettingError, key};
use crate::traj::TrajError;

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
    /// sample budget (`Problem::check_delay`).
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
        /// (`Problem::table_samples`).
        table: f64,
        /// The budget (`Problem::sample_budget`).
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
        /// The methods that take a fractional delay (`DelayPolicy`).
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

/// The largest frame error of the full output, relative to the move, that `pptc-modal` accepts
/// before refusing with [`FfError::InexactModalFrames`].
pub const MODAL_FRAME_TOLERANCE: f64 = 1e-8;
