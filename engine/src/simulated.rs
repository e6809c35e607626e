//! The one engine builder: a plant (any [`Plant`], simulated or remote), a controller
//! and a trajectory spec become a runnable loop, every value checked by the engine's own
//! rules. [`crate::RunRecipe`] builds through it; so do the tests that hand it limits.

use ckcm_control::{Controller, ControllerConfig, ExternalLawSource, FieldErrors};
use ckcm_plant_interface::Plant;
use ckcm_plant_sim::{Kinematics, SimConfig, SimulatedCkcm, Trajectory, TrajectorySpec};

use super::{Engine, EngineError, PlanarReference, RunLimits};

/// The engine of a 2-DOF CKCM run on plant `P`, tracking a planar reference.
pub type RecipeEngine<P> = Engine<2, P, PlanarReference>;

/// The engine of a simulated 2-DOF CKCM run.
pub type SimulatedEngine = RecipeEngine<SimulatedCkcm>;

/// What was wrong with a run's configuration; each variant lists every offending field.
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

/// A ready-to-run engine on `plant`, the reference on the kinematics of the model in
/// `sim`: validates the controller and the trajectory, checks the path, starts the plant
/// at rest on q_d(0). A custom law's module comes from `laws` (without one, a custom
/// law is refused: `law.custom: needs its module`).
pub(crate) fn engine_over<P: Plant<2>>(
    plant: P,
    sim: &SimConfig,
    controller: &ControllerConfig,
    trajectory: TrajectorySpec,
    limits: RunLimits<2>,
    laws: Option<&dyn ExternalLawSource>,
) -> Result<RecipeEngine<P>, SetupError> {
    let controller = match laws {
        Some(laws) => Controller::<2>::with_laws(controller, laws)?,
        None => Controller::<2>::new(controller)?,
    };
    let trajectory = Trajectory::new(trajectory).map_err(SetupError::Trajectory)?;
    let reference = PlanarReference {
        trajectory,
        kinematics: Kinematics::new(sim.model.d_m, sim.legs),
    };
    Ok(Engine::new(plant, controller, reference, limits)?)
}

/// A ready-to-run engine on the simulation of `sim` with these limits (what a
/// [`crate::RunRecipe`] builds, for callers that hold limits rather than a recipe).
pub fn simulated_engine(
    sim: SimConfig,
    controller: &ControllerConfig,
    trajectory: TrajectorySpec,
    limits: RunLimits<2>,
) -> Result<SimulatedEngine, SetupError> {
    let plant = SimulatedCkcm::new(sim).map_err(SetupError::Plant)?;
    engine_over(plant, &sim, controller, trajectory, limits, None)
}
