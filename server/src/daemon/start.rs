//! StartRun as reserve → prepare → commit. The reserve checks the request against the
//! daemon's state and marks the rig STARTING, under the registry lock; the prepare does
//! the slow work outside every lock (the remote rig's handshake, the engine's check of
//! the whole path, the free-space check, the recording file, the threads); the commit
//! registers the run, or the rollback frees the rig, under the lock again. An e-stop, a
//! lease take-over or a shutdown during the prepare reaches the reservation's halt cell:
//! the prepare checks it between its slow steps and rolls back (the rig stays latched);
//! once the threads run, the loop itself halts at its first tick.

use std::sync::Arc;
use std::time::Duration;

use ckcm_control::ControllerConfig;
use ckcm_control::params::short;

use super::catalog::recording_file;
use super::free_space::check_free_space;
use super::registry::{RigEntry, RunEntry};
use super::rig_safety::{CurrentRun, Reservation, RunSlot};
use super::run_setup::{check_duration, merged_plant, setup_error};
use super::setpoints::{Feeding, SetpointSlot};
use super::{Daemon, DaemonError, RunNotice, RunView, SimulationOverrides, StartRun};
use crate::config::{HEARTBEAT_WINDOW_RANGE_S, RigConfig, RigKindConfig};
use crate::link::{LinkState, RigLink, rig_engine, rig_streamed_engine};
use crate::recorder::{Manifest, RecordingWriter, RunIdentity};
use crate::run::{self, ClockMode, Deadman, RunEngine, RunStatus, Watchdogs};
use crate::wall_clock::unix_now;
use ckcm_engine::setpoints::DEFAULT_SETPOINT_CAPACITY;
use ckcm_engine::{HaltRule, RunRecipe, SetpointGate, setpoint_stream};
use ckcm_plant_sim::{Kinematics, TrajectorySpec};

/// What the reserve hands the prepare: the request, checked, and copies of everything it
/// needs, so the prepare reads nothing under a lock.
struct Ticket {
    rig_id: String,
    token: u64,
    status: Arc<RunStatus>,
    controller_id: String,
    controller: ControllerConfig,
    /// A custom law's module (shared with the store: a clone is a reference).
    module: Option<ckcm_custom_law::LawModule>,
    rig: RigConfig,
    link: Option<Arc<RigLink>>,
    request: StartRun,
    /// The heartbeat window, s, when the run needs one.
    heartbeat_window_s: Option<f64>,
    /// The timer of the live lease the run starts under.
    lease_timer: Option<Arc<Deadman>>,
}

/// A run whose engine, recording and threads exist: all that is left is to register it.
struct Prepared {
    run_id: String,
    manifest: Manifest,
    entry: RunEntry,
}

impl Daemon {
    /// Validates a run, checks its whole path, and starts its threads: reserve →
    /// prepare → commit (see the module's note). The registry lock is never held across
    /// the slow steps, so the safety calls of every rig, and other rigs' starts, go on.
    pub fn start_run(&self, request: StartRun) -> Result<RunView, DaemonError> {
        if self.shutting_down() {
            return Err(DaemonError::Unavailable(
                "the daemon is shutting down".into(),
            ));
        }
        let ticket = self.reserve(request)?;
        match self.prepare(&ticket) {
            Ok(prepared) => Ok(self.commit(&ticket, prepared)),
            Err(e) => {
                self.roll_back(&ticket);
                Err(e)
            }
        }
    }

