//! Sweeps: many ACCELERATED runs of one base on the simulation twin of a controller's
//! rig, run by `ckcm_sweep` on a worker pool. A sweep's base is resolved exactly as a
//! run is (the controller, the rig's plant with the request's overrides, the rig's force
//! limit, safety limits and safe state), so a point equals the run StartRun would make.
//! A sweep never takes its rig and never touches a run thread. The table has its own
//! lock, never held with the registry's; rows live only in the results file. Every point
//! is held to the caps of a run (substeps, ticks, length: a sweep past one is refused at
//! its start), and its workers run at the lowest CPU priority (SCHED_IDLE).

mod follow;
mod points;
mod runner;
mod store;
#[cfg(test)]
mod tests;

use std::path::PathBuf;
use std::sync::Arc;

use ckcm_control::ControllerConfig;
use ckcm_plant_sim::TrajectorySpec;
use ckcm_sweep::plan::{CheckedPlan, PLAN_VERSION};
use ckcm_sweep::{Axis, Combine, PointSetup, SweepPlan, Value};

pub use follow::Follow;
use store::{Meta, SweepFiles};

use super::free_space::check_free_space;
use super::jobs::{self, JobBase, JobHandle, JobStatus, JobView, Jobs, lower_priority};
use super::run_setup::{check_duration, merged_plant, point_caps, setup_error};
use super::{Daemon, DaemonError, SimulationOverrides, SweepId, stored};
use crate::wall_clock::unix_now;

/// A sweep as a client asks for it.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepRequest {
    /// The base: controller, path, each point's length, simulation options.
    pub base: JobBase,
    /// The axes.
    pub axes: Vec<Axis>,
    /// How they combine.
    pub combine: Combine,
    /// The points one by one.
    pub points: Option<Vec<Vec<Value>>>,
}

/// A sweep as handlers see it.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepView {
    /// Its id, phase, base controller and rig, times and error.
    pub status: JobStatus,
    /// Its points.
    pub points: u64,
    /// Rows written so far.
    pub done: u64,
    /// Rows by outcome: completed, halted, faulted, invalid.
    pub counts: [u64; 4],
    /// Closed-loop ticks run.
    pub ticks: u64,
    /// Its worker threads.
    pub workers: u32,
    /// Its axes' targets.
    pub axes: Vec<String>,
    /// Its plan's digest.
    pub digest: String,
    /// Its points' ticks are recorded.
    pub recorded: bool,
}

impl SweepView {
    fn new(meta: &Meta, plan: &CheckedPlan) -> SweepView {
        SweepView {
            status: JobStatus::running(
                &meta.id,
                &meta.controller_id,
                &meta.rig_id,
                meta.created_unix_s,
            ),
            points: plan.len(),
            done: 0,
            counts: [0; 4],
            ticks: 0,
            workers: meta.workers,
            axes: plan.targets(),
            digest: plan.digest(),
            recorded: meta.record_points,
        }
    }

    fn end(&mut self, end: &store::End) {
        self.status
            .end(end.phase, end.ended_unix_s, end.error.clone());
        self.done = end.done;
        self.counts = end.counts;
        self.ticks = end.ticks;
    }
}

/// A resolved plan, ready to store.
pub struct ResolvedPlan {
    /// The plan, checked.
    pub plan: CheckedPlan,
    /// The controller's rig.
    pub rig_id: String,
}

impl JobView for SweepView {
    type Id = SweepId;

    fn status(&self) -> &JobStatus {
        &self.status
    }
}

/// The daemon's sweeps.
pub(super) type Sweeps = Jobs<SweepView>;

/// The sweeps found in `dir`.
pub(super) fn scan(dir: PathBuf) -> Sweeps {
    let found = store::scan(&dir);
    Jobs::new("sweep", dir, found)
}

/// INVALID_ARGUMENT from a plan's (field, rule) pairs, each field under `spec.`.
impl Daemon {
    /// The base of a sweep or tuning: the controller `controller_id` on the simulation
    /// twin of its rig (the rig's plant with `simulation` over it, its force limit,
    /// safety limits and safe state), exactly as StartRun resolves a run, and the rig.
    /// A base that cannot run is refused (fields under `spec.`).
    pub(super) fn resolve_base(
        &self,
        controller_id: &str,
        trajectory: &TrajectorySpec,
        duration_s: f64,
        simulation: &SimulationOverrides,
    ) -> Result<(PointSetup, String), DaemonError> {
        check_duration(&self.config, duration_s, None, "spec.duration_s")?;
        let (controller, rig_id, rig): (ControllerConfig, String, crate::config::RigConfig) = {
            let reg = self.registry();
            let c = reg.controller(controller_id)?;
            if c.custom.is_some() {
                // A sweep's points vary the built-in laws' gains and run on a worker pool
                // that holds no module store.
                return Err(DaemonError::FailedPrecondition(format!(
                    "spec.controller_id: controller `{controller_id}` runs a custom law; sweeps and tunings run the built-in laws only"
                )));
            }
            let rig = reg.rig(&c.rig_id)?.config.clone();
            (c.config.clone(), c.rig_id.clone(), rig)
        };
        check_duration(
            &self.config,
            duration_s,
            Some(controller.period_s),
            "spec.duration_s",
        )?;
        let plant = merged_plant(rig.sim_config(), simulation, "spec.simulation")?;
        let base = PointSetup {
            safe_state: rig.safe_state.engine(controller.period_s),
            controller,
            plant,
            trajectory: trajectory.clone(),
            duration_s,
            force_limit_n: rig.force_limit_n,
            safety: rig.safety_limits(),
        };
        // A base that cannot run would make every point invalid: refuse it up front.
        base.engine().map_err(|e| setup_error(&rig_id, "spec", e))?;
        Ok((base, rig_id))
    }

