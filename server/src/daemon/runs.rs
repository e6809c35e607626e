//! Runs: starting one (a pure `RunPlan::resolve` that checks and prepares everything,
//! then `Daemon::launch` that creates the recording and spawns the threads), reading,
//! listing (in pages), deleting, stopping, heartbeats, waiting for the end, and the ways
//! to its telemetry and recording.

use ckcm_control::params::short;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use ckcm_control::ControllerConfig;
use ckcm_plant_sim::{SimConfig, TrajectorySpec};
use tokio::sync::watch;

use super::catalog::{Ending, recording_file};
use super::free_space::check_free_space;
use super::registry::{Registry, RunEntry, RunRef};
use super::run_setup::{check_duration, merged_plant};
use super::{Daemon, DaemonError, RunNotice, RunPage, RunPhase, RunQuery, RunView, StartRun};
use crate::config::{DaemonConfig, HEARTBEAT_WINDOW_RANGE_S};
use crate::link::{PlantChoice, RigEngine, rig_engine};
use crate::recorder::{Manifest, RecordingWriter};
use crate::run::{self, ClockMode, Deadman, FinalReport, Watchdogs};
use crate::telemetry::Hub;
use crate::wall_clock::unix_now;
use ckcm_engine::{EngineError, HaltRule, RunLimits, SafeState, SafetyLimits, SetupError};
use ckcm_plant_sim::PlantError;

/// A run that passed every check, with its engine built: all that is left is to give
/// it an id, create its recording and spawn its threads.
pub(super) struct RunPlan {
    rig_id: String,
    controller_id: String,
    controller: ControllerConfig,
    plant: SimConfig,
    trajectory: TrajectorySpec,
    clock: ClockMode,
    duration_s: f64,
    force_limit_n: Option<[f64; 2]>,
    safety: SafetyLimits,
    safe_state: SafeState,
    engine: RigEngine,
    /// The heartbeat window, s, when the run needs one.
    heartbeat_window_s: Option<f64>,
    /// The timer of the live lease the run starts under.
    lease_timer: Option<Arc<Deadman>>,
    lease_id: Option<String>,
}

