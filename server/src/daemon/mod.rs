//! The daemon's core: the registry of rigs, controllers and runs, and every operation the
//! gRPC services expose, in domain types. Handlers convert proto to these types, call
//! one method, and convert back.
//!
//! The operations are grouped by concern: `controllers`, `runs` (a pure run plan,
//! then its launch; listing, deleting) and `safety` (e-stop, reset, leases), all methods
//! of [`Daemon`] over the `registry`, whose ended runs are the `catalog` (rebuilt from
//! the data dir at start, trimmed by retention); the types handlers see are in `views`
//! and `error`; what observers (metrics) read is in `tally`.
//!
//! Locking: one `std::sync::Mutex` around the registry, held only for short, in-memory
//! critical sections: never across an `.await`, a handshake, a path check, a file's
//! creation or deletion, or a wait for a thread (StartRun is reserve → prepare →
//! commit, `start`; reaping and retention are the `janitor`'s, outside it). Each rig's
//! e-stop, lease and run slot are its [`rig_safety::RigSafety`], behind a small lock of
//! its own that the safety calls (EStop, StopRun, Heartbeat, RetainLease) take without
//! the registry's; the order is registry → rig, never the other way. Run threads never
//! take either: they talk to the daemon through their command channel and their
//! `RunStatus` (see [`crate::run`]). Lease and heartbeat timers are lock-free
//! [`crate::run::Deadman`]s, shared with the run loops that read them.

mod catalog;
mod controllers;
pub mod custom_laws;
mod error;
mod free_space;
pub mod ids;
mod janitor;
mod jobs;
mod notices;
mod recordings;
mod registry;
mod replay;
mod rig_safety;
mod run_setup;
mod runs;
mod safety;
mod setpoints;
mod start;
mod stored;
mod sweeps;
mod tally;
mod tunings;
mod views;

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};

use crate::config::DaemonConfig;
use catalog::Catalog;
use ckcm_engine::HaltRule;
use registry::Registry;

pub use custom_laws::{CustomLawView, DeclaredParam, DryRun, ModuleShelf};
pub use error::DaemonError;
pub use ids::{ControllerId, Id, LeaseId, PresetId, RigId, RunId, SweepId, TuningId};
pub use jobs::{JobBase, JobPhase};
pub use notices::{NOTICE_CAPACITY, RunNotice};
pub use recordings::{FILE_PIECE, FilePiece, Produced, REPLAY_BATCH, STREAM_CAPACITY};
pub use replay::{Replay, ReplayItem, ReplayRequest, RunEnd};
pub use setpoints::{BatchAck, MAX_BATCH_POINTS, PointRefusal, SetpointStream};
pub use sweeps::{Follow, ResolvedPlan, SweepRequest, SweepView};
pub use tally::{GoingRun, Observation, RigObservation, RigTotals};
pub use tunings::{PresetRecord, TuneRequest, TuningView};
pub use views::{
    ControllerView, EstopRecord, Latch, LeaseView, RigState, RigView, RunPage, RunPhase, RunQuery,
    RunView, SimulationOverrides, StartRun,
};

/// The daemon.
pub struct Daemon {
    config: DaemonConfig,
    registry: Mutex<Registry>,
    /// Each rig's e-stop, lease and run slot, reached without the registry lock.
    safety: rig_safety::SafetyPlane,
    /// Wakes the janitor (each run's end rings it).
    janitor_bell: Arc<janitor::Bell>,
    /// How many passes the janitor has made (WaitRun waits for the one after a run's
    /// end, so the run is in the catalog and retention applied when it returns).
    tidied: tokio::sync::watch::Sender<u64>,
    next_id: AtomicU64,
    shutting_down: AtomicBool,
    notices: notices::Notices,
    sweeps: sweeps::Sweeps,
    tunings: tunings::Tunings,
    /// Held by a sweep's or a tuning's start across its check of `sweep.max_active`
    /// (over both tables) and its insert: one start at a time, and the two tables'
    /// locks are never taken in both orders.
    job_starts: Mutex<()>,
    /// Custom laws' compiled modules, by SHA-256 (a leaf lock, after the registry's).
    modules: Arc<ModuleShelf>,
}

