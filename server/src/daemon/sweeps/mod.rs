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

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};

use ckcm_control::ControllerConfig;
use ckcm_plant_sim::TrajectorySpec;
use ckcm_sweep::plan::{CheckedPlan, PLAN_VERSION};
use ckcm_sweep::{Axis, Combine, PointSetup, SweepPlan, Value};
use serde::{Deserialize, Serialize};
use tokio::sync::watch;

pub use follow::Follow;
pub(super) use store::id_number;
use store::{Meta, SweepFiles};

use super::free_space::check_free_space;
use super::run_setup::{check_duration, merged_plant, point_caps, setup_error};
use super::{Daemon, DaemonError, SimulationOverrides, SweepId, stored};
use crate::wall_clock::unix_now;

/// A sweep as a client asks for it.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepRequest {
    /// The base controller (its rig gives the plant and the limits).
    pub controller_id: String,
    /// The desired path.
    pub trajectory: TrajectorySpec,
    /// Each point's run length, s.
    pub duration_s: f64,
    /// The base's simulation options.
    pub simulation: SimulationOverrides,
    /// The axes.
    pub axes: Vec<Axis>,
    /// How they combine.
    pub combine: Combine,
    /// The points one by one.
    pub points: Option<Vec<Vec<Value>>>,
}

/// Where a sweep is in its life.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SweepPhase {
    /// Points are running.
    Running,
    /// Every point has its row.
    Completed,
    /// Cancelled or shut down; its rows done are kept.
    Cancelled,
    /// Its results file could not be written.
    Failed,
    /// Found at start without an end.
    Interrupted,
}

/// A sweep as handlers see it.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepView {
    /// Its id.
    pub id: String,
    /// Where it is.
    pub phase: SweepPhase,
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
    /// The base controller.
    pub controller_id: String,
    /// That controller's rig.
    pub rig_id: String,
    /// When it started.
    pub created_unix_s: f64,
    /// When it ended.
    pub ended_unix_s: Option<f64>,
    /// Why it was cancelled or failed.
    pub error: Option<String>,
    /// Its points' ticks are recorded.
    pub recorded: bool,
}

impl SweepView {
    fn new(meta: &Meta, plan: &CheckedPlan) -> SweepView {
        SweepView {
            id: meta.id.clone(),
            phase: SweepPhase::Running,
            points: plan.len(),
            done: 0,
            counts: [0; 4],
            ticks: 0,
            workers: meta.workers,
            axes: plan.targets(),
            digest: plan.digest(),
            controller_id: meta.controller_id.clone(),
            rig_id: meta.rig_id.clone(),
            created_unix_s: meta.created_unix_s,
            ended_unix_s: None,
            error: None,
            recorded: meta.record_points,
        }
    }

