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

impl From<nmp::Error> for CliError {
    fn from(e: nmp::Error) -> Self {
        CliError::Input(e.to_string())
    }
}
impl From<nmp::LtiError> for CliError {
    fn from(e: nmp::LtiError) -> Self {
        CliError::Input(e.to_string())
    }
}
impl From<nmp::PlantError> for CliError {
    fn from(e: nmp::PlantError) -> Self {
        CliError::Input(e.to_string())
    }
}

/// Result of a command.
pub type CliResult<T = ()> = Result<T, CliError>;
