//! Reserve → prepare → commit, step by step on a daemon with one simulated rig: what the
//! reservation blocks, what an e-stop during each step does, and the checks the reserve
//! makes before anything is built.

use std::sync::Arc;

use super::*;
use crate::config::{DaemonConfig, Overrides};
use crate::daemon::{ControllerId, Id, RigState};
use crate::run::EndReason;
use ckcm_control::LawKind;
use ckcm_plant_sim::TrajectorySpec;
use ckcm_testkit::ScratchDir;

/// A daemon on the default configuration (one simulated rig `sim0`) in `dir`, and the
/// id of a paper controller on `sim0`.
fn daemon(dir: &ScratchDir) -> (Arc<Daemon>, String) {
    let overrides = Overrides {
        data_dir: Some(dir.path().to_path_buf()),
        ..Overrides::default()
    };
    let config = DaemonConfig::load(None, std::iter::empty(), &overrides).expect("defaults");
    let d = Daemon::new(config);
    let ctl = d
        .create_controller("sim0", ControllerConfig::paper(LawKind::SynTdeNftsmc, 2))
        .expect("paper gains")
        .id
        .into_string();
    (d, ctl)
}

fn request(controller_id: &str, clock: ClockMode) -> StartRun {
    StartRun {
        controller_id: ControllerId::from_checked(controller_id.to_owned()),
        trajectory: TrajectorySpec::Paper,
        duration_s: 0.1,
        clock,
        simulation: SimulationOverrides::default(),
        heartbeat_window_s: None,
        lease_id: None,
    }
}

fn recordings(dir: &ScratchDir) -> usize {
    std::fs::read_dir(dir.join("runs")).map_or(0, |d| d.count())
}

#[tokio::test]
async fn a_reservation_marks_the_rig_starting_and_refuses_a_second_start_at_once() {
    let dir = ScratchDir::new("start-reserve");
    let (d, ctl) = daemon(&dir);
    let ticket = d
        .reserve(request(&ctl, ClockMode::Accelerated))
        .expect("valid");
    assert_eq!(d.get_rig("sim0").unwrap().state(), RigState::Starting);
    match d.start_run(request(&ctl, ClockMode::Accelerated)) {
        Err(DaemonError::FailedPrecondition(m)) => assert!(
            m.contains("another StartRun is preparing a run on it"),
            "{m}"
        ),
        other => panic!(
            "expected FAILED_PRECONDITION, got {:?}",
            other.map(|v| v.id)
        ),
    }
    // Its controller may not change or go while its parameters are being used.
    let update = d
        .update_controller(
            &ctl,
            ControllerConfig::paper(LawKind::Linear, 2),
            None,
            None,
            "t",
        )
        .await;
    assert!(
        matches!(update, Err(DaemonError::FailedPrecondition(ref m)) if m.contains("is starting")),
        "{:?}",
        update.err()
    );
    assert!(matches!(
        d.delete_controller(&ctl),
        Err(DaemonError::FailedPrecondition(_))
    ));
    assert!(
        matches!(d.reset_rig("sim0", "t"), Err(DaemonError::FailedPrecondition(ref m)) if m.contains("preparing"))
    );
    d.roll_back(&ticket);
    assert_eq!(d.get_rig("sim0").unwrap().state(), RigState::Idle);
    let view = d
        .start_run(request(&ctl, ClockMode::Accelerated))
        .expect("the rig is free again");
    assert_eq!(view.total_ticks, 100);
    assert_eq!(view.heartbeat_window_s, None);
    let ended = d.wait_run(&view.id).await.unwrap();
    assert_eq!(ended.ended.unwrap().reason, EndReason::Completed);
}

#[tokio::test]
async fn an_e_stop_during_the_prepare_rolls_the_start_back_with_the_rig_latched() {
    let dir = ScratchDir::new("start-estop");
    let (d, ctl) = daemon(&dir);
    let ticket = d
        .reserve(request(&ctl, ClockMode::Realtime))
        .expect("valid");
    // The e-stop finds no run to wait for: it returns at once, latched.
    let rigs = d.estop(Some("sim0"), "op", 1.0).await.unwrap();
    assert_eq!(rigs[0].state(), RigState::Estopped);
    assert_eq!(rigs[0].estop.as_ref().unwrap().run_id, None);
    match d.prepare(&ticket) {
        Err(DaemonError::FailedPrecondition(m)) => {
            assert!(
                m.contains("e-stopped while the run was being prepared"),
                "{m}"
            )
        }
        other => panic!(
            "expected FAILED_PRECONDITION, got {:?}",
            other.map(|p| p.run_id)
        ),
    }
    d.roll_back(&ticket);
    assert_eq!(recordings(&dir), 0, "nothing was recorded");
    let rig = d.get_rig("sim0").unwrap();
    assert_eq!((rig.state(), rig.active_run), (RigState::Estopped, None));
    match d.start_run(request(&ctl, ClockMode::Accelerated)) {
        Err(DaemonError::FailedPrecondition(m)) => {
            assert!(m.contains("e-stopped (by `op`)"), "{m}")
        }
        other => panic!(
            "expected FAILED_PRECONDITION, got {:?}",
            other.map(|v| v.id)
        ),
    }
    d.reset_rig("sim0", "op").unwrap();
    assert_eq!(d.get_rig("sim0").unwrap().state(), RigState::Idle);
}

#[tokio::test]
async fn an_e_stop_after_the_threads_start_halts_the_run_at_its_first_tick() {
    let dir = ScratchDir::new("start-estop-late");
    let (d, ctl) = daemon(&dir);
    let mut start = request(&ctl, ClockMode::Realtime);
    start.duration_s = 5.0;
    start.heartbeat_window_s = Some(60.0);
    let ticket = d.reserve(start).expect("valid");
    let prepared = d.prepare(&ticket).expect("prepared");
    d.estop(Some("sim0"), "op", 2.5).await.unwrap();
    let view = d.commit(&ticket, prepared);
    let ended = d.wait_run(&view.id).await.unwrap().ended.unwrap();
    assert_eq!(ended.reason, EndReason::Estop);
    let halt = ended.halt.unwrap();
    assert_eq!((halt.trigger_tick, halt.requested_unix_s), (0, 2.5));
    assert!(halt.tick <= 1, "safe state at tick {}", halt.tick);
    assert_eq!(recordings(&dir), 1, "the run that started is recorded");
}

#[test]
fn an_unknown_controller_or_a_duration_past_the_cap_is_refused_before_anything_is_built() {
    let dir = ScratchDir::new("start-refused");
    let (d, ctl) = daemon(&dir);
    assert_eq!(
        d.start_run(request("ctl-9", ClockMode::Accelerated)).err(),
        Some(DaemonError::not_found::<crate::daemon::ControllerId>(
            "ctl-9"
        ))
    );
    let mut start = request(&ctl, ClockMode::Accelerated);
    start.duration_s = d.config().server.max_duration_s * 2.0;
    match d.start_run(start) {
        Err(DaemonError::InvalidArgument(m)) => {
            assert!(
                m.starts_with("duration_s:") && m.contains("server.max_duration_s"),
                "{m}"
            )
        }
        other => panic!("expected INVALID_ARGUMENT, got {:?}", other.map(|v| v.id)),
    }
    assert_eq!(d.get_rig("sim0").unwrap().state(), RigState::Idle);
    assert_eq!(recordings(&dir), 0);
}
