//! A point's setup: everything one closed-loop run on the simulation twin is built from
//! (controller, plant, trajectory, length, the rig's limits), as plain serializable
//! values. The daemon resolves a sweep's base into one from a rig and a controller, the
//! same way it resolves a run; a plan file carries it, so `ckcm-sweep` needs no daemon.

use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use ckcm_control::{ControllerConfig, LawKind};
use ckcm_engine::reproduction::{PaperOptions, paper_controller};
use ckcm_engine::{
    RunLimits, SafeState, SafetyLimits, SetupError, SimulatedEngine, simulated_engine,
};
use ckcm_plant_sim::{SimConfig, TrajectorySpec};
use serde::{Deserialize, Serialize};

/// The caps every point is held to, as the daemon holds a run (its StartRun caps):
/// RK4 substeps a period, ticks and seconds of a point. A point past one is invalid
/// and never runs; the daemon's sweeps and tunings use its configured caps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointCaps {
    /// Most RK4 substeps a period.
    pub max_substeps: u32,
    /// Most closed-loop ticks.
    pub max_ticks: u64,
    /// Longest run, s.
    pub max_duration_s: f64,
}

/// [`PointCaps::max_substeps`] by default: StartRun's cap.
pub const MAX_SUBSTEPS: u32 = 10_000;

impl Default for PointCaps {
    /// StartRun's default caps: 10,000 substeps, 36,000,000 ticks, 3,600 s.
    fn default() -> Self {
        PointCaps {
            max_substeps: MAX_SUBSTEPS,
            max_ticks: 36_000_000,
            max_duration_s: 3600.0,
        }
    }
}

impl PointCaps {
    /// What `setup` breaks of these caps, as (field, rule).
    pub fn check(&self, setup: &PointSetup) -> Option<(String, String)> {
        let substeps = setup.plant.substeps;
        if substeps > self.max_substeps {
            return Some((
                "plant.substeps".into(),
                format!(
                    "must be ≤ {} (the cap of a run), got {substeps}",
                    self.max_substeps
                ),
            ));
        }
        let (duration_s, period_s) = (setup.duration_s, setup.controller.period_s);
        if !(duration_s.is_finite() && duration_s > 0.0 && duration_s <= self.max_duration_s) {
            return Some((
                "duration_s".into(),
                format!(
                    "must be finite, > 0 and ≤ {} s (the cap of a run), got {duration_s}",
                    self.max_duration_s
                ),
            ));
        }
        let ticks = (duration_s / period_s).round();
        if !(ticks <= self.max_ticks as f64) {
            return Some((
                "duration_s".into(),
                format!(
                    "{duration_s} s at the period {period_s} s is {ticks} ticks, more than {} (the cap of a run)",
                    self.max_ticks
                ),
            ));
        }
        None
    }
}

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

    /// [`PointSetup::engine`], its plant stopping between substeps once `abort` is
    /// raised (a cancelled sweep stops within a period's first substeps).
    pub fn abortable_engine(&self, abort: Arc<AtomicBool>) -> Result<SimulatedEngine, SetupError> {
        Ok(self.engine()?.map_plant(|p| p.abort_on(abort)))
    }
}