    /// Checks `request` against the caps and the state of the rig (its going run or
    /// start, e-stop, latch, lease) and marks the rig STARTING. Under the registry
    /// lock; nothing here waits or touches a file or a socket.
    fn reserve(&self, request: StartRun) -> Result<Ticket, DaemonError> {
        let config = &self.config;
        check_duration(config, request.duration_s, None, "duration_s")?;
        let reg = self.registry();
        let controller = reg.controller(&request.controller_id)?;
        let rig_id = controller.rig_id.clone();
        let controller_config = controller.config.clone();
        let module = match &controller_config.law {
            ckcm_control::LawParams::Custom(p) => {
                Some(self.modules.get(&p.module_sha256).ok_or_else(|| {
                    DaemonError::Internal(format!(
                        "controller `{}`: its module {} is not in the store",
                        request.controller_id, p.module_sha256
                    ))
                })?)
            }
            _ => None,
        };
        check_duration(
            config,
            request.duration_s,
            Some(controller_config.period_s),
            "duration_s",
        )?;
        let rig_entry = reg.rig(&rig_id)?;
        // Reservations are made under the registry lock, which is held: this count
        // cannot grow before this one is made (one rig's lock at a time).
        let accelerated_starting = self.safety.starting_with(ClockMode::Accelerated);
        let mut safety = rig_entry.safety.lock();
        if safety.starting().is_some() {
            return Err(DaemonError::FailedPrecondition(format!(
                "rig `{rig_id}` is busy: another StartRun is preparing a run on it; one run per rig at a time"
            )));
        }
        if let Some((Some(busy), _)) = safety.busy() {
            return Err(DaemonError::FailedPrecondition(format!(
                "rig `{rig_id}` is busy with run `{busy}`; one run per rig at a time"
            )));
        }
        if let Some(e) = &safety.estop {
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
            && link.state() == LinkState::Faulted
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
        let lease_timer = safety.check_lease(&rig_id, request.lease_id.as_deref())?;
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
                .count()
                + accelerated_starting;
            if going >= cap {
                return Err(DaemonError::ResourceExhausted(format!(
                    "{going} accelerated runs are going, the configured cap (server.max_accelerated_runs) is {cap}"
                )));
            }
        }
        check_remote_request(rig_entry, &rig_id, &request)?;
        let needs_heartbeat =
            request.clock == ClockMode::Realtime || rig_entry.config.deadman_accelerated;
        let status = Arc::new(RunStatus::new());
        let token = self.safety.token();
        safety.run = RunSlot::Starting(Reservation {
            token,
            controller_id: request.controller_id.clone(),
            clock: request.clock,
            lease_id: request.lease_id.clone(),
            status: Arc::clone(&status),
        });
        Ok(Ticket {
            rig_id: rig_id.clone(),
            token,
            status,
            controller_id: request.controller_id.to_string(),
            controller: controller_config,
            module,
            rig: rig_entry.config.clone(),
            link: rig_entry.link.clone(),
            heartbeat_window_s: needs_heartbeat.then_some(heartbeat_window_s),
            lease_timer,
            request,
        })
    }

