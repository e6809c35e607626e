//! A point's setup: everything one closed-loop run on the simulation twin is built from
//! (controller, plant, trajectory, length, the rig's limits), as plain serializable
//! values. The daemon resolves a sweep's base into one from a rig and a controller, the
//! same way it resolves a run; a plan file carries it, so `ckcm-sweep` needs no daemon.

use ckcm_control::{ControllerConfig, LawKind};
use ckcm_engine::reproduction::{PaperOptions, paper_controller};
use ckcm_engine::{
    RunLimits, SafeState, SafetyLimits, SetupError, SimulatedEngine, simulated_engine,
};
use ckcm_plant_sim::{SimConfig, TrajectorySpec};
use serde::{Deserialize, Serialize};

/// The base of every point of a sweep (and, with the axes' values put in, each point's).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PointSetup {
    /// The law, its gains and options.
    pub controller: ControllerConfig,
    /// The simulated plant (model, mass scale, disturbance, sensor, substeps).
    pub plant: SimConfig,
    /// The desired path.
    pub trajectory: TrajectorySpec,
    /// Run length, s.
    pub duration_s: f64,
    /// |τ_i| is clipped to this, N; absent: no saturation.
    #[serde(default)]
    pub force_limit_n: Option<[f64; 2]>,
    /// The per-tick limits whose breach halts the point (the rig's, when the daemon
    /// resolved the base from a rig).
    #[serde(default = "SafetyLimits::unlimited")]
    pub safety: SafetyLimits,
    /// What a halted point applies.
    #[serde(default)]
    pub safe_state: SafeState,
}

impl PointSetup {
    /// The paper's comparison setup for law `kind`: Table 2's gains at L = 9.999e-4 s on
    /// the Table 1 plant tracking (52), no saturation, no limits (what
    /// `ckcm_engine::reproduction` runs).
    pub fn paper(kind: LawKind, duration_s: f64) -> PointSetup {
        let options = PaperOptions {
            duration_s,
            ..PaperOptions::default()
        };
        PointSetup {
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

    /// The run's limits.
    pub fn limits(&self) -> RunLimits<2> {
        RunLimits::new(
            self.duration_s,
            self.force_limit_n,
            self.safety,
            self.safe_state,
        )
    }

    /// A ready-to-run engine: every value is checked here, by the engine's own rules.
    pub fn engine(&self) -> Result<SimulatedEngine, SetupError> {
        simulated_engine(
            self.plant,
            &self.controller,
            self.trajectory.clone(),
            self.limits(),
        )
    }
}
