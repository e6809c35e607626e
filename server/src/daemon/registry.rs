//! The registry: every rig, controller and run the daemon knows (going runs with their
//! threads' handles; ended ones, compact, in the [`Catalog`]), the lookups that turn an
//! unknown id into NOT_FOUND, the rules that derive a rig's state (its going run, its
//! latch, its lease), and the views handlers get.
//!
//! It is plain data behind the daemon's registry mutex (see the locking note in
//! [`super`]): nothing here waits or spawns; the only lock taken here is a rig's
//! [`RigSafety`] (registry → rig, never the other way).

use std::borrow::Borrow;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;

use ckcm_control::ControllerConfig;

use super::catalog::{Catalog, EndedRun, run_id};
use super::error::DaemonError;
use super::ids::{ControllerId, Id, RigId, RunId};
use super::rig_safety::{RigSafety, SafetyPlane};
use super::tally::RigTotals;
use super::views::{ControllerView, Latch, RigView, RunView};
use crate::config::{DaemonConfig, RigConfig, RigKindConfig};
use crate::link::RigLink;
use crate::run::{ClockMode, Deadman, EndRecord, LiveSnapshot, RunHandle};
use crate::wall_clock::unix_now;
use ckcm_engine::MetricsAccumulator;

/// Controller (and lease) ids end in a number from one in-memory counter: sorting by it
/// lists oldest first (the map's string order would put `ctl-10` before `ctl-2`). Run
/// ids need none: they are fixed-width times, whose string order is creation order.
pub(super) fn creation_order(id: &str) -> u64 {
    id.rsplit('-')
        .next()
        .and_then(|n| n.parse().ok())
        .unwrap_or(u64::MAX)
}

/// The entry `id` of `map`, or NOT_FOUND naming the kind of `I`.
fn entry<'a, I: Id + Ord + Borrow<str>, T>(
    map: &'a BTreeMap<I, T>,
    id: &str,
) -> Result<&'a T, DaemonError> {
    map.get(id).ok_or_else(|| DaemonError::not_found::<I>(id))
}

/// The entry `id` of `map` to change, or NOT_FOUND naming the kind of `I`.
fn entry_mut<'a, I: Id + Ord + Borrow<str>, T>(
    map: &'a mut BTreeMap<I, T>,
    id: &str,
) -> Result<&'a mut T, DaemonError> {
    map.get_mut(id)
        .ok_or_else(|| DaemonError::not_found::<I>(id))
}

/// A configured rig and what happened on it.
pub(super) struct RigEntry {
    pub(super) config: RigConfig,
    /// The latest run started on this rig (running or ended).
    pub(super) last_run: Option<String>,
    /// The run whose latched end a reset acknowledged.
    pub(super) reset_run: Option<String>,
    /// Its e-stop, lease and run slot, shared with the safety calls (which take only
    /// this, never the registry).
    pub(super) safety: Arc<RigSafety>,
    /// The link of a remote rig (`None`: simulated, or its socket could not be opened,
    /// see `link_error`).
    pub(super) link: Option<Arc<RigLink>>,
    pub(super) link_error: Option<String>,
    /// What happened on it over the daemon's life (ended runs folded in at their reap).
    pub(super) totals: RigTotals,
    /// The link statistics of its last ended run that had a link.
    pub(super) last_link: Option<crate::outcome::LinkSummary>,
}

/// A controller: its rig and its parameters.
pub(super) struct ControllerEntry {
    pub(super) rig_id: String,
    pub(super) config: ControllerConfig,
    /// A custom law's module, parameters in effect and dry run (`None`: a built-in law).
    pub(super) custom: Option<super::custom_laws::CustomLawView>,
}

/// A going run (or one that just ended and is not yet moved to the catalog) and the
/// handle to its threads.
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
    /// A streamed run's feed, taken by one StreamSetpoints call at a time (`None`: the
    /// run's path is known ahead).
    pub(super) setpoints: Option<Arc<super::setpoints::SetpointSlot>>,
}

impl RunEntry {
    pub(super) fn running(&self) -> bool {
        self.handle.status.ended().is_none()
    }

    /// The compact record of this run, ended with `end`: its threads, hub and timers go.
    fn into_ended(self, end: EndRecord, recording_bytes: u64) -> EndedRun {
        let status = &self.handle.status;
        EndedRun {
            recording_bytes,
            started_unix_s: status.started_unix_s(),
            realtime_elevated: status.elevated(),
            realtime_cpus: status.pinned_cpus().to_vec(),
            telemetry_dropped: self.handle.hub.dropped(),
            heartbeat_window_s: self.heartbeat.as_ref().map(|h| h.window().as_secs_f64()),
            ending: Box::new(end),
            rig_id: self.rig_id,
            controller_id: self.controller_id,
            clock: self.clock,
            period_s: self.period_s,
            total_ticks: self.total_ticks,
            spec: self.spec,
            updates: self.updates,
            lease_id: self.lease_id,
        }
    }
}

