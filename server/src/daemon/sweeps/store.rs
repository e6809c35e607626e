//! Where a sweep lives on disk, in `DATA_DIR/sweeps/`: `ID.plan.json` (what it computes,
//! as `ckcm-sweep` reads it), `ID.meta.json` (who started it, when, on what), the
//! results `ID.jsonl` (`ID.jsonl.partial` while it runs) and `ID.end.json` (how it
//! ended). Each is written whole under a temporary name and renamed, except the results,
//! which grow a row at a time. At start the daemon rebuilds its sweep table from these;
//! a sweep with no end file was cut short (INTERRUPTED), and its rows written so far are
//! counted from its file. A file that does not read is logged with its path and reason.
//! Ids are `sweep-NNNNNN`, and sort by their number (`sweep-1000000` after
//! `sweep-999999`).

use std::path::{Path, PathBuf};

use ckcm_sweep::SweepPlan;
use ckcm_sweep::results::{ResultsReader, partial_path};
use serde::{Deserialize, Serialize};

use super::SweepView;
use crate::daemon::jobs::{JobPhase, id_number};
use crate::daemon::stored::{read_json, read_logged};

/// The files of sweep `id` in `dir`.
pub(super) struct SweepFiles {
    /// Its points' recordings, when it records them.
    pub points: PathBuf,
    pub plan: PathBuf,
    pub meta: PathBuf,
    pub results: PathBuf,
    pub end: PathBuf,
}

impl SweepFiles {
    pub fn of(dir: &Path, id: &str) -> SweepFiles {
        SweepFiles {
            points: dir.join(id),
            plan: dir.join(format!("{id}.plan.json")),
            meta: dir.join(format!("{id}.meta.json")),
            results: dir.join(format!("{id}.jsonl")),
            end: dir.join(format!("{id}.end.json")),
        }
    }

    /// The results file as it is now: the finished one, or the one still growing.
    pub fn readable_results(&self) -> PathBuf {
        if self.results.exists() {
            self.results.clone()
        } else {
            partial_path(&self.results)
        }
    }
}

/// Who started a sweep, when, and on what.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(super) struct Meta {
    pub id: String,
    pub controller_id: String,
    pub rig_id: String,
    #[serde(with = "ckcm_engine::json_float::bound")]
    pub created_unix_s: f64,
    pub workers: u32,
    /// Every point's ticks recorded (absent in files of before recordings: false).
    #[serde(default)]
    pub record_points: bool,
}

/// How a sweep ended.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(super) struct End {
    pub phase: JobPhase,
    #[serde(with = "ckcm_engine::json_float::bound")]
    pub ended_unix_s: f64,
    pub error: Option<String>,
    pub done: u64,
    pub counts: [u64; 4],
    pub ticks: u64,
}

/// The outcome word of a row as a count slot: completed, halted, faulted, invalid.
pub(super) fn slot(word: &str) -> usize {
    match word {
        "completed" => 0,
        "halted" => 1,
        "faulted" => 2,
        _ => 3,
    }
}

/// Every sweep found in `dir`, oldest first; files that do not read are skipped with a
/// warning, never deleted.
pub(super) fn scan(dir: &Path) -> Vec<SweepView> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut ids: Vec<String> = entries
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            e.file_name()
                .to_str()?
                .strip_suffix(".meta.json")
                .map(str::to_owned)
        })
        .collect();
    ids.sort_by_key(|id| (id_number(id), id.clone()));
    let mut views = Vec::new();
    for id in ids {
        let files = SweepFiles::of(dir, &id);
        let meta = match read_json::<Meta>(&files.meta) {
            Ok(meta) => meta,
            Err(reason) => {
                tracing::warn!(sweep = %id, path = %files.meta.display(), %reason, "skipping a sweep whose meta file does not read; left in place");
                continue;
            }
        };
        let plan = match read_json::<SweepPlan>(&files.plan) {
            Ok(plan) => plan,
            Err(reason) => {
                tracing::warn!(sweep = %id, path = %files.plan.display(), %reason, "skipping a sweep whose plan file does not read; left in place");
                continue;
            }
        };
        let plan = match plan.check() {
            Ok(plan) => plan,
            Err(e) => {
                tracing::warn!(sweep = %id, path = %files.plan.display(), reason = %e, "skipping a sweep whose plan no longer checks; left in place");
                continue;
            }
        };
        let mut view = SweepView::new(&meta, &plan);
        match read_logged::<End>(&files.end, "a sweep's end file") {
            Some(end) => view.end(&end),
            None => {
                let (done, counts, ticks) = count_rows(&files.readable_results());
                view.status.phase = JobPhase::Interrupted;
                view.done = done;
                view.counts = counts;
                view.ticks = ticks;
            }
        }
        views.push(view);
    }
    views
}

/// The rows of a results file that read, by outcome, and their ticks; where it stops
/// reading before its end (a row cut by the kill, or damage) is logged.
fn count_rows(path: &Path) -> (u64, [u64; 4], u64) {
    let (mut done, mut counts, mut ticks) = (0, [0u64; 4], 0);
    let mut reader = match ResultsReader::open(path) {
        Ok((_, reader)) => reader,
        Err(e) => {
            tracing::warn!(path = %path.display(), reason = %e, "an interrupted sweep's results do not read; it shows no rows");
            return (done, counts, ticks);
        }
    };
    loop {
        match reader.next_row() {
            Ok(Some(row)) => {
                done += 1;
                counts[slot(row.outcome.word())] += 1;
                ticks += row.ticks;
            }
            Ok(None) => break,
            Err(e) => {
                tracing::warn!(path = %path.display(), rows = done, reason = %e, "an interrupted sweep's results stop reading here; the rows before are counted");
                break;
            }
        }
    }
    (done, counts, ticks)
}
