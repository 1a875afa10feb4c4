//! The errors of measured data and of identification.

/// Errors of measured data and of identification.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IdentError {
    /// The data file cannot be read or parsed.
    #[error("{0}")]
    Data(String),
    /// A setting is out of range.
    #[error("{0}")]
    InvalidArgument(String),
    /// A setting of the request out of range, named as a key ([`crate::setting`]).
    #[error(transparent)]
    Setting(#[from] crate::setting::SettingError),
    /// A fit failed numerically (not a verdict on the data).
    #[error("{0}")]
    Internal(String),
}

/// An [`IdentError::Data`] with the message `m`.
pub(super) fn data_err(m: impl Into<String>) -> IdentError {
    IdentError::Data(m.into())
}
