//! The daemon's core: the registry of rigs, controllers and runs, and every operation the
//! gRPC services expose, in domain types. Handlers convert proto to these types, call
//! one method, and convert back.
//!
//! Locking: one `std::sync::Mutex` around the registry, held only for short, non-async
//! critical sections (never across an `.await`). Run threads never take it: they talk
//! to the daemon through their command channel and their `RunStatus`.

pub mod deadman;
pub mod recorder;
pub mod recordings;
pub mod runner;
pub mod telemetry;

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

use ckcm_control::{Controller, ControllerConfig, FieldError, LawKind};
use ckcm_plant_sim::{SimConfig, TrajectorySpec};

use crate::config::{DaemonConfig, HEARTBEAT_WINDOW_RANGE_S, LEASE_TIMEOUT_RANGE_S, RigConfig};
use ckcm_engine::{Halt, HaltRule, RunLimits, SetupError, simulated_engine};
use deadman::Deadman;
use recorder::{EndReason, Manifest, RecordingWriter};
use runner::{ClockMode, FinalReport, RunCommand, RunHandle, Watchdogs};

fn unix_now() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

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
    /// The e-stop latched on it, until a reset.
    pub estop: Option<EstopRecord>,
    /// The fault latched by its last run's end, until a reset.
    pub latch: Option<Latch>,
    /// Its lease, if one was acquired and not released.
    pub lease: Option<LeaseView>,
}

/// An e-stop, latched on a rig until an explicit reset.
#[derive(Clone, Debug, PartialEq)]
pub struct EstopRecord {
    /// Who pressed it.
    pub by: String,
    /// When, s since the Unix epoch.
    pub at_unix_s: f64,
    /// The run it halted, if one was going.
    pub run_id: Option<String>,
}

/// The end of a rig's last run that keeps the rig from starting another until a reset.
#[derive(Clone, Debug, PartialEq)]
pub struct Latch {
    /// The run.
    pub run_id: String,
    /// How it ended.
    pub reason: EndReason,
    /// The rule, tick and values, for a halt.
    pub halt: Option<Halt>,
    /// The fault in words.
    pub fault: Option<String>,
}

/// A rig's lease as clients see it.
#[derive(Clone, Debug, PartialEq)]
pub struct LeaseView {
    /// Lease id (the credential commands carry).
    pub id: String,
    /// Rig.
    pub rig_id: String,
    /// Who holds it.
    pub holder: String,
    /// Its timeout, s.
    pub timeout_s: f64,
    /// Whether it went stale (not retained within its timeout): anyone may acquire it.
    pub stale: bool,
    /// Seconds since it was last retained.
    pub since_retained_s: f64,
    /// When it was acquired, s since the Unix epoch.
    pub acquired_unix_s: f64,
    /// The holder it was taken over from, if it was.
    pub taken_over_from: Option<String>,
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
    /// The heartbeat window, s (`None`: no heartbeat needed).
    pub heartbeat_window_s: Option<f64>,
    /// The lease it was started under.
    pub lease_id: Option<String>,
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
    /// Heartbeat window, s (`None`: the configured default).
    pub heartbeat_window_s: Option<f64>,
    /// The lease the caller holds on the rig, if any.
    pub lease_id: Option<String>,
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

impl SimulationOverrides {
    /// Most RK4 substeps per period a run may ask for: a run stops only at a tick
    /// boundary, so a tick must stay short. A run's rule, not the plant's: a rig's own
    /// configuration is not bound by it.
    pub const MAX_SUBSTEPS: u32 = 10_000;

    /// Every rule these overrides break on their own, by field; the values they share
    /// with the rig's configuration are the plant's to check once merged into it.
    pub fn validate(&self) -> Vec<FieldError> {
        match self.substeps {
            Some(n) if n > Self::MAX_SUBSTEPS => vec![FieldError {
                field: "substeps".into(),
                rule: format!("must be ≤ {} (0: the rig's), got {n}", Self::MAX_SUBSTEPS),
            }],
            _ => Vec::new(),
        }
    }
}

struct RigEntry {
    config: RigConfig,
    /// The latest run started on this rig (running or ended).
    last_run: Option<String>,
    estop: Option<EstopRecord>,
    /// The run whose latched end a reset acknowledged.
    reset_run: Option<String>,
    lease: Option<LeaseEntry>,
}

struct LeaseEntry {
    id: String,
    holder: String,
    timer: Arc<Deadman>,
    acquired_unix_s: f64,
    taken_over_from: Option<String>,
}

impl LeaseEntry {
    fn live(&self) -> bool {
        self.timer.lapsed(std::time::Instant::now()).is_none()
    }

