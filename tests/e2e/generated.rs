//! Data dirs of generated runs for the catalog's tests and bench: recordings of a few
//! paper samples each, written by `RecordingWriter` as the daemon writes them, finished
//! or cut as a kill leaves them. (The bench includes this file by path.)

use std::path::{Path, PathBuf};
use std::time::Duration;

use ckcm_control::LawKind;
use ckcm_engine::reproduction::{PaperOptions, paper_controller, paper_engine};
use ckcm_recording::outcome::{EndReason, EndRecord};
use ckcm_recording::{Manifest, RecordingWriter};

/// Samples in each generated recording.
pub const SAMPLES: usize = 5;

/// How the files of a generated data dir are made.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Layout {
    /// Four recordings (rig sim0 or lab1, ended or interrupted, by `i % 4`), every file
    /// a hard link to one of them: 20,000 runs take no disk (each file's manifest names
    /// its template's id; the catalog lists files by name).
    Linked,
    /// Every file its own recording (rig as above; one in 100 interrupted), as a data
    /// dir after months of work.
    Distinct,
}

/// The recording `dir/ID.mcap` of [`SAMPLES`] ticks of a paper run on `rig`, started an
/// hour ago: finished (COMPLETED), or (`finished` false) as a kill leaves it, every
/// sample in a complete chunk and no end.
pub fn recording(dir: &Path, id: &str, rig: &str, finished: bool) -> PathBuf {
    let options = PaperOptions {
        duration_s: 1.0,
        ..PaperOptions::default()
    };
    let mut engine = paper_engine(LawKind::Linear, &options).unwrap();
    let an_hour_ago = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_secs_f64()
        - 3600.0;
    let manifest = Manifest::new(
        ckcm_recording::RunIdentity {
            run_id: String::from(id),
            rig_id: String::from(rig),
            rig_kind: ckcm_recording::RigKind::Simulated,
            controller_id: String::from("ctl-1"),
            clock: String::from("accelerated"),
            started_unix_s: an_hour_ago,
        },
        ckcm_engine::RunRecipe {
            controller: paper_controller(LawKind::Linear, &options),
            plant: ckcm_plant_sim::SimConfig::default(),
            trajectory: ckcm_plant_sim::TrajectorySpec::Paper,
            duration_s: options.duration_s,
            force_limit_n: None,
            safety: ckcm_engine::SafetyLimits::unlimited(),
            safe_state: ckcm_engine::SafeState::ZeroForce,
        },
    );
    let path = dir.join(format!("{id}.mcap"));
    let writing = dir.join(format!("{id}.writing"));
    // A zero flush interval writes each sample's chunk at once.
    let mut writer =
        RecordingWriter::create_with_flush_interval(&writing, &manifest, Duration::ZERO).unwrap();
    for _ in 0..SAMPLES {
        writer.sample(&engine.step().unwrap()).unwrap();
    }
    if finished {
        let end = EndRecord {
            reason: EndReason::Completed,
            fault: None,
            ticks: SAMPLES as u64,
            metrics: engine.metrics().summary(),
            timing: Default::default(),
            halt: None,
            saturated_ticks: [0; 2],
            updates: 0,
            controller: None,
            link: None,
            recording_error: None,
        };
        writer.finish(&end).unwrap();
        std::fs::rename(&writing, &path).unwrap();
    } else {
        // The bytes on disk while the writer is alive: what a kill leaves.
        std::fs::copy(&writing, &path).unwrap();
        drop(writer);
        std::fs::remove_file(&writing).unwrap();
    }
    path
}

/// The id of generated run `i`: 2025-01-01 00:00:00 UTC plus `i` ms (i < 60,000).
pub fn generated_id(i: usize) -> String {
    format!("run-20250101-0000{:02}-{:03}", i / 1000, i % 1000)
}

/// Fills `runs` (a data dir's `runs/`) with `n` generated runs; returns their ids in
/// order.
pub fn generate(runs: &Path, n: usize, layout: Layout) -> Vec<String> {
    std::fs::create_dir_all(runs).unwrap();
    let rig = |i: usize| if i.is_multiple_of(2) { "sim0" } else { "lab1" };
    let ids: Vec<String> = (0..n).map(generated_id).collect();
    match layout {
        Layout::Linked => {
            let templates = runs.with_file_name("templates");
            std::fs::create_dir_all(&templates).unwrap();
            let paths: Vec<PathBuf> = (0..4)
                .map(|k| recording(&templates, &generated_id(k), rig(k), k < 2))
                .collect();
            for (i, id) in ids.iter().enumerate() {
                std::fs::hard_link(&paths[i % 4], runs.join(format!("{id}.mcap"))).unwrap();
            }
        }
        Layout::Distinct => {
            for (i, id) in ids.iter().enumerate() {
                recording(runs, id, rig(i), i % 100 != 99);
            }
        }
    }
    ids
}
