//! The errors of building an estimator and of restoring one from its journal.

/// A configuration the estimator cannot run with; names the key.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OrientationError {
    #[error("orientation estimator: key `{key}`: {message}")]
    Invalid { key: &'static str, message: String },
}

/// A journaled record the estimator cannot take.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RestoreError {
    #[error("frequency index {index} is not below the {frequencies} configured frequencies")]
    Frequency { index: usize, frequencies: usize },
    #[error("lag {lag_updates} updates is not in the configured lag grid")]
    Lag { lag_updates: i64 },
    #[error("the record's position or bearing is not finite")]
    NonFinite,
    #[error("a {record} record in the journal of the {method} method")]
    OtherMethod {
        record: &'static str,
        method: &'static str,
    },
}
