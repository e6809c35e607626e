//! The safety plane under contention: EStop and Heartbeat on one rig while another rig's
//! StartRun is slow (a remote lockstep rig that never answers START; a long ACCELERATED
//! run whose whole path is being checked), while the rig itself is being started, and
//! while a sweep runs. Each test asserts what a lock held across the slow work would
//! break: the EStop returns while the slow start is still STARTING, the run it halts
//! reaches its safe state within two ticks of the request, and the heartbeats of a going
//! run with a short window keep it alive (no HEARTBEAT_LOST). The latencies are printed
//! next to an idle e-stop's from the same test; `benches/safety_contention` gives the
//! figures.

use std::time::{Duration, Instant};

use ckcm_plant_sim::rig::{RigHandle, RigOptions, RigServer};
use ckcm_proto::v1 as pb;
use ckcm_testkit::grpc::{self, follow_until_tick, start_run as start, wait_run as wait};
use ckcm_testkit::{Daemon, Setup};
use pb::run_service_client::RunServiceClient;
use pb::{EndReason as Reason, HaltRule as Rule};
use tonic::Code;
use tonic::transport::Channel;

use crate::{assert_safe_halt, controller, realtime};

/// sim0 (the run that is e-stopped), sim1 (idle, or the slow ACCELERATED start) and
/// `lab`, a remote lockstep rig at `lab` whose run's HELLO and START each wait 3 s for
/// an answer.
fn config(lab: std::net::SocketAddr) -> String {
    format!(
        r#"
[server]
realtime_priority = 0

[rigs.sim0]
kind = "simulated"

[rigs.sim1]
kind = "simulated"

[rigs.lab]
kind = "remote"
[rigs.lab.remote]
address = "{lab}"
mode = "lockstep"
connect_timeout_ms = 3000
lockstep_timeout_ms = 3000
"#
    )
}

/// A lockstep rig on loopback (see [`go_silent`]).
fn silent_rig() -> RigHandle {
    RigServer::bind("127.0.0.1:0".parse().unwrap(), RigOptions::default())
        .expect("bind the rig")
        .spawn()
}

/// The rig neither reads nor sends from now on: a run's HELLO sent now waits the lab's
/// `connect_timeout_ms` (3 s) for a WELCOME that never comes. (The daemon's idle link
/// takes a second without STATEs to notice; the StartRun is sent at once.)
fn go_silent(rig: &RigHandle) {
    rig.stall_for(Duration::from_secs(60));
}

async fn daemon(name: &str, rig: &RigHandle) -> (Daemon, Channel) {
    let d = Setup::new(name)
        .toml(&config(rig.local_addr()))
        .start()
        .await;
    let ch = d.channel().await;
    grpc::wait_link(&ch, "lab", pb::LinkState::Connected).await;
    (d, ch)
}