    fn end(&mut self, end: &store::End) {
        self.phase = end.phase;
        self.ended_unix_s = Some(end.ended_unix_s);
        self.error = end.error.clone();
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

struct SweepEntry {
    view: Arc<watch::Sender<SweepView>>,
    cancel: Arc<AtomicBool>,
    cancel_reason: Arc<Mutex<Option<String>>>,
}

/// The daemon's sweeps.
pub(super) struct Sweeps {
    dir: PathBuf,
    entries: Mutex<BTreeMap<String, SweepEntry>>,
    next: AtomicU64,
}

impl Sweeps {
    /// The sweeps found in `dir`.
    pub fn scan(dir: PathBuf) -> Sweeps {
        let mut entries = BTreeMap::new();
        let mut next = 1;
        for view in store::scan(&dir) {
            next = next.max(store::id_number(&view.id) + 1);
            entries.insert(
                view.id.clone(),
                SweepEntry {
                    view: Arc::new(watch::channel(view).0),
                    cancel: Arc::new(AtomicBool::new(true)),
                    cancel_reason: Arc::default(),
                },
            );
        }
        Sweeps {
            dir,
            entries: Mutex::new(entries),
            next: AtomicU64::new(next),
        }
    }

    fn entries(&self) -> MutexGuard<'_, BTreeMap<String, SweepEntry>> {
        self.entries.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Sweeps going now.
    pub fn going(&self) -> usize {
        self.entries()
            .values()
            .filter(|e| e.view.borrow().phase == SweepPhase::Running)
            .count()
    }

    /// Cancels every going sweep with `reason`; the receivers see each one end (its
    /// points stop within about a thousand ticks).
    pub fn cancel_all(&self, reason: &str) -> Vec<watch::Receiver<SweepView>> {
        let entries = self.entries();
        entries
            .values()
            .filter(|e| e.view.borrow().phase == SweepPhase::Running)
            .map(|e| {
                *e.cancel_reason.lock().unwrap_or_else(|p| p.into_inner()) =
                    Some(reason.to_owned());
                e.cancel.store(true, Ordering::Relaxed);
                e.view.subscribe()
            })
            .collect()
    }
}

/// INVALID_ARGUMENT from a plan's (field, rule) pairs, each field under `spec.`.
fn spec_error(errors: &[(String, String)]) -> DaemonError {
    DaemonError::InvalidArgument(
        errors
            .iter()
            .map(|(f, r)| format!("spec.{f}: {r}"))
            .collect::<Vec<_>>()
            .join("; "),
    )
}

/// Puts the calling sweep or tuning thread (`job`) at the lowest CPU priority, logging
/// what it got.
pub(super) fn lower_priority(job: &str) {
    match ckcm_sweep::priority::lower_current_thread() {
        ckcm_sweep::priority::Lowered::Idle => {
            tracing::debug!(job, "sweep workers run SCHED_IDLE")
        }
        ckcm_sweep::priority::Lowered::Nice19(why) => {
            tracing::info!(
                job,
                why,
                "sweep workers run at nice 19 (SCHED_IDLE refused)"
            )
        }
        ckcm_sweep::priority::Lowered::Unchanged(why) => {
            tracing::warn!(
                job,
                why,
                "sweep workers run at normal priority: SCHED_IDLE and nice 19 were refused"
            )
        }
    }
}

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
        let (base, rig_id) = self.resolve_base(
            &request.controller_id,
            &request.trajectory,
            request.duration_s,
            &request.simulation,
        )?;
        let plan = SweepPlan {
            version: PLAN_VERSION,
            base,
            axes: request.axes.clone(),
            combine: request.combine,
            points: request.points.clone(),
            shards: shards.max(1),
        }
        .check()
        .map_err(|e| spec_error(&e.0))?
        .with_caps(point_caps(&self.config));
        // Every point is held to the caps of a run, before any runs.
        let capped = plan.cap_errors();
        if !capped.is_empty() {
            return Err(spec_error(&capped));
        }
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
        let most = self.config.sweep.workers();
        let workers = match workers {
            None => most,
            Some(w) if (w as usize) <= most => w as usize,
            Some(w) => {
                return Err(DaemonError::InvalidArgument(format!(
                    "workers: must be 0 (sweep.workers) to {most} (sweep.workers), got {w}"
                )));
            }
        };
        let ResolvedPlan { plan, rig_id } = self.plan_sweep(request, 1)?;
        let sweeps = &self.sweeps;
        check_free_space(&sweeps.dir, &self.config.recording)?;
        let mut entries = sweeps.entries();
        let going = entries
            .values()
            .filter(|e| e.view.borrow().phase == SweepPhase::Running)
            .count()
            + self.tunings.going();
        let cap = self.config.sweep.max_active as usize;
        if going >= cap {
            return Err(DaemonError::ResourceExhausted(format!(
                "{going} sweeps and tunings are going, the configured cap (sweep.max_active) is {cap}"
            )));
        }
        std::fs::create_dir_all(&sweeps.dir).map_err(|e| {
            DaemonError::storage(&format!("the sweeps' dir {}", sweeps.dir.display()), &e)
        })?;
        let (id, files) = loop {
            let id = format!("sweep-{:06}", sweeps.next.fetch_add(1, Ordering::Relaxed));
            let files = SweepFiles::of(&sweeps.dir, &id);
            if !files.meta.exists() && !files.plan.exists() {
                break (id, files);
            }
        };
        let meta = Meta {
            id: id.clone(),
            controller_id: request.controller_id.clone(),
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
        let sender = Arc::new(watch::channel(view.clone()).0);
        let cancel = Arc::new(AtomicBool::new(false));
        let cancel_reason = Arc::new(Mutex::new(None));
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
            cancel: Arc::clone(&cancel),
            cancel_reason: Arc::clone(&cancel_reason),
            view: Arc::clone(&sender),
        };
        std::thread::Builder::new()
            .name(id.clone())
            .spawn(move || {
                // The pool's threads inherit this: every point at the lowest priority.
                lower_priority(&job.view.borrow().id);
                runner::run(job)
            })
            .map_err(|e| DaemonError::Internal(format!("cannot start sweep `{id}`: {e}")))?;
        // The thread is not joined: it ends by itself after its end file, and the view
        // says so (shutdown waits on that).
        tracing::info!(sweep = %id, points = view.points, workers, "sweep started");
        entries.insert(
            id,
            SweepEntry {
                view: sender,
                cancel,
                cancel_reason,
            },
        );
        Ok(view)
    }

