//! Where tunings and presets live on disk: `DATA_DIR/tunings/ID.json` (the request as
//! resolved, written at start), `ID.progress.json` (its runs, best and last steps so
//! far, rewritten as it goes), `ID.end.json` (how it ended, with the result), and
//! `DATA_DIR/presets/NAME.json` (a completed tuning's controller, scores and history).
//! Each file is written whole under a temporary name and renamed (`super::super::stored`);
//! every computed float (scores, steps, values, times) is kept exactly, ±∞ and NaN
//! included. At start the daemon reads them back: a tuning without an end file is
//! INTERRUPTED with the progress it had; a file that does not read is logged with its
//! path and reason.

use std::path::{Path, PathBuf};

use ckcm_control::ControllerConfig;
use ckcm_sweep::tune::objective::Score;
use ckcm_sweep::tune::{Step, TuneResult, TuneSpec};
use serde::{Deserialize, Serialize};

use crate::daemon::jobs::JobPhase;

/// A tuning as started.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(super) struct Started {
    pub id: String,
    pub preset_name: String,
    pub controller_id: String,
    pub rig_id: String,
    #[serde(with = "ckcm_engine::json_float::bound")]
    pub created_unix_s: f64,
    pub workers: u32,
    pub spec: TuneSpec,
}

/// How a tuning ended.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(super) struct Ended {
    pub phase: JobPhase,
    #[serde(with = "ckcm_engine::json_float::bound")]
    pub ended_unix_s: f64,
    pub error: Option<String>,
    pub result: Option<TuneResult>,
}

/// A stored preset.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PresetRecord {
    /// Its name.
    pub name: String,
    /// The controller it creates.
    pub controller: ControllerConfig,
    /// The tuning that made it.
    pub tuning_id: String,
    /// The rig it was tuned on the twin of.
    pub rig_id: String,
    /// The tuned targets, and their values.
    pub targets: Vec<String>,
    /// The values.
    #[serde(with = "ckcm_engine::json_float::bounds")]
    pub values: Vec<f64>,
    /// The base's score.
    pub start: Score,
    /// Its score.
    pub best: Score,
    /// The objective's history.
    pub history: Vec<Step>,
    /// When it was stored.
    #[serde(with = "ckcm_engine::json_float::bound")]
    pub created_unix_s: f64,
}

/// How far a tuning has got, rewritten as it goes: what an INTERRUPTED one shows.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub(super) struct Progress {
    /// Runs spent.
    pub runs: u64,
    /// The last steps (at most [`super::HISTORY_KEPT`]).
    pub history: Vec<Step>,
}

pub(super) fn tuning_file(dir: &Path, id: &str) -> PathBuf {
    dir.join(format!("{id}.json"))
}

pub(super) fn end_file(dir: &Path, id: &str) -> PathBuf {
    dir.join(format!("{id}.end.json"))
}

pub(super) fn preset_file(dir: &Path, name: &str) -> PathBuf {
    dir.join(format!("{name}.json"))
}

pub(super) fn progress_file(dir: &Path, id: &str) -> PathBuf {
    dir.join(format!("{id}.progress.json"))
}

/// Every JSON file of `dir` whose name ends in `.json` but not in any of `skip`, by
/// stem.
pub(super) fn stems(dir: &Path, skip: &[&str]) -> Vec<String> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut stems: Vec<String> = entries
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            let name = e.file_name().to_str()?.to_owned();
            (!skip.iter().any(|s| name.ends_with(s)))
                .then(|| name.strip_suffix(".json").map(str::to_owned))?
        })
        .collect();
    stems.sort();
    stems
}
