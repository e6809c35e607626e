//! The thread of one sweep: runs its plan on the worker pool into its results file,
//! publishing each row's counts to the sweep's view, and records how it ended. The
//! pool's threads are plain OS threads doing ACCELERATED engine runs at the lowest CPU
//! priority; nothing here touches the daemon's registry or any run thread. The disk's
//! free-space floor is checked as rows and recordings grow (a sweep under it ends
//! FAILED, saying so), and a panic anywhere in the sweep ends it FAILED with the panic's
//! message: the end file is always written and the view always ends, so neither a
//! CancelSweep nor a shutdown waits on a sweep that will never end.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

use ckcm_sweep::plan::CheckedPlan;
use ckcm_sweep::results::{self, RecordPoints, ResultsError};
use ckcm_sweep::{Row, pool};
use tokio::sync::watch;

use super::SweepView;
use super::store::{self, End, SweepFiles};
use crate::config::RecordingConfig;
use crate::daemon::free_space::check_free_space;
use crate::daemon::jobs::JobPhase;
use crate::daemon::stored;
use crate::wall_clock::unix_now;

/// Rows between two looks at the free space when the points are not recorded (a row is
/// a few hundred bytes); a recorded sweep looks at every row.
const FLOOR_CHECK_ROWS: u64 = 64;

/// What a sweep's thread needs.
pub(super) struct Job {
    pub plan: CheckedPlan,
    pub files: SweepFiles,
    pub workers: usize,
    pub cancel: Arc<AtomicBool>,
    /// Why it was cancelled, set before the flag is raised.
    pub cancel_reason: Arc<Mutex<Option<String>>>,
    pub view: Arc<watch::Sender<SweepView>>,
    /// Where each point's ticks go, when the sweep records them.
    pub record: Option<super::points::PointRecorder>,
    /// The free-space floor.
    pub floor: RecordingConfig,
}

/// The sweep's work: [`results::run_recorded`] in the daemon, a stand-in in tests.
pub(super) type Execute = fn(
    &CheckedPlan,
    usize,
    &Arc<AtomicBool>,
    &Path,
    Option<&dyn RecordPoints>,
    &mut dyn FnMut(&Row),
) -> Result<Option<PathBuf>, ResultsError>;

fn execute(
    plan: &CheckedPlan,
    workers: usize,
    cancel: &Arc<AtomicBool>,
    path: &Path,
    record: Option<&dyn RecordPoints>,
    each: &mut dyn FnMut(&Row),
) -> Result<Option<PathBuf>, ResultsError> {
    results::run_recorded(plan, 0..plan.len(), workers, cancel, path, record, each)
}

/// Runs `job` to its end on the calling thread.
pub(super) fn run(job: Job) {
    run_with(job, execute)
}

/// Runs `job` with `work` doing its points.
pub(super) fn run_with(job: Job, work: Execute) {
    let Job {
        plan,
        files,
        workers,
        cancel,
        cancel_reason,
        view,
        record,
        floor,
    } = job;
    let record = record.as_ref().map(|r| r as &dyn RecordPoints);
    let recorded = record.is_some();
    let dir = files
        .results
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_default();
    let floor_failure: Mutex<Option<String>> = Mutex::new(None);
    let mut rows = 0u64;
    let mut each = |row: &Row| {
        view.send_modify(|v| {
            v.done += 1;
            v.counts[store::slot(row.outcome.word())] += 1;
            v.ticks += row.ticks;
        });
        rows += 1;
        if (recorded || rows.is_multiple_of(FLOOR_CHECK_ROWS))
            && let Err(e) = check_free_space(&dir, &floor)
        {
            crate::sync::lock(&floor_failure).get_or_insert(e.to_string());
            cancel.store(true, Ordering::Relaxed);
        }
    };
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        work(&plan, workers, &cancel, &files.results, record, &mut each)
    }));
    let floor_failure = floor_failure
        .into_inner()
        .unwrap_or_else(|p| p.into_inner());
    let (phase, error) = match outcome {
        Err(payload) => {
            let message = pool::panic_message(payload.as_ref());
            tracing::error!(sweep = %view.borrow().status.id, panic = %message, "a sweep's thread panicked; the sweep ends FAILED");
            (
                JobPhase::Failed,
                Some(format!("the sweep failed on a panic: {message}")),
            )
        }
        Ok(Err(e)) => (JobPhase::Failed, Some(e.to_string())),
        Ok(Ok(_)) if floor_failure.is_some() => (
            JobPhase::Failed,
            floor_failure.map(|m| format!("RESOURCE_EXHAUSTED: {m}")),
        ),
        Ok(Ok(Some(_))) => (JobPhase::Completed, None),
        Ok(Ok(None)) => (
            JobPhase::Cancelled,
            crate::sync::lock(&cancel_reason).clone(),
        ),
    };
    let snapshot = view.borrow().clone();
    let end = End {
        phase,
        ended_unix_s: unix_now(),
        error,
        done: snapshot.done,
        counts: snapshot.counts,
        ticks: snapshot.ticks,
    };
    // The end file is written whatever the floor says: it is small, and without it a
    // restart would show the sweep INTERRUPTED.
    let no_floor = RecordingConfig {
        min_free_bytes: 0,
        ..floor
    };
    if let Err(e) = stored::write_json(&files.end, &end, &no_floor, "the sweep's end file") {
        tracing::error!(sweep = %snapshot.status.id, error = %e, "cannot write the sweep's end file; a restart will show it INTERRUPTED");
    }
    tracing::info!(sweep = %snapshot.status.id, phase = ?end.phase, done = end.done, points = snapshot.points, "sweep ended");
    view.send_modify(|v| v.end(&end));
}
