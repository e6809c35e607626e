//! Runs: starting one (a pure `RunPlan::resolve` that checks and prepares everything,
//! then `Daemon::launch` that creates the recording and spawns the threads), reading,
//! listing, stopping, heartbeats, waiting for the end, and the ways to its telemetry and
//! recording.

use ckcm_control::params::short;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

use ckcm_control::ControllerConfig;
use ckcm_plant_sim::{SimConfig, TrajectorySpec};
use tokio::sync::watch;

use super::registry::{Registry, RunEntry, creation_order};
use super::{Daemon, DaemonError, RunView, StartRun};
use crate::config::{DaemonConfig, HEARTBEAT_WINDOW_RANGE_S, RecordingConfig};
use crate::recorder::{self, Manifest, RecordingWriter};
use crate::run::{self, ClockMode, Deadman, FinalReport, Watchdogs};
use crate::telemetry::Hub;
use crate::wall_clock::unix_now;
use ckcm_engine::{
    HaltRule, RunLimits, SafeState, SafetyLimits, SetupError, SimulatedEngine, simulated_engine,
};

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
    engine: SimulatedEngine,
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
        let max = config.server.max_duration_s;
        if !(request.duration_s.is_finite()
            && request.duration_s > 0.0
            && request.duration_s <= max)
        {
            return Err(DaemonError::InvalidArgument(format!(
                "duration_s: must be finite, > 0 and ≤ {} s (server.max_duration_s), got {}",
                short(max),
                short(request.duration_s)
            )));
        }
        let controller = reg.controller(&request.controller_id)?;
        let rig_id = controller.rig_id.clone();
        let controller_config = controller.config.clone();
        let ticks = (request.duration_s / controller_config.period_s).round();
        let max_ticks = config.server.max_ticks;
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
        let mut plant: SimConfig = rig.sim_config();
        let o = request.simulation;
        let override_errors = o.validate();
        if !override_errors.is_empty() {
            return Err(DaemonError::fields("simulation.", &override_errors));
        }
        if let Some(scale) = o.mass_scale {
            plant.mass_scale = scale;
        }
        plant.disturbance = o.disturbance;
        if let Some(sensor) = o.sensor {
            plant.sensor = sensor;
        }
        if let Some(substeps) = o.substeps {
            plant.substeps = substeps;
        }
        let limits = RunLimits::new(
            request.duration_s,
            rig.force_limit_n,
            rig.safety_limits(),
            rig.safe_state.engine(controller_config.period_s),
        );
        let needs_heartbeat = request.clock == ClockMode::Realtime || rig.deadman_accelerated;
        let engine = simulated_engine(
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

/// Refuses a run when the file system `dir` is on (or would be, as its nearest existing
/// ancestor) has less free space than `recording.min_free_bytes`: a run that fills the
/// disk would end RECORDING_FAILED.
fn check_free_space(dir: &Path, config: &RecordingConfig) -> Result<(), DaemonError> {
    let floor = config.min_free_bytes;
    if floor == 0 {
        return Ok(());
    }
    let existing = dir
        .ancestors()
        .find(|p| p.exists())
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let free = rustix::fs::statvfs(existing)
        .map(|s| s.f_bavail.saturating_mul(s.f_frsize))
        .map_err(|e| {
            DaemonError::Internal(format!(
                "cannot read the free space of `{}` for recording.min_free_bytes ({floor}; 0 disables the check): {e}",
                existing.display()
            ))
        })?;
    if config.too_little_free(free) {
        return Err(DaemonError::ResourceExhausted(format!(
            "the data dir `{}` has {free} bytes free, under recording.min_free_bytes ({floor}); free some space or lower the floor (0 disables the check)",
            existing.display()
        )));
    }
    Ok(())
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
        // Recordings are created new, never over a file: skip the ids an earlier daemon
        // on this data dir used (until the run catalog keeps the counter).
        let (run_id, recording_path) = loop {
            let id = self.new_id("run");
            let path = runs_dir.join(format!("{id}.{}", recorder::FILE_EXTENSION));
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
            self.config.server.realtime_priority,
            writer,
            watchdogs,
        )
        .map_err(|e| DaemonError::Internal(format!("cannot start the run thread: {e}")))?;
        reg.rig_mut(&plan.rig_id)?.last_run = Some(run_id.clone());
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

    /// Every run since start, oldest first.
    pub fn list_runs(&self) -> Vec<RunView> {
        let reg = self.registry();
        let mut runs: Vec<RunView> = reg
            .runs
            .keys()
            .filter_map(|id| reg.run_view(id).ok())
            .collect();
        runs.sort_by_key(|r| creation_order(&r.id));
        runs
    }

    /// Asks a run to stop: its next tick applies zero force and it ends STOPPED.
    pub fn stop_run(&self, id: &str, lease_id: Option<&str>) -> Result<RunView, DaemonError> {
        let reg = self.registry();
        let run = reg.run(id)?;
        if run.running() {
            reg.check_lease(&run.rig_id, lease_id)?;
            run.handle.status.request_halt(HaltRule::Stopped);
        }
        reg.run_view(id)
    }

    /// Keeps a run's client session alive; returns the run's heartbeat window (`None`:
    /// the run needs none).
    pub fn heartbeat(&self, id: &str) -> Result<(RunView, Option<f64>), DaemonError> {
        let reg = self.registry();
        let run = reg.run(id)?;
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

    /// Waits until a run has ended.
    pub async fn wait_run(&self, id: &str) -> Result<RunView, DaemonError> {
        let mut watch = self.registry().run(id)?.handle.status.watch_end();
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
    ) -> Result<(Arc<Hub>, watch::Receiver<Option<FinalReport>>), DaemonError> {
        let reg = self.registry();
        let run = reg.run(id)?;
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
}

#[cfg(test)]
mod tests {
    //! The run plan is pure: these check its rules on a registry built by hand, with no
    //! thread, file or clock involved.

    use super::*;
    use crate::config::Overrides;
    use crate::daemon::registry::ControllerEntry;
    use crate::daemon::{EstopRecord, SimulationOverrides};
    use ckcm_control::LawKind;

    /// The default configuration (one simulated rig `sim0`) and its registry with one
    /// paper controller `ctl-1` on that rig.
    fn setup() -> (DaemonConfig, Registry) {
        let config = DaemonConfig::load(None, std::iter::empty(), &Overrides::default())
            .expect("the defaults are valid");
        let mut reg = Registry::new(&config);
        reg.controllers.insert(
            "ctl-1".into(),
            ControllerEntry {
                rig_id: "sim0".into(),
                config: ControllerConfig::paper(LawKind::SynTdeNftsmc, 2),
            },
        );
        (config, reg)
    }

    fn request(clock: ClockMode) -> StartRun {
        StartRun {
            controller_id: "ctl-1".into(),
            trajectory: TrajectorySpec::Paper,
            duration_s: 0.1,
            clock,
            simulation: SimulationOverrides::default(),
            heartbeat_window_s: None,
            lease_id: None,
        }
    }

    #[test]
    fn a_plan_merges_the_overrides_and_arms_the_heartbeat_of_a_realtime_run() {
        let (config, reg) = setup();
        let mut start = request(ClockMode::Realtime);
        start.simulation.mass_scale = Some(1.5);
        start.simulation.substeps = Some(3);
        let plan = RunPlan::resolve(&reg, &config, start).expect("valid");
        assert_eq!(plan.rig_id, "sim0");
        assert_eq!((plan.plant.mass_scale, plan.plant.substeps), (1.5, 3));
        assert_eq!(
            plan.heartbeat_window_s,
            Some(config.safety.heartbeat_window_s)
        );
        assert_eq!(plan.engine.total_ticks(), 100);
        let accelerated = RunPlan::resolve(&reg, &config, request(ClockMode::Accelerated));
        assert_eq!(accelerated.expect("valid").heartbeat_window_s, None);
    }

    #[test]
    fn an_unknown_controller_or_an_e_stopped_rig_is_refused_before_anything_is_built() {
        let (config, mut reg) = setup();
        let mut start = request(ClockMode::Accelerated);
        start.controller_id = "ctl-9".into();
        assert_eq!(
            RunPlan::resolve(&reg, &config, start).err(),
            Some(DaemonError::not_found("controller", "ctl-9"))
        );
        reg.rig_mut("sim0").unwrap().estop = Some(EstopRecord {
            by: "op".into(),
            at_unix_s: 0.0,
            run_id: None,
        });
        let refused = RunPlan::resolve(&reg, &config, request(ClockMode::Accelerated));
        assert!(
            matches!(&refused, Err(DaemonError::FailedPrecondition(m)) if m.contains("e-stopped (by `op`)")),
            "{:?}",
            refused.err()
        );
    }

    #[test]
    fn a_duration_past_the_cap_names_the_field_and_the_setting() {
        let (config, reg) = setup();
        let mut start = request(ClockMode::Accelerated);
        start.duration_s = config.server.max_duration_s * 2.0;
        match RunPlan::resolve(&reg, &config, start) {
            Err(DaemonError::InvalidArgument(m)) => {
                assert!(m.starts_with("duration_s:") && m.contains("server.max_duration_s"))
            }
            other => panic!("expected INVALID_ARGUMENT, got {:?}", other.err()),
        }
    }
}
