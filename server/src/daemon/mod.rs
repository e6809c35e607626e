//! The daemon's core: the registry of rigs, controllers and runs, and every operation the
//! gRPC services expose, in domain types. Handlers convert proto to these types, call
//! one method, and convert back.
//!
//! Locking: one `std::sync::Mutex` around the registry, held only for short, non-async
//! critical sections (never across an `.await`). Run threads never take it: they talk
//! to the daemon through their command channel and their `RunStatus`.

pub mod convert;
pub mod recorder;
pub mod runner;
pub mod service;
pub mod telemetry;

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

use ckcm_control::{Controller, ControllerConfig, FieldError, LawKind};
use ckcm_plant_sim::{SimConfig, TrajectorySpec};

use crate::config::{DaemonConfig, RigConfig};
use crate::engine::{RunLimits, SetupError, simulated_engine};
use recorder::{EndReason, Manifest, RecordingWriter};
use runner::{ClockMode, FinalReport, RunCommand, RunHandle};

/// Ids end in a number from one daemon-wide counter: sorting by it lists oldest first
/// (the map's string order would put `run-10` before `run-2`).
fn creation_order(id: &str) -> u64 {
    id.rsplit('-')
        .next()
        .and_then(|n| n.parse().ok())
        .unwrap_or(u64::MAX)
}

/// Everything a request can get wrong, mapped one to one onto gRPC codes.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DaemonError {
    /// A field breaks a rule; the message names the field and the rule.
    #[error("{0}")]
    InvalidArgument(String),
    /// No such id.
    #[error("{kind} `{id}` not found")]
    NotFound {
        /// rig, controller or run.
        kind: &'static str,
        /// The id asked for.
        id: String,
    },
    /// The request conflicts with the current state.
    #[error("{0}")]
    FailedPrecondition(String),
    /// A configured cap is reached.
    #[error("{0}")]
    ResourceExhausted(String),
    /// The daemon is shutting down.
    #[error("{0}")]
    Unavailable(String),
    /// Something failed on the daemon's side.
    #[error("{0}")]
    Internal(String),
}

impl DaemonError {
    /// INVALID_ARGUMENT from field errors, prefixing each field with `prefix`.
    pub fn fields(prefix: &str, errors: &[FieldError]) -> Self {
        DaemonError::InvalidArgument(
            errors
                .iter()
                .map(|e| format!("{prefix}{}: {}", e.field, e.rule))
                .collect::<Vec<_>>()
                .join("; "),
        )
    }
}

/// A rig as the daemon sees it.
#[derive(Clone, Debug)]
pub struct RigView {
    /// Id.
    pub id: String,
    /// Configuration.
    pub config: RigConfig,
    /// The run going on it.
    pub active_run: Option<String>,
    /// Whether its last run ended with a plant fault.
    pub faulted: bool,
}

/// A controller as the daemon sees it.
#[derive(Clone, Debug)]
pub struct ControllerView {
    /// Id.
    pub id: String,
    /// Its rig.
    pub rig_id: String,
    /// Law, gains, options.
    pub config: ControllerConfig,
    /// The run it is in.
    pub active_run: Option<String>,
}

/// A run as the daemon sees it.
#[derive(Clone, Debug)]
pub struct RunView {
    /// Id.
    pub id: String,
    /// Rig.
    pub rig_id: String,
    /// Controller.
    pub controller_id: String,
    /// Law.
    pub law: LawKind,
    /// Pacing.
    pub clock: ClockMode,
    /// Period, s.
    pub period_s: f64,
    /// Ticks planned.
    pub total_ticks: u64,
    /// Ticks done.
    pub ticks_done: u64,
    /// Live metrics and timing.
    pub live: runner::LiveSnapshot,
    /// Set once ended.
    pub ended: Option<FinalReport>,
    /// Samples lost by slow subscribers.
    pub telemetry_dropped: u64,
    /// Recording file.
    pub recording_path: PathBuf,
    /// Wall-clock time of tick 0's deadline, s since the Unix epoch.
    pub started_unix_s: f64,
    /// Whether the run thread runs with SCHED_FIFO priority.
    pub realtime_elevated: bool,
}

