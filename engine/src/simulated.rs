//! Builds an engine over the in-process simulated CKCM from plain configuration: the
//! one place where a plant, a controller and a trajectory spec become a runnable loop.

use ckcm_control::{Controller, ControllerConfig, FieldErrors};
use ckcm_plant_sim::{Kinematics, SimConfig, SimulatedCkcm, Trajectory, TrajectorySpec};

use super::{Engine, EngineError, PlanarReference, RunLimits};

/// The engine of a simulated 2-DOF CKCM run.
pub type SimulatedEngine = Engine<2, SimulatedCkcm, PlanarReference>;

/// What was wrong with a simulated run's configuration; each variant lists every
/// offending field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SetupError {
    /// The plant configuration.
    #[error("plant: {0}")]
    Plant(FieldErrors),
    /// The controller configuration.
    #[error("controller: {0}")]
    Controller(#[from] FieldErrors),
    /// The trajectory specification (its fields name `trajectory.…`).
    #[error("{0}")]
    Trajectory(FieldErrors),
    /// The run itself (duration, limits, workspace, start).
    #[error(transparent)]
    Engine(#[from] EngineError),
}

/// A ready-to-run engine: validates everything, checks the path, starts the plant at
/// rest on q_d(0).
pub fn simulated_engine(
    sim: SimConfig,
    controller: &ControllerConfig,
    trajectory: TrajectorySpec,
    limits: RunLimits<2>,
) -> Result<SimulatedEngine, SetupError> {
    let plant = SimulatedCkcm::new(sim).map_err(SetupError::Plant)?;
    let controller = Controller::<2>::new(controller)?;
    let trajectory = Trajectory::new(trajectory).map_err(SetupError::Trajectory)?;
    let reference = PlanarReference {
        trajectory,
        kinematics: Kinematics::new(sim.model.d_m, sim.legs),
    };
    Ok(Engine::new(plant, controller, reference, limits)?)
}
