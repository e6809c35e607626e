//! The janitor: a background thread, woken by each run's end (and once a minute, for
//! the age limit), that moves ended runs to the catalog and applies the retention
//! limits. It reads file sizes and deletes files outside the registry lock, taking the
//! lock only to list, to move entries, and to put back an entry whose file could not be
//! deleted; so no request, and no safety call, waits on its file work.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex, Weak};
use std::time::Duration;

use super::Daemon;
use super::catalog::delete_file;
use super::registry::file_bytes;
use crate::wall_clock::unix_now;

/// How long the janitor sleeps without a ring: the age limit is applied at least this
/// often.
const IDLE_WAKE: Duration = Duration::from_secs(60);

/// What wakes the janitor: rung by each run's drain thread once its end is out.
#[derive(Default)]
pub(super) struct Bell {
    rung: Mutex<bool>,
    wake: Condvar,
    closed: AtomicBool,
}

impl Bell {
    /// Wakes the janitor (never blocks for long: the lock guards one flag).
    pub(super) fn ring(&self) {
        *crate::sync::lock(&self.rung) = true;
        self.wake.notify_one();
    }

    /// Tells the janitor to exit.
    pub(super) fn close(&self) {
        self.closed.store(true, Ordering::Release);
        self.ring();
    }

    /// Waits for a ring or `timeout`; `false` once closed.
    fn wait(&self, timeout: Duration) -> bool {
        let rung = crate::sync::lock(&self.rung);
        let (mut rung, _) = self
            .wake
            .wait_timeout_while(rung, timeout, |r| {
                !*r && !self.closed.load(Ordering::Acquire)
            })
            .unwrap_or_else(|p| p.into_inner());
        *rung = false;
        !self.closed.load(Ordering::Acquire)
    }
}

/// Starts the janitor of `daemon`, woken by `bell`; it exits when the bell is closed
/// or the daemon is gone.
pub(super) fn spawn(daemon: Weak<Daemon>, bell: Arc<Bell>) {
    let spawned = std::thread::Builder::new()
        .name("ckcm-janitor".into())
        .spawn(move || {
            while bell.wait(IDLE_WAKE) {
                let Some(daemon) = daemon.upgrade() else {
                    break;
                };
                daemon.tidy();
            }
        });
    if let Err(e) = spawned {
        tracing::error!(error = %e, "cannot start the janitor thread: ended runs stay in memory until WaitRun and retention is not applied");
    }
}

impl Daemon {
    /// The file run `id` has, or would have, in the data dir.
    #[cfg(test)]
    pub(super) fn file_of_run(&self, id: &str) -> std::path::PathBuf {
        super::catalog::recording_file(&self.config.server.data_dir.join("runs"), id)
    }

    /// Moves every ended run to the catalog and applies the retention limits; returns how
    /// many runs were moved. File sizes are read and files deleted outside the lock.
    pub(super) fn tidy(&self) -> usize {
        let ended = self.registry().ended_going();
        let sizes: Vec<(String, u64)> = ended
            .iter()
            .map(|(id, path)| (id.clone(), file_bytes(path)))
            .collect();
        let (reaped, expired) = {
            let mut reg = self.registry();
            let reaped = reg.reap(&sizes);
            let latching: Vec<String> = reg
                .rigs
                .keys()
                .filter_map(|rig| reg.latch_of_rig(rig).map(|l| l.run_id))
                .collect();
            let expired = reg
                .catalog
                .take_expired(&self.config.recording, unix_now(), |id| {
                    latching.iter().any(|l| l == id)
                });
            (reaped, expired)
        };
        let mut kept = Vec::new();
        for e in expired {
            match delete_file(&e.path) {
                Ok(()) => {
                    tracing::info!(run = %e.id, bytes = e.run.recording_bytes, limit = %format!("recording.{}", e.limit), "retention removed a run");
                }
                Err(err) => {
                    tracing::warn!(run = %e.id, path = %e.path.display(), error = %err, "retention cannot delete the recording; kept");
                    kept.push(e);
                }
            }
        }
        if !kept.is_empty() {
            let mut reg = self.registry();
            for e in kept {
                reg.catalog.restore(e.id, e.run);
            }
        }
        self.tidied.send_modify(|n| *n += 1);
        reaped
    }
}

#[cfg(test)]
#[path = "janitor_tests.rs"]
mod tests;
