//! The daemon's core: the registry of rigs, controllers and runs, and every operation the
//! gRPC services expose, in domain types. Handlers convert proto to these types, call
//! one method, and convert back.
//!
//! The operations are grouped by concern: `controllers`, `runs` (a pure run plan,
//! then its launch) and `safety` (e-stop, reset, leases), all methods of [`Daemon`]
//! over the `registry`; the types handlers see are in `views` and `error`.
//!
//! Locking: one `std::sync::Mutex` around the registry, held only for short, non-async
//! critical sections (never across an `.await`). Run threads never take it: they talk
//! to the daemon through their command channel and their `RunStatus` (see
//! [`crate::run`]). Lease and heartbeat timers are lock-free [`crate::run::Deadman`]s,
//! shared with the run loops that read them.

mod controllers;
mod error;
mod recordings;
mod registry;
mod replay;
mod runs;
mod safety;
mod views;

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};

use crate::config::DaemonConfig;
use ckcm_engine::HaltRule;
use registry::Registry;

pub use error::DaemonError;
pub use recordings::{FILE_PIECE, FilePiece, Produced, REPLAY_BATCH, STREAM_CAPACITY};
pub use replay::{Replay, ReplayItem, ReplayRequest, RunEnd};
pub use views::{
    ControllerView, EstopRecord, Latch, LeaseView, RigView, RunView, SimulationOverrides, StartRun,
};

/// The daemon.
pub struct Daemon {
    config: DaemonConfig,
    registry: Mutex<Registry>,
    next_id: AtomicU64,
    shutting_down: AtomicBool,
}

impl Daemon {
    /// A daemon serving the rigs of `config`.
    pub fn new(config: DaemonConfig) -> Arc<Self> {
        Arc::new(Daemon {
            registry: Mutex::new(Registry::new(&config)),
            config,
            next_id: AtomicU64::new(1),
            shutting_down: AtomicBool::new(false),
        })
    }

    /// The registry, locked (a poisoned lock is taken as is).
    fn registry(&self) -> MutexGuard<'_, Registry> {
        self.registry.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// A new id `{prefix}-{n}`, from one counter for every kind of id.
    fn new_id(&self, prefix: &str) -> String {
        format!("{prefix}-{}", self.next_id.fetch_add(1, Ordering::Relaxed))
    }

    fn shutting_down(&self) -> bool {
        self.shutting_down.load(Ordering::Acquire)
    }

    /// The configuration in force.
    pub fn config(&self) -> &DaemonConfig {
        &self.config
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
        for mut w in watches {
            let _ = w.wait_for(Option::is_some).await;
        }
        let reg = self.registry();
        let mut unrecorded: Vec<String> = reg
            .runs
            .iter()
            .filter(|(_, r)| {
                r.handle
                    .status
                    .ended()
                    .is_some_and(|e| e.recording_error.is_some())
            })
            .map(|(id, _)| id.clone())
            .collect();
        unrecorded.sort_by_key(|id| registry::creation_order(id));
        unrecorded
    }
}
