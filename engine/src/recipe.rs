//! The run recipe: what a closed-loop run is (controller, plant setup, desired path,
//! length, the rig's limits and safe state), as plain serializable values, and the one
//! builder that turns a recipe into an engine over any plant. A run's manifest, a sweep's
//! point and a replay all hold a [`RunRecipe`] and build through [`RunRecipe::engine_on`].

use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use ckcm_control::{ControllerConfig, LawKind};
use ckcm_plant_interface::Plant;
use ckcm_plant_sim::{SimConfig, SimulatedCkcm, TrajectorySpec};
use serde::{Deserialize, Serialize};

use crate::reproduction::{PaperOptions, paper_controller};
use crate::setpoints::SetpointFeed;
use crate::simulated::{engine_over, streamed_engine_over};
use crate::{
    RecipeEngine, RunLimits, SafeState, SafetyLimits, SetupError, SimulatedEngine,
    SimulatedStreamedEngine, StreamedEngine,
};

/// Everything a run is built from, as its manifest records it (the field names are the
/// manifest's and a sweep plan's, so files written before this type stay readable).
/// Unknown fields are refused where a recipe stands alone (a sweep plan); a manifest
/// that flattens it keeps its own fields beside these.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunRecipe {
    /// The law, its gains and options (its `period_s` is the run's control period).
    pub controller: ControllerConfig,
    /// The plant model and simulation options; on a remote rig, the model the reference
    /// kinematics come from (its sensor says whether the rig measures velocity).
    pub plant: SimConfig,
    /// The desired path.
    pub trajectory: TrajectorySpec,
    /// Run length, s.
    pub duration_s: f64,
    /// |τ_i| is clipped to this, N; absent: no saturation.
    #[serde(default)]
    pub force_limit_n: Option<[f64; 2]>,
    /// The per-tick limits whose breach halts the run (absent in a version-2 manifest:
    /// none but finiteness).
    #[serde(default = "SafetyLimits::unlimited")]
    pub safety: SafetyLimits,
    /// What a halted run applies (absent in a version-2 manifest: zero force).
    #[serde(default)]
    pub safe_state: SafeState,
}

impl RunRecipe {
    /// The paper's comparison setup for law `kind`: Table 2's gains at L = 9.999e-4 s on
    /// the Table 1 plant tracking (52), no saturation, no limits (what
    /// [`crate::reproduction`] runs).
    pub fn paper(kind: LawKind, duration_s: f64) -> RunRecipe {
        let options = PaperOptions {
            duration_s,
            ..PaperOptions::default()
        };
        RunRecipe {
            controller: paper_controller(kind, &options),
            plant: SimConfig {
                substeps: options.substeps,
                ..SimConfig::default()
            },
            trajectory: TrajectorySpec::Paper,
            duration_s,
            force_limit_n: None,
            safety: SafetyLimits::unlimited(),
            safe_state: SafeState::ZeroForce,
        }
    }

    /// The control period L, s (the controller's).
    pub fn period_s(&self) -> f64 {
        self.controller.period_s
    }

    /// The ticks the run has: round(T / L), as the engine counts them.
    pub fn total_ticks(&self) -> u64 {
        (self.duration_s / self.period_s()).round() as u64
    }

    /// The run's limits: its duration, force limit, safety limits and safe state.
    pub fn limits(&self) -> RunLimits<2> {
        RunLimits::new(
            self.duration_s,
            self.force_limit_n,
            self.safety,
            self.safe_state,
        )
    }

    /// A ready-to-run engine on `plant`, whatever drives it (the simulation, a remote
    /// rig, a wrapper): the controller, the trajectory and the limits validated, the
    /// whole path checked against the workspace, the plant put at rest on q_d(0). The
    /// reference uses the kinematics of the recipe's plant model.
    pub fn engine_on<P: Plant<2>>(&self, plant: P) -> Result<RecipeEngine<P>, SetupError> {
        engine_over(
            plant,
            &self.plant,
            &self.controller,
            self.trajectory.clone(),
            self.limits(),
        )
    }

    /// Whether the recipe's trajectory is streamed (built by
    /// [`RunRecipe::streamed_engine_on`]; [`RunRecipe::engine_on`] refuses it).
    pub fn is_streamed(&self) -> bool {
        matches!(self.trajectory, TrajectorySpec::Streamed(_))
    }

