//! The StartRun request.

use ckcm_plant_sim::TrajectorySpec;
use ckcm_proto::v1 as pb;

use super::{AtField, FieldError, FromProto, id, optional_id};
use crate::api::or_default;
use crate::daemon::{SimulationOverrides, StartRun};
use crate::run::ClockMode;

/// Checked field by field in request order: trajectory, clock, simulation (the
/// duration, heartbeat window and caps are the daemon's, against its configuration).
impl TryFrom<pb::StartRunRequest> for StartRun {
    type Error = FieldError;

    fn try_from(req: pb::StartRunRequest) -> Result<Self, FieldError> {
        let pb::StartRunRequest {
            controller_id,
            trajectory,
            duration_s,
            clock,
            simulation,
            heartbeat_window_s,
            lease_id,
        } = req;
        Ok(StartRun {
            controller_id: id("controller_id", controller_id)?,
            // An absent trajectory and one without a kind break the same rule.
            trajectory: TrajectorySpec::from_proto(trajectory.unwrap_or_default())
                .at("trajectory")?,
            duration_s,
            clock: ClockMode::from_proto(clock).at("clock")?,
            simulation: simulation
                .map(SimulationOverrides::try_from)
                .transpose()
                .at("simulation")?
                .unwrap_or_default(),
            heartbeat_window_s: or_default(heartbeat_window_s),
            lease_id: optional_id("lease_id", lease_id)?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_start_request_is_checked_in_field_order_and_zero_means_default() {
        let paper = || {
            Some(pb::Trajectory {
                kind: Some(pb::trajectory::Kind::Paper(pb::trajectory::Paper {})),
            })
        };
        let start = |req: pb::StartRunRequest| StartRun::try_from(req).map_err(|e| e.to_string());
        let m = start(pb::StartRunRequest {
            clock: 9,
            ..Default::default()
        })
        .unwrap_err();
        assert!(m.starts_with("trajectory: one of"), "{m}");
        let m = start(pb::StartRunRequest {
            trajectory: paper(),
            clock: 9,
            ..Default::default()
        })
        .unwrap_err();
        assert_eq!(
            m,
            "clock: must be CLOCK_REALTIME or CLOCK_ACCELERATED, got 9"
        );
        let ok = start(pb::StartRunRequest {
            controller_id: "ctl-1".into(),
            trajectory: paper(),
            duration_s: 1.0,
            clock: pb::Clock::Accelerated.into(),
            ..Default::default()
        })
        .unwrap();
        assert_eq!(
            (ok.heartbeat_window_s, ok.lease_id, ok.simulation),
            (None, None, SimulationOverrides::default())
        );
    }
}
