//! The proto enums and their domain twins. An enum field arrives as an `i32` that may
//! name no value at all, so the request side converts from that `i32`.

use ckcm_control::{LawKind, SyncKind, VelocitySource};
use ckcm_engine::HaltRule;
use ckcm_proto::v1 as pb;

use super::{FieldErrors, FromProto, ToProto};
use crate::run::{ClockMode, EndReason};

impl FromProto<i32> for LawKind {
    fn from_proto(value: i32) -> Result<Self, FieldErrors> {
        match pb::Law::try_from(value) {
            Ok(pb::Law::Linear) => Ok(LawKind::Linear),
            Ok(pb::Law::TdeLinear) => Ok(LawKind::TdeLinear),
            Ok(pb::Law::SynTdeLinear) => Ok(LawKind::SynTdeLinear),
            Ok(pb::Law::SynTdeSmc) => Ok(LawKind::SynTdeSmc),
            Ok(pb::Law::SynTdeNftsmc) => Ok(LawKind::SynTdeNftsmc),
            Ok(pb::Law::Custom) => Err(FieldErrors::new(
                "",
                "LAW_CUSTOM has no preset: give spec.gains.custom (the module and its parameters)",
            )),
            Ok(pb::Law::Unspecified) | Err(_) => Err(FieldErrors::new(
                "",
                format!(
                    "must be one of LAW_LINEAR, LAW_TDE_LINEAR, LAW_SYN_TDE_LINEAR, LAW_SYN_TDE_SMC, LAW_SYN_TDE_NFTSMC, got {value}"
                ),
            )),
        }
    }
}

impl ToProto for LawKind {
    type Proto = pb::Law;

    fn to_proto(&self) -> pb::Law {
        match self {
            LawKind::Linear => pb::Law::Linear,
            LawKind::TdeLinear => pb::Law::TdeLinear,
            LawKind::SynTdeLinear => pb::Law::SynTdeLinear,
            LawKind::SynTdeSmc => pb::Law::SynTdeSmc,
            LawKind::SynTdeNftsmc => pb::Law::SynTdeNftsmc,
            LawKind::Custom => pb::Law::Custom,
        }
    }
}

/// The proto enum `E` a raw value names; else the rule "unknown `what` `value`".
pub(super) fn known<E: TryFrom<i32>>(value: i32, what: &str) -> Result<E, FieldErrors> {
    E::try_from(value).map_err(|_| FieldErrors::new("", format!("unknown {what} {value}")))
}

/// Unspecified is the default, cyclic.
impl FromProto<i32> for SyncKind {
    fn from_proto(value: i32) -> Result<Self, FieldErrors> {
        Ok(match known(value, "sync matrix")? {
            pb::SyncMatrix::Unspecified | pb::SyncMatrix::Cyclic => SyncKind::Cyclic,
            pb::SyncMatrix::Tridiagonal => SyncKind::Tridiagonal,
        })
    }
}

impl ToProto for SyncKind {
    type Proto = pb::SyncMatrix;

    fn to_proto(&self) -> pb::SyncMatrix {
        match self {
            SyncKind::Cyclic => pb::SyncMatrix::Cyclic,
            SyncKind::Tridiagonal => pb::SyncMatrix::Tridiagonal,
        }
    }
}

/// Unspecified is the default, measured.
impl FromProto<i32> for VelocitySource {
    fn from_proto(value: i32) -> Result<Self, FieldErrors> {
        Ok(match known(value, "velocity source")? {
            pb::VelocitySource::Unspecified | pb::VelocitySource::Measured => {
                VelocitySource::Measured
            }
            pb::VelocitySource::Difference => VelocitySource::Difference,
        })
    }
}

impl ToProto for VelocitySource {
    type Proto = pb::VelocitySource;

    fn to_proto(&self) -> pb::VelocitySource {
        match self {
            VelocitySource::Measured => pb::VelocitySource::Measured,
            VelocitySource::Difference => pb::VelocitySource::Difference,
        }
    }
}

/// A run has no default pacing: unspecified is refused.
impl FromProto<i32> for ClockMode {
    fn from_proto(value: i32) -> Result<Self, FieldErrors> {
        match pb::Clock::try_from(value) {
            Ok(pb::Clock::Realtime) => Ok(ClockMode::Realtime),
            Ok(pb::Clock::Accelerated) => Ok(ClockMode::Accelerated),
            _ => Err(FieldErrors::new(
                "",
                format!("must be CLOCK_REALTIME or CLOCK_ACCELERATED, got {value}"),
            )),
        }
    }
}

