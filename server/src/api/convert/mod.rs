//! Conversions between the `ckcm.v1` messages and the domain types. Requests are
//! destructured whole (a new proto field fails to compile until it is handled) and
//! validated once, with errors that name the request field as the client spelled it.
//!
//! A conversion names fields relative to the message it converts; the caller prefixes
//! its own field on the way up ([`AtField::at`]), so `p2` of the NFTSMC gains becomes
//! `spec.gains.syn_tde_nftsmc.p2` without any conversion knowing where it sits.

mod controller;
mod enums;
mod ids;
mod link;
mod run;
mod sample;
mod simulation;
mod sweep;
mod trajectory;
mod tuning;
mod views;

use std::fmt;

pub use controller::{ControllerSource, CreateController, UpdateController};
pub use ids::{id, optional_id};
pub use sample::{FieldMask, SubscribeArgs};

use crate::daemon::DaemonError;

/// Every rule a request breaks (at least one), each with the path of its field.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FieldError(Vec<Violation>);

/// One broken rule.
#[derive(Clone, Debug, PartialEq, Eq)]
struct Violation {
    field: String,
    rule: String,
}

impl FieldError {
    /// `rule` broken by `field` (empty: the message being converted itself).
    pub fn new(field: impl Into<String>, rule: impl Into<String>) -> Self {
        FieldError(vec![Violation {
            field: field.into(),
            rule: rule.into(),
        }])
    }

    /// Every (field, rule) of `violations`, or `Ok` when there is none.
    pub fn all(violations: impl IntoIterator<Item = (String, String)>) -> Result<(), Self> {
        let violations: Vec<Violation> = violations
            .into_iter()
            .map(|(field, rule)| Violation { field, rule })
            .collect();
        if violations.is_empty() {
            Ok(())
        } else {
            Err(FieldError(violations))
        }
    }

    /// The same rules, with each field a child of `parent`: `phi` at `preset_switching`
    /// is `preset_switching.phi`, `[1]` at `noise_std_n` is `noise_std_n[1]`, and the
    /// message itself (an empty field) is `parent`.
    pub fn at(mut self, parent: &str) -> Self {
        for v in &mut self.0 {
            v.field = if v.field.is_empty() {
                parent.to_owned()
            } else if v.field.starts_with('[') {
                format!("{parent}{}", v.field)
            } else {
                format!("{parent}.{}", v.field)
            };
        }
        self
    }
}

impl fmt::Display for FieldError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, v) in self.0.iter().enumerate() {
            if i > 0 {
                f.write_str("; ")?;
            }
            write!(f, "{}: {}", v.field, v.rule)?;
        }
        Ok(())
    }
}

impl std::error::Error for FieldError {}

impl From<FieldError> for DaemonError {
    fn from(e: FieldError) -> Self {
        DaemonError::InvalidArgument(e.to_string())
    }
}

impl From<FieldError> for tonic::Status {
    fn from(e: FieldError) -> Self {
        DaemonError::from(e).into()
    }
}

/// [`FieldError::at`] on a conversion's result.
pub trait AtField<T> {
    /// The error's fields as children of `parent`.
    fn at(self, parent: &str) -> Result<T, FieldError>;
}

impl<T> AtField<T> for Result<T, FieldError> {
    fn at(self, parent: &str) -> Result<T, FieldError> {
        self.map_err(|e| e.at(parent))
    }
}

/// A domain value from (part of) a request: `TryFrom` for the pairs where the orphan
/// rule forbids it, a type of `ckcm-control`, `ckcm-plant-sim` or `ckcm-engine` from
/// one of `ckcm-proto` (neither is this crate's). Errors name fields relative to `P`.
pub trait FromProto<P>: Sized {
    /// The domain value, validated.
    fn from_proto(message: P) -> Result<Self, FieldError>;
}

/// The proto form of a domain value: `From` for the pairs where the orphan rule forbids
/// it (see [`FromProto`]).
pub trait ToProto {
    /// The proto message or enum.
    type Proto;
    /// The proto form.
    fn to_proto(&self) -> Self::Proto;
}

/// A required sub-message: `None` is "is required".
fn required<T>(message: Option<T>) -> Result<T, FieldError> {
    message.ok_or_else(|| FieldError::new("", "is required"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_are_prefixed_on_the_way_up() {
        let e = FieldError::all([
            ("phi".to_owned(), "must be finite".to_owned()),
            ("[1]".to_owned(), "must be finite".to_owned()),
            (String::new(), "is required".to_owned()),
        ])
        .unwrap_err()
        .at("switching")
        .at("spec");
        assert_eq!(
            e.to_string(),
            "spec.switching.phi: must be finite; spec.switching[1]: must be finite; spec.switching: is required"
        );
        assert_eq!(
            DaemonError::from(e.clone()),
            DaemonError::InvalidArgument(e.to_string())
        );
        assert!(FieldError::all(Vec::new()).is_ok());
    }
}
