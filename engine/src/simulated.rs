//! The one engine builder: a plant (any [`Plant`], simulated or remote), a controller
//! and a trajectory spec become a runnable loop, every value checked by the engine's own
//! rules. [`crate::RunRecipe`] builds through it; so do the tests that hand it limits.

use ckcm_control::{Controller, ControllerConfig, FieldErrors};
use ckcm_plant_interface::Plant;
use ckcm_plant_sim::{Kinematics, SimConfig, SimulatedCkcm, Trajectory, TrajectorySpec};

use super::{Engine, EngineError, PlanarReference, RunLimits};
use crate::setpoints::{SetpointFeed, SetpointGate, StreamedReference};

/// The engine of a 2-DOF CKCM run on plant `P`, tracking a planar reference.
pub type RecipeEngine<P> = Engine<2, P, PlanarReference>;

/// The engine of a simulated 2-DOF CKCM run.
pub type SimulatedEngine = RecipeEngine<SimulatedCkcm>;

/// The engine of a streamed-setpoint run on plant `P`.
pub type StreamedEngine<P> = Engine<2, P, StreamedReference>;

/// The engine of a streamed-setpoint run on the simulated CKCM.
pub type SimulatedStreamedEngine = StreamedEngine<SimulatedCkcm>;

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
/// at rest on q_d(0).
pub(crate) fn engine_over<P: Plant<2>>(
    plant: P,
    sim: &SimConfig,
    controller: &ControllerConfig,
    trajectory: TrajectorySpec,
    limits: RunLimits<2>,
) -> Result<RecipeEngine<P>, SetupError> {
    let controller = Controller::<2>::new(controller)?;
    let trajectory = Trajectory::new(trajectory).map_err(SetupError::Trajectory)?;
    let reference = PlanarReference {
        trajectory,
        kinematics: Kinematics::new(sim.model.d_m, sim.legs),
    };
    Ok(Engine::new(plant, controller, reference, limits)?)
}

/// A ready-to-run streamed engine on `plant`, fed by `feed`: the controller and the
/// streamed settings validated (a closed-form trajectory is refused), the plant put at
/// rest on the start point. The whole-path checks are skipped: the gate checks each
/// point as it arrives.
pub(crate) fn streamed_engine_over<P: Plant<2>>(
    plant: P,
    sim: &SimConfig,
    controller: &ControllerConfig,
    trajectory: &TrajectorySpec,
    limits: RunLimits<2>,
    feed: SetpointFeed,
) -> Result<StreamedEngine<P>, SetupError> {
    let controller = Controller::<2>::new(controller)?;
    let TrajectorySpec::Streamed(spec) = trajectory else {
        return Err(SetupError::Trajectory(FieldErrors::new(
            "trajectory.kind",
            "a streamed engine needs a `streamed` trajectory",
        )));
    };
    spec.validate(controller.period_s())
        .map_err(SetupError::Trajectory)?;
    let kinematics = Kinematics::new(sim.model.d_m, sim.legs);
    // The start is the path's first knot: the gate's position rules hold for it too.
    SetpointGate::new(spec, limits.safety, kinematics, controller.period_s())
        .check_position(&spec.start_m.into())
        .map_err(|refusal| {
            SetupError::Trajectory(FieldErrors::new(
                "trajectory.streamed.start_m",
                format!(
                    "{} (value {}, bound {})",
                    refusal.rule.describe(),
                    refusal.value,
                    refusal.bound
                ),
            ))
        })?;
    let reference = StreamedReference::new(*spec, kinematics, controller.period_s(), feed);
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
    engine_over(plant, &sim, controller, trajectory, limits)
}
