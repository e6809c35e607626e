//! A tuning's thread: tunes (a panic caught: the tuning ends FAILED with its message),
//! stores its progress as it goes (at most every [`PROGRESS_EVERY`], the first step at
//! once), then its preset and its end.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use ckcm_sweep::tune::{Step, TuneError, TuneResult, TuneSpec};

use super::store::{self, Ended, Progress, Started};
use super::{HISTORY_KEPT, PresetRecord, TuningView};
use crate::config::RecordingConfig;
use crate::daemon::jobs::JobPhase;
use crate::daemon::stored;
use crate::wall_clock::unix_now;

/// Least time between two writes of a tuning's progress file (the first step's is
/// always written).
const PROGRESS_EVERY: Duration = Duration::from_millis(250);

/// What a tuning's thread needs.
pub(super) struct Job {
    pub started: Started,
    pub workers: usize,
    pub cancel: Arc<AtomicBool>,
    pub view: Arc<tokio::sync::watch::Sender<TuningView>>,
    pub dir: PathBuf,
    pub presets_dir: PathBuf,
    pub floor: RecordingConfig,
}

/// A tuning's thread: tunes with `tuner` (`ckcm_sweep::tune::tune_capped` in the
/// daemon, a stand-in in tests; a panic in it is caught: the tuning ends FAILED with
/// its message), stores its progress as it goes, then the preset and the end.
pub(super) fn run(
    job: Job,
    tuner: impl FnOnce(
        &TuneSpec,
        usize,
        &Arc<AtomicBool>,
        &mut dyn FnMut(&Step),
    ) -> Result<TuneResult, TuneError>,
) {
    let Job {
        started,
        workers,
        cancel,
        view,
        dir,
        presets_dir,
        floor,
    } = job;
    let progress_path = store::progress_file(&dir, &started.id);
    let mut last_write: Option<Instant> = None;
    let mut on_step = |step: &Step| {
        let due = last_write.is_none_or(|t| t.elapsed() >= PROGRESS_EVERY);
        let mut progress = None;
        view.send_modify(|v| {
            v.runs = step.runs;
            v.history.push_back(step.clone());
            if v.history.len() > HISTORY_KEPT {
                v.history.pop_front();
            }
            if due {
                progress = Some(Progress {
                    runs: v.runs,
                    history: v.history.iter().cloned().collect(),
                });
            }
        });
        if let Some(progress) = progress {
            last_write = Some(Instant::now());
            if let Err(e) =
                stored::write_json(&progress_path, &progress, &floor, "a tuning's progress")
            {
                tracing::warn!(tuning = %started.id, error = %e, "cannot store the tuning's progress");
            }
        }
    };
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        tuner(&started.spec, workers, &cancel, &mut on_step)
    }));
    let (phase, error, result) = match outcome {
        Err(payload) => {
            let message = ckcm_sweep::pool::panic_message(payload.as_ref());
            tracing::error!(tuning = %started.id, panic = %message, "a tuning's thread panicked; the tuning ends FAILED");
            (
                JobPhase::Failed,
                Some(format!("the tuning failed on a panic: {message}")),
                None,
            )
        }
        Ok(Ok(r)) if r.stopped == ckcm_sweep::tune::Stopped::Cancelled => (
            JobPhase::Cancelled,
            Some("cancelled; no preset stored".to_owned()),
            Some(r),
        ),
        Ok(Ok(r)) => {
            let preset = PresetRecord {
                name: started.preset_name.clone(),
                controller: r.controller.clone(),
                tuning_id: started.id.clone(),
                rig_id: started.rig_id.clone(),
                targets: started
                    .spec
                    .params
                    .iter()
                    .map(|p| p.target.clone())
                    .collect(),
                values: r.values.clone(),
                start: r.start,
                best: r.best,
                history: r.history.clone(),
                created_unix_s: unix_now(),
            };
            let path = store::preset_file(&presets_dir, &started.preset_name);
            let what = format!("preset `{}`", started.preset_name);
            match stored::write_json(&path, &preset, &floor, &what) {
                Ok(()) => (JobPhase::Completed, None, Some(r)),
                Err(e) => (
                    JobPhase::Failed,
                    Some(format!("cannot store {what}: {e}")),
                    Some(r),
                ),
            }
        }
        Ok(Err(e)) if cancel.load(Ordering::Relaxed) => {
            (JobPhase::Cancelled, Some(e.to_string()), None)
        }
        Ok(Err(e)) => (JobPhase::Failed, Some(e.to_string()), None),
    };
    let end = Ended {
        phase,
        ended_unix_s: unix_now(),
        error,
        result,
    };
    // The end is written whatever the floor says: it is small, and without it a
    // restart would show the tuning INTERRUPTED.
    let no_floor = RecordingConfig {
        min_free_bytes: 0,
        ..floor
    };
    if let Err(e) = stored::write_json(
        &store::end_file(&dir, &started.id),
        &end,
        &no_floor,
        "a tuning's end",
    ) {
        tracing::error!(tuning = %started.id, error = %e, "cannot write the tuning's end file");
    }
    tracing::info!(tuning = %started.id, phase = ?end.phase, "tuning ended");
    view.send_modify(|v| v.end(&end));
}
