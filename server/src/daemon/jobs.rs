//! The one table of the daemon's background jobs, sweeps and tunings: their shared
//! phase ([`JobPhase`]) and request base ([`JobBase`]), and [`Jobs`], a table of views
//! each behind a `watch` channel (so CancelSweep, WatchSweep and shutdown wait on a
//! change instead of polling), with a cancel flag and reason each, ids `PREFIX-NNNNNN`
//! minted past every one found on disk, and the rules both kinds of start share (the
//! worker count, the `sweep.max_active` cap counted over both kinds, the lowest CPU
//! priority). A table has its own lock, never held with the registry's.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};

use ckcm_plant_sim::TrajectorySpec;
use serde::{Deserialize, Serialize};
use tokio::sync::watch;

use super::{ControllerId, DaemonError, Id, SimulationOverrides};

/// Where a sweep or a tuning is in its life (stored in their end files as the snake
/// case word: `running`, `completed`, …).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JobPhase {
    /// Its points or runs are going.
    Running,
    /// Every point has its row; a tuning's preset is stored.
    Completed,
    /// Cancelled or shut down; a sweep's rows done are kept.
    Cancelled,
    /// Its results or preset could not be written, or it panicked.
    Failed,
    /// Found at start without an end.
    Interrupted,
}

/// What a sweep and a tuning are both based on, as a client asks: the base controller
/// on the simulation twin of its rig, tracking `trajectory` for `duration_s` with
/// `simulation` over the rig's plant (resolved as StartRun resolves a run).
#[derive(Clone, Debug, PartialEq)]
pub struct JobBase {
    /// The base controller (its rig gives the plant and the limits).
    pub controller_id: ControllerId,
    /// The desired path.
    pub trajectory: TrajectorySpec,
    /// Each point's or run's length, s.
    pub duration_s: f64,
    /// The base's simulation options.
    pub simulation: SimulationOverrides,
}

/// What every sweep's and tuning's view says of its life: who, on what, when, and how it
/// ended.
#[derive(Clone, Debug, PartialEq)]
pub struct JobStatus {
    /// Its id.
    pub id: String,
    /// Where it is.
    pub phase: JobPhase,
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
}

impl JobStatus {
    /// A job RUNNING since `created_unix_s`.
    pub(super) fn running(
        id: &str,
        controller_id: &str,
        rig_id: &str,
        created_unix_s: f64,
    ) -> Self {
        JobStatus {
            id: id.to_owned(),
            phase: JobPhase::Running,
            controller_id: controller_id.to_owned(),
            rig_id: rig_id.to_owned(),
            created_unix_s,
            ended_unix_s: None,
            error: None,
        }
    }

    /// The job ended in `phase` at `ended_unix_s`, with `error`.
    pub(super) fn end(&mut self, phase: JobPhase, ended_unix_s: f64, error: Option<String>) {
        self.phase = phase;
        self.ended_unix_s = Some(ended_unix_s);
        self.error = error;
    }
}

impl super::Daemon {
    /// The base of a sweep or tuning resolved as StartRun resolves a run (the one
    /// resolution, `Daemon::resolve_base` in `sweeps`), and the controller's rig.
    pub(super) fn resolve_job_base(
        &self,
        base: &JobBase,
    ) -> Result<(ckcm_sweep::PointSetup, String), DaemonError> {
        self.resolve_base(
            &base.controller_id,
            &base.trajectory,
            base.duration_s,
            &base.simulation,
        )
    }
}

/// What the table needs of a job's view: its status.
pub(super) trait JobView: Clone + Send + Sync + 'static {
    /// The kind of id its jobs have (it names the kind in NOT_FOUND).
    type Id: Id;
    /// Its status.
    fn status(&self) -> &JobStatus;
    /// Its id.
    fn id(&self) -> &str {
        &self.status().id
    }
    /// Where it is.
    fn phase(&self) -> JobPhase {
        self.status().phase
    }
}

