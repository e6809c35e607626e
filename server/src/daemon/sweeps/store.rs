//! Where a sweep lives on disk, in `DATA_DIR/sweeps/`: `ID.plan.json` (what it computes,
//! as `ckcm-sweep` reads it), `ID.meta.json` (who started it, when, on what), the
//! results `ID.jsonl` (`ID.jsonl.partial` while it runs) and `ID.end.json` (how it
//! ended). Each is written whole under a temporary name and renamed, except the results,
//! which grow a row at a time. At start the daemon rebuilds its sweep table from these;
//! a sweep with no end file was cut short (INTERRUPTED), and its rows written so far are
//! counted from its file.

use std::path::{Path, PathBuf};

use ckcm_sweep::SweepPlan;
use ckcm_sweep::results::{ResultsReader, partial_path};
use serde::{Deserialize, Serialize};

use super::{SweepPhase, SweepView};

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
    pub created_unix_s: f64,
    pub workers: u32,
    /// Every point's ticks recorded (absent in files of before recordings: false).
    #[serde(default)]
    pub record_points: bool,
}

/// How a sweep ended.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(super) struct End {
    pub phase: SweepPhase,
    pub ended_unix_s: f64,
    pub error: Option<String>,
    pub done: u64,
    pub counts: [u64; 4],
    pub ticks: u64,
}

/// Writes `value` as JSON to `path` through a temporary name.
pub(super) fn write_json(path: &Path, value: &impl Serialize) -> std::io::Result<()> {
    let tmp = path.with_extension("tmp");
    let text = serde_json::to_string_pretty(value).map_err(std::io::Error::other)?;
    std::fs::write(&tmp, text)?;
    std::fs::File::open(&tmp)?.sync_all()?;
    std::fs::rename(&tmp, path)
}

fn read_json<T: for<'de> Deserialize<'de>>(path: &Path) -> Option<T> {
    serde_json::from_str(&std::fs::read_to_string(path).ok()?).ok()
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
    ids.sort();
    let mut views = Vec::new();
    for id in ids {
        let files = SweepFiles::of(dir, &id);
        let (Some(meta), Some(plan)) = (
            read_json::<Meta>(&files.meta),
            read_json::<SweepPlan>(&files.plan),
        ) else {
            tracing::warn!(sweep = %id, "skipping a sweep whose meta or plan file does not read");
            continue;
        };
        let Ok(plan) = plan.check() else {
            tracing::warn!(sweep = %id, "skipping a sweep whose plan no longer checks");
            continue;
        };
        let mut view = SweepView::new(&meta, &plan);
        match read_json::<End>(&files.end) {
            Some(end) => view.end(&end),
            None => {
                let (done, counts, ticks) = count_rows(&files.readable_results());
                view.phase = SweepPhase::Interrupted;
                view.done = done;
                view.counts = counts;
                view.ticks = ticks;
            }
        }
        views.push(view);
    }
    views
}

/// The rows of a results file that read, by outcome, and their ticks.
fn count_rows(path: &Path) -> (u64, [u64; 4], u64) {
    let (mut done, mut counts, mut ticks) = (0, [0u64; 4], 0);
    if let Ok((_, mut reader)) = ResultsReader::open(path) {
        while let Ok(Some(row)) = reader.next_row() {
            done += 1;
            counts[slot(row.outcome.word())] += 1;
            ticks += row.ticks;
        }
    }
    (done, counts, ticks)
}