/// The size of a file, bytes (0 if it cannot be read).
pub(super) fn file_bytes(path: &std::path::Path) -> u64 {
    std::fs::metadata(path).map_or(0, |m| m.len())
}

/// A run, going or ended.
pub(super) enum RunRef<'a> {
    Going(&'a RunEntry),
    Ended(&'a EndedRun),
}

/// Every rig, controller and run, by id.
pub(super) struct Registry {
    pub(super) rigs: BTreeMap<RigId, RigEntry>,
    pub(super) controllers: BTreeMap<ControllerId, ControllerEntry>,
    /// Going runs (and just-ended ones until [`Registry::reap`] moves them).
    pub(super) runs: BTreeMap<String, RunEntry>,
    /// Ended runs, of this life and earlier ones.
    pub(super) catalog: Catalog,
    /// The millisecond of the last run id issued (or the catalog's newest).
    last_run_ms: Option<u64>,
}

impl Registry {
    /// The rigs of `config`, idle, no controllers, and the ended runs of `catalog`; each
    /// rig's safety state is `safety`'s.
    pub(super) fn with_catalog(
        config: &DaemonConfig,
        catalog: Catalog,
        safety: &SafetyPlane,
    ) -> Self {
        let rigs = config
            .rigs
            .iter()
            .map(|(id, rig)| {
                let (link, link_error) = match &rig.remote {
                    Some(remote) if rig.kind == RigKindConfig::Remote => {
                        let limits = rig.force_limit_n.unwrap_or(crate::config::rig::DEFAULT_FORCE_LIMIT_N);
                        match RigLink::start(id, remote, limits) {
                            Ok(link) => (Some(Arc::new(link)), None),
                            Err(e) => {
                                tracing::error!(rig = %id, error = %e, "cannot open the rig's link socket");
                                (None, Some(format!("its link socket could not be opened: {e}")))
                            }
                        }
                    }
                    _ => (None, None),
                };
                let entry = RigEntry {
                    config: rig.clone(),
                    last_run: None,
                    reset_run: None,
                    safety: Arc::clone(safety.rig(id).expect("one safety state per configured rig")),
                    link,
                    link_error,
                    totals: RigTotals::default(),
                    last_link: None,
                };
                // Checked by the configuration (`rigs.<id>`).
                (RigId::from_checked(id.clone()), entry)
            })
            .collect();
        // The newest id of this format decides; older builds' ids (`run-2`) cannot clash.
        let last_run_ms = catalog.runs().keys().rev().find_map(|id| run_id::parse(id));
        Registry {
            rigs,
            controllers: BTreeMap::new(),
            runs: BTreeMap::new(),
            catalog,
            last_run_ms,
        }
    }

    /// A new run id: the wall clock's millisecond, or one past the last id issued or
    /// listed if the clock says otherwise.
    pub(super) fn new_run_id(&mut self) -> String {
        let now_ms = (unix_now() * 1000.0) as u64;
        let ms = run_id::next_ms(now_ms, self.last_run_ms);
        self.last_run_ms = Some(ms);
        run_id::format(ms)
    }

    /// The going runs that have ended (their recordings closed) and wait to be moved to
    /// the catalog, with their files (the janitor reads their sizes outside the lock).
    pub(super) fn ended_going(&self) -> Vec<(String, PathBuf)> {
        self.runs
            .iter()
            .filter(|(_, r)| !r.running())
            .map(|(id, r)| (id.clone(), r.recording_path.clone()))
            .collect()
    }

    /// Moves the ended runs of `sizes` (id, recording bytes) to the catalog as compact
    /// records; returns how many.
    pub(super) fn reap(&mut self, sizes: &[(String, u64)]) -> usize {
        let ended: Vec<(String, u64, EndRecord)> = sizes
            .iter()
            .filter_map(|(id, bytes)| {
                Some((
                    id.clone(),
                    *bytes,
                    self.runs.get(id)?.handle.status.ended()?,
                ))
            })
            .collect();
        for (id, bytes, end) in &ended {
            let entry = self.runs.remove(id).expect("listed above");
            // Final: the loop and the drain thread are done with them.
            let side = entry.handle.status.side();
            if let Some(rig) = self.rigs.get_mut(entry.rig_id.as_str()) {
                rig.totals.add_setpoints(&entry);
            }
            let ended = entry.into_ended(end.clone(), *bytes);
            if let Some(rig) = self.rigs.get_mut(ended.rig_id.as_str()) {
                rig.totals
                    .fold_ended(&side, end, ended.telemetry_dropped, ended.recording_bytes);
                rig.last_link = side.link.or(rig.last_link);
            }
            self.catalog.insert(id.clone(), ended);
        }
        ended.len()
    }

    /// The run `id`, going or ended, or NOT_FOUND.
    pub(super) fn lookup(&self, id: &str) -> Result<RunRef<'_>, DaemonError> {
        match (self.runs.get(id), self.catalog.get(id)) {
            (Some(going), _) => Ok(RunRef::Going(going)),
            (None, Some(ended)) => Ok(RunRef::Ended(ended)),
            (None, None) => Err(DaemonError::not_found::<RunId>(id)),
        }
    }

    /// Whether run `id` latches its rig now (so retention and DeleteRun keep it).
    pub(super) fn latches_a_rig(&self, id: &str) -> bool {
        self.catalog.get(id).is_some_and(|r| {
            self.latch_of_rig(&r.rig_id)
                .is_some_and(|latch| latch.run_id == id)
        })
    }

    /// The rig `id`, or NOT_FOUND.
    pub(super) fn rig(&self, id: &str) -> Result<&RigEntry, DaemonError> {
        entry(&self.rigs, id)
    }

    /// The rig `id` to change, or NOT_FOUND.
    pub(super) fn rig_mut(&mut self, id: &str) -> Result<&mut RigEntry, DaemonError> {
        entry_mut(&mut self.rigs, id)
    }

    /// The controller `id`, or NOT_FOUND.
    pub(super) fn controller(&self, id: &str) -> Result<&ControllerEntry, DaemonError> {
        entry(&self.controllers, id)
    }

    /// The controller `id` to change, or NOT_FOUND.
    pub(super) fn controller_mut(&mut self, id: &str) -> Result<&mut ControllerEntry, DaemonError> {
        entry_mut(&mut self.controllers, id)
    }

    /// The run going on the rig, if any.
    pub(super) fn active_run_of_rig(&self, rig_id: &str) -> Option<&str> {
        let run_id = self.rigs.get(rig_id)?.last_run.as_deref()?;
        self.runs
            .get(run_id)
            .filter(|r| r.running())
            .map(|_| run_id)
    }

    /// The latched end of the rig's last run, unless a reset acknowledged it. Only runs
    /// of this daemon's life latch (`last_run` starts empty): an earlier run's end never
    /// does.
    pub(super) fn latch_of_rig(&self, rig_id: &str) -> Option<Latch> {
        let rig = self.rigs.get(rig_id)?;
        let run_id = rig.last_run.as_ref()?;
        if rig.reset_run.as_ref() == Some(run_id) {
            return None;
        }
        let end = match self.lookup(run_id).ok()? {
            RunRef::Going(r) => r.handle.status.ended()?,
            RunRef::Ended(r) => (*r.ending).clone(),
        };
        end.reason.latches().then(|| Latch {
            run_id: run_id.clone(),
            reason: end.reason,
            halt: end.halt,
            fault: end.fault,
        })
    }

    /// Checks that a command on `rig_id` may go ahead under `lease_id` (see
    /// [`super::rig_safety::SafetyState::check_lease`]).
    pub(super) fn check_lease(
        &self,
        rig_id: &str,
        lease_id: Option<&str>,
    ) -> Result<Option<Arc<Deadman>>, DaemonError> {
        self.rig(rig_id)?
            .safety
            .lock()
            .check_lease(rig_id, lease_id)
    }

    /// The rig a StartRun is preparing a run of controller `controller_id` on, if any:
    /// its parameters are copied, so it may not change or go until the start settles.
    pub(super) fn starting_with_controller(&self, controller_id: &str) -> Option<&str> {
        self.rigs
            .iter()
            .find(|(_, r)| {
                r.safety
                    .lock()
                    .starting()
                    .is_some_and(|s| s.controller_id == controller_id)
            })
            .map(|(id, _)| id.as_str())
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
        let (key, rig) = self
            .rigs
            .get_key_value(id)
            .ok_or_else(|| DaemonError::not_found::<RigId>(id))?;
        let active_run = self.active_run_of_rig(id).map(str::to_owned);
        let (estop, lease, starting) = {
            let safety = rig.safety.lock();
            (
                safety.estop.clone(),
                safety.lease.as_ref().map(|l| l.view(id)),
                safety.starting().is_some(),
            )
        };
        Ok(RigView {
            id: key.clone(),
            config: rig.config.clone(),
            latch: active_run
                .is_none()
                .then(|| self.latch_of_rig(id))
                .flatten(),
            active_run,
            starting,
            estop,
            lease,
            link: rig.link.as_ref().map(|l| l.view()),
        })
    }

    /// The controller `id` as handlers see it.
    pub(super) fn controller_view(&self, id: &str) -> Result<ControllerView, DaemonError> {
        let (key, c) = self
            .controllers
            .get_key_value(id)
            .ok_or_else(|| DaemonError::not_found::<ControllerId>(id))?;
        Ok(ControllerView {
            id: key.clone(),
            rig_id: c.rig_id.clone(),
            config: c.config.clone(),
            active_run: self.active_run_of_controller(id).map(str::to_owned),
            custom: c.custom.clone(),
        })
    }

    /// The digests of the modules the controllers name (what the module store keeps).
    pub(super) fn modules_named(&self) -> std::collections::BTreeSet<String> {
        self.controllers
            .values()
            .filter_map(|c| match &c.config.law {
                ckcm_control::LawParams::Custom(p) => Some(p.module_sha256.clone()),
                _ => None,
            })
            .collect()
    }

    /// Records an update run `run_id` took: its parameters are in effect from now on.
    /// Returns how many updates the run has taken, this one included (the number the
    /// loop gave its recorded event).
    pub(super) fn note_update(&mut self, run_id: &str, spec: ControllerConfig) -> u64 {
        match self.runs.get_mut(run_id) {
            Some(run) => {
                run.spec = spec;
                run.updates += 1;
                run.updates
            }
            None => 0,
        }
    }

    /// The run `id` as handlers see it.
    pub(super) fn run_view(&self, id: &str) -> Result<RunView, DaemonError> {
        let r = match self.lookup(id)? {
            RunRef::Going(r) => r,
            RunRef::Ended(r) => return Ok(ended_view(id, r, self.catalog.path(id))),
        };
        let status = &r.handle.status;
        let base = base_view(id, &r.rig_id, &r.controller_id, &r.spec, r.updates);
        Ok(RunView {
            clock: r.clock,
            period_s: r.period_s,
            total_ticks: r.total_ticks,
            ticks_done: status.ticks_done(),
            live: status.live(),
            ended: status.ended(),
            telemetry_dropped: r.handle.hub.dropped(),
            recording_bytes: file_bytes(&r.recording_path),
            recording_path: r.recording_path.clone(),
            started_unix_s: status.started_unix_s(),
            realtime_elevated: status.elevated(),
            realtime_cpus: status.pinned_cpus().to_vec(),
            heartbeat_window_s: r.heartbeat.as_ref().map(|h| h.window().as_secs_f64()),
            lease_id: r.lease_id.clone(),
            link_local_address: self
                .rigs
                .get(r.rig_id.as_str())
                .and_then(|rig| rig.link.as_ref())
                .and_then(|l| l.view().local_address),
            ..base
        })
    }
}

