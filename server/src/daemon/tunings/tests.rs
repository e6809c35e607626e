//! A tuning's thread and files by hand: a panic in the tuner ends the tuning FAILED with
//! its message, every float a tuning's files hold reads back (±∞ and NaN included),
//! and ids past 999,999 keep their order.

use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use ckcm_control::LawKind;
use ckcm_sweep::PointSetup;
use ckcm_sweep::tune::objective::{Objective, Score};
use ckcm_sweep::tune::space::{Kind, Param, Scale};
use ckcm_sweep::tune::{Step, Stopped, TuneResult, TuneSpec};

use super::job::{Job, run};
use super::store::{self, Ended, Progress, Started};
use super::{PresetRecord, TuningView, Tunings};
use crate::config::{DaemonConfig, Overrides, RecordingConfig};
use crate::daemon::jobs::JobPhase;
use crate::daemon::{Daemon, stored};

fn scratch(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("ckcm-tunings-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn started(id: &str, created_unix_s: f64) -> Started {
    Started {
        id: id.into(),
        preset_name: format!("p-{id}"),
        controller_id: "ctl-1".into(),
        rig_id: "sim0".into(),
        created_unix_s,
        workers: 1,
        spec: TuneSpec {
            base: PointSetup::paper(LawKind::Linear, 0.05),
            params: vec![Param {
                target: "gains.kp".into(),
                low: f64::NEG_INFINITY,
                high: f64::INFINITY,
                scale: Scale::Linear,
                kind: Kind::Real,
            }],
            scenario_targets: vec![],
            scenarios: vec![],
            objective: Objective {
                aate_weight: f64::NAN,
                chattering_weight: f64::INFINITY,
                saturation_weight: f64::NEG_INFINITY,
                halt_penalty: 1.0,
            },
            budget: 60,
            polish_share: f64::NAN,
            population: 0,
            seed: 1,
        },
    }
}

/// A score and a step with a non-finite value in every float.
fn odd_score() -> Score {
    Score {
        value: f64::INFINITY,
        aate_mm: f64::NAN,
        chattering_n: f64::NEG_INFINITY,
        saturated_fraction: f64::NAN,
        halted: 2,
    }
}

fn odd_step(runs: u64) -> Step {
    Step {
        phase: "cma-es".into(),
        runs,
        best: f64::NEG_INFINITY,
        step_best: f64::INFINITY,
        sigma: f64::NAN,
    }
}

fn floor() -> RecordingConfig {
    RecordingConfig {
        min_free_bytes: 0,
        ..RecordingConfig::default()
    }
}

/// JSON text of `value` again: equal texts are equal floats, NaN included.
fn text(value: &impl serde::Serialize) -> String {
    serde_json::to_string(value).unwrap()
}

#[test]
fn every_float_a_tunings_files_hold_reads_back_infinities_and_nan_included() {
    let data = scratch("floats");
    let dir = data.join("tunings");
    let s = started("tune-000001", f64::INFINITY);
    let result = TuneResult {
        values: vec![f64::NAN, f64::INFINITY],
        best: odd_score(),
        start: odd_score(),
        controller: s.spec.base.controller.clone(),
        history: vec![odd_step(1), odd_step(60)],
        runs: 60,
        refused: 3,
        stopped: Stopped::Budget,
    };
    let end = Ended {
        phase: JobPhase::Completed,
        ended_unix_s: f64::NEG_INFINITY,
        error: None,
        result: Some(result.clone()),
    };
    let preset = PresetRecord {
        name: "p".into(),
        controller: s.spec.base.controller.clone(),
        tuning_id: s.id.clone(),
        rig_id: "sim0".into(),
        targets: vec!["gains.kp".into()],
        values: vec![f64::NEG_INFINITY, f64::NAN],
        start: odd_score(),
        best: odd_score(),
        history: vec![odd_step(7)],
        created_unix_s: f64::NAN,
    };
    let progress = Progress {
        runs: 12,
        history: vec![odd_step(12)],
    };
    stored::write_json(&store::tuning_file(&dir, &s.id), &s, &floor(), "t").unwrap();
    stored::write_json(&store::end_file(&dir, &s.id), &end, &floor(), "t").unwrap();
    let preset_path = store::preset_file(&data.join("presets"), "p");
    stored::write_json(&preset_path, &preset, &floor(), "t").unwrap();
    // A second tuning, cut short: only its progress.
    let cut = started("tune-000002", 1.5);
    stored::write_json(&store::tuning_file(&dir, &cut.id), &cut, &floor(), "t").unwrap();
    stored::write_json(
        &store::progress_file(&dir, &cut.id),
        &progress,
        &floor(),
        "t",
    )
    .unwrap();

    let back: Started = stored::read_json(&store::tuning_file(&dir, &s.id)).unwrap();
    assert_eq!(text(&back), text(&s));
    let back: Ended = stored::read_json(&store::end_file(&dir, &s.id)).unwrap();
    assert_eq!(text(&back), text(&end));
    assert_eq!(back.result.unwrap().history[1].step_best, f64::INFINITY);
    let back: PresetRecord = stored::read_json(&preset_path).unwrap();
    assert_eq!(text(&back), text(&preset));

    let tunings = Tunings::scan(&data);
    let done = tunings.table.get("tune-000001").unwrap();
    assert_eq!(done.status.phase, JobPhase::Completed);
    assert_eq!((done.runs, done.refused), (60, 3));
    assert_eq!(text(&done.best), text(&Some(odd_score())));
    let interrupted = tunings.table.get("tune-000002").unwrap();
    assert_eq!(interrupted.status.phase, JobPhase::Interrupted);
    assert_eq!(interrupted.runs, 12, "its progress, not 0");
    assert_eq!(text(&interrupted.history), text(&progress.history));
    std::fs::remove_dir_all(&data).ok();
}

#[test]
fn a_panic_in_the_tuner_ends_the_tuning_failed_with_its_message() {
    let dir = scratch("panic");
    let s = started("tune-000001", 1.0);
    let view = Arc::new(tokio::sync::watch::channel(TuningView::new(&s)).0);
    let job = Job {
        started: s,
        workers: 1,
        cancel: Arc::new(AtomicBool::new(false)),
        view: Arc::clone(&view),
        dir: dir.join("tunings"),
        presets_dir: dir.join("presets"),
        floor: floor(),
    };
    run(job, |_, _, _, progress| {
        progress(&odd_step(3));
        panic!("min > max in clamp")
    });
    let v = view.borrow().clone();
    assert_eq!(v.status.phase, JobPhase::Failed);
    assert_eq!(
        v.status.error.as_deref(),
        Some("the tuning failed on a panic: min > max in clamp")
    );
    let end: Ended =
        stored::read_json(&store::end_file(&dir.join("tunings"), "tune-000001")).unwrap();
    assert_eq!(end.phase, JobPhase::Failed);
    let progress: Progress =
        stored::read_json(&store::progress_file(&dir.join("tunings"), "tune-000001")).unwrap();
    assert_eq!(progress.runs, 3);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn tunings_past_999999_are_listed_newest_first_and_numbered_on() {
    let data = scratch("ids");
    let dir = data.join("tunings");
    for id in ["tune-999999", "tune-1000000", "tune-000002"] {
        let s = started(id, 1.0);
        stored::write_json(&store::tuning_file(&dir, id), &s, &floor(), "t").unwrap();
    }
    let mut config = DaemonConfig::load(None, std::iter::empty(), &Overrides::default()).unwrap();
    config.server.data_dir = data.clone();
    let daemon = Daemon::new(config);
    let ids: Vec<String> = daemon
        .list_tunings()
        .into_iter()
        .map(|t| t.status.id)
        .collect();
    assert_eq!(ids, ["tune-1000000", "tune-999999", "tune-000002"]);
    assert_eq!(daemon.tunings.table.lock().mint(|_| false), "tune-1000001");
    std::fs::remove_dir_all(&data).ok();
}