impl Daemon {
    /// A daemon serving the rigs of `config`, with every earlier run of its data dir in
    /// its catalog (read before it returns), trimmed to the retention limits.
    pub fn new(config: DaemonConfig) -> Arc<Self> {
        let catalog = Catalog::scan(config.server.data_dir.join("runs"));
        let safety = rig_safety::SafetyPlane::new(config.rigs.keys());
        let mut registry = Registry::with_catalog(&config, catalog, &safety);
        let modules = ModuleShelf::new(&config.server.data_dir);
        let (stored_controllers, first_id) = controllers::load(&config, &registry, &modules);
        registry.controllers.extend(stored_controllers);
        let sweeps = sweeps::scan(config.server.data_dir.join("sweeps"));
        let tunings = tunings::Tunings::scan(&config.server.data_dir);
        let janitor_bell = Arc::new(janitor::Bell::default());
        let daemon = Arc::new(Daemon {
            registry: Mutex::new(registry),
            safety,
            janitor_bell: Arc::clone(&janitor_bell),
            tidied: tokio::sync::watch::Sender::new(0),
            config,
            next_id: AtomicU64::new(first_id),
            shutting_down: AtomicBool::new(false),
            notices: notices::Notices::new(),
            sweeps,
            tunings,
            job_starts: Mutex::new(()),
            modules,
        });
        // Module files no stored controller names (a crash between a delete and its
        // file's removal) go before the daemon serves.
        daemon.release_unused_modules();
        daemon.modules.delete_strays();
        // The earlier lives' runs beyond the limits go before the daemon serves.
        daemon.tidy();
        janitor::spawn(Arc::downgrade(&daemon), janitor_bell);
        daemon
    }

    /// The registry, locked (a poisoned lock is taken as is). Held only for in-memory
    /// work: see the locking note above.
    fn registry(&self) -> MutexGuard<'_, Registry> {
        crate::sync::lock(&self.registry)
    }

    /// A new id `{prefix}-{n}` of kind `I` (controllers, stored, and leases), from one
    /// counter that starts past every controller id ever handed out (see
    /// `controllers::load`).
    fn new_id<I: Id>(&self, prefix: &str) -> I {
        I::from_checked(format!(
            "{prefix}-{}",
            self.next_id.fetch_add(1, Ordering::Relaxed)
        ))
    }

    fn shutting_down(&self) -> bool {
        self.shutting_down.load(Ordering::Acquire)
    }

    /// The configuration in force.
    pub fn config(&self) -> &DaemonConfig {
        &self.config
    }

    /// Notices of runs starting and taking updates from now on (see [`RunNotice`]).
    pub fn run_notices(&self) -> tokio::sync::broadcast::Receiver<RunNotice> {
        self.notices.subscribe()
    }

    /// Every rig.
    pub fn list_rigs(&self) -> Vec<RigView> {
        let reg = self.registry();
        reg.rigs
            .keys()
            .filter_map(|id| reg.rig_view(id).ok())
            .collect()
    }

    /// One rig.
    pub fn get_rig(&self, id: &str) -> Result<RigView, DaemonError> {
        self.registry().rig_view(id)
    }

    /// Stops every run with reason SHUTDOWN and waits until their recordings are closed;
    /// returns the ids of the runs (of the daemon's whole life) whose recording failed.
    pub async fn shutdown(&self) -> Vec<String> {
        self.shutting_down.store(true, Ordering::Release);
        // Starts being prepared roll back at their next step; one that commits anyway is
        // halted by its commit. Wait for them to settle (each is bounded by its rig's
        // handshake timeouts), so every run is in the registry below.
        for (_, rig) in self.safety.rigs() {
            if let Some(r) = rig.lock().starting() {
                r.status.request_halt(HaltRule::Shutdown);
            }
        }
        while self.safety.any_starting() {
            tokio::time::sleep(std::time::Duration::from_millis(5)).await;
        }
        let watches: Vec<_> = {
            let reg = self.registry();
            reg.runs
                .values()
                .filter(|r| r.running())
                .map(|r| {
                    r.handle.status.request_halt(HaltRule::Shutdown);
                    r.handle.status.watch_end()
                })
                .collect()
        };
        // Sweeps and tunings after the runs' halts are asked for: a run's safe stop
        // comes first. Each stops within its points' next thousand ticks.
        let sweeps = self.sweeps.cancel_all("the daemon shut down");
        let tunings = self.tunings.cancel_all("the daemon shut down");
        for mut w in watches {
            let _ = w.wait_for(Option::is_some).await;
        }
        jobs::ended(sweeps).await;
        jobs::ended(tunings).await;
        let reg = self.registry();
        let going = reg.runs.iter().filter(|(_, r)| {
            r.handle
                .status
                .ended()
                .is_some_and(|e| e.recording_error.is_some())
        });
        let ended = reg
            .catalog
            .runs()
            .iter()
            .filter(|(_, r)| r.ending.recording_error.is_some());
        let mut unrecorded: Vec<String> = going
            .map(|(id, _)| id.clone())
            .chain(ended.map(|(id, _)| id.clone()))
            .collect();
        unrecorded.sort();
        unrecorded
    }
}

impl Drop for Daemon {
    fn drop(&mut self) {
        self.janitor_bell.close();
    }
}
