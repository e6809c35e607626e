//! A sweep's thread and files by hand: a panic ends the sweep FAILED with its message
//! (its end file written, its view ended), a sweep under the free-space floor ends
//! FAILED saying so, its files' times read back whatever they are, and ids past 999,999
//! keep their order.

use std::sync::atomic::AtomicBool;
use std::sync::{Arc, Mutex};

use ckcm_control::LawKind;
use ckcm_sweep::{Axis, AxisValues, PointSetup, SweepPlan, Value};
use tokio::sync::watch;

use super::SweepView;
use super::runner::{Job, run, run_with};
use super::store::{End, Meta, SweepFiles};
use crate::config::{DaemonConfig, Overrides, RecordingConfig};
use crate::daemon::jobs::JobPhase;
use crate::daemon::{Daemon, stored};

fn scratch(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("ckcm-sweeps-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn plan(points: usize) -> SweepPlan {
    SweepPlan::product(
        PointSetup::paper(LawKind::Linear, 0.005),
        vec![Axis {
            target: "gains.kd".into(),
            values: Some(AxisValues::List {
                values: (0..points)
                    .map(|i| Value::Number(150.0 + i as f64))
                    .collect(),
            }),
        }],
    )
}

fn meta(id: &str, created_unix_s: f64) -> Meta {
    Meta {
        id: id.into(),
        controller_id: "ctl-1".into(),
        rig_id: "sim0".into(),
        created_unix_s,
        workers: 1,
        record_points: false,
    }
}

fn no_floor() -> RecordingConfig {
    RecordingConfig {
        min_free_bytes: 0,
        ..RecordingConfig::default()
    }
}

/// A job of `points` points in `dir`, and its view.
fn job(
    dir: &std::path::Path,
    points: usize,
    floor: RecordingConfig,
) -> (Job, Arc<watch::Sender<SweepView>>) {
    let plan = plan(points).check().unwrap();
    let view = Arc::new(watch::channel(SweepView::new(&meta("sweep-000001", 1.0), &plan)).0);
    let job = Job {
        plan,
        files: SweepFiles::of(dir, "sweep-000001"),
        workers: 1,
        cancel: Arc::new(AtomicBool::new(false)),
        cancel_reason: Arc::new(Mutex::new(None)),
        view: Arc::clone(&view),
        record: None,
        floor,
    };
    (job, view)
}

#[test]
fn a_panic_in_a_sweep_ends_it_failed_with_its_message() {
    let dir = scratch("panic");
    let (job, view) = job(&dir, 3, no_floor());
    run_with(job, |_, _, _, _, _, _| panic!("a point broke"));
    let v = view.borrow().clone();
    assert_eq!(v.status.phase, JobPhase::Failed);
    assert_eq!(
        v.status.error.as_deref(),
        Some("the sweep failed on a panic: a point broke")
    );
    let end: End = stored::read_json(&SweepFiles::of(&dir, "sweep-000001").end).unwrap();
    assert_eq!(end.phase, JobPhase::Failed);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_sweep_under_the_free_space_floor_ends_failed_saying_so() {
    let dir = scratch("floor");
    let floor = RecordingConfig {
        min_free_bytes: u64::MAX,
        ..RecordingConfig::default()
    };
    let (job, view) = job(&dir, 200, floor);
    run(job);
    let v = view.borrow().clone();
    assert_eq!(v.status.phase, JobPhase::Failed);
    let error = v.status.error.unwrap();
    assert!(
        error.starts_with("RESOURCE_EXHAUSTED: the data dir")
            && error.contains("recording.min_free_bytes"),
        "{error}"
    );
    // Stopped at the first look (every 64 rows), not at the end.
    assert!(v.done >= 64 && v.done < 200, "{}", v.done);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn sweeps_past_999999_are_listed_newest_first_with_their_times_exact() {
    let data = scratch("ids");
    let dir = data.join("sweeps");
    let p = plan(1);
    for (id, t) in [
        ("sweep-999999", f64::INFINITY),
        ("sweep-1000000", f64::NAN),
        ("sweep-000002", 2.5),
    ] {
        let files = SweepFiles::of(&dir, id);
        stored::write_json(&files.plan, &p, &no_floor(), "plan").unwrap();
        stored::write_json(&files.meta, &meta(id, t), &no_floor(), "meta").unwrap();
        let end = End {
            phase: JobPhase::Completed,
            ended_unix_s: f64::NEG_INFINITY,
            error: None,
            done: 1,
            counts: [1, 0, 0, 0],
            ticks: 5,
        };
        stored::write_json(&files.end, &end, &no_floor(), "end").unwrap();
    }
    let mut config = DaemonConfig::load(None, std::iter::empty(), &Overrides::default()).unwrap();
    config.server.data_dir = data.clone();
    let daemon = Daemon::new(config);
    let list = daemon.list_sweeps();
    let ids: Vec<&str> = list.iter().map(|v| v.status.id.as_str()).collect();
    assert_eq!(ids, ["sweep-1000000", "sweep-999999", "sweep-000002"]);
    assert!(list[0].status.created_unix_s.is_nan());
    assert_eq!(list[1].status.created_unix_s, f64::INFINITY);
    assert_eq!(list[1].status.ended_unix_s, Some(f64::NEG_INFINITY));
    assert_eq!(list[1].status.phase, JobPhase::Completed);
    assert_eq!(daemon.sweeps.lock().mint(|_| false), "sweep-1000001");
    std::fs::remove_dir_all(&data).ok();
}
