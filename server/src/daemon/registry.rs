//! The registry: every rig, controller and run the daemon knows, the lookups that turn
//! an unknown id into NOT_FOUND, the rules that derive a rig's state (its going run, its
//! latch, its lease), and the views handlers get.
//!
//! It is plain data behind the daemon's one mutex (see the locking note in
//! [`super`]): nothing here locks, waits or spawns.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use ckcm_control::ControllerConfig;

use super::error::{DaemonError, echo};
use super::views::{ControllerView, EstopRecord, Latch, LeaseView, RigView, RunView};
use crate::config::{DaemonConfig, RigConfig};
use crate::run::{ClockMode, Deadman, RunHandle};

/// Ids end in a number from one daemon-wide counter: sorting by it lists oldest first
/// (the map's string order would put `run-10` before `run-2`).
pub(super) fn creation_order(id: &str) -> u64 {
    id.rsplit('-')
        .next()
        .and_then(|n| n.parse().ok())
        .unwrap_or(u64::MAX)
}

/// The entry `id` of `map`, or NOT_FOUND naming `kind`.
fn entry<'a, T>(
    map: &'a BTreeMap<String, T>,
    kind: &'static str,
    id: &str,
) -> Result<&'a T, DaemonError> {
    map.get(id).ok_or_else(|| DaemonError::not_found(kind, id))
}

/// The entry `id` of `map` to change, or NOT_FOUND naming `kind`.
fn entry_mut<'a, T>(
    map: &'a mut BTreeMap<String, T>,
    kind: &'static str,
    id: &str,
) -> Result<&'a mut T, DaemonError> {
    map.get_mut(id)
        .ok_or_else(|| DaemonError::not_found(kind, id))
}

/// A configured rig and what happened on it.
pub(super) struct RigEntry {
    pub(super) config: RigConfig,
    /// The latest run started on this rig (running or ended).
    pub(super) last_run: Option<String>,
    pub(super) estop: Option<EstopRecord>,
    /// The run whose latched end a reset acknowledged.
    pub(super) reset_run: Option<String>,
    pub(super) lease: Option<LeaseEntry>,
}

/// A rig's lease: who holds it and the timer its retains reset.
pub(super) struct LeaseEntry {
    pub(super) id: String,
    pub(super) holder: String,
    pub(super) timer: Arc<Deadman>,
    pub(super) acquired_unix_s: f64,
    pub(super) taken_over_from: Option<String>,
}

impl LeaseEntry {
    /// Whether it was retained within its timeout (a stale lease binds no one).
    pub(super) fn live(&self) -> bool {
        self.timer.lapsed(Instant::now()).is_none()
    }

    pub(super) fn view(&self, rig_id: &str) -> LeaseView {
        let now = Instant::now();
        LeaseView {
            id: self.id.clone(),
            rig_id: rig_id.to_owned(),
            holder: self.holder.clone(),
            timeout_s: self.timer.window().as_secs_f64(),
            stale: self.timer.lapsed(now).is_some(),
            since_retained_s: self.timer.since_last(now).as_secs_f64(),
            acquired_unix_s: self.acquired_unix_s,
            taken_over_from: self.taken_over_from.clone(),
        }
    }
}

/// A controller: its rig and its parameters.
pub(super) struct ControllerEntry {
    pub(super) rig_id: String,
    pub(super) config: ControllerConfig,
}

/// A started run (going or ended) and the handle to its threads.
pub(super) struct RunEntry {
    pub(super) rig_id: String,
    pub(super) controller_id: String,
    pub(super) clock: ClockMode,
    pub(super) period_s: f64,
    pub(super) total_ticks: u64,
    pub(super) recording_path: PathBuf,
    pub(super) handle: RunHandle,
    pub(super) heartbeat: Option<Arc<Deadman>>,
    pub(super) lease_id: Option<String>,
    /// The law, gains and options in effect: the start's, then each accepted update's.
    pub(super) spec: ControllerConfig,
    /// Accepted mid-run updates.
    pub(super) updates: u64,
}

impl RunEntry {
    pub(super) fn running(&self) -> bool {
        self.handle.status.ended().is_none()
    }
}

/// Every rig, controller and run, by id.
pub(super) struct Registry {
    pub(super) rigs: BTreeMap<String, RigEntry>,
    pub(super) controllers: BTreeMap<String, ControllerEntry>,
    pub(super) runs: BTreeMap<String, RunEntry>,
}

impl Registry {
    /// The rigs of `config`, idle, with no controllers or runs.
    pub(super) fn new(config: &DaemonConfig) -> Self {
        let rigs = config
            .rigs
            .iter()
            .map(|(id, rig)| {
                let entry = RigEntry {
                    config: rig.clone(),
                    last_run: None,
                    estop: None,
                    reset_run: None,
                    lease: None,
                };
                (id.clone(), entry)
            })
            .collect();
        Registry {
            rigs,
            controllers: BTreeMap::new(),
            runs: BTreeMap::new(),
        }
    }

    /// The rig `id`, or NOT_FOUND.
    pub(super) fn rig(&self, id: &str) -> Result<&RigEntry, DaemonError> {
        entry(&self.rigs, "rig", id)
    }

    /// The rig `id` to change, or NOT_FOUND.
    pub(super) fn rig_mut(&mut self, id: &str) -> Result<&mut RigEntry, DaemonError> {
        entry_mut(&mut self.rigs, "rig", id)
    }

    /// The controller `id`, or NOT_FOUND.
    pub(super) fn controller(&self, id: &str) -> Result<&ControllerEntry, DaemonError> {
        entry(&self.controllers, "controller", id)
    }