    /// The slow part, outside every lock: the remote rig's session, the engine (which
    /// checks the whole path), the free space, the recording and the threads.
    fn prepare(&self, t: &Ticket) -> Result<Prepared, DaemonError> {
        let rig_id = &t.rig_id;
        let request = &t.request;
        let period_s = t.controller.period_s;
        let remote = match &t.link {
            Some(link) => Some(link.plant(period_s).map_err(|e| {
                // Only a link that is not CONNECTED is told to wait for it; a period the
                // rig does not accept, or a failed handshake, says what it is.
                let wait = if e.starts_with("its link is") {
                    "; nothing starts on it until it is CONNECTED"
                } else {
                    ""
                };
                DaemonError::FailedPrecondition(format!("rig `{rig_id}`: {e}{wait}"))
            })?),
            None => None,
        };
        let recipe = RunRecipe {
            controller: t.controller.clone(),
            plant: merged_plant(t.rig.sim_config(), &request.simulation, "simulation")?,
            trajectory: request.trajectory.clone(),
            duration_s: request.duration_s,
            // A remote rig's own force limit, where lower, is the run's (its WELCOME's).
            force_limit_n: crate::link::run_force_limit(remote.as_ref(), t.rig.force_limit_n),
            safety: t.rig.safety_limits(),
            safe_state: t.rig.safe_state.engine(period_s),
        };
        let laws = t
            .module
            .as_ref()
            .map(|m| m as &dyn ckcm_control::ExternalLawSource);
        let (engine, feeding) = match &recipe.trajectory {
            // The client's points, checked one by one by the gate as they arrive.
            TrajectorySpec::Streamed(spec) => {
                let (sender, feed) = setpoint_stream(DEFAULT_SETPOINT_CAPACITY);
                let engine = rig_streamed_engine(remote, &recipe, feed, laws)
                    .map_err(|e| setup_error(rig_id, "", e))?;
                let kinematics = Kinematics::new(recipe.plant.model.d_m, recipe.plant.legs);
                let gate = SetpointGate::new(spec, recipe.safety, kinematics, period_s)
                    .with_clock(sender.playback_clock());
                let feeding = Feeding {
                    sender,
                    gate,
                    newest_t_s: None,
                };
                (RunEngine::Streamed(engine), Some(feeding))
            }
            _ => (
                RunEngine::Planar(
                    rig_engine(remote, &recipe, laws).map_err(|e| setup_error(rig_id, "", e))?,
                ),
                None,
            ),
        };
        self.checkpoint(t)?;
        let runs_dir = self.config.server.data_dir.join("runs");
        check_free_space(&runs_dir, &self.config.recording)?;
        // Ids come after every id in the catalog; a file of the same name that the
        // catalog skipped (unreadable) is not overwritten either: the next id is taken.
        let (run_id, recording_path) = loop {
            let id = self.registry().new_run_id();
            let path = recording_file(&runs_dir, &id);
            if !path.exists() {
                break (id, path);
            }
        };
        let identity = RunIdentity {
            run_id: run_id.clone(),
            rig_id: rig_id.clone(),
            rig_kind: engine.plant().kind(),
            controller_id: t.controller_id.clone(),
            clock: request.clock.name().to_owned(),
            started_unix_s: unix_now(),
        };
        let link_terms = engine.plant().link_terms(&t.controller);
        let manifest = Manifest::new(identity, recipe).with_link_terms(link_terms);
        let writer = RecordingWriter::create_with_flush_interval(
            &recording_path,
            &manifest,
            self.config.recording.flush_interval(),
        )
        .map_err(|e| match &e {
            // A full disk is RESOURCE_EXHAUSTED, as for every file the daemon stores.
            crate::recorder::RecordingError::Io { source, .. } => {
                DaemonError::storage(&format!("the recording of run `{run_id}`"), source)
            }
            _ => DaemonError::Internal(e.to_string()),
        })?;
        // The custom law's module goes into the recording with it, so a replay runs it.
        let mut writer = writer;
        let attached = match &t.module {
            Some(m) => writer
                .law_module(0, m.sha256(), m.bytes())
                .map_err(|e| DaemonError::Internal(e.to_string())),
            None => Ok(()),
        };
        if let Err(e) = attached.and_then(|()| self.checkpoint(t)) {
            drop(writer);
            if let Err(io) = std::fs::remove_file(&recording_path) {
                tracing::warn!(path = %recording_path.display(), error = %io, "cannot remove the recording of a start rolled back");
            }
            return Err(e);
        }
        let entry = self.spawn_run(t, &run_id, recording_path, (engine, feeding), writer)?;
        Ok(Prepared {
            run_id,
            manifest,
            entry,
        })
    }

    /// Starts the run's threads on the reservation's status.
    fn spawn_run(
        &self,
        t: &Ticket,
        run_id: &str,
        recording_path: std::path::PathBuf,
        (engine, feeding): (RunEngine, Option<Feeding>),
        writer: RecordingWriter,
    ) -> Result<RunEntry, DaemonError> {
        let period_s = engine.period_s();
        let total_ticks = engine.total_ticks();
        let heartbeat = t
            .heartbeat_window_s
            .map(|window_s| Arc::new(Deadman::new(Duration::from_secs_f64(window_s))));
        let watchdogs = Watchdogs {
            heartbeat: heartbeat.clone(),
            lease: t.lease_timer.clone(),
        };
        let bell = Arc::clone(&self.janitor_bell);
        t.status.set_end_hook(Box::new(move || bell.ring()));
        let handle = run::spawn(
            (run_id, Arc::clone(&t.status)),
            engine,
            t.request.clock,
            run::RealtimePolicy {
                priority: self.config.server.realtime_priority,
                cpus: self.config.server.cpu_affinity.clone(),
            },
            writer,
            watchdogs,
            crate::telemetry::ring_ticks(self.config.server.live_history_s, period_s, total_ticks),
        )
        .map_err(|e| DaemonError::Internal(format!("cannot start the run thread: {e}")))?;
        let setpoints = feeding.map(|feeding| {
            let slot = SetpointSlot::new(feeding);
            slot.set_loop_thread(handle.loop_thread.clone());
            Arc::new(slot)
        });
        Ok(RunEntry {
            rig_id: t.rig_id.clone(),
            controller_id: t.controller_id.clone(),
            clock: t.request.clock,
            period_s,
            total_ticks,
            recording_path,
            handle,
            heartbeat,
            lease_id: t.request.lease_id.clone().map(String::from),
            spec: t.controller.clone(),
            updates: 0,
            setpoints,
        })
    }

