//! Outside causes: e-stop, a lapsed heartbeat, a lost and a taken-over lease, and the
//! hold policy after an e-stop.

use ckcm_proto::v1 as pb;
use ckcm_testkit::grpc::{
    self, follow_until_tick, recording, start_run as start, wait_run as wait,
};
use pb::run_service_client::RunServiceClient;
use pb::safety_service_client::SafetyServiceClient;
use pb::{EndReason as Reason, HaltRule as Rule};
use tonic::Code;

use crate::{
    assert_latched_until_reset, assert_refused, assert_safe_halt, controller,
    daemon_with_controller, realtime,
};

#[tokio::test]
async fn estop_halts_within_one_tick_latches_and_needs_a_reset() {
    let (_daemon, ch, id) = daemon_with_controller("estop", "sim0").await;
    let run = start(&ch, realtime(&id, 20.0, 60.0)).await.unwrap();
    follow_until_tick(&ch, &run.id, 300).await;
    let reply = grpc::e_stop(&ch, "", "alice").await.unwrap();
    assert_eq!(reply.rigs.len(), 4, "an empty rig_id stops every rig");
    let sim0 = reply.rigs.iter().find(|r| r.id == "sim0").unwrap();
    assert_eq!(sim0.state, pb::RigState::Estopped as i32);
    let estop = sim0.estop.clone().unwrap();
    assert_eq!(
        (estop.by.as_str(), estop.run_id.as_str()),
        ("alice", run.id.as_str())
    );
    // EStop returns once the run has applied its safe state.
    let ended = grpc::get_run(&ch, &run.id).await.unwrap();
    let halt = assert_safe_halt(&ch, &ended, Reason::Estop, Rule::Estop).await;
    assert!(halt.trigger_tick >= 300);
    eprintln!(
        "estop: trigger tick {} → safe tick {}",
        halt.trigger_tick, halt.tick
    );
    // Idle rigs are latched too.
    let other = controller(&ch, "slow").await;
    assert_eq!(
        start(&ch, realtime(&other, 0.05, 60.0))
            .await
            .unwrap_err()
            .code(),
        Code::FailedPrecondition
    );
    assert_latched_until_reset(&ch, "sim0", &id, pb::RigState::Estopped).await;
}

#[tokio::test]
async fn a_lapsed_heartbeat_halts_the_run_and_latches_the_rig() {
    let (_daemon, ch, id) = daemon_with_controller("heartbeat", "sim0").await;
    let window_s = 0.2;
    let run = start(&ch, realtime(&id, 20.0, window_s)).await.unwrap();
    assert_eq!(run.heartbeat_window_s, window_s);
    // Heartbeats keep it going well past its window…
    let mut runs = RunServiceClient::new(ch.clone());
    let heartbeat = pb::HeartbeatRequest {
        run_id: run.id.clone(),
    };
    let mut last_beat_tick = 0;
    for _ in 0..30 {
        let beat = runs
            .heartbeat(heartbeat.clone())
            .await
            .unwrap()
            .into_inner();
        assert_eq!(beat.window_s, window_s);
        last_beat_tick = beat.ticks_done;
        tokio::time::sleep(std::time::Duration::from_millis(20)).await;
    }
    assert!(
        last_beat_tick >= 400,
        "alive at tick {last_beat_tick}, past twice its window"
    );
    // …and their absence stops it.
    let ended = wait(&ch, &run.id).await;
    let halt = assert_safe_halt(&ch, &ended, Reason::HeartbeatLost, Rule::HeartbeatLost).await;
    assert_eq!(halt.bound, window_s);
    assert!(
        halt.value >= 0.0 && halt.value < window_s,
        "noticed {} s late",
        halt.value
    );
    assert!(halt.tick > last_beat_tick);
    eprintln!(
        "heartbeat {window_s} s: noticed {:.6} s after the window, at tick {} (last beat at tick ≥ {last_beat_tick})",
        halt.value, halt.tick
    );
    let late = runs.heartbeat(heartbeat).await.unwrap_err();
    assert_eq!(late.code(), Code::FailedPrecondition);
    assert_latched_until_reset(&ch, "sim0", &id, pb::RigState::Faulted).await;
}