/// A run's inputs after conversion from the request.
#[derive(Clone, Debug)]
pub struct StartRun {
    /// Which controller.
    pub controller_id: String,
    /// Desired path.
    pub trajectory: TrajectorySpec,
    /// Length, s.
    pub duration_s: f64,
    /// Pacing.
    pub clock: ClockMode,
    /// Simulation options applied on top of the rig's configuration.
    pub simulation: SimulationOverrides,
}

/// Per-run options of a simulated rig.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SimulationOverrides {
    /// Mass factor (1: none).
    pub mass_scale: Option<f64>,
    /// Disturbance.
    pub disturbance: ckcm_plant_sim::DisturbanceSpec,
    /// Sensor model.
    pub sensor: Option<ckcm_plant_sim::SensorSpec>,
    /// RK4 substeps per period, instead of the rig's.
    pub substeps: Option<u32>,
}

struct RigEntry {
    config: RigConfig,
    /// The latest run started on this rig (running or ended).
    last_run: Option<String>,
}

struct ControllerEntry {
    rig_id: String,
    config: ControllerConfig,
}

struct RunEntry {
    rig_id: String,
    controller_id: String,
    law: LawKind,
    clock: ClockMode,
    period_s: f64,
    total_ticks: u64,
    recording_path: PathBuf,
    handle: RunHandle,
}

impl RunEntry {
    fn running(&self) -> bool {
        self.handle.status.ended().is_none()
    }
}

#[derive(Default)]
struct Registry {
    rigs: BTreeMap<String, RigEntry>,
    controllers: BTreeMap<String, ControllerEntry>,
    runs: BTreeMap<String, RunEntry>,
}

impl Registry {
    fn active_run_of_rig(&self, rig_id: &str) -> Option<&str> {
        let run_id = self.rigs.get(rig_id)?.last_run.as_deref()?;
        self.runs
            .get(run_id)
            .filter(|r| r.running())
            .map(|_| run_id)
    }