    /// Refuses to go on once an e-stop, a lease take-over or a shutdown reached the
    /// reservation (nothing is started; the e-stop stays latched).
    fn checkpoint(&self, t: &Ticket) -> Result<(), DaemonError> {
        let rig_id = &t.rig_id;
        match t.status.halt_requested() {
            None if self.shutting_down() => Err(DaemonError::Unavailable(
                "the daemon is shutting down".into(),
            )),
            None => Ok(()),
            Some(HaltRule::EStop) => Err(DaemonError::FailedPrecondition(format!(
                "rig `{rig_id}` was e-stopped while the run was being prepared; nothing was started, and nothing starts on it until ResetRig"
            ))),
            Some(HaltRule::LeaseRevoked) => Err(DaemonError::FailedPrecondition(format!(
                "rig `{rig_id}`: the lease the run was to start under was taken over while it was being prepared; nothing was started"
            ))),
            Some(HaltRule::Shutdown) => Err(DaemonError::Unavailable(
                "the daemon is shutting down".into(),
            )),
            Some(rule) => Err(DaemonError::FailedPrecondition(format!(
                "rig `{rig_id}`: the start was halted ({}) while it was being prepared; nothing was started",
                rule.describe()
            ))),
        }
    }

    /// Registers the prepared run and makes it the rig's current run, under the lock.
    fn commit(&self, t: &Ticket, p: Prepared) -> RunView {
        let Prepared {
            run_id,
            manifest,
            entry,
        } = p;
        let mut reg = self.registry();
        if let Ok(rig) = reg.rig_mut(&t.rig_id) {
            rig.safety.lock().run = RunSlot::Current(CurrentRun {
                run_id: run_id.clone(),
                status: Arc::clone(&t.status),
                heartbeat: entry.heartbeat.clone(),
                lease_id: entry.lease_id.clone(),
            });
            rig.last_run = Some(run_id.clone());
            rig.totals.runs_started += 1;
        }
        // Shutdown waits for every start to settle before it halts the registered runs:
        // one that commits after it looked is halted here.
        if self.shutting_down() {
            t.status.request_halt(HaltRule::Shutdown);
        }
        self.notices.send(RunNotice::Started {
            run_id: run_id.clone(),
            rig_id: t.rig_id.clone(),
            manifest: Arc::new(manifest),
        });
        reg.runs.insert(run_id.clone(), entry);
        reg.run_view(&run_id).expect("registered above")
    }

    /// Frees the rig of a start that failed (its e-stop, if one came, stays latched).
    fn roll_back(&self, t: &Ticket) {
        if let Some(rig) = self.safety.rig(&t.rig_id) {
            let mut state = rig.lock();
            if state.starting().is_some_and(|s| s.token == t.token) {
                state.run = RunSlot::Idle;
            }
        }
    }
}

/// Refuses what a remote rig cannot do, without touching its link: simulation
/// overrides (the rig is not simulated here), ACCELERATED on a rig-clocked rig, a rig
/// whose link socket could not be opened.
fn check_remote_request(
    rig: &RigEntry,
    rig_id: &str,
    request: &StartRun,
) -> Result<(), DaemonError> {
    if rig.config.kind != RigKindConfig::Remote {
        return Ok(());
    }
    let o: &SimulationOverrides = &request.simulation;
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
    Ok(())
}

#[cfg(test)]
#[path = "start_tests.rs"]
mod tests;