impl RunPlan {
    /// Checks `request` against the caps of `config` and the state of `reg` (the rig's
    /// going run, e-stop, latch and lease), merges its simulation options over the rig's,
    /// and builds the engine, which checks the whole path. Changes nothing.
    pub(super) fn resolve(
        reg: &Registry,
        config: &DaemonConfig,
        request: StartRun,
    ) -> Result<RunPlan, DaemonError> {
        check_duration(config, request.duration_s, None, "duration_s")?;
        let controller = reg.controller(&request.controller_id)?;
        let rig_id = controller.rig_id.clone();
        let controller_config = controller.config.clone();
        check_duration(
            config,
            request.duration_s,
            Some(controller_config.period_s),
            "duration_s",
        )?;
        if let Some(busy) = reg.active_run_of_rig(&rig_id) {
            return Err(DaemonError::FailedPrecondition(format!(
                "rig `{rig_id}` is busy with run `{busy}`; one run per rig at a time"
            )));
        }
        let rig_entry = reg.rig(&rig_id)?;
        if let Some(e) = &rig_entry.estop {
            return Err(DaemonError::FailedPrecondition(format!(
                "rig `{rig_id}` is e-stopped (by `{}`{}); nothing starts on it until ResetRig",
                e.by,
                e.run_id
                    .as_ref()
                    .map(|r| format!(", halting `{r}`"))
                    .unwrap_or_default()
            )));
        }
        if let Some(link) = &rig_entry.link
            && link.state() == crate::link::LinkState::Faulted
        {
            let v = link.view();
            return Err(DaemonError::FailedPrecondition(format!(
                "rig `{rig_id}`: its link is FAULTED (rig status bits {:#x}, latch reason {}); nothing starts on it until ResetRig",
                v.status_bits, v.latch_reason
            )));
        }
        if let Some(latch) = reg.latch_of_rig(&rig_id) {
            return Err(DaemonError::FailedPrecondition(format!(
                "rig `{rig_id}` is latched by the end of run `{}` ({:?}: {}); nothing starts on it until ResetRig",
                latch.run_id,
                latch.reason,
                latch.fault.as_deref().unwrap_or("no detail")
            )));
        }
        let lease_timer = reg.check_lease(&rig_id, request.lease_id.as_deref())?;
        let heartbeat_window_s = request
            .heartbeat_window_s
            .unwrap_or(config.safety.heartbeat_window_s);
        let (lo, hi) = HEARTBEAT_WINDOW_RANGE_S;
        if !(heartbeat_window_s >= lo && heartbeat_window_s <= hi) {
            return Err(DaemonError::InvalidArgument(format!(
                "heartbeat_window_s: must be between {lo} and {hi} s (0: the configured {} s), got {}",
                config.safety.heartbeat_window_s,
                short(heartbeat_window_s)
            )));
        }
        if request.clock == ClockMode::Accelerated {
            let cap = config.server.max_accelerated_runs as usize;
            let going = reg
                .runs
                .values()
                .filter(|r| r.clock == ClockMode::Accelerated && r.running())
                .count();
            if going >= cap {
                return Err(DaemonError::ResourceExhausted(format!(
                    "{going} accelerated runs are going, the configured cap (server.max_accelerated_runs) is {cap}"
                )));
            }
        }
        let rig = &rig_entry.config;
        let o = request.simulation;
        let remote = remote_plant(rig_entry, &rig_id, &request, &o, controller_config.period_s)?;
        let plant = merged_plant(rig.sim_config(), &o, "simulation.")?;
        let limits = RunLimits::new(
            request.duration_s,
            rig.force_limit_n,
            rig.safety_limits(),
            rig.safe_state.engine(controller_config.period_s),
        );
        let needs_heartbeat = request.clock == ClockMode::Realtime || rig.deadman_accelerated;
        let choice = match remote {
            Some(p) => PlantChoice::Remote(p),
            None => PlantChoice::Simulated(plant),
        };
        let engine = rig_engine(
            choice,
            plant,
            &controller_config,
            request.trajectory.clone(),
            limits,
        )
        .map_err(|e| match e {
            SetupError::Plant(errors) => DaemonError::InvalidArgument(
                errors
                    .iter()
                    .map(|(f, r)| format!("simulation.{f}: {r}"))
                    .collect::<Vec<_>>()
                    .join("; "),
            ),
            SetupError::Controller(errors) => DaemonError::fields("controller.", &errors.0),
            SetupError::Engine(EngineError::Plant(e @ PlantError::RigStart { .. })) => {
                DaemonError::Unavailable(format!("rig `{rig_id}`: {e}"))
            }
            SetupError::Engine(EngineError::Plant(
                e @ (PlantError::RigEstop { .. }
                | PlantError::RigFault { .. }
                | PlantError::LinkLost { .. }),
            )) => DaemonError::FailedPrecondition(format!("rig `{rig_id}`: {e}")),
            other => DaemonError::InvalidArgument(other.to_string()),
        })?;
        Ok(RunPlan {
            rig_id,
            controller_id: request.controller_id,
            controller: controller_config,
            plant,
            trajectory: request.trajectory,
            clock: request.clock,
            duration_s: request.duration_s,
            force_limit_n: rig.force_limit_n,
            safety: limits.safety,
            safe_state: limits.safe_state,
            engine,
            heartbeat_window_s: needs_heartbeat.then_some(heartbeat_window_s),
            lease_timer,
            lease_id: request.lease_id,
        })
    }
}

/// The plant of a run on a remote rig (`None` for a simulated rig): refuses simulation
/// overrides (the rig is not simulated here), ACCELERATED on a rig-clocked rig, and a
/// link that is not CONNECTED; then takes the session.
fn remote_plant(
    rig: &super::registry::RigEntry,
    rig_id: &str,
    request: &StartRun,
    o: &super::SimulationOverrides,
    period_s: f64,
) -> Result<Option<crate::link::RemotePlant>, DaemonError> {
    if rig.config.kind != crate::config::RigKindConfig::Remote {
        return Ok(None);
    }
    let overridden = [
        ("simulation.mass_scale", o.mass_scale.is_some()),
        (
            "simulation.disturbance",
            o.disturbance != ckcm_plant_sim::DisturbanceSpec::default(),
        ),
        ("simulation.sensor", o.sensor.is_some()),
        ("simulation.substeps", o.substeps.is_some()),
    ];
    if let Some((field, _)) = overridden.iter().find(|(_, set)| *set) {
        return Err(DaemonError::InvalidArgument(format!(
            "{field}: rig `{rig_id}` is a remote rig; simulation overrides apply only to a simulated rig"
        )));
    }
    let Some(link) = &rig.link else {
        return Err(DaemonError::Unavailable(format!(
            "rig `{rig_id}`: {}",
            rig.link_error.as_deref().unwrap_or("it has no link")
        )));
    };
    if link.rig_clocked() && request.clock == ClockMode::Accelerated {
        return Err(DaemonError::FailedPrecondition(format!(
            "rig `{rig_id}` is rig-clocked (rigs.{rig_id}.remote.mode): the rig keeps time, so only REALTIME runs; ACCELERATED needs a lockstep rig"
        )));
    }
    link.plant(period_s).map(Some).map_err(|e| {
        DaemonError::FailedPrecondition(format!(
            "rig `{rig_id}`: {e}; nothing starts on it until it is CONNECTED"
        ))
    })
}

