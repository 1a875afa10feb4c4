//! The methods: [`Method`], the table that describes each one ([`METHODS`]: its name, help
//! line, flags, settings and delay policy), the settings of single methods
//! ([`MethodSettings`]) and a method that does not apply ([`Skipped`]). Below the problem and
//! the designs, which name methods; the design functions themselves are dispatched from
//! `registry.rs`, above the method files.

use super::error::FfError;
use crate::setting::{SettingError, key, text};
use serde::Serialize;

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

/// What a method is and what it takes: the one table a method is added to (its name, its help
/// line, which shared settings it reads, how it takes a fractional input delay), beside its
/// design function ([`MethodInfo::design`], one arm of a `match` the compiler holds complete);
/// `ff::design`, the CLI's help, `compare`'s finite-preactuation budget and the refusals read
/// it, so no list of methods is written anywhere else.
/// A table of descriptors rather than a trait object per method: the methods share one
/// `Problem` and differ only in a few flags and settings, and a `const` table keeps the
/// order of Tables 2.2 and 3.1, the CLI's help and [`Method::ALL`] in one place. The design
/// functions are not in it: the table sits below the problem and the designs, which read the
/// methods' names and flags, and the designs' dispatch above them (`ff/registry.rs`).
#[derive(Debug, Clone, Copy)]
pub struct MethodInfo {
    /// The method.
    pub method: Method,
    /// Its name in the CLI, the JSON and the Python package.
    pub name: &'static str,
    /// One line: what it is, with the dissertation's equations.
    pub summary: &'static str,
    /// It takes the shared finite preactuation budget (`Problem::finite_preactuation`).
    pub finite_preactuation: bool,
    /// It lifts frames (`Problem::frame_samples`).
    pub multirate: bool,
    /// It takes the bounds and objective (`Problem::constraints`, `Problem::objective`).
    pub constrained: bool,
    /// The settings of [`MethodSettings`] it reads.
    pub settings: &'static [Setting],
    /// How it takes an input delay that is not a whole number of samples.
    pub delay: DelayPolicy,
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
    /// (the PPTC family, [`LiftedPlant::with_delay`](super::lifted::LiftedPlant::with_delay)).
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

/// FPPTC's default redundancy `n_r` of the polynomial (Fig. 3.13), [`MethodSettings`]'s
/// default (also `fpptc::DEFAULT_REDUNDANCY`).
pub const DEFAULT_REDUNDANCY: usize = 8;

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
            fpptc_redundancy: DEFAULT_REDUNDANCY,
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