    /// One sweep.
    pub fn get_sweep(&self, id: &str) -> Result<SweepView, DaemonError> {
        let entries = self.sweeps.entries();
        entries
            .get(id)
            .map(|e| e.view.borrow().clone())
            .ok_or_else(|| DaemonError::not_found::<SweepId>(id))
    }

    /// Every sweep, newest first (by the id's number: `sweep-1000000` before
    /// `sweep-999999`).
    pub fn list_sweeps(&self) -> Vec<SweepView> {
        let entries = self.sweeps.entries();
        let mut list: Vec<SweepView> = entries.values().map(|e| e.view.borrow().clone()).collect();
        list.sort_by_key(|v| std::cmp::Reverse((store::id_number(&v.id), v.id.clone())));
        list
    }

    /// Cancels a going sweep (an ended one is returned as it is).
    pub fn cancel_sweep(&self, id: &str) -> Result<SweepView, DaemonError> {
        let mut entries = self.sweeps.entries();
        let entry = entries
            .get_mut(id)
            .ok_or_else(|| DaemonError::not_found::<SweepId>(id))?;
        if entry.view.borrow().phase == SweepPhase::Running {
            *entry
                .cancel_reason
                .lock()
                .unwrap_or_else(|p| p.into_inner()) = Some("cancelled by CancelSweep".into());
            entry.cancel.store(true, Ordering::Relaxed);
        }
        Ok(entry.view.borrow().clone())
    }

    /// Follows sweep `id`'s rows from `from_index` (see [`Follow`]).
    pub fn follow_sweep(
        &self,
        id: &str,
        from_index: u64,
        live: bool,
    ) -> Result<Follow, DaemonError> {
        let entries = self.sweeps.entries();
        let entry = entries
            .get(id)
            .ok_or_else(|| DaemonError::not_found::<SweepId>(id))?;
        let files = SweepFiles::of(&self.sweeps.dir, id);
        Follow::open(
            files.readable_results(),
            files.results.clone(),
            entry.view.subscribe(),
            from_index,
            live,
        )
    }

    /// The path of sweep `id`'s results file as it is now.
    pub fn sweep_results_path(&self, id: &str) -> Result<PathBuf, DaemonError> {
        let entries = self.sweeps.entries();
        entries
            .get(id)
            .ok_or_else(|| DaemonError::not_found::<SweepId>(id))?;
        Ok(SweepFiles::of(&self.sweeps.dir, id).readable_results())
    }
}