/// What a going and an ended run's views share, the rest zero.
fn base_view(
    id: &str,
    rig_id: &str,
    controller_id: &str,
    spec: &ControllerConfig,
    updates: u64,
) -> RunView {
    RunView {
        id: id.to_owned(),
        rig_id: rig_id.to_owned(),
        controller_id: controller_id.to_owned(),
        law: spec.law.kind(),
        spec: spec.clone(),
        updates,
        clock: ClockMode::Accelerated,
        period_s: 0.0,
        total_ticks: 0,
        ticks_done: 0,
        live: LiveSnapshot {
            metrics: MetricsAccumulator::new(),
            timing: Default::default(),
            saturated_ticks: [0; 2],
            link: None,
        },
        ended: None,
        telemetry_dropped: 0,
        recording_path: PathBuf::new(),
        recording_bytes: 0,
        started_unix_s: 0.0,
        realtime_elevated: false,
        realtime_cpus: Vec::new(),
        heartbeat_window_s: None,
        lease_id: None,
        link_local_address: None,
    }
}

/// The view of the ended run `id`, whose file is `recording_path`.
pub(super) fn ended_view(id: &str, r: &EndedRun, recording_path: PathBuf) -> RunView {
    RunView {
        clock: r.clock,
        period_s: r.period_s,
        total_ticks: r.total_ticks,
        ticks_done: r.ticks(),
        live: LiveSnapshot {
            metrics: MetricsAccumulator::new(),
            timing: Default::default(),
            saturated_ticks: r.ending.saturated_ticks,
            link: None,
        },
        ended: Some((*r.ending).clone()),
        telemetry_dropped: r.telemetry_dropped,
        recording_path,
        recording_bytes: r.recording_bytes,
        started_unix_s: r.started_unix_s,
        realtime_elevated: r.realtime_elevated,
        realtime_cpus: r.realtime_cpus.clone(),
        heartbeat_window_s: r.heartbeat_window_s,
        lease_id: r.lease_id.clone(),
        ..base_view(id, &r.rig_id, &r.controller_id, &r.spec, r.updates)
    }
}