    fn active_run_of_controller(&self, controller_id: &str) -> Option<&str> {
        self.runs
            .iter()
            .find(|(_, r)| r.controller_id == controller_id && r.running())
            .map(|(id, _)| id.as_str())
    }
}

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
        let mut registry = Registry::default();
        for (id, rig) in &config.rigs {
            registry.rigs.insert(
                id.clone(),
                RigEntry {
                    config: rig.clone(),
                    last_run: None,
                },
            );
        }
        Arc::new(Daemon {
            config,
            registry: Mutex::new(registry),
            next_id: AtomicU64::new(1),
            shutting_down: AtomicBool::new(false),
        })
    }

    fn registry(&self) -> MutexGuard<'_, Registry> {
        self.registry.lock().unwrap_or_else(|p| p.into_inner())
    }

    fn new_id(&self, prefix: &str) -> String {
        format!("{prefix}-{}", self.next_id.fetch_add(1, Ordering::Relaxed))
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
            .filter_map(|id| Self::rig_view(&reg, id))
            .collect()
    }

    /// One rig.
    pub fn get_rig(&self, id: &str) -> Result<RigView, DaemonError> {
        Self::rig_view(&self.registry(), id).ok_or_else(|| DaemonError::NotFound {
            kind: "rig",
            id: id.to_owned(),
        })
    }

    fn rig_view(reg: &Registry, id: &str) -> Option<RigView> {
        let rig = reg.rigs.get(id)?;
        let active_run = reg.active_run_of_rig(id).map(str::to_owned);
        let faulted = active_run.is_none()
            && rig
                .last_run
                .as_ref()
                .and_then(|r| reg.runs.get(r))
                .and_then(|r| r.handle.status.ended())
                .is_some_and(|end| end.reason == EndReason::Fault);
        Some(RigView {
            id: id.to_owned(),
            config: rig.config.clone(),
            active_run,
            faulted,
        })
    }

    /// Creates a controller on `rig_id` after validating `config` for the rig's joints.
    pub fn create_controller(
        &self,
        rig_id: &str,
        config: ControllerConfig,
    ) -> Result<ControllerView, DaemonError> {
        Controller::<2>::new(&config).map_err(|e| DaemonError::fields("", &e.0))?;
        let mut reg = self.registry();
        if !reg.rigs.contains_key(rig_id) {
            return Err(DaemonError::NotFound {
                kind: "rig",
                id: rig_id.to_owned(),
            });
        }
        let id = self.new_id("ctl");
        reg.controllers.insert(
            id.clone(),
            ControllerEntry {
                rig_id: rig_id.to_owned(),
                config: config.clone(),
            },
        );
        Ok(ControllerView {
            id,
            rig_id: rig_id.to_owned(),
            config,
            active_run: None,
        })
    }

    /// One controller.
    pub fn get_controller(&self, id: &str) -> Result<ControllerView, DaemonError> {
        let reg = self.registry();
        Self::controller_view(&reg, id).ok_or_else(|| DaemonError::NotFound {
            kind: "controller",
            id: id.to_owned(),
        })
    }

    fn controller_view(reg: &Registry, id: &str) -> Option<ControllerView> {
        let c = reg.controllers.get(id)?;
        Some(ControllerView {
            id: id.to_owned(),
            rig_id: c.rig_id.clone(),
            config: c.config.clone(),
            active_run: reg.active_run_of_controller(id).map(str::to_owned),
        })
    }

    /// Controllers, optionally of one rig.
    pub fn list_controllers(&self, rig_id: Option<&str>) -> Vec<ControllerView> {
        let reg = self.registry();
        let mut list = reg
            .controllers
            .iter()
            .filter(|(_, c)| rig_id.is_none_or(|r| c.rig_id == r))
            .filter_map(|(id, _)| Self::controller_view(&reg, id))
            .collect::<Vec<_>>();
        list.sort_by_key(|c| creation_order(&c.id));
        list
    }

    /// Replaces a controller's parameters. While it runs, the new ones reach the loop at
    /// a tick boundary; the result names that tick. A rejected update changes nothing.
    pub async fn update_controller(
        &self,
        id: &str,
        config: ControllerConfig,
    ) -> Result<(ControllerView, Option<u64>), DaemonError> {
        let built =
            Controller::<2>::new(&config).map_err(|e| DaemonError::fields("spec.", &e.0))?;
        let pending = {
            let reg = self.registry();
            let entry = reg
                .controllers
                .get(id)
                .ok_or_else(|| DaemonError::NotFound {
                    kind: "controller",
                    id: id.to_owned(),
                })?;
            match reg.active_run_of_controller(id) {
                Some(run_id) => {
                    if config.period_s != entry.config.period_s {
                        return Err(DaemonError::InvalidArgument(format!(
                            "spec.period_s: cannot change while the controller runs (is {}, asked {})",
                            entry.config.period_s, config.period_s
                        )));
                    }
                    let (reply, answer) = tokio::sync::oneshot::channel();
                    reg.runs[run_id]
                        .handle
                        .commands
                        .try_send(RunCommand::Update {
                            controller: Box::new(built),
                            reply,
                        })
                        .map_err(|_| {
                            DaemonError::FailedPrecondition(format!(
                                "run `{run_id}` is not taking commands; try again"
                            ))
                        })?;
                    Some(answer)
                }
                None => None,
            }
        };
        let effective = match pending {
            None => None,
            Some(answer) => match tokio::time::timeout(Duration::from_secs(5), answer).await {
                Ok(Ok((Some(tick), _old))) => Some(tick),
                Ok(Ok((None, _))) => {
                    return Err(DaemonError::InvalidArgument(
                        "spec.period_s: cannot change while the controller runs".into(),
                    ));
                }
                // The run ended before its next tick: the update applies to the stored
                // configuration only.
                Ok(Err(_)) => None,
                Err(_) => {
                    return Err(DaemonError::Internal(
                        "the run did not take the update within 5 s".into(),
                    ));
                }
            },
        };
        let mut reg = self.registry();
        let entry = reg
            .controllers
            .get_mut(id)
            .ok_or_else(|| DaemonError::NotFound {
                kind: "controller",
                id: id.to_owned(),
            })?;
        entry.config = config;
        let view = Self::controller_view(&reg, id).expect("present");
        Ok((view, effective))
    }

    /// Deletes a controller that is not running.
    pub fn delete_controller(&self, id: &str) -> Result<(), DaemonError> {
        let mut reg = self.registry();
        if !reg.controllers.contains_key(id) {
            return Err(DaemonError::NotFound {
                kind: "controller",
                id: id.to_owned(),
            });
        }
        if let Some(run) = reg.active_run_of_controller(id) {
            return Err(DaemonError::FailedPrecondition(format!(
                "controller `{id}` is running in run `{run}`; stop the run first"
            )));
        }
        reg.controllers.remove(id);
        Ok(())
    }

    /// Validates a run, checks its whole path, and starts its threads.
    pub fn start_run(&self, request: StartRun) -> Result<RunView, DaemonError> {
        if self.shutting_down.load(Ordering::Acquire) {
            return Err(DaemonError::Unavailable(
                "the daemon is shutting down".into(),
            ));
        }
        let max = self.config.server.max_duration_s;
        if !(request.duration_s.is_finite()
            && request.duration_s > 0.0
            && request.duration_s <= max)
        {
            return Err(DaemonError::InvalidArgument(format!(
                "duration_s: must be finite, > 0 and ≤ {max} s (server.max_duration_s), got {}",
                request.duration_s
            )));
        }
        let mut reg = self.registry();
        let controller =
            reg.controllers
                .get(&request.controller_id)
                .ok_or_else(|| DaemonError::NotFound {
                    kind: "controller",
                    id: request.controller_id.clone(),
                })?;
        let rig_id = controller.rig_id.clone();
        let controller_config = controller.config.clone();
        if let Some(busy) = reg.active_run_of_rig(&rig_id) {
            return Err(DaemonError::FailedPrecondition(format!(
                "rig `{rig_id}` is busy with run `{busy}`; one run per rig at a time"
            )));
        }
        if request.clock == ClockMode::Accelerated {
            let cap = self.config.server.max_accelerated_runs as usize;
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
        let rig = &reg.rigs[&rig_id].config;
        let mut sim: SimConfig = rig.sim_config();
        let o = request.simulation;
        if let Some(scale) = o.mass_scale {
            sim.mass_scale = scale;
        }
        sim.disturbance = o.disturbance;
        if let Some(sensor) = o.sensor {
            sim.sensor = sensor;
        }
        if let Some(substeps) = o.substeps {
            sim.substeps = substeps;
        }
        let mut limits = RunLimits::unsaturated(request.duration_s);
        if let Some(f) = rig.force_limit_n {
            limits.force_limit_n = f.into();
        }
        let engine = simulated_engine(sim, &controller_config, request.trajectory.clone(), limits)
            .map_err(|e| match e {
                SetupError::Plant(errors) => DaemonError::InvalidArgument(
                    errors
                        .iter()
                        .map(|(f, r)| format!("simulation.{f}: {r}"))
                        .collect::<Vec<_>>()
                        .join("; "),
                ),
                SetupError::Controller(errors) => DaemonError::fields("controller.", &errors.0),
                other => DaemonError::InvalidArgument(other.to_string()),
            })?;
        let run_id = self.new_id("run");
        let recording_path = self
            .config
            .server
            .data_dir
            .join("runs")
            .join(format!("{run_id}.jsonl"));
        let manifest = Manifest {
            format: "ckcm-recording".into(),
            version: 1,
            software: format!("ckcmd {}", env!("CARGO_PKG_VERSION")),
            run_id: run_id.clone(),
            rig_id: rig_id.clone(),
            controller_id: request.controller_id.clone(),
            controller: controller_config.clone(),
            plant: sim,
            trajectory: request.trajectory,
            clock: request.clock.name().into(),
            duration_s: request.duration_s,
            period_s: engine.period_s(),
            total_ticks: engine.total_ticks(),
            force_limit_n: rig.force_limit_n,
            started_unix_s: std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0.0, |d| d.as_secs_f64()),
        };
        let writer = RecordingWriter::create(&recording_path, &manifest)
            .map_err(|e| DaemonError::Internal(e.to_string()))?;
        let total_ticks = engine.total_ticks();
        let period_s = engine.period_s();
        let handle = runner::spawn(
            &run_id,
            engine,
            request.clock,
            self.config.server.realtime_priority,
            writer,
        )
        .map_err(|e| DaemonError::Internal(format!("cannot start the run thread: {e}")))?;
        reg.rigs.get_mut(&rig_id).expect("checked").last_run = Some(run_id.clone());
        reg.runs.insert(
            run_id.clone(),
            RunEntry {
                rig_id,
                controller_id: request.controller_id,
                law: controller_config.law.kind(),
                clock: request.clock,
                period_s,
                total_ticks,
                recording_path,
                handle,
            },
        );
        Ok(Self::run_view(&reg, &run_id).expect("inserted"))
    }

    fn run_view(reg: &Registry, id: &str) -> Option<RunView> {
        let r = reg.runs.get(id)?;
        let status = &r.handle.status;
        Some(RunView {
            id: id.to_owned(),
            rig_id: r.rig_id.clone(),
            controller_id: r.controller_id.clone(),
            law: r.law,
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
        })
    }

    /// One run.
    pub fn get_run(&self, id: &str) -> Result<RunView, DaemonError> {
        Self::run_view(&self.registry(), id).ok_or_else(|| DaemonError::NotFound {
            kind: "run",
            id: id.to_owned(),
        })
    }

    /// Every run since start, oldest first.
    pub fn list_runs(&self) -> Vec<RunView> {
        let reg = self.registry();
        let mut runs: Vec<RunView> = reg
            .runs
            .keys()
            .filter_map(|id| Self::run_view(&reg, id))
            .collect();
        runs.sort_by_key(|r| creation_order(&r.id));
        runs
    }

    /// Asks a run to stop (it ends STOPPED at its next tick boundary).
    pub fn stop_run(&self, id: &str, reason: EndReason) -> Result<RunView, DaemonError> {
        let reg = self.registry();
        let run = reg.runs.get(id).ok_or_else(|| DaemonError::NotFound {
            kind: "run",
            id: id.to_owned(),
        })?;
        if run.running() {
            // A full channel means 16 commands are already waiting; a stop among them or
            // the run's end will come.
            let _ = run.handle.commands.try_send(RunCommand::Stop(reason));
        }
        Ok(Self::run_view(&reg, id).expect("present"))
    }

    /// Waits until a run has ended.
    pub async fn wait_run(&self, id: &str) -> Result<RunView, DaemonError> {
        let mut watch = {
            let reg = self.registry();
            let run = reg.runs.get(id).ok_or_else(|| DaemonError::NotFound {
                kind: "run",
                id: id.to_owned(),
            })?;
            run.handle.status.watch_end()
        };
        watch
            .wait_for(Option::is_some)
            .await
            .map_err(|_| DaemonError::Internal("run status lost".into()))?;
        self.get_run(id)
    }

    /// The telemetry hub and end watch of a run.
    pub fn telemetry(
        &self,
        id: &str,
    ) -> Result<
        (
            Arc<telemetry::Hub>,
            tokio::sync::watch::Receiver<Option<FinalReport>>,
        ),
        DaemonError,
    > {
        let reg = self.registry();
        let run = reg.runs.get(id).ok_or_else(|| DaemonError::NotFound {
            kind: "run",
            id: id.to_owned(),
        })?;
        Ok((Arc::clone(&run.handle.hub), run.handle.status.watch_end()))
    }

    /// The recording file of an ended run.
    pub fn recording_path(&self, id: &str) -> Result<PathBuf, DaemonError> {
        let view = self.get_run(id)?;
        if view.ended.is_none() {
            return Err(DaemonError::FailedPrecondition(format!(
                "run `{id}` is still going; its recording is complete when it ends (subscribe with from_start for the samples so far)"
            )));
        }
        Ok(view.recording_path)
    }

    /// Stops every run with reason SHUTDOWN and waits until their recordings are closed.
    pub async fn shutdown(&self) {
        self.shutting_down.store(true, Ordering::Release);
        let watches: Vec<_> = {
            let reg = self.registry();
            reg.runs
                .values()
                .filter(|r| r.running())
                .map(|r| {
                    let _ = r
                        .handle
                        .commands
                        .try_send(RunCommand::Stop(EndReason::Shutdown));
                    r.handle.status.watch_end()
                })
                .collect()
        };
        for mut w in watches {
            let _ = w.wait_for(Option::is_some).await;
        }
    }
}
