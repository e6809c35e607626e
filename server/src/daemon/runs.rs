//! Runs: reading, listing (in pages), deleting, stopping, heartbeats, waiting for the
//! end, and the ways to a run's telemetry and recording (starting one is `start`).
//! Stopping and heartbeats reach the run through its rig's safety state, never the
//! registry lock.

use std::path::PathBuf;
use std::sync::Arc;

use tokio::sync::watch;

use super::catalog::delete_file;
use super::registry::{RunEntry, RunRef};
use super::{Daemon, DaemonError, RunPage, RunPhase, RunQuery, RunView};
use crate::run::EndRecord;
use crate::telemetry::Hub;
use crate::wall_clock::unix_now;
use ckcm_engine::HaltRule;

impl Daemon {
    /// One run.
    pub fn get_run(&self, id: &str) -> Result<RunView, DaemonError> {
        self.registry().run_view(id)
    }

    /// One page of the runs `query` asks for: going ones and the catalog's, in id
    /// (creation) order or its reverse, after `query.after`.
    pub fn list_runs(&self, query: &RunQuery) -> RunPage {
        use std::ops::Bound::{Excluded, Unbounded};
        let reg = self.registry();
        let wanted = |rig: &str, phase: RunPhase| {
            query.rig_id.as_deref().is_none_or(|r| r == rig)
                && (query.phases.is_empty() || query.phases.contains(&phase))
        };
        let going_phase = |r: &RunEntry| match r.running() {
            true => RunPhase::Running,
            false => RunPhase::Ended,
        };
        let going = reg
            .runs
            .iter()
            .filter(|(_, r)| wanted(&r.rig_id, going_phase(r)))
            .map(|(id, _)| id);
        let ended = reg
            .catalog
            .runs()
            .iter()
            .filter(|(_, r)| wanted(&r.rig_id, r.phase()))
            .map(|(id, _)| id);
        let total_size = (going.clone().count() + ended.clone().count()) as u64;
        let range = match (&query.after, query.newest_first) {
            (None, _) => (Unbounded, Unbounded),
            (Some(a), false) => (Excluded(a.as_str()), Unbounded),
            (Some(a), true) => (Unbounded, Excluded(a.as_str())),
        };
        let in_range = |id: &&String| std::ops::RangeBounds::<str>::contains(&range, id.as_str());
        // Going runs are few: sorted beside the catalog's page, not merged key by key.
        let mut ids: Vec<&String> = going.filter(in_range).collect();
        let page = query.page_size + 1;
        let catalog_ids = reg.catalog.runs().range::<str, _>(range);
        let catalog_ids = catalog_ids
            .filter(|(_, r)| wanted(&r.rig_id, r.phase()))
            .map(|(id, _)| id);
        if query.newest_first {
            ids.extend(catalog_ids.rev().take(page));
            ids.sort_by(|a, b| b.cmp(a));
        } else {
            ids.extend(catalog_ids.take(page));
            ids.sort();
        }
        ids.truncate(page);
        let more = ids.len() > query.page_size;
        ids.truncate(query.page_size);
        RunPage {
            query: query.clone(),
            more_after: more.then(|| ids.last().map(|id| (*id).clone())).flatten(),
            runs: ids.iter().filter_map(|id| reg.run_view(id).ok()).collect(),
            total_size,
        }
    }

    /// Deletes an ended or interrupted run: its catalog entry is taken out under the
    /// lock, its recording deleted outside it (and the entry put back if that fails);
    /// returns the bytes freed. A going run, or one whose end latches its rig, is kept.
    pub fn delete_run(&self, id: &str) -> Result<u64, DaemonError> {
        let (run, path) = {
            let mut reg = self.registry();
            let rig_id = match reg.lookup(id)? {
                RunRef::Going(_) => {
                    return Err(DaemonError::FailedPrecondition(format!(
                        "run `{id}` is going; stop it (StopRun) and delete it once it has ended"
                    )));
                }
                RunRef::Ended(r) => r.rig_id.clone(),
            };
            if reg.latches_a_rig(id) {
                return Err(DaemonError::FailedPrecondition(format!(
                    "run `{id}` latches rig `{rig_id}` (its end is not acknowledged); ResetRig first"
                )));
            }
            let path = reg.catalog.path(id);
            (reg.catalog.take(id).expect("looked up above"), path)
        };
        if let Err(e) = delete_file(&path) {
            let error = DaemonError::Internal(format!(
                "cannot delete the recording of run `{id}` ({}): {e}",
                path.display()
            ));
            self.registry().catalog.restore(id.to_owned(), run);
            return Err(error);
        }
        tracing::info!(run = %id, bytes = run.recording_bytes, "run deleted");
        Ok(run.recording_bytes)
    }

