//! The daemon's one error type: everything a request can get wrong, in the domain's
//! words. The API maps each variant onto one gRPC code.

use std::fmt;

use ckcm_control::FieldError;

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
    /// A name that must be new is taken (a tuning's preset).
    #[error("{0}")]
    AlreadyExists(String),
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
        let message = DaemonError::not_found("run", &long).to_string();
        assert_eq!(message, format!("run `{}…` not found", "r".repeat(128)));
    }
}
