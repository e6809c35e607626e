//! The daemon's one error type: everything a request can get wrong, in the domain's
//! words. The API maps each variant onto one gRPC code.

use ckcm_control::FieldError;

/// Everything a request can get wrong, mapped one to one onto gRPC codes.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DaemonError {
    /// A field breaks a rule; the message names the field and the rule.
    #[error("{0}")]
    InvalidArgument(String),
    /// No such id.
    #[error("{kind} `{id}` not found")]
    NotFound {
        /// rig, controller, run or lease.
        kind: &'static str,
        /// The id asked for.
        id: String,
    },
    /// The request conflicts with the current state.
    #[error("{0}")]
    FailedPrecondition(String),
    /// A configured cap is reached.
    #[error("{0}")]
    ResourceExhausted(String),
    /// The daemon is shutting down.
    #[error("{0}")]
    Unavailable(String),
    /// Something failed on the daemon's side.
    #[error("{0}")]
    Internal(String),
}

impl DaemonError {
    /// NOT_FOUND: there is no `kind` (rig, controller, run, lease) with this `id`.
    pub fn not_found(kind: &'static str, id: &str) -> Self {
        DaemonError::NotFound {
            kind,
            id: id.to_owned(),
        }
    }

    /// INVALID_ARGUMENT from field errors, prefixing each field with `prefix`.
    pub fn fields(prefix: &str, errors: &[FieldError]) -> Self {
        DaemonError::InvalidArgument(
            errors
                .iter()
                .map(|e| format!("{prefix}{}: {}", e.field, e.rule))
                .collect::<Vec<_>>()
                .join("; "),
        )
    }
}