    /// The controller `id` to change, or NOT_FOUND.
    pub(super) fn controller_mut(&mut self, id: &str) -> Result<&mut ControllerEntry, DaemonError> {
        entry_mut(&mut self.controllers, "controller", id)
    }

    /// The run `id`, or NOT_FOUND.
    pub(super) fn run(&self, id: &str) -> Result<&RunEntry, DaemonError> {
        entry(&self.runs, "run", id)
    }

    /// The rig whose current lease is `lease_id`, or NOT_FOUND.
    pub(super) fn rig_of_lease(&self, lease_id: &str) -> Result<String, DaemonError> {
        self.rigs
            .iter()
            .find(|(_, r)| r.lease.as_ref().is_some_and(|l| l.id == lease_id))
            .map(|(id, _)| id.clone())
            .ok_or_else(|| DaemonError::not_found("lease", lease_id))
    }

    /// The run going on the rig, if any.
    pub(super) fn active_run_of_rig(&self, rig_id: &str) -> Option<&str> {
        let run_id = self.rigs.get(rig_id)?.last_run.as_deref()?;
        self.runs
            .get(run_id)
            .filter(|r| r.running())
            .map(|_| run_id)
    }

    /// The latched end of the rig's last run, unless a reset acknowledged it.
    pub(super) fn latch_of_rig(&self, rig_id: &str) -> Option<Latch> {
        let rig = self.rigs.get(rig_id)?;
        let run_id = rig.last_run.as_ref()?;
        if rig.reset_run.as_ref() == Some(run_id) {
            return None;
        }
        let end = self.runs.get(run_id)?.handle.status.ended()?;
        end.reason.latches().then(|| Latch {
            run_id: run_id.clone(),
            reason: end.reason,
            halt: end.halt,
            fault: end.fault,
        })
    }

    /// Checks that a command on `rig_id` may go ahead under `lease_id`; returns the
    /// lease's timer when the command runs under a live lease.
    pub(super) fn check_lease(
        &self,
        rig_id: &str,
        lease_id: Option<&str>,
    ) -> Result<Option<Arc<Deadman>>, DaemonError> {
        let live = self
            .rigs
            .get(rig_id)
            .and_then(|r| r.lease.as_ref())
            .filter(|l| l.live());
        match (live, lease_id) {
            (Some(l), Some(id)) if l.id == id => Ok(Some(Arc::clone(&l.timer))),
            (Some(l), _) => Err(DaemonError::FailedPrecondition(format!(
                "rig `{rig_id}` is leased by `{}` (lease `{}`); commands need that lease — wait until it goes stale ({} s without a retain) or take it over (AcquireLease with take_over)",
                l.holder,
                l.id,
                l.timer.window().as_secs_f64()
            ))),
            // The one id quoted here that no lookup has matched: bounded.
            (None, Some(id)) => Err(DaemonError::FailedPrecondition(format!(
                "lease_id: `{}` is not the current lease of rig `{rig_id}` (it went stale, was released or taken over); acquire the lease again",
                echo(id)
            ))),
            (None, None) => Ok(None),
        }
    }

    /// The run the controller is going in, if any.
    pub(super) fn active_run_of_controller(&self, controller_id: &str) -> Option<&str> {
        self.runs
            .iter()
            .find(|(_, r)| r.controller_id == controller_id && r.running())
            .map(|(id, _)| id.as_str())
    }

    /// The rig `id` as handlers see it.
    pub(super) fn rig_view(&self, id: &str) -> Result<RigView, DaemonError> {
        let rig = self.rig(id)?;
        let active_run = self.active_run_of_rig(id).map(str::to_owned);
        Ok(RigView {
            id: id.to_owned(),
            config: rig.config.clone(),
            latch: active_run
                .is_none()
                .then(|| self.latch_of_rig(id))
                .flatten(),
            active_run,
            estop: rig.estop.clone(),
            lease: rig.lease.as_ref().map(|l| l.view(id)),
        })
    }

    /// The controller `id` as handlers see it.
    pub(super) fn controller_view(&self, id: &str) -> Result<ControllerView, DaemonError> {
        let c = self.controller(id)?;
        Ok(ControllerView {
            id: id.to_owned(),
            rig_id: c.rig_id.clone(),
            config: c.config.clone(),
            active_run: self.active_run_of_controller(id).map(str::to_owned),
        })
    }

    /// Records an update run `run_id` took: its parameters are in effect from now on.
    pub(super) fn note_update(&mut self, run_id: &str, spec: ControllerConfig) {
        if let Some(run) = self.runs.get_mut(run_id) {
            run.spec = spec;
            run.updates += 1;
        }
    }

    /// The run `id` as handlers see it.
    pub(super) fn run_view(&self, id: &str) -> Result<RunView, DaemonError> {
        let r = self.run(id)?;
        let status = &r.handle.status;
        Ok(RunView {
            id: id.to_owned(),
            rig_id: r.rig_id.clone(),
            controller_id: r.controller_id.clone(),
            law: r.spec.law.kind(),
            spec: r.spec.clone(),
            updates: r.updates,
            clock: r.clock,
            period_s: r.period_s,
            total_ticks: r.total_ticks,
            ticks_done: status.ticks_done(),
            live: status.live(),
            ended: status.ended(),
            telemetry_dropped: r.handle.hub.dropped(),
            recording_path: r.recording_path.clone(),
            started_unix_s: status.started_unix_s(),
            realtime_elevated: status.elevated(),
            heartbeat_window_s: r.heartbeat.as_ref().map(|h| h.window().as_secs_f64()),
            lease_id: r.lease_id.clone(),
        })
    }
}