/// One job of a table: its view (the job's thread sends to it), the flag its thread
/// watches and why it was raised (set before the flag).
pub(super) struct JobHandle<V> {
    pub view: Arc<watch::Sender<V>>,
    pub cancel: Arc<AtomicBool>,
    pub cancel_reason: Arc<Mutex<Option<String>>>,
}

impl<V: JobView> JobHandle<V> {
    /// A job starting with `view`.
    pub fn new(view: V) -> JobHandle<V> {
        JobHandle {
            view: Arc::new(watch::channel(view).0),
            cancel: Arc::new(AtomicBool::new(false)),
            cancel_reason: Arc::default(),
        }
    }

    /// A job found on disk (its thread is long gone: the flag is raised already).
    fn found(view: V) -> JobHandle<V> {
        let handle = JobHandle::new(view);
        handle.cancel.store(true, Ordering::Relaxed);
        handle
    }

    fn going(&self) -> bool {
        self.view.borrow().phase() == JobPhase::Running
    }

    /// Asks a going job to stop with `reason`; an ended one is left as it is.
    fn cancel(&self, reason: &str) {
        if self.going() {
            *crate::sync::lock(&self.cancel_reason) = Some(reason.to_owned());
            self.cancel.store(true, Ordering::Relaxed);
        }
    }
}

/// The jobs of one kind, by id.
pub(super) struct Jobs<V> {
    /// The ids' prefix: `sweep`, `tune`.
    prefix: &'static str,
    /// Where its files are.
    dir: PathBuf,
    entries: Mutex<BTreeMap<String, JobHandle<V>>>,
    next: AtomicU64,
}

/// A table locked by a start: what it counts and adds while it holds the lock.
pub(super) struct JobsLocked<'a, V> {
    jobs: &'a Jobs<V>,
    entries: MutexGuard<'a, BTreeMap<String, JobHandle<V>>>,
}

impl<V: JobView> JobsLocked<'_, V> {
    /// Jobs of this table going now.
    pub fn going(&self) -> usize {
        self.entries.values().filter(|e| e.going()).count()
    }

    /// Any going job's view that `f` holds for.
    pub fn any_going(&self, f: impl Fn(&V) -> bool) -> bool {
        self.entries
            .values()
            .any(|e| e.going() && f(&e.view.borrow()))
    }

    /// A new id, past every id handed out or found, whose files `taken` says are free.
    pub fn mint(&self, taken: impl Fn(&str) -> bool) -> String {
        loop {
            let n = self.jobs.next.fetch_add(1, Ordering::Relaxed);
            let id = format!("{}-{n:06}", self.jobs.prefix);
            if !taken(&id) {
                return id;
            }
        }
    }

    /// Adds a started job.
    pub fn insert(&mut self, id: String, handle: JobHandle<V>) {
        self.entries.insert(id, handle);
    }
}

impl<V: JobView> Jobs<V> {
    /// A table (ids `prefix-NNNNNN`, files in `dir`) holding the jobs `found` on disk;
    /// new ids are numbered past theirs.
    pub fn new(prefix: &'static str, dir: PathBuf, found: impl IntoIterator<Item = V>) -> Jobs<V> {
        let mut entries = BTreeMap::new();
        let mut next = 1;
        for view in found {
            next = next.max(id_number(view.id()) + 1);
            entries.insert(view.id().to_owned(), JobHandle::found(view));
        }
        Jobs {
            prefix,
            dir,
            entries: Mutex::new(entries),
            next: AtomicU64::new(next),
        }
    }

