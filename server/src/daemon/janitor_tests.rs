//! The janitor on a daemon that keeps two runs: WaitRun returns with the run in the
//! catalog and the oldest file gone, and a file that cannot be deleted keeps its entry
//! (and is deleted by a later pass once it can be).

use std::sync::Arc;

use crate::config::{DaemonConfig, Overrides};
use crate::daemon::{ControllerId, Daemon, Id, RunQuery, SimulationOverrides, StartRun};
use crate::run::ClockMode;
use ckcm_control::{ControllerConfig, LawKind};
use ckcm_plant_sim::TrajectorySpec;
use ckcm_testkit::ScratchDir;

fn daemon(dir: &ScratchDir) -> (Arc<Daemon>, String) {
    let overrides = Overrides {
        data_dir: Some(dir.path().to_path_buf()),
        ..Overrides::default()
    };
    let env = [
        ("CKCM__RECORDING__MAX_RUNS".to_owned(), "2".to_owned()),
        ("CKCM__RECORDING__MIN_FREE_BYTES".to_owned(), "0".to_owned()),
    ];
    let config = DaemonConfig::load(None, env, &overrides).expect("valid");
    assert_eq!(config.recording.max_runs, 2);
    let d = Daemon::new(config);
    let ctl = d
        .create_controller("sim0", ControllerConfig::paper(LawKind::Linear, 2))
        .unwrap()
        .id
        .into_string();
    (d, ctl)
}

async fn run(d: &Daemon, ctl: &str) -> String {
    let view = d
        .start_run(StartRun {
            controller_id: ControllerId::from_checked(ctl.to_owned()),
            trajectory: TrajectorySpec::Paper,
            duration_s: 0.02,
            clock: ClockMode::Accelerated,
            simulation: SimulationOverrides::default(),
            heartbeat_window_s: None,
            lease_id: None,
        })
        .unwrap();
    d.wait_run(&view.id).await.unwrap();
    view.id
}

fn listed(d: &Daemon) -> Vec<String> {
    let query = RunQuery {
        page_size: 100,
        after: None,
        rig_id: None,
        phases: Vec::new(),
        newest_first: false,
    };
    d.list_runs(&query).runs.into_iter().map(|r| r.id).collect()
}

#[tokio::test]
async fn wait_run_returns_with_the_run_reaped_and_the_oldest_beyond_the_limit_deleted() {
    let dir = ScratchDir::new("janitor");
    let (d, ctl) = daemon(&dir);
    let first = run(&d, &ctl).await;
    let second = run(&d, &ctl).await;
    assert!(d.registry().runs.is_empty(), "both moved to the catalog");
    let third = run(&d, &ctl).await;
    assert_eq!(listed(&d), [second.clone(), third.clone()]);
    assert!(!d.file_of_run(&first).exists());

    // A file that cannot be deleted (a directory stands in its place) keeps its entry.
    let stuck = d.file_of_run(&second);
    std::fs::remove_file(&stuck).unwrap();
    std::fs::create_dir(&stuck).unwrap();
    std::fs::write(stuck.join("keep"), b"x").unwrap();
    let fourth = run(&d, &ctl).await;
    assert_eq!(listed(&d), [second.clone(), third.clone(), fourth.clone()]);
    // Once it can be deleted, the next pass does.
    std::fs::remove_dir_all(&stuck).unwrap();
    let fifth = run(&d, &ctl).await;
    assert_eq!(listed(&d), [fourth, fifth]);
    assert!(!d.file_of_run(&third).exists());
}