impl Daemon {
    /// Validates a run, checks its whole path, and starts its threads.
    pub fn start_run(&self, request: StartRun) -> Result<RunView, DaemonError> {
        if self.shutting_down() {
            return Err(DaemonError::Unavailable(
                "the daemon is shutting down".into(),
            ));
        }
        let mut reg = self.registry();
        let plan = RunPlan::resolve(&reg, &self.config, request)?;
        self.launch(&mut reg, plan)
    }

    /// Gives a resolved run its id, creates its recording, spawns its threads and
    /// registers it. Called under the same registry lock as the resolve, so the state it
    /// was checked against still holds.
    fn launch(&self, reg: &mut Registry, plan: RunPlan) -> Result<RunView, DaemonError> {
        let runs_dir = self.config.server.data_dir.join("runs");
        check_free_space(&runs_dir, &self.config.recording)?;
        // Ids come after every id in the catalog; a file of the same name that the
        // catalog skipped (unreadable) is not overwritten either: the next id is taken.
        let (run_id, recording_path) = loop {
            let id = reg.new_run_id();
            let path = recording_file(&runs_dir, &id);
            if !path.exists() {
                break (id, path);
            }
        };
        let total_ticks = plan.engine.total_ticks();
        let period_s = plan.engine.period_s();
        let manifest = Manifest::new(
            &run_id,
            &plan.rig_id,
            &plan.controller_id,
            plan.controller.clone(),
            plan.plant,
            plan.trajectory,
            plan.clock.name(),
            plan.duration_s,
            period_s,
            total_ticks,
            plan.force_limit_n,
            unix_now(),
            plan.safety,
            plan.safe_state,
        );
        let writer = RecordingWriter::create_with_flush_interval(
            &recording_path,
            &manifest,
            self.config.recording.flush_interval(),
        )
        .map_err(|e| DaemonError::Internal(e.to_string()))?;
        let heartbeat = plan
            .heartbeat_window_s
            .map(|window_s| Arc::new(Deadman::new(Duration::from_secs_f64(window_s))));
        let watchdogs = Watchdogs {
            heartbeat: heartbeat.clone(),
            lease: plan.lease_timer,
        };
        let handle = run::spawn(
            &run_id,
            plan.engine,
            plan.clock,
            run::RealtimePolicy {
                priority: self.config.server.realtime_priority,
                cpus: self.config.server.cpu_affinity.clone(),
            },
            writer,
            watchdogs,
            crate::telemetry::ring_ticks(self.config.server.live_history_s, period_s, total_ticks),
        )
        .map_err(|e| DaemonError::Internal(format!("cannot start the run thread: {e}")))?;
        let rig = reg.rig_mut(&plan.rig_id)?;
        rig.last_run = Some(run_id.clone());
        rig.totals.runs_started += 1;
        self.notices.send(RunNotice::Started {
            run_id: run_id.clone(),
            rig_id: plan.rig_id.clone(),
            manifest: Arc::new(manifest),
        });
        reg.runs.insert(
            run_id.clone(),
            RunEntry {
                rig_id: plan.rig_id,
                controller_id: plan.controller_id,
                clock: plan.clock,
                period_s,
                total_ticks,
                recording_path,
                handle,
                heartbeat,
                lease_id: plan.lease_id,
                spec: plan.controller.clone(),
                updates: 0,
            },
        );
        reg.run_view(&run_id)
    }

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
            .filter(|(_, r)| wanted(&r.rig_id, r.ending.phase()))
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
            .filter(|(_, r)| wanted(&r.rig_id, r.ending.phase()))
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