    /// Where its files are.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The table locked, for a start's checks and its insert.
    pub fn lock(&self) -> JobsLocked<'_, V> {
        JobsLocked {
            jobs: self,
            entries: crate::sync::lock(&self.entries),
        }
    }

    /// Jobs going now.
    pub fn going(&self) -> usize {
        self.lock().going()
    }

    /// NOT_FOUND for job `id` of this kind.
    pub fn not_found(&self, id: &str) -> DaemonError {
        DaemonError::not_found::<V::Id>(id)
    }

    /// Job `id`'s view as it is now.
    pub fn get(&self, id: &str) -> Result<V, DaemonError> {
        self.with(id, |e| e.view.borrow().clone())
    }

    /// What `f` makes of job `id`'s handle, under the table's lock.
    pub fn with<T>(&self, id: &str, f: impl FnOnce(&JobHandle<V>) -> T) -> Result<T, DaemonError> {
        let entries = crate::sync::lock(&self.entries);
        entries.get(id).map(f).ok_or_else(|| self.not_found(id))
    }

    /// Every job, newest first (by the id's number: `sweep-1000000` before
    /// `sweep-999999`).
    pub fn list(&self) -> Vec<V> {
        let mut list: Vec<V> = crate::sync::lock(&self.entries)
            .values()
            .map(|e| e.view.borrow().clone())
            .collect();
        list.sort_by_key(|v| std::cmp::Reverse((id_number(v.id()), v.id().to_owned())));
        list
    }

    /// Cancels job `id` with `reason` if it is going; returns its view (an ended one
    /// as it is).
    pub fn cancel(&self, id: &str, reason: &str) -> Result<V, DaemonError> {
        self.with(id, |e| {
            e.cancel(reason);
            e.view.borrow().clone()
        })
    }

    /// Cancels every going job with `reason`; the receivers see each one end.
    pub fn cancel_all(&self, reason: &str) -> Vec<watch::Receiver<V>> {
        crate::sync::lock(&self.entries)
            .values()
            .filter(|e| e.going())
            .map(|e| {
                e.cancel(reason);
                e.view.subscribe()
            })
            .collect()
    }
}

/// Waits until every view of `watches` has left RUNNING (a job's thread always ends its
/// view, whatever happens to it).
pub(super) async fn ended<V: JobView>(watches: Vec<watch::Receiver<V>>) {
    for mut w in watches {
        let _ = w.wait_for(|v| v.phase() != JobPhase::Running).await;
    }
}

/// The number of a `PREFIX-N` id, for ordering (an id without one sorts first).
pub(in crate::daemon) fn id_number(id: &str) -> u64 {
    id.rsplit_once('-')
        .and_then(|(_, n)| n.parse().ok())
        .unwrap_or(0)
}

/// A job's worker threads: `requested`, or `most` (sweep.workers) when `None`.
pub(super) fn workers(requested: Option<u32>, most: usize) -> Result<usize, DaemonError> {
    match requested {
        None => Ok(most),
        Some(w) if (w as usize) <= most => Ok(w as usize),
        Some(w) => Err(DaemonError::InvalidArgument(format!(
            "workers: must be 0 (sweep.workers) to {most} (sweep.workers), got {w}"
        ))),
    }
}