impl From<ClockMode> for pb::Clock {
    fn from(c: ClockMode) -> Self {
        match c {
            ClockMode::Realtime => pb::Clock::Realtime,
            ClockMode::Accelerated => pb::Clock::Accelerated,
        }
    }
}

impl ToProto for HaltRule {
    type Proto = pb::HaltRule;

    fn to_proto(&self) -> pb::HaltRule {
        match self {
            HaltRule::NonFinite => pb::HaltRule::NonFinite,
            HaltRule::LegLength => pb::HaltRule::LegLength,
            HaltRule::Velocity => pb::HaltRule::Velocity,
            HaltRule::Workspace => pb::HaltRule::Workspace,
            HaltRule::Singularity => pb::HaltRule::Singularity,
            HaltRule::TrackingDivergence => pb::HaltRule::TrackingDivergence,
            HaltRule::SurfaceDivergence => pb::HaltRule::SurfaceDivergence,
            HaltRule::EStop => pb::HaltRule::Estop,
            HaltRule::HeartbeatLost => pb::HaltRule::HeartbeatLost,
            HaltRule::LeaseLost => pb::HaltRule::LeaseLost,
            HaltRule::LeaseRevoked => pb::HaltRule::LeaseRevoked,
            HaltRule::Stopped => pb::HaltRule::Stopped,
            HaltRule::Shutdown => pb::HaltRule::Shutdown,
            HaltRule::RecordingFailed => pb::HaltRule::RecordingFailed,
            HaltRule::SetpointsStarved => pb::HaltRule::SetpointsStarved,
            HaltRule::ControllerFault => pb::HaltRule::ControllerFault,
        }
    }
}

impl ToProto for EndReason {
    type Proto = pb::EndReason;

    fn to_proto(&self) -> pb::EndReason {
        match self {
            EndReason::Completed => pb::EndReason::Completed,
            EndReason::Stopped => pb::EndReason::Stopped,
            EndReason::Fault => pb::EndReason::Fault,
            EndReason::Shutdown => pb::EndReason::Shutdown,
            EndReason::Overflow => pb::EndReason::Overflow,
            EndReason::Estop => pb::EndReason::Estop,
            EndReason::HeartbeatLost => pb::EndReason::HeartbeatLost,
            EndReason::LeaseLost => pb::EndReason::LeaseLost,
            EndReason::LeaseRevoked => pb::EndReason::LeaseRevoked,
            EndReason::LimitTrip => pb::EndReason::LimitTrip,
            EndReason::RecordingFailed => pb::EndReason::RecordingFailed,
            EndReason::PlantLinkLost => pb::EndReason::PlantLinkLost,
            EndReason::RigEstop => pb::EndReason::RigEstop,
            EndReason::RigFault => pb::EndReason::RigFault,
            EndReason::SetpointsStarved => pb::EndReason::SetpointsStarved,
            EndReason::ControllerFault => pb::EndReason::ControllerFault,
            // The proto has no such reason: an interrupted run is a run state
            // (RUN_STATE_INTERRUPTED) whose end reason stays UNSPECIFIED, as before.
            EndReason::Interrupted => pb::EndReason::Unspecified,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_law_round_trips_and_unknown_values_are_refused() {
        for kind in [
            LawKind::Linear,
            LawKind::TdeLinear,
            LawKind::SynTdeLinear,
            LawKind::SynTdeSmc,
            LawKind::SynTdeNftsmc,
        ] {
            let wire = kind.to_proto() as i32;
            assert_eq!(LawKind::from_proto(wire), Ok(kind));
        }
        for value in [0, 99, -1] {
            let e = LawKind::from_proto(value).unwrap_err().at("preset");
            assert!(e.to_string().starts_with("preset: must be one of"), "{e}");
        }
        assert_eq!(SyncKind::from_proto(0), Ok(SyncKind::Cyclic));
        assert_eq!(VelocitySource::from_proto(0), Ok(VelocitySource::Measured));
        assert!(ClockMode::from_proto(0).is_err());
        assert_eq!(
            ClockMode::from_proto(pb::Clock::Accelerated as i32),
            Ok(ClockMode::Accelerated)
        );
    }
}