    /// Asks a run to stop: its next tick applies zero force and it ends STOPPED (an
    /// ended run is left as it is). The halt is asked through the rig's safety state,
    /// without the registry lock; only the reply's view takes it.
    pub fn stop_run(&self, id: &str, lease_id: Option<&str>) -> Result<RunView, DaemonError> {
        let arrived_unix_s = unix_now();
        if let Some((rig_id, state)) = self.safety.find_run(id) {
            let run = state.current(id).expect("found by its id");
            if run.running() {
                state.check_lease(rig_id, lease_id)?;
                run.status
                    .request_halt_at(HaltRule::Stopped, arrived_unix_s);
            }
        }
        self.registry().run_view(id)
    }

    /// Keeps a run's client session alive; returns the run's ticks done and its
    /// heartbeat window (`None`: the run needs none). A going run is reached through its
    /// rig's safety state alone; only an older run's refusal reads the registry.
    pub fn heartbeat(&self, id: &str) -> Result<(u64, Option<f64>), DaemonError> {
        if let Some((_, state)) = self.safety.find_run(id) {
            let run = state.current(id).expect("found by its id");
            if let Some(end) = run.status.ended() {
                return Err(DaemonError::FailedPrecondition(format!(
                    "run `{id}` has ended ({:?}); nothing to keep alive",
                    end.reason
                )));
            }
            let window = match &run.heartbeat {
                Some(timer) => {
                    if !timer.beat() {
                        return Err(DaemonError::FailedPrecondition(format!(
                            "run `{id}`: its heartbeat already lapsed (window {} s); the run is stopping with HEARTBEAT_LOST",
                            timer.window().as_secs_f64()
                        )));
                    }
                    Some(timer.window().as_secs_f64())
                }
                None => None,
            };
            return Ok((run.status.ticks_done(), window));
        }
        let reg = self.registry();
        Err(match reg.lookup(id)? {
            RunRef::Going(run) => {
                DaemonError::FailedPrecondition(match run.handle.status.ended() {
                    Some(end) => format!(
                        "run `{id}` has ended ({:?}); nothing to keep alive",
                        end.reason
                    ),
                    None => {
                        format!("run `{id}` is not its rig's current run; nothing to keep alive")
                    }
                })
            }
            RunRef::Ended(r) => DaemonError::FailedPrecondition(if r.interrupted() {
                format!(
                    "run `{id}` was interrupted (an earlier daemon was killed); nothing to keep alive"
                )
            } else {
                format!(
                    "run `{id}` has ended ({:?}); nothing to keep alive",
                    r.ending.reason
                )
            }),
        })
    }

    /// Waits until a run has ended (an ended or interrupted one: at once) and the janitor
    /// has moved it to the catalog (so retention has counted it).
    pub async fn wait_run(&self, id: &str) -> Result<RunView, DaemonError> {
        let (mut watch, _) = self.end_watch(id)?;
        watch
            .wait_for(Option::is_some)
            .await
            .map_err(|_| DaemonError::Internal("run status lost".into()))?;
        let mut tidied = self.tidied.subscribe();
        while self.registry().runs.contains_key(id) {
            // The janitor was rung by the run's end: its next pass moves it. (Bounded: a
            // janitor that could not start only delays the catalog, never the reply.)
            match tokio::time::timeout(std::time::Duration::from_secs(1), tidied.changed()).await {
                Ok(Ok(())) => {}
                Ok(Err(_)) | Err(_) => break,
            }
        }
        self.get_run(id)
    }

    /// The telemetry hub and end watch of a run (an ended run's hub is closed: its
    /// samples come from the recording).
    pub fn telemetry(
        &self,
        id: &str,
    ) -> Result<(Arc<Hub>, watch::Receiver<Option<EndRecord>>), DaemonError> {
        let (end, hub) = self.end_watch(id)?;
        Ok((hub, end))
    }

    /// A run's end watch and hub; for an ended run, a watch that already holds its end
    /// and a closed hub.
    fn end_watch(
        &self,
        id: &str,
    ) -> Result<(watch::Receiver<Option<EndRecord>>, Arc<Hub>), DaemonError> {
        let reg = self.registry();
        let ended = match reg.lookup(id)? {
            RunRef::Going(run) => {
                return Ok((run.handle.status.watch_end(), Arc::clone(&run.handle.hub)));
            }
            // An interrupted run's end is what was recovered (readers take its state
            // from GetRun, INTERRUPTED).
            RunRef::Ended(r) => (*r.ending).clone(),
        };
        let hub = Hub::new(0);
        hub.close();
        Ok((watch::channel(Some(ended)).1, Arc::new(hub)))
    }

    /// The recording file of an ended or interrupted run: the one way to a run's file.
    pub fn recording_path(&self, id: &str) -> Result<PathBuf, DaemonError> {
        let view = self.get_run(id)?;
        if view.ended.is_none() {
            return Err(DaemonError::FailedPrecondition(format!(
                "run `{id}` is still going; its recording is complete when it ends (subscribe with from_start for the samples so far)"
            )));
        }
        Ok(view.recording_path)
    }
}