    /// Resolves `request` into a plan cut in `shards`: the base exactly as StartRun
    /// would build its run, then the axes checked. Changes nothing.
    pub fn plan_sweep(
        &self,
        request: &SweepRequest,
        shards: u64,
    ) -> Result<ResolvedPlan, DaemonError> {
        let (base, rig_id) = self.resolve_job_base(&request.base)?;
        let plan = SweepPlan {
            version: PLAN_VERSION,
            base,
            axes: request.axes.clone(),
            combine: request.combine,
            points: request.points.clone(),
            shards: shards.max(1),
        }
        .check()
        .map_err(|e| DaemonError::from(e.0.at("spec")))?
        .with_caps(point_caps(&self.config));
        // Every point is held to the caps of a run, before any runs.
        let capped = plan.cap_errors();
        capped.at("spec").into_result()?;
        let max = self.config.sweep.max_points;
        if plan.len() > max {
            return Err(DaemonError::ResourceExhausted(format!(
                "spec.axes: the sweep has {} points, more than sweep.max_points ({max})",
                plan.len()
            )));
        }
        Ok(ResolvedPlan { plan, rig_id })
    }

    /// Resolves, stores and starts a sweep on `workers` threads (`None`: sweep.workers),
    /// every point's ticks recorded when `record_points`.
    pub fn start_sweep(
        &self,
        request: &SweepRequest,
        workers: Option<u32>,
        record_points: bool,
    ) -> Result<SweepView, DaemonError> {
        if self.shutting_down() {
            return Err(DaemonError::Unavailable(
                "the daemon is shutting down".into(),
            ));
        }
        let workers = jobs::workers(workers, self.config.sweep.workers())?;
        let ResolvedPlan { plan, rig_id } = self.plan_sweep(request, 1)?;
        let sweeps = &self.sweeps;
        check_free_space(sweeps.dir(), &self.config.recording)?;
        let _one_start = crate::sync::lock(&self.job_starts);
        let mut table = sweeps.lock();
        jobs::check_cap(
            table.going() + self.tunings.going(),
            self.config.sweep.max_active as usize,
        )?;
        std::fs::create_dir_all(sweeps.dir()).map_err(|e| {
            DaemonError::storage(&format!("the sweeps' dir {}", sweeps.dir().display()), &e)
        })?;
        let id = table.mint(|id| {
            let files = SweepFiles::of(sweeps.dir(), id);
            files.meta.exists() || files.plan.exists()
        });
        let files = SweepFiles::of(sweeps.dir(), &id);
        let meta = Meta {
            id: id.clone(),
            controller_id: request.base.controller_id.to_string(),
            rig_id,
            created_unix_s: unix_now(),
            workers: workers as u32,
            record_points,
        };
        let floor = &self.config.recording;
        stored::write_json(
            &files.plan,
            plan.plan(),
            floor,
            &format!("sweep `{id}`'s plan"),
        )?;
        stored::write_json(&files.meta, &meta, floor, &format!("sweep `{id}`'s meta"))?;
        let view = SweepView::new(&meta, &plan);
        let handle = JobHandle::new(view.clone());
        let record = record_points.then(|| points::PointRecorder {
            dir: files.points.clone(),
            sweep_id: id.clone(),
            rig_id: meta.rig_id.clone(),
            controller_id: meta.controller_id.clone(),
            floor: self.config.recording.clone(),
        });
        let job = runner::Job {
            floor: self.config.recording.clone(),
            record,
            plan,
            files,
            workers,
            cancel: Arc::clone(&handle.cancel),
            cancel_reason: Arc::clone(&handle.cancel_reason),
            view: Arc::clone(&handle.view),
        };
        std::thread::Builder::new()
            .name(id.clone())
            .spawn(move || {
                // The pool's threads inherit this: every point at the lowest priority.
                lower_priority(&job.view.borrow().status.id);
                runner::run(job)
            })
            .map_err(|e| DaemonError::Internal(format!("cannot start sweep `{id}`: {e}")))?;
        // The thread is not joined: it ends by itself after its end file, and the view
        // says so (shutdown waits on that).
        tracing::info!(sweep = %id, points = view.points, workers, "sweep started");
        table.insert(id, handle);
        Ok(view)
    }

    /// One sweep.
    pub fn get_sweep(&self, id: &str) -> Result<SweepView, DaemonError> {
        self.sweeps.get(id)
    }

    /// Every sweep, newest first (by the id's number: `sweep-1000000` before
    /// `sweep-999999`).
    pub fn list_sweeps(&self) -> Vec<SweepView> {
        self.sweeps.list()
    }

    /// Cancels a going sweep (an ended one is returned as it is).
    pub fn cancel_sweep(&self, id: &str) -> Result<SweepView, DaemonError> {
        self.sweeps.cancel(id, "cancelled by CancelSweep")
    }

    /// Follows sweep `id`'s rows from `from_index` (see [`Follow`]).
    pub fn follow_sweep(
        &self,
        id: &str,
        from_index: u64,
        live: bool,
    ) -> Result<Follow, DaemonError> {
        let view = self.sweeps.with(id, |e| e.view.subscribe())?;
        let files = SweepFiles::of(self.sweeps.dir(), id);
        Follow::open(
            files.readable_results(),
            files.results.clone(),
            view,
            from_index,
            live,
        )
    }

    /// The path of sweep `id`'s results file as it is now.
    pub fn sweep_results_path(&self, id: &str) -> Result<PathBuf, DaemonError> {
        self.sweeps.with(id, |_| ())?;
        Ok(SweepFiles::of(self.sweeps.dir(), id).readable_results())
    }
}
