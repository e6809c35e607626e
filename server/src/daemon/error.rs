//! The daemon's one error type: everything a request can get wrong, in the domain's
//! words. The API maps each variant onto one gRPC code.

use std::fmt;

use ckcm_control::FieldErrors;

use super::ids::Id;

/// The most characters of one client-given value (an id, a name) a message quotes.
pub const MAX_ECHO_CHARS: usize = 128;

/// Client-given `text` as a message quotes it: whole up to [`MAX_ECHO_CHARS`]
/// characters; longer, its first ones and `…`, so that no message grows with a request.
pub fn echo(text: &str) -> Echo<'_> {
    Echo(text)
}

/// See [`echo`].
#[derive(Clone, Copy, Debug)]
pub struct Echo<'a>(&'a str);

impl fmt::Display for Echo<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.0.char_indices().nth(MAX_ECHO_CHARS) {
            None => f.write_str(self.0),
            Some((cut, _)) => write!(f, "{}…", &self.0[..cut]),
        }
    }
}

/// Everything a request can get wrong, mapped one to one onto gRPC codes.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DaemonError {
    /// A field breaks a rule; the message names the field and the rule.
    #[error("{0}")]
    InvalidArgument(String),
    /// No such id.
    #[error("{kind} `{}` not found", echo(.id))]
    NotFound {
        /// The id's kind ([`Id::KIND`]): rig, controller, run, lease, sweep, tuning, preset.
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
    /// A name that must be new is taken (a tuning's preset).
    #[error("{0}")]
    AlreadyExists(String),
    /// The daemon is shutting down.
    #[error("{0}")]
    Unavailable(String),
    /// Something failed on the daemon's side.
    #[error("{0}")]
    Internal(String),
    /// A stored file (a recording, a preset) is damaged: it cannot be read as what it
    /// should be. The message names the file and what is wrong.
    #[error("{0}")]
    DataLoss(String),
}

impl DaemonError {
    /// NOT_FOUND: there is no id `id` of the kind `I` names (`rig`, `run`, …).
    pub fn not_found<I: Id>(id: &str) -> Self {
        DaemonError::NotFound {
            kind: I::KIND,
            id: id.to_owned(),
        }
    }

    /// A failed write of `what` (a file the daemon stores): RESOURCE_EXHAUSTED when the
    /// disk or the quota is full, INTERNAL otherwise; the message names `what` and the
    /// cause.
    pub fn storage(what: &str, e: &std::io::Error) -> Self {
        use std::io::ErrorKind;
        let message = format!("cannot write {what}: {e}");
        match e.kind() {
            ErrorKind::StorageFull | ErrorKind::QuotaExceeded | ErrorKind::FileTooLarge => {
                DaemonError::ResourceExhausted(format!("{message}; free some space"))
            }
            _ => DaemonError::Internal(message),
        }
    }
}

/// INVALID_ARGUMENT naming each field and its rule (`key: rule; …`); a caller that knows
/// where the checked value sits prefixes first (`errors.at("spec")`).
impl From<FieldErrors> for DaemonError {
    fn from(e: FieldErrors) -> Self {
        DaemonError::InvalidArgument(e.to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_quote_at_most_128_characters_of_client_text() {
        assert_eq!(echo("run-404").to_string(), "run-404");
        let exact = "é".repeat(MAX_ECHO_CHARS);
        assert_eq!(echo(&exact).to_string(), exact);
        let long = "r".repeat(10_240);
        assert_eq!(
            echo(&long).to_string(),
            format!("{}…", "r".repeat(MAX_ECHO_CHARS))
        );
        let message = DaemonError::not_found::<crate::daemon::RunId>(&long).to_string();
        assert_eq!(message, format!("run `{}…` not found", "r".repeat(128)));
    }

    #[test]
    fn field_errors_are_invalid_argument_with_their_key_rule_message() {
        let mut e = FieldErrors::new("k1[0]", "must be finite and > 0, got 0");
        e.push("", "is required");
        assert_eq!(
            DaemonError::from(e.at("spec.controller")),
            DaemonError::InvalidArgument(
                "spec.controller.k1[0]: must be finite and > 0, got 0; spec.controller: is required"
                    .into()
            )
        );
    }

    #[test]
    fn a_full_disk_is_resource_exhausted_and_other_write_errors_internal() {
        let full = std::io::Error::from_raw_os_error(28); // ENOSPC
        match DaemonError::storage("preset `p`", &full) {
            DaemonError::ResourceExhausted(m) => {
                assert!(m.starts_with("cannot write preset `p`: "), "{m}")
            }
            other => panic!("expected RESOURCE_EXHAUSTED, got {other:?}"),
        }
        let quota = std::io::Error::from_raw_os_error(122); // EDQUOT
        assert!(matches!(
            DaemonError::storage("x", &quota),
            DaemonError::ResourceExhausted(_)
        ));
        let denied = std::io::Error::from_raw_os_error(13); // EACCES
        assert!(matches!(
            DaemonError::storage("x", &denied),
            DaemonError::Internal(_)
        ));
    }
}