/// RESOURCE_EXHAUSTED when `going` sweeps and tunings already reach `sweep.max_active`
/// (`cap`).
pub(super) fn check_cap(going: usize, cap: usize) -> Result<(), DaemonError> {
    if going >= cap {
        return Err(DaemonError::ResourceExhausted(format!(
            "{going} sweeps and tunings are going, the configured cap (sweep.max_active) is {cap}"
        )));
    }
    Ok(())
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

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Clone, Debug, PartialEq)]
    struct View {
        status: JobStatus,
    }

    impl JobView for View {
        type Id = crate::daemon::SweepId;

        fn status(&self) -> &JobStatus {
            &self.status
        }
    }

    fn view(id: &str, phase: JobPhase) -> View {
        let mut status = JobStatus::running(id, "ctl-1", "sim0", 1.0);
        status.phase = phase;
        View { status }
    }

    fn table() -> Jobs<View> {
        Jobs::new(
            "sweep",
            PathBuf::from("/nonexistent"),
            [
                view("sweep-999999", JobPhase::Completed),
                view("sweep-1000000", JobPhase::Interrupted),
                view("sweep-000002", JobPhase::Failed),
            ],
        )
    }

    #[test]
    fn ids_are_minted_past_every_one_found_and_listed_newest_first() {
        let jobs = table();
        let ids: Vec<String> = jobs.list().into_iter().map(|v| v.status.id).collect();
        assert_eq!(ids, ["sweep-1000000", "sweep-999999", "sweep-000002"]);
        let locked = jobs.lock();
        assert_eq!(locked.mint(|_| false), "sweep-1000001");
        // An id whose files exist already is passed over.
        assert_eq!(locked.mint(|id| id == "sweep-1000002"), "sweep-1000003");
    }

    #[test]
    fn a_job_found_on_disk_is_not_going_and_a_cancel_leaves_it_as_it_is() {
        let jobs = table();
        assert_eq!(jobs.going(), 0);
        let v = jobs.cancel("sweep-999999", "by hand").unwrap();
        assert_eq!(v.phase(), JobPhase::Completed);
        let reason = jobs
            .with("sweep-999999", |e| {
                crate::sync::lock(&e.cancel_reason).clone()
            })
            .unwrap();
        assert_eq!(reason, None);
        assert!(jobs.cancel_all("shutdown").is_empty());
    }

    #[test]
    fn cancel_all_raises_the_flag_with_its_reason_and_waits_for_the_end() {
        let jobs = table();
        let handle = JobHandle::new(view("sweep-1000001", JobPhase::Running));
        let (flag, sender) = (Arc::clone(&handle.cancel), Arc::clone(&handle.view));
        jobs.lock().insert("sweep-1000001".into(), handle);
        assert_eq!(jobs.going(), 1);
        let watches = jobs.cancel_all("the daemon shut down");
        assert_eq!(watches.len(), 1);
        assert!(flag.load(Ordering::Relaxed));
        let reason = jobs
            .with("sweep-1000001", |e| {
                crate::sync::lock(&e.cancel_reason).clone()
            })
            .unwrap();
        assert_eq!(reason.as_deref(), Some("the daemon shut down"));
        // The job's thread ends its view; the wait returns then.
        let runtime = tokio::runtime::Builder::new_current_thread()
            .enable_time()
            .build()
            .unwrap();
        runtime.block_on(async {
            let waiting = tokio::spawn(ended(watches));
            tokio::task::yield_now().await;
            assert!(!waiting.is_finished());
            sender.send_modify(|v| v.status.end(JobPhase::Cancelled, 2.0, None));
            tokio::time::timeout(std::time::Duration::from_secs(5), waiting)
                .await
                .unwrap()
                .unwrap();
        });
        assert_eq!(jobs.going(), 0);
    }

    #[test]
    fn a_status_runs_then_ends_with_its_time_and_error() {
        let mut s = JobStatus::running("tune-000001", "ctl-2", "sim1", 10.5);
        assert_eq!(
            (s.phase, s.ended_unix_s, s.error.as_deref()),
            (JobPhase::Running, None, None)
        );
        s.end(JobPhase::Failed, 12.0, Some("disk full".into()));
        assert_eq!(
            (
                s.phase,
                s.ended_unix_s,
                s.error.as_deref(),
                s.created_unix_s
            ),
            (JobPhase::Failed, Some(12.0), Some("disk full"), 10.5)
        );
    }

    #[test]
    fn a_missing_job_is_not_found_by_its_kind() {
        let err = table().get("sweep-7").unwrap_err();
        assert!(matches!(
            err,
            DaemonError::NotFound { kind: "sweep", ref id } if id == "sweep-7"
        ));
    }

    #[test]
    fn workers_and_the_cap_are_checked() {
        assert_eq!(workers(None, 4).unwrap(), 4);
        assert_eq!(workers(Some(0), 4).unwrap(), 0);
        assert_eq!(workers(Some(4), 4).unwrap(), 4);
        assert!(matches!(
            workers(Some(5), 4),
            Err(DaemonError::InvalidArgument(m)) if m == "workers: must be 0 (sweep.workers) to 4 (sweep.workers), got 5"
        ));
        assert!(check_cap(1, 2).is_ok());
        assert!(matches!(
            check_cap(2, 2),
            Err(DaemonError::ResourceExhausted(_))
        ));
    }
}
