//! Conversions between the `ckcm.v1` messages and the domain types. Requests are
//! destructured whole (a new proto field fails to compile until it is handled) and
//! validated once, with errors that name the request field as the client spelled it.
//!
//! A conversion names fields relative to the message it converts; the caller prefixes
//! its own field on the way up ([`AtField::at`]), so `p2` of the NFTSMC gains becomes
//! `spec.gains.syn_tde_nftsmc.p2` without any conversion knowing where it sits. The
//! error is `ckcm_control`'s [`FieldErrors`], the one the laws, the plant, the engine
//! and the configuration report in too.

mod controller;
mod enums;
mod ids;
mod link;
mod run;
mod sample;
mod setpoint;
mod simulation;
mod sweep;
mod trajectory;
mod tuning;
mod views;

pub use controller::{ControllerSource, CreateController, UpdateController};
pub use ids::{id, optional_id};
pub use sample::{FieldMask, SubscribeArgs};
pub use setpoint::setpoint;

pub use ckcm_control::{AtField, FieldErrors};

use crate::daemon::DaemonError;

/// A conversion's result in a handler: its field errors as INVALID_ARGUMENT. The orphan
/// rule forbids `From<FieldErrors> for Status` (both types are foreign here), so `?`
/// needs this one step: `id::<RigId>("rig_id", rig_id).into_status()?`.
pub trait IntoStatus<T> {
    /// The value, or the errors as the status the daemon answers them with.
    fn into_status(self) -> Result<T, tonic::Status>;
}

impl<T> IntoStatus<T> for Result<T, FieldErrors> {
    fn into_status(self) -> Result<T, tonic::Status> {
        self.map_err(|e| DaemonError::from(e).into())
    }
}

/// A domain value from (part of) a request: `TryFrom` for the pairs where the orphan
/// rule forbids it, a type of `ckcm-control`, `ckcm-plant-sim` or `ckcm-engine` from
/// one of `ckcm-proto` (neither is this crate's). Errors name fields relative to `P`.
pub trait FromProto<P>: Sized {
    /// The domain value, validated.
    fn from_proto(message: P) -> Result<Self, FieldErrors>;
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
fn required<T>(message: Option<T>) -> Result<T, FieldErrors> {
    message.ok_or_else(|| FieldErrors::new("", "is required"))
}
