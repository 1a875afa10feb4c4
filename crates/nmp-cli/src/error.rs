//! CLI errors and exit codes: 0 ok, 2 bad input (including unwritable output paths), 1 internal
//! failure.

use std::fmt;

/// A failure of a command.
#[derive(Debug)]
pub enum CliError {
    /// The user's input was wrong: exit code 2.
    Input(String),
    /// Something failed that should not have: exit code 1.
    Internal(String),
}

impl CliError {
    /// A bad-input error.
    pub fn input(msg: impl Into<String>) -> Self {
        CliError::Input(msg.into())
    }
    /// The exit code.
    pub fn code(&self) -> i32 {
        match self {
            CliError::Input(_) => 2,
            CliError::Internal(_) => 1,
        }
    }
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CliError::Input(m) => write!(f, "{m}"),
            CliError::Internal(m) => write!(f, "internal error: {m}"),
        }
    }
}

/// The one place the library's errors become exit codes: an internal failure (a numerical
/// method that stopped without an answer) exits 1 with what happened, everything else is a
/// verdict on the input and exits 2.
impl From<nmp::Error> for CliError {
    fn from(e: nmp::Error) -> Self {
        match e {
            nmp::Error::Ff(nmp::ff::FfError::Internal(m))
            | nmp::Error::Ident(nmp::ident::IdentError::Internal(m))
            | nmp::Error::Control(nmp::control::ControlError::Internal(m)) => CliError::Internal(m),
            other => CliError::Input(other.with_settings_as(flag)),
        }
    }
}

/// A library setting as the CLI's flag: `max_samples` is `--max-samples`; the settings whose
/// flag is named otherwise are listed.
pub fn flag(setting: &str) -> String {
    match setting {
        "error_filter_hz" => "--error-filter".into(),
        "feedback" => "--no-feedback".into(),
        s => format!("--{}", s.replace('_', "-")),
    }
}

macro_rules! via_library_error {
    ($($t:ty),*) => {$(
        impl From<$t> for CliError {
            fn from(e: $t) -> Self {
                CliError::from(nmp::Error::from(e))
            }
        }
    )*};
}

via_library_error!(
    nmp::LtiError,
    nmp::PlantError,
    nmp::ff::FfError,
    nmp::traj::TrajError,
    nmp::control::ControlError,
    nmp::delay::DelayError,
    nmp::ident::IdentError
);

/// Result of a command.
pub type CliResult<T = ()> = Result<T, CliError>;
