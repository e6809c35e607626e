//! What a run and a sweep (or tuning) share in resolving their recipe: the caps on a
//! run's length, the rig's plant with a request's simulation options put in, and the
//! status of a recipe whose engine cannot be built.

use ckcm_control::params::short;
use ckcm_engine::{EngineError, SetupError};
use ckcm_plant_interface::PlantError;
use ckcm_plant_sim::SimConfig;
use ckcm_sweep::PointCaps;

use super::{DaemonError, SimulationOverrides};
use crate::config::DaemonConfig;

/// Refuses a run length (`field`) that is not finite and > 0, is longer than
/// `server.max_duration_s`, or (with the controller's period) has more ticks than
/// `server.max_ticks`. Runs and sweeps' points are held to the same caps.
pub(super) fn check_duration(
    config: &DaemonConfig,
    duration_s: f64,
    period_s: Option<f64>,
    field: &str,
) -> Result<(), DaemonError> {
    let max = config.server.max_duration_s;
    if !(duration_s.is_finite() && duration_s > 0.0 && duration_s <= max) {
        return Err(DaemonError::InvalidArgument(format!(
            "{field}: must be finite, > 0 and ≤ {} s (server.max_duration_s), got {}",
            short(max),
            short(duration_s)
        )));
    }
    if let Some(period_s) = period_s {
        let ticks = (duration_s / period_s).round();
        let max_ticks = config.server.max_ticks;
        if !(ticks <= max_ticks as f64) {
            return Err(DaemonError::InvalidArgument(format!(
                "{field}: {duration_s} s at the controller's period {period_s} s is {ticks} ticks, more than server.max_ticks ({max_ticks})"
            )));
        }
    }
    Ok(())
}

/// The caps every point of a sweep or tuning is held to: a run's (`server.max_ticks`,
/// `server.max_duration_s`, and the substeps StartRun allows).
pub(super) fn point_caps(config: &DaemonConfig) -> PointCaps {
    PointCaps {
        max_substeps: SimulationOverrides::MAX_SUBSTEPS,
        max_ticks: config.server.max_ticks,
        max_duration_s: config.server.max_duration_s,
    }
}

/// The rig's simulation `plant` with a request's overrides `o` put in, or the rules they
/// break (named under `prefix`, e.g. `simulation`). Runs and sweeps merge them the same way.
pub(super) fn merged_plant(
    mut plant: SimConfig,
    o: &SimulationOverrides,
    prefix: &str,
) -> Result<SimConfig, DaemonError> {
    o.validate().map_err(|e| e.at(prefix))?;
    if let Some(scale) = o.mass_scale {
        plant.mass_scale = scale;
    }
    plant.disturbance = o.disturbance;
    if let Some(sensor) = o.sensor {
        plant.sensor = sensor;
    }
    if let Some(substeps) = o.substeps {
        plant.substeps = substeps;
    }
    Ok(plant)
}

/// The status of an engine that could not be built for rig `rig_id`, its fields named
/// under `prefix` (`""` for StartRun, `spec` for a sweep's or tuning's base): a bad
/// value is INVALID_ARGUMENT; a remote rig that cannot start is UNAVAILABLE, one
/// e-stopped, faulted or lost FAILED_PRECONDITION.
pub(super) fn setup_error(rig_id: &str, prefix: &str, e: SetupError) -> DaemonError {
    match e {
        SetupError::Plant(errors) => errors.at("simulation").at(prefix).into(),
        SetupError::Controller(errors) => errors.at("controller").at(prefix).into(),
        SetupError::Engine(EngineError::Plant(e @ PlantError::RigStart { .. })) => {
            DaemonError::Unavailable(format!("rig `{rig_id}`: {e}"))
        }
        SetupError::Engine(EngineError::Plant(
            e @ (PlantError::RigEstop { .. }
            | PlantError::RigFault { .. }
            | PlantError::LinkLost { .. }),
        )) => DaemonError::FailedPrecondition(format!("rig `{rig_id}`: {e}")),
        other if prefix.is_empty() => DaemonError::InvalidArgument(other.to_string()),
        other => DaemonError::InvalidArgument(format!("{prefix}: {other}")),
    }
}
