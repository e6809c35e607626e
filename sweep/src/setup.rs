//! A point's setup: a [`RunRecipe`], everything one closed-loop run on the simulation
//! twin is built from, the one a run's manifest records. The daemon resolves a sweep's
//! base into one from a rig and a controller, the same way it resolves a run; a plan
//! file carries it, so `ckcm-sweep` needs no daemon. Here: the caps a point is held to.

use ckcm_engine::RunRecipe;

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

/// The base of every point of a sweep (and, with the axes' values put in, each point's):
/// a run's recipe, so a point is built, recorded and replayed as a run is.
pub type PointSetup = RunRecipe;
