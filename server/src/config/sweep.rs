//! `[sweep]`: the daemon's sweep worker pool and its caps (docs/tuning.md). Sweep and
//! tuning workers run SCHED_IDLE (nice 19 where refused), and by default leave one core
//! to a REALTIME run.

use ckcm_control::FieldErrors;
use serde::{Deserialize, Serialize};

/// Most workers `sweep.workers` may name.
pub const MAX_WORKERS: u32 = 1024;
/// `sweep.max_points` by default: a million points of a 20 s run is about four months
/// of one core, far past any study; the cap catches a mistyped range.
pub const DEFAULT_MAX_POINTS: u64 = 1_000_000;
/// `sweep.max_active` by default: one sweep takes every core already.
pub const DEFAULT_MAX_ACTIVE: u32 = 1;

/// `[sweep]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SweepConfig {
    /// Worker threads of a sweep (0: every core the daemon may use but one, at least
    /// one: a REALTIME run keeps a core).
    pub workers: u32,
    /// Most points one sweep may have (up to 100,000,000).
    pub max_points: u64,
    /// Most sweeps going at once; a StartSweep past it is RESOURCE_EXHAUSTED.
    pub max_active: u32,
}

impl Default for SweepConfig {
    fn default() -> Self {
        SweepConfig {
            workers: 0,
            max_points: DEFAULT_MAX_POINTS,
            max_active: DEFAULT_MAX_ACTIVE,
        }
    }
}

impl SweepConfig {
    /// The workers a sweep gets when it asks for none: `sweep.workers`, or (0) every
    /// core the daemon may use but one, at least one, so that a REALTIME run that may go
    /// on any rig keeps a core of its own.
    pub fn workers(&self) -> usize {
        if self.workers == 0 {
            workers_leaving_a_core(ckcm_sweep::pool::default_workers())
        } else {
            self.workers as usize
        }
    }

    /// Records every rule `[sweep]` breaks.
    pub(super) fn validate(&self, errors: &mut FieldErrors) {
        if self.workers > MAX_WORKERS {
            errors.push(
                "sweep.workers",
                format!(
                    "must be 0 (every core) to {MAX_WORKERS}, got {}",
                    self.workers
                ),
            );
        }
        let max = ckcm_sweep::plan::MAX_POINTS;
        if !(1..=max).contains(&self.max_points) {
            errors.push(
                "sweep.max_points",
                format!("must be 1 to {max}, got {}", self.max_points),
            );
        }
        if !(1..=64).contains(&self.max_active) {
            errors.push(
                "sweep.max_active",
                format!("must be 1 to 64, got {}", self.max_active),
            );
        }
    }
}

/// The default workers on `cores` cores: one fewer, at least one.
pub fn workers_leaving_a_core(cores: usize) -> usize {
    cores.saturating_sub(1).max(1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_workers_leave_a_core_to_a_realtime_run() {
        assert_eq!(workers_leaving_a_core(1), 1);
        assert_eq!(workers_leaving_a_core(2), 1);
        assert_eq!(workers_leaving_a_core(16), 15);
        let cores = ckcm_sweep::pool::default_workers();
        assert_eq!(
            SweepConfig::default().workers(),
            cores.saturating_sub(1).max(1)
        );
        let set = SweepConfig {
            workers: 7,
            ..SweepConfig::default()
        };
        assert_eq!(set.workers(), 7);
    }
}