    /// A ready-to-run engine of a streamed recipe on `plant`, its reference fed by
    /// `feed` (from [`crate::setpoint_stream`]): the controller and the streamed
    /// settings validated, the plant put at rest on the start point. A recipe of a
    /// closed-form trajectory is refused (build it with [`RunRecipe::engine_on`]).
    pub fn streamed_engine_on<P: Plant<2>>(
        &self,
        plant: P,
        feed: SetpointFeed,
    ) -> Result<StreamedEngine<P>, SetupError> {
        streamed_engine_over(
            plant,
            &self.plant,
            &self.controller,
            &self.trajectory,
            self.limits(),
            feed,
        )
    }

    /// [`RunRecipe::streamed_engine_on`] the recipe's simulated plant (a replay).
    pub fn streamed_engine(
        &self,
        feed: SetpointFeed,
    ) -> Result<SimulatedStreamedEngine, SetupError> {
        self.streamed_engine_on(self.simulated_plant()?, feed)
    }

    /// The recipe's simulated plant, or every rule its configuration breaks.
    pub fn simulated_plant(&self) -> Result<SimulatedCkcm, SetupError> {
        SimulatedCkcm::new(self.plant).map_err(SetupError::Plant)
    }

    /// A ready-to-run engine on the recipe's simulated plant ([`RunRecipe::engine_on`]).
    pub fn engine(&self) -> Result<SimulatedEngine, SetupError> {
        self.engine_on(self.simulated_plant()?)
    }

    /// [`RunRecipe::engine`], its plant stopping between substeps once `abort` is
    /// raised (a cancelled sweep stops within a period's first substeps).
    pub fn abortable_engine(&self, abort: Arc<AtomicBool>) -> Result<SimulatedEngine, SetupError> {
        self.engine_on(self.simulated_plant()?.abort_on(abort))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::EngineError;

    #[test]
    fn the_paper_recipe_counts_its_ticks_as_its_engine_does() {
        let recipe = RunRecipe::paper(LawKind::SynTdeNftsmc, 0.5);
        let engine = recipe.engine().unwrap();
        assert_eq!(recipe.period_s(), 9.999e-4);
        assert_eq!(recipe.total_ticks(), 500);
        assert_eq!(engine.total_ticks(), recipe.total_ticks());
        assert_eq!(engine.period_s(), recipe.period_s());
    }

    #[test]
    fn a_bad_recipe_names_what_is_wrong() {
        let mut recipe = RunRecipe::paper(LawKind::Linear, 0.5);
        recipe.plant.substeps = 0;
        assert!(matches!(recipe.engine(), Err(SetupError::Plant(e)) if !e.is_empty()));
        let mut recipe = RunRecipe::paper(LawKind::Linear, 0.5);
        recipe.duration_s = f64::NAN;
        assert!(matches!(
            recipe.engine(),
            Err(SetupError::Engine(EngineError::Duration { .. }))
        ));
    }

    #[test]
    fn the_same_recipe_on_a_wrapped_plant_runs_the_same_samples() {
        let recipe = RunRecipe::paper(LawKind::SynTdeNftsmc, 0.05);
        let mut direct = recipe.engine().unwrap();
        let mut wrapped = recipe
            .abortable_engine(Arc::new(AtomicBool::new(false)))
            .unwrap();
        let (mut a, mut b) = (Vec::new(), Vec::new());
        direct.run_to_end(|s| a.push(*s));
        wrapped.run_to_end(|s| b.push(*s));
        assert_eq!(a.len(), 50);
        assert_eq!(format!("{a:?}"), format!("{b:?}"));
    }

    #[test]
    fn a_recipe_refuses_unknown_fields_and_reads_old_defaults() {
        let mut json = serde_json::to_value(RunRecipe::paper(LawKind::Linear, 1.0)).unwrap();
        let object = json.as_object_mut().unwrap();
        object.remove("safety");
        object.remove("safe_state");
        object.remove("force_limit_n");
        let back: RunRecipe = serde_json::from_value(json.clone()).unwrap();
        assert_eq!(back.safety, SafetyLimits::unlimited());
        assert_eq!(back.safe_state, SafeState::ZeroForce);
        assert_eq!(back, RunRecipe::paper(LawKind::Linear, 1.0));
        json.as_object_mut()
            .unwrap()
            .insert("duration".into(), 1.0.into());
        let error = serde_json::from_value::<RunRecipe>(json).unwrap_err();
        assert!(
            error.to_string().contains("unknown field `duration`"),
            "{error}"
        );
    }
}