#[tokio::test]
async fn a_lease_not_retained_halts_its_run_and_a_take_over_revokes_it() {
    let (_daemon, ch, id) = daemon_with_controller("lease", "sim0").await;
    let mut safety = SafetyServiceClient::new(ch.clone());
    let acquire = |holder: &str, timeout_s: f64, take_over: bool| pb::AcquireLeaseRequest {
        rig_id: "sim0".into(),
        holder: holder.into(),
        timeout_s,
        take_over,
    };
    let a = safety
        .acquire_lease(acquire("alice", 0.3, false))
        .await
        .unwrap()
        .into_inner();
    assert_eq!((a.holder.as_str(), a.rig_id.as_str()), ("alice", "sim0"));
    // Others are refused, with the holder named; commands without the lease too.
    let refused = safety
        .acquire_lease(acquire("bob", 5.0, false))
        .await
        .unwrap_err();
    assert_refused(&refused, Code::FailedPrecondition, "alice");
    let no_lease = start(&ch, realtime(&id, 5.0, 60.0)).await.unwrap_err();
    assert_refused(&no_lease, Code::FailedPrecondition, "leased by `alice`");
    // Alice's run, under her lease; she retains it a while, then stops.
    let mut request = realtime(&id, 20.0, 60.0);
    request.lease_id = a.lease_id.clone();
    let run = start(&ch, request).await.unwrap();
    assert_eq!(run.lease_id, a.lease_id);
    let retain = pb::RetainLeaseRequest {
        lease_id: a.lease_id.clone(),
    };
    for _ in 0..10 {
        safety.retain_lease(retain.clone()).await.unwrap();
        tokio::time::sleep(std::time::Duration::from_millis(50)).await;
    }
    let ended = wait(&ch, &run.id).await;
    let halt = assert_safe_halt(&ch, &ended, Reason::LeaseLost, Rule::LeaseLost).await;
    assert_eq!(halt.bound, 0.3);
    assert!(
        halt.tick >= 450,
        "retained for 0.5 s, so alive past tick 450: {}",
        halt.tick
    );
    // The stale lease cannot be revived; bob may now acquire without a take-over.
    let stale = safety.retain_lease(retain).await.unwrap_err();
    assert_eq!(stale.code(), Code::FailedPrecondition);
    let b = safety
        .acquire_lease(acquire("bob", 5.0, false))
        .await
        .unwrap()
        .into_inner();
    assert!(b.taken_over_from.is_empty());
    // The rig stays latched by the lost lease until a reset.
    let mut request = realtime(&id, 20.0, 60.0);
    request.lease_id = b.lease_id.clone();
    assert_eq!(
        start(&ch, request.clone()).await.unwrap_err().code(),
        Code::FailedPrecondition
    );
    grpc::reset_rig(&ch, "sim0", "bob").await.unwrap();
    // Bob's run; carol takes the lease over: bob's run halts LEASE_REVOKED, recorded.
    let run = start(&ch, request).await.unwrap();
    follow_until_tick(&ch, &run.id, 100).await;
    let c = safety
        .acquire_lease(acquire("carol", 5.0, true))
        .await
        .unwrap()
        .into_inner();
    assert_eq!(c.taken_over_from, "bob");
    let ended = wait(&ch, &run.id).await;
    assert_safe_halt(&ch, &ended, Reason::LeaseRevoked, Rule::LeaseRevoked).await;
    let stop_with_old = grpc::stop_run(&ch, &run.id, &b.lease_id).await;
    // The run has ended, so there is nothing to refuse; a new start with bob's lease is.
    assert!(stop_with_old.is_ok());
    let mut request = realtime(&id, 1.0, 60.0);
    request.lease_id = b.lease_id.clone();
    let old = start(&ch, request).await.unwrap_err();
    assert_eq!(old.code(), Code::FailedPrecondition);
    let rig = grpc::get_rig(&ch, "sim0").await.unwrap();
    assert_eq!(rig.lease.unwrap().holder, "carol");
}

#[tokio::test]
async fn a_hold_policy_holds_the_position_at_the_halt_then_ends() {
    let (_daemon, ch, id) = daemon_with_controller("hold", "held").await;
    let rig = grpc::get_rig(&ch, "held").await.unwrap();
    assert_eq!((rig.safe_state.as_str(), rig.hold_s), ("hold", 0.5));
    let run = start(&ch, realtime(&id, 20.0, 60.0)).await.unwrap();
    follow_until_tick(&ch, &run.id, 300).await;
    grpc::e_stop(&ch, "held", "test").await.unwrap();
    let ended = wait(&ch, &run.id).await;
    assert_eq!(ended.end_reason, Reason::Estop as i32);
    let halt = ended.halt.clone().unwrap();
    assert!(halt.tick - halt.trigger_tick <= 1, "{halt:?}");
    let samples = recording(&ch, &run.id).await;
    assert_eq!(samples.len() as u64, ended.ticks_done);
    let at_halt = samples.iter().position(|s| s.tick == halt.tick).unwrap();
    let held = &samples[at_halt + 1..];
    // 0.5 s of hold at L = 9.999e-4 s.
    assert_eq!(held.len(), 500, "hold ticks");
    let q_hold = samples[at_halt].q_m.clone();
    let mut max_drift: f64 = 0.0;
    for s in held {
        assert_eq!(s.q_d_m, q_hold, "the hold's reference is the halt position");
        let drift = s
            .q_m
            .iter()
            .zip(&q_hold)
            .map(|(q, h)| (q - h).abs())
            .fold(0.0, f64::max);
        max_drift = max_drift.max(drift);
    }
    // A PD hold against Coulomb friction stops within the friction band, 5 N / kp =
    // 2.5 mm at the default kp = 2000 N/m; twice that bounds the drift.
    assert!(
        max_drift < 5e-3,
        "drifted up to {max_drift} m during the hold"
    );
    // At the end it is still: the last 50 ticks move less than 0.01 mm.
    let tail = &held[held.len() - 50..];
    for j in 0..2 {
        let span = tail.iter().map(|s| s.q_m[j]).fold(f64::MIN, f64::max)
            - tail.iter().map(|s| s.q_m[j]).fold(f64::MAX, f64::min);
        assert!(
            span < 1e-5,
            "joint {j} still moving: {span} m over 50 ticks"
        );
    }
    assert_latched_until_reset(&ch, "held", &id, pb::RigState::Estopped).await;
}