/// Heartbeats `run_id` every 20 ms until it has ended; returns the slowest reply, s.
fn heartbeats(ch: &Channel, run_id: &str) -> tokio::task::JoinHandle<f64> {
    let mut runs = RunServiceClient::new(ch.clone());
    let request = pb::HeartbeatRequest {
        run_id: run_id.into(),
    };
    tokio::spawn(async move {
        let mut slowest: f64 = 0.0;
        loop {
            let sent = Instant::now();
            let reply = runs.heartbeat(request.clone()).await;
            slowest = slowest.max(sent.elapsed().as_secs_f64());
            if reply.is_err() {
                return slowest;
            }
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    })
}

/// An e-stop of `rig`; its reply time, s.
async fn timed_estop(ch: &Channel, rig: &str) -> (f64, pb::EStopResponse) {
    let sent = Instant::now();
    let reply = grpc::e_stop(ch, rig, "operator").await.unwrap();
    (sent.elapsed().as_secs_f64(), reply)
}

/// A REALTIME run on sim0 with a 300 ms heartbeat window, heartbeated, past tick 200.
async fn going_run(ch: &Channel) -> (pb::Run, tokio::task::JoinHandle<f64>) {
    let id = controller(ch, "sim0").await;
    let run = start(ch, realtime(&id, 60.0, 0.3)).await.unwrap();
    let beats = heartbeats(ch, &run.id);
    follow_until_tick(ch, &run.id, 200).await;
    (run, beats)
}

/// The e-stopped run's end: ESTOP within two ticks of the request, the request's arrival
/// time recorded, and the heartbeats never lapsed (it did not end HEARTBEAT_LOST).
async fn assert_estopped_in_time(
    ch: &Channel,
    run: &pb::Run,
    beats: tokio::task::JoinHandle<f64>,
) -> f64 {
    let ended = wait(ch, &run.id).await;
    let halt = assert_safe_halt(ch, &ended, Reason::Estop, Rule::Estop).await;
    assert!(halt.tick - halt.trigger_tick <= 2, "{halt:?}");
    assert!(halt.requested_unix_s > 0.0, "{halt:?}");
    assert!(
        halt.description.contains("requested at"),
        "{}",
        halt.description
    );
    beats.await.unwrap()
}

/// An idle rig's e-stop and reset, the baseline of the test it is in.
async fn idle_estop(ch: &Channel) -> f64 {
    let (idle, _) = timed_estop(ch, "sim1").await;
    grpc::reset_rig(ch, "sim1", "operator").await.unwrap();
    idle
}

#[tokio::test]
async fn an_estop_and_heartbeats_never_wait_for_another_rigs_start_whose_rig_never_answers() {
    let rig = silent_rig();
    let (_d, ch) = daemon("contention-remote", &rig).await;
    let idle = idle_estop(&ch).await;
    let (run, beats) = going_run(&ch).await;
    let lab = controller(&ch, "lab").await;
    go_silent(&rig);
    let slow = {
        let ch = ch.clone();
        tokio::spawn(async move { start(&ch, realtime(&lab, 5.0, 60.0)).await })
    };
    grpc::wait_rig_state(&ch, "lab", pb::RigState::Starting).await;
    // The lab's StartRun waits 3 s for a WELCOME that never comes: hold for a second of it
    // so the run's heartbeats would have lapsed (300 ms) behind a lock it held.
    tokio::time::sleep(Duration::from_secs(1)).await;
    let (busy, reply) = timed_estop(&ch, "sim0").await;
    assert_eq!(reply.rigs[0].state, pb::RigState::Estopped as i32);
    if slow.is_finished() {
        panic!(
            "the lab's start ended before the EStop returned: {:?}",
            slow.await.unwrap().map(|r| r.id)
        );
    }
    assert_eq!(
        grpc::get_rig(&ch, "lab").await.unwrap().state,
        pb::RigState::Starting as i32
    );
    let slowest_beat = assert_estopped_in_time(&ch, &run, beats).await;
    let refused = slow.await.unwrap().unwrap_err();
    assert_eq!(refused.code(), Code::FailedPrecondition, "{refused:?}");
    assert!(
        refused.message().contains("no WELCOME"),
        "{}",
        refused.message()
    );
    // The failed start freed the lab.
    assert_eq!(
        grpc::get_rig(&ch, "lab").await.unwrap().state,
        pb::RigState::Idle as i32
    );
    eprintln!(
        "e-stop reply: idle {:.2} ms, behind the lab's 3 s start {:.2} ms; slowest heartbeat {:.2} ms",
        idle * 1e3,
        busy * 1e3,
        slowest_beat * 1e3
    );
}

#[tokio::test]
async fn an_estop_during_the_rigs_own_slow_start_latches_it_and_nothing_starts() {
    let rig = silent_rig();
    let (_d, ch) = daemon("contention-own", &rig).await;
    let lab = controller(&ch, "lab").await;
    go_silent(&rig);
    let slow = {
        let ch = ch.clone();
        let lab = lab.clone();
        tokio::spawn(async move { start(&ch, realtime(&lab, 5.0, 60.0)).await })
    };
    grpc::wait_rig_state(&ch, "lab", pb::RigState::Starting).await;
    let (_, reply) = timed_estop(&ch, "lab").await;
    let latched = &reply.rigs[0];
    assert_eq!(latched.state, pb::RigState::Estopped as i32, "{latched:?}");
    assert_eq!(
        latched.estop.as_ref().unwrap().run_id,
        "",
        "no run was going yet"
    );
    assert!(!slow.is_finished(), "the EStop did not wait for the start");
    assert!(slow.await.unwrap().is_err(), "the start was rolled back");
    assert!(
        grpc::list_runs(&ch).await.is_empty(),
        "nothing was registered"
    );
    let again = start(&ch, realtime(&lab, 5.0, 60.0)).await.unwrap_err();
    assert_eq!(again.code(), Code::FailedPrecondition);
    assert!(again.message().contains("e-stopped"), "{}", again.message());
}

#[tokio::test]
async fn an_estop_never_waits_for_a_long_accelerated_runs_path_check() {
    let rig = silent_rig();
    let (_d, ch) = daemon("contention-path", &rig).await;
    let idle = idle_estop(&ch).await;
    let (run, beats) = going_run(&ch).await;
    // 3,600 s at the paper's period: 3.6 M ticks of path checked before the start.
    let long = controller(&ch, "sim1").await;
    let slow = {
        let ch = ch.clone();
        tokio::spawn(async move {
            start(
                &ch,
                grpc::paper_run(&long, 3600.0, pb::Clock::Accelerated, 0.0),
            )
            .await
        })
    };
    grpc::wait_rig_state(&ch, "sim1", pb::RigState::Starting).await;
    let (busy, _) = timed_estop(&ch, "sim0").await;
    let still_starting = grpc::get_rig(&ch, "sim1").await.unwrap().state;
    let slowest_beat = assert_estopped_in_time(&ch, &run, beats).await;
    let long_run = slow.await.unwrap().expect("the long run starts");
    grpc::stop_run(&ch, &long_run.id, "").await.unwrap();
    wait(&ch, &long_run.id).await;
    eprintln!(
        "e-stop reply: idle {:.2} ms, during a 3.6 M-tick path check {:.2} ms (sim1 then {}); slowest heartbeat {:.2} ms",
        idle * 1e3,
        busy * 1e3,
        pb::RigState::try_from(still_starting).map_or("?", |s| s.as_str_name()),
        slowest_beat * 1e3
    );
}

#[tokio::test]
async fn an_estop_during_a_sweep_halts_within_two_ticks() {
    let rig = silent_rig();
    let (_d, ch) = daemon("contention-sweep", &rig).await;
    let idle = idle_estop(&ch).await;
    let (run, beats) = going_run(&ch).await;
    let base = controller(&ch, "sim1").await;
    let sweep = grpc::start_seed_sweep(&ch, &base, 24, 20.0).await;
    let (busy, _) = timed_estop(&ch, "sim0").await;
    let slowest_beat = assert_estopped_in_time(&ch, &run, beats).await;
    grpc::cancel_sweep(&ch, &sweep).await;
    eprintln!(
        "e-stop reply: idle {:.2} ms, during a sweep {:.2} ms; slowest heartbeat {:.2} ms",
        idle * 1e3,
        busy * 1e3,
        slowest_beat * 1e3
    );
}
