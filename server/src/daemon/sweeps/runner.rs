//! The thread of one sweep: runs its plan on the worker pool into its results file,
//! publishing each row's counts to the sweep's view, and records how it ended. The
//! pool's threads are plain OS threads doing ACCELERATED engine runs; nothing here
//! touches the daemon's registry or any run thread.

use std::sync::atomic::AtomicBool;
use std::sync::{Arc, Mutex};

use ckcm_sweep::plan::CheckedPlan;
use ckcm_sweep::results;
use tokio::sync::watch;

use super::store::{self, End, SweepFiles};
use super::{SweepPhase, SweepView};
use crate::wall_clock::unix_now;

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
}

/// Runs `job` to its end on the calling thread.
pub(super) fn run(job: Job) {
    let Job {
        plan,
        files,
        workers,
        cancel,
        cancel_reason,
        view,
        record,
    } = job;
    let record = record
        .as_ref()
        .map(|r| r as &dyn ckcm_sweep::results::RecordPoints);
    let outcome = results::run_recorded(
        &plan,
        0..plan.len(),
        workers,
        &cancel,
        &files.results,
        record,
        |row| {
            view.send_modify(|v| {
                v.done += 1;
                v.counts[store::slot(row.outcome.word())] += 1;
                v.ticks += row.ticks;
            });
        },
    );
    let (phase, error) = match outcome {
        Ok(Some(_)) => (SweepPhase::Completed, None),
        Ok(None) => (
            SweepPhase::Cancelled,
            cancel_reason
                .lock()
                .unwrap_or_else(|p| p.into_inner())
                .clone(),
        ),
        Err(e) => (SweepPhase::Failed, Some(e.to_string())),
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
    if let Err(e) = store::write_json(&files.end, &end) {
        tracing::error!(sweep = %snapshot.id, error = %e, "cannot write the sweep's end file; a restart will show it INTERRUPTED");
    }
    tracing::info!(sweep = %snapshot.id, phase = ?end.phase, done = end.done, points = snapshot.points, "sweep ended");
    view.send_modify(|v| v.end(&end));
}