    fn view(&self, rig_id: &str) -> LeaseView {
        let now = std::time::Instant::now();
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
    heartbeat: Option<Arc<Deadman>>,
    lease_id: Option<String>,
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

    /// The latched end of the rig's last run, unless a reset acknowledged it.
    fn latch_of_rig(&self, rig_id: &str) -> Option<Latch> {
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
    fn check_lease(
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
            (None, Some(id)) => Err(DaemonError::FailedPrecondition(format!(
                "lease_id: `{id}` is not the current lease of rig `{rig_id}` (it went stale, was released or taken over); acquire the lease again"
            ))),
            (None, None) => Ok(None),
        }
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
                    estop: None,
                    reset_run: None,
                    lease: None,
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
        Some(RigView {
            id: id.to_owned(),
            config: rig.config.clone(),
            latch: active_run.is_none().then(|| reg.latch_of_rig(id)).flatten(),
            active_run,
            estop: rig.estop.clone(),
            lease: rig.lease.as_ref().map(|l| l.view(id)),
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
        lease_id: Option<&str>,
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
            reg.check_lease(&entry.rig_id, lease_id)?;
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
        let ticks = (request.duration_s / controller_config.period_s).round();
        let max_ticks = self.config.server.max_ticks;
        if !(ticks <= max_ticks as f64) {
            return Err(DaemonError::InvalidArgument(format!(
                "duration_s: {} s at the controller's period {} s is {ticks} ticks, more than server.max_ticks ({max_ticks})",
                request.duration_s, controller_config.period_s
            )));
        }
        if let Some(busy) = reg.active_run_of_rig(&rig_id) {
            return Err(DaemonError::FailedPrecondition(format!(
                "rig `{rig_id}` is busy with run `{busy}`; one run per rig at a time"
            )));
        }
        if let Some(e) = &reg.rigs[&rig_id].estop {
            return Err(DaemonError::FailedPrecondition(format!(
                "rig `{rig_id}` is e-stopped (by `{}`{}); nothing starts on it until ResetRig",
                e.by,
                e.run_id
                    .as_ref()
                    .map(|r| format!(", halting `{r}`"))
                    .unwrap_or_default()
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
            .unwrap_or(self.config.safety.heartbeat_window_s);
        let (lo, hi) = HEARTBEAT_WINDOW_RANGE_S;
        if !(heartbeat_window_s >= lo && heartbeat_window_s <= hi) {
            return Err(DaemonError::InvalidArgument(format!(
                "heartbeat_window_s: must be between {lo} and {hi} s (0: the configured {} s), got {heartbeat_window_s}",
                self.config.safety.heartbeat_window_s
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
        let override_errors = o.validate();
        if !override_errors.is_empty() {
            return Err(DaemonError::fields("simulation.", &override_errors));
        }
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
        limits.safety = rig.safety_limits();
        limits.safe_state = rig.safe_state.engine(controller_config.period_s);
        let needs_heartbeat = request.clock == ClockMode::Realtime || rig.deadman_accelerated;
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
        let heartbeat = needs_heartbeat
            .then(|| Arc::new(Deadman::new(Duration::from_secs_f64(heartbeat_window_s))));
        let watchdogs = Watchdogs {
            heartbeat: heartbeat.clone(),
            lease: lease_timer,
        };
        let handle = runner::spawn(
            &run_id,
            engine,
            request.clock,
            self.config.server.realtime_priority,
            writer,
            watchdogs,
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
                heartbeat,
                lease_id: request.lease_id,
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
            heartbeat_window_s: r.heartbeat.as_ref().map(|h| h.window().as_secs_f64()),
            lease_id: r.lease_id.clone(),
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

    /// Asks a run to stop: its next tick applies zero force and it ends STOPPED.
    pub fn stop_run(&self, id: &str, lease_id: Option<&str>) -> Result<RunView, DaemonError> {
        let reg = self.registry();
        let run = reg.runs.get(id).ok_or_else(|| DaemonError::NotFound {
            kind: "run",
            id: id.to_owned(),
        })?;
        if run.running() {
            reg.check_lease(&run.rig_id, lease_id)?;
            run.handle.status.request_halt(HaltRule::Stopped);
        }
        Ok(Self::run_view(&reg, id).expect("present"))
    }

    /// Keeps a run's client session alive; returns the run's heartbeat window (`None`:
    /// the run needs none).
    pub fn heartbeat(&self, id: &str) -> Result<(RunView, Option<f64>), DaemonError> {
        let reg = self.registry();
        let run = reg.runs.get(id).ok_or_else(|| DaemonError::NotFound {
            kind: "run",
            id: id.to_owned(),
        })?;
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
        Ok((Self::run_view(&reg, id).expect("present"), window))
    }

    /// E-stops one rig, or every rig (`None`): latches the e-stop, makes the going run
    /// apply zero force at its next tick (ending ESTOP), and waits (up to 2 s) until it
    /// has. Any operator may press it, lease or not.
    pub async fn estop(&self, rig_id: Option<&str>, by: &str) -> Result<Vec<RigView>, DaemonError> {
        let (ids, watches) = {
            let mut reg = self.registry();
            let ids: Vec<String> = match rig_id {
                Some(id) if reg.rigs.contains_key(id) => vec![id.to_owned()],
                Some(id) => {
                    return Err(DaemonError::NotFound {
                        kind: "rig",
                        id: id.to_owned(),
                    });
                }
                None => reg.rigs.keys().cloned().collect(),
            };
            let mut watches = Vec::new();
            for id in &ids {
                let active = reg.active_run_of_rig(id).map(str::to_owned);
                if let Some(run_id) = &active {
                    let status = &reg.runs[run_id].handle.status;
                    status.request_halt(HaltRule::EStop);
                    watches.push(status.watch_end());
                }
                let rig = reg.rigs.get_mut(id).expect("listed");
                if rig.estop.is_none() {
                    rig.estop = Some(EstopRecord {
                        by: by.to_owned(),
                        at_unix_s: unix_now(),
                        run_id: active,
                    });
                }
                tracing::warn!(rig = %id, by, "e-stop latched");
            }
            (ids, watches)
        };
        for mut w in watches {
            let _ = tokio::time::timeout(Duration::from_secs(2), w.wait_for(Option::is_some)).await;
        }
        let reg = self.registry();
        Ok(ids
            .iter()
            .filter_map(|id| Self::rig_view(&reg, id))
            .collect())
    }

    /// Clears a rig's e-stop and the latched end of its last run, so runs may start
    /// again. Refused while a run is going.
    pub fn reset_rig(&self, rig_id: &str, by: &str) -> Result<RigView, DaemonError> {
        let mut reg = self.registry();
        if !reg.rigs.contains_key(rig_id) {
            return Err(DaemonError::NotFound {
                kind: "rig",
                id: rig_id.to_owned(),
            });
        }
        if let Some(run) = reg.active_run_of_rig(rig_id) {
            return Err(DaemonError::FailedPrecondition(format!(
                "rig `{rig_id}` has run `{run}` going; stop it before a reset"
            )));
        }
        let rig = reg.rigs.get_mut(rig_id).expect("checked");
        let cleared_estop = rig.estop.take();
        rig.reset_run = rig.last_run.clone();
        tracing::warn!(rig = %rig_id, by, estop_cleared = cleared_estop.is_some(), "rig reset");
        Ok(Self::rig_view(&reg, rig_id).expect("present"))
    }

    /// Acquires a rig's lease for `holder`. A live lease held by someone else is refused
    /// unless `take_over`, which revokes it (runs started under it halt LEASE_REVOKED)
    /// and records whom it was taken from.
    pub fn acquire_lease(
        &self,
        rig_id: &str,
        holder: &str,
        timeout_s: Option<f64>,
        take_over: bool,
    ) -> Result<LeaseView, DaemonError> {
        let timeout_s = timeout_s.unwrap_or(self.config.safety.lease_timeout_s);
        let (lo, hi) = LEASE_TIMEOUT_RANGE_S;
        if !(timeout_s >= lo && timeout_s <= hi) {
            return Err(DaemonError::InvalidArgument(format!(
                "timeout_s: must be between {lo} and {hi} s (0: the configured {} s), got {timeout_s}",
                self.config.safety.lease_timeout_s
            )));
        }
        if holder.is_empty() || holder.len() > 128 || holder.chars().any(char::is_control) {
            return Err(DaemonError::InvalidArgument(
                "holder: must be 1-128 printable characters".into(),
            ));
        }
        let mut reg = self.registry();
        let Some(rig) = reg.rigs.get(rig_id) else {
            return Err(DaemonError::NotFound {
                kind: "rig",
                id: rig_id.to_owned(),
            });
        };
        let mut taken_over_from = None;
        if let Some(old) = rig.lease.as_ref().filter(|l| l.live()) {
            if !take_over {
                return Err(DaemonError::FailedPrecondition(format!(
                    "rig `{rig_id}` is leased by `{}` (lease `{}`, retained {:.3} s ago, timeout {} s); wait until it goes stale or take it over (take_over)",
                    old.holder,
                    old.id,
                    old.timer
                        .since_last(std::time::Instant::now())
                        .as_secs_f64(),
                    old.timer.window().as_secs_f64()
                )));
            }
            let old_id = old.id.clone();
            taken_over_from = Some(old.holder.clone());
            for run in reg.runs.values() {
                if run.running() && run.lease_id.as_deref() == Some(old_id.as_str()) {
                    run.handle.status.request_halt(HaltRule::LeaseRevoked);
                }
            }
            tracing::warn!(rig = %rig_id, from = %taken_over_from.as_deref().unwrap_or(""), to = holder, lease = %old_id, "lease taken over");
        }
        let id = self.new_id("lease");
        let entry = LeaseEntry {
            id,
            holder: holder.to_owned(),
            timer: Arc::new(Deadman::new(Duration::from_secs_f64(timeout_s))),
            acquired_unix_s: unix_now(),
            taken_over_from,
        };
        let view = entry.view(rig_id);
        reg.rigs.get_mut(rig_id).expect("checked").lease = Some(entry);
        Ok(view)
    }

    fn rig_of_lease(reg: &Registry, lease_id: &str) -> Result<String, DaemonError> {
        reg.rigs
            .iter()
            .find(|(_, r)| r.lease.as_ref().is_some_and(|l| l.id == lease_id))
            .map(|(id, _)| id.clone())
            .ok_or_else(|| DaemonError::NotFound {
                kind: "lease",
                id: lease_id.to_owned(),
            })
    }

    /// Keeps a lease alive; a stale one cannot be revived (acquire it again).
    pub fn retain_lease(&self, lease_id: &str) -> Result<LeaseView, DaemonError> {
        let reg = self.registry();
        let rig_id = Self::rig_of_lease(&reg, lease_id)?;
        let lease = reg.rigs[&rig_id].lease.as_ref().expect("found");
        if !lease.timer.beat() {
            return Err(DaemonError::FailedPrecondition(format!(
                "lease_id: `{lease_id}` went stale (not retained within {} s); acquire the lease again",
                lease.timer.window().as_secs_f64()
            )));
        }
        Ok(lease.view(&rig_id))
    }

    /// Gives a lease back. Refused while a run started under it is going.
    pub fn release_lease(&self, lease_id: &str) -> Result<(), DaemonError> {
        let mut reg = self.registry();
        let rig_id = Self::rig_of_lease(&reg, lease_id)?;
        if let Some((run_id, _)) = reg
            .runs
            .iter()
            .find(|(_, r)| r.running() && r.lease_id.as_deref() == Some(lease_id))
        {
            return Err(DaemonError::FailedPrecondition(format!(
                "run `{run_id}` was started under lease `{lease_id}` and is going; stop it first"
            )));
        }
        reg.rigs.get_mut(&rig_id).expect("found").lease = None;
        Ok(())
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
                    r.handle.status.request_halt(HaltRule::Shutdown);
                    r.handle.status.watch_end()
                })
                .collect()
        };
        for mut w in watches {
            let _ = w.wait_for(Option::is_some).await;
        }
    }
}
