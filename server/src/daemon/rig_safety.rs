//! Each rig's safety state, reached without the registry lock: its e-stop latch, its
//! lease, and its run slot (idle, a start being prepared, or its current run's halt
//! cell, heartbeat and lease), so that EStop, Heartbeat, StopRun and RetainLease never
//! wait on a StartRun, a sweep, retention, a catalog scan or another rig's link.
//!
//! Locking: one small mutex per rig, held only to read or swap a few fields: never
//! across I/O, a wait, a handshake or another rig's lock. The registry lock may be held
//! while a rig's is taken (registry → rig), never the other way round, so no safety
//! call ever waits for the registry.

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Instant;

use super::error::{DaemonError, echo};
use super::ids::{ControllerId, LeaseId};
use super::views::{EstopRecord, LeaseView};
use crate::run::{ClockMode, Deadman, RunStatus};

/// A rig's safety state.
#[derive(Default)]
pub(super) struct RigSafety {
    state: Mutex<SafetyState>,
    /// E-stops that latched this rig over the daemon's life (for the metrics).
    estops: AtomicU64,
}

/// What the rig's mutex guards.
#[derive(Default)]
pub(super) struct SafetyState {
    /// The e-stop latched on it, until a reset.
    pub(super) estop: Option<EstopRecord>,
    /// Its lease, if one was acquired and not released.
    pub(super) lease: Option<LeaseEntry>,
    /// Its run: none, one being started, or the last one started.
    pub(super) run: RunSlot,
}

/// A rig's run, as the safety calls see it.
#[derive(Default)]
pub(super) enum RunSlot {
    /// No run started in this daemon's life (or the last start was rolled back).
    #[default]
    Idle,
    /// A StartRun reserved the rig and is preparing the run outside every lock.
    Starting(Reservation),
    /// The last run started on the rig, going or ended.
    Current(CurrentRun),
}

/// A start in progress: the status its run will have, made at the reservation so that an
/// e-stop or a lease take-over during the start reaches it (the start then rolls back).
pub(super) struct Reservation {
    /// Tells this start from a later one.
    pub(super) token: u64,
    pub(super) controller_id: ControllerId,
    pub(super) clock: ClockMode,
    pub(super) lease_id: Option<LeaseId>,
    pub(super) status: Arc<RunStatus>,
}

/// The last run started on a rig.
pub(super) struct CurrentRun {
    pub(super) run_id: String,
    pub(super) status: Arc<RunStatus>,
    pub(super) heartbeat: Option<Arc<Deadman>>,
    pub(super) lease_id: Option<String>,
}

impl CurrentRun {
    pub(super) fn running(&self) -> bool {
        self.status.ended().is_none()
    }
}

/// A rig's lease: who holds it and the timer its retains reset.
pub(super) struct LeaseEntry {
    pub(super) id: LeaseId,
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

impl SafetyState {
    /// The run going (or being started) on the rig: its id (`None` while starting) and
    /// its status.
    pub(super) fn busy(&self) -> Option<(Option<&str>, &Arc<RunStatus>)> {
        match &self.run {
            RunSlot::Idle => None,
            RunSlot::Starting(r) => Some((None, &r.status)),
            RunSlot::Current(c) => c.running().then_some((Some(c.run_id.as_str()), &c.status)),
        }
    }

    /// The current run if it is `run_id`.
    pub(super) fn current(&self, run_id: &str) -> Option<&CurrentRun> {
        match &self.run {
            RunSlot::Current(c) if c.run_id == run_id => Some(c),
            _ => None,
        }
    }

    /// The reservation, if a start is being prepared.
    pub(super) fn starting(&self) -> Option<&Reservation> {
        match &self.run {
            RunSlot::Starting(r) => Some(r),
            _ => None,
        }
    }

    /// The lease if it is live.
    pub(super) fn live_lease(&self) -> Option<&LeaseEntry> {
        self.lease.as_ref().filter(|l| l.live())
    }

    /// Checks that a command on rig `rig_id` may go ahead under `lease_id`; returns the
    /// lease's timer when the command runs under a live lease.
    pub(super) fn check_lease(
        &self,
        rig_id: &str,
        lease_id: Option<&str>,
    ) -> Result<Option<Arc<Deadman>>, DaemonError> {
        match (self.live_lease(), lease_id) {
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
}

impl RigSafety {
    /// The rig's state, locked (a poisoned lock is taken as is: every field stays
    /// consistent on its own).
    pub(super) fn lock(&self) -> MutexGuard<'_, SafetyState> {
        crate::sync::lock(&self.state)
    }

    /// Counts an e-stop that latched the rig.
    pub(super) fn count_estop(&self) {
        self.estops.fetch_add(1, Ordering::Relaxed);
    }

    /// E-stops that latched the rig so far.
    pub(super) fn estops(&self) -> u64 {
        self.estops.load(Ordering::Relaxed)
    }
}

/// Every rig's safety state, by rig id. The set of rigs is fixed at start, so the map
/// itself is never locked.
#[derive(Default)]
pub(super) struct SafetyPlane {
    rigs: BTreeMap<String, Arc<RigSafety>>,
    next_token: AtomicU64,
}

impl SafetyPlane {
    /// One idle, unlatched state for each of `rig_ids`.
    pub(super) fn new<'a>(rig_ids: impl IntoIterator<Item = &'a String>) -> Self {
        SafetyPlane {
            rigs: rig_ids
                .into_iter()
                .map(|id| (id.clone(), Arc::default()))
                .collect(),
            next_token: AtomicU64::new(1),
        }
    }

    /// The rig `id`'s state, if it is configured.
    pub(super) fn rig(&self, id: &str) -> Option<&Arc<RigSafety>> {
        self.rigs.get(id)
    }

    /// Every rig, in id order.
    pub(super) fn rigs(&self) -> impl Iterator<Item = (&String, &Arc<RigSafety>)> {
        self.rigs.iter()
    }

    /// A token no earlier reservation had.
    pub(super) fn token(&self) -> u64 {
        self.next_token.fetch_add(1, Ordering::Relaxed)
    }

    /// The rig whose current run is `run_id`, with its state locked.
    pub(super) fn find_run(&self, run_id: &str) -> Option<(&String, MutexGuard<'_, SafetyState>)> {
        self.rigs.iter().find_map(|(id, rig)| {
            let state = rig.lock();
            state.current(run_id).is_some().then_some((id, state))
        })
    }

    /// The rig whose lease is `lease_id`, with its state locked.
    pub(super) fn find_lease(
        &self,
        lease_id: &str,
    ) -> Option<(&String, MutexGuard<'_, SafetyState>)> {
        self.rigs.iter().find_map(|(id, rig)| {
            let state = rig.lock();
            state
                .lease
                .as_ref()
                .is_some_and(|l| l.id == lease_id)
                .then_some((id, state))
        })
    }

    /// Starts being prepared now with `clock` (for the accelerated-runs cap).
    pub(super) fn starting_with(&self, clock: ClockMode) -> usize {
        self.rigs
            .values()
            .filter(|r| r.lock().starting().is_some_and(|s| s.clock == clock))
            .count()
    }

    /// Whether any start is being prepared (shutdown waits for them to settle).
    pub(super) fn any_starting(&self) -> bool {
        self.rigs.values().any(|r| r.lock().starting().is_some())
    }
}