    /// Deletes an ended or interrupted run: its recording, then its catalog entry;
    /// returns the bytes freed. A going run, or one whose end latches its rig, is kept.
    pub fn delete_run(&self, id: &str) -> Result<u64, DaemonError> {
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
        let bytes = reg.catalog.delete(id).map_err(|e| {
            DaemonError::Internal(format!(
                "cannot delete the recording of run `{id}` ({}): {e}",
                reg.catalog.path(id).display()
            ))
        })?;
        tracing::info!(run = %id, bytes, "run deleted");
        Ok(bytes)
    }

    /// Asks a run to stop: its next tick applies zero force and it ends STOPPED (an
    /// ended run is left as it is).
    pub fn stop_run(&self, id: &str, lease_id: Option<&str>) -> Result<RunView, DaemonError> {
        let reg = self.registry();
        if let RunRef::Going(run) = reg.lookup(id)?
            && run.running()
        {
            reg.check_lease(&run.rig_id, lease_id)?;
            run.handle.status.request_halt(HaltRule::Stopped);
        }
        reg.run_view(id)
    }

    /// Keeps a run's client session alive; returns the run's heartbeat window (`None`:
    /// the run needs none).
    pub fn heartbeat(&self, id: &str) -> Result<(RunView, Option<f64>), DaemonError> {
        let reg = self.registry();
        let run = match reg.lookup(id)? {
            RunRef::Going(run) => run,
            RunRef::Ended(r) => {
                return Err(DaemonError::FailedPrecondition(match &r.ending {
                    Ending::Ended(end) => format!(
                        "run `{id}` has ended ({:?}); nothing to keep alive",
                        end.reason
                    ),
                    Ending::Interrupted { .. } => format!(
                        "run `{id}` was interrupted (an earlier daemon was killed); nothing to keep alive"
                    ),
                }));
            }
        };
        if let Some(end) = run.handle.status.ended() {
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
        Ok((reg.run_view(id)?, window))
    }

    /// Waits until a run has ended (an ended or interrupted one: at once).
    pub async fn wait_run(&self, id: &str) -> Result<RunView, DaemonError> {
        let (mut watch, _) = self.end_watch(id)?;
        watch
            .wait_for(Option::is_some)
            .await
            .map_err(|_| DaemonError::Internal("run status lost".into()))?;
        self.get_run(id)
    }

    /// The telemetry hub and end watch of a run (an ended run's hub is closed: its
    /// samples come from the recording).
    pub fn telemetry(
        &self,
        id: &str,
    ) -> Result<(Arc<Hub>, watch::Receiver<Option<FinalReport>>), DaemonError> {
        let (end, hub) = self.end_watch(id)?;
        Ok((hub, end))
    }

    /// A run's end watch and hub; for an ended run, a watch that already holds its end
    /// and a closed hub.
    fn end_watch(
        &self,
        id: &str,
    ) -> Result<(watch::Receiver<Option<FinalReport>>, Arc<Hub>), DaemonError> {
        let reg = self.registry();
        let ended = match reg.lookup(id)? {
            RunRef::Going(run) => {
                return Ok((run.handle.status.watch_end(), Arc::clone(&run.handle.hub)));
            }
            RunRef::Ended(r) => match &r.ending {
                Ending::Ended(end) => (**end).clone(),
                // Only the watch's "ended" matters to readers (they take the run's
                // state from GetRun, INTERRUPTED): a report of what was recovered.
                Ending::Interrupted { ticks, metrics } => FinalReport {
                    reason: crate::run::EndReason::Shutdown,
                    fault: Some("interrupted: an earlier daemon was killed mid-run".into()),
                    ticks: *ticks,
                    metrics: metrics.summary(),
                    timing: Default::default(),
                    recording_error: None,
                    halt: None,
                    saturated_ticks: [0; 2],
                    link: None,
                },
            },
        };
        let hub = Hub::new(0);
        hub.close();
        Ok((watch::channel(Some(ended)).1, Arc::new(hub)))
    }

    /// The recording file of an ended or interrupted run: the one way to a run's file.
    pub fn recording_path(&self, id: &str) -> Result<PathBuf, DaemonError> {
        let view = self.get_run(id)?;
        if view.ended.is_none() && !view.interrupted {
            return Err(DaemonError::FailedPrecondition(format!(
                "run `{id}` is still going; its recording is complete when it ends (subscribe with from_start for the samples so far)"
            )));
        }
        Ok(view.recording_path)
    }
}

#[cfg(test)]
#[path = "runs_tests.rs"]
mod tests;
