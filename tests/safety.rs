//! Every fault path of a REALTIME run on a simulated rig, through the real `ckcmd`: an
//! injected fault (e-stop, lost heartbeat, lost and taken-over lease, a plant driven to
//! diverge, a non-finite sensor value, a velocity limit, SIGTERM), then from the run's
//! own recording: the safe state (zero force) within one tick of the trigger, the
//! recorded reason and values, the recording complete, and no new run without a reset.

#[path = "support/ckcmd.rs"]
mod ckcmd;

use ckcm_proto::v1 as pb;
use ckcmd::{Ckcmd, scratch_dir};
use pb::controller_service_client::ControllerServiceClient;
use pb::recording_service_client::RecordingServiceClient;
use pb::rig_service_client::RigServiceClient;
use pb::run_service_client::RunServiceClient;
use pb::safety_service_client::SafetyServiceClient;
use pb::telemetry_service_client::TelemetryServiceClient;
use tonic::Code;
use tonic::transport::Channel;

/// sim0 with the default limits; `tight` trips on |e| > 2 mm and `slow` on |q̇| > 0.2 m/s,
/// both with 30 N actuators (the paper's run needs at most 26 N), so a larger disturbance
/// cannot be rejected and the plant is driven away.
const CONFIG: &str = r#"
[server]
max_ticks = 1000000
# Normal scheduling: nine daemons run side by side here, and SCHED_FIFO run threads
# would starve the test's own heartbeats on a 2-core machine.
realtime_priority = 0

[rigs.sim0]
kind = "simulated"

[rigs.tight]
kind = "simulated"
force_limit_n = [30.0, 30.0]
[rigs.tight.limits]
tracking_error_max_m = 0.002

[rigs.held]
kind = "simulated"
[rigs.held.safe_state]
policy = "hold"
hold_s = 0.5

[rigs.slow]
kind = "simulated"
force_limit_n = [30.0, 30.0]
[rigs.slow.limits]
velocity_max_m_s = 0.2
"#;

async fn daemon(name: &str) -> Ckcmd {
    let dir = scratch_dir(&format!("{name}-config"));
    let path = dir.join("ckcmd.toml");
    std::fs::write(&path, CONFIG).unwrap();
    Ckcmd::start(name, &["--config", path.to_str().unwrap()]).await
}

async fn controller(ch: &Channel, rig: &str) -> String {
    ControllerServiceClient::new(ch.clone())
        .create_controller(pb::CreateControllerRequest {
            rig_id: rig.into(),
            source: Some(pb::create_controller_request::Source::Preset(
                pb::Law::SynTdeNftsmc.into(),
            )),
            preset_switching: None,
        })
        .await
        .unwrap()
        .into_inner()
        .id
}

fn realtime(controller_id: &str, duration_s: f64, heartbeat_window_s: f64) -> pb::StartRunRequest {
    pb::StartRunRequest {
        controller_id: controller_id.into(),
        trajectory: Some(pb::Trajectory {
            kind: Some(pb::trajectory::Kind::Paper(pb::trajectory::Paper {})),
        }),
        duration_s,
        clock: pb::Clock::Realtime.into(),
        heartbeat_window_s,
        ..Default::default()
    }
}

async fn start(ch: &Channel, request: pb::StartRunRequest) -> Result<pb::Run, tonic::Status> {
    RunServiceClient::new(ch.clone())
        .start_run(request)
        .await
        .map(|r| r.into_inner())
}

/// Reads the run's live telemetry until it has reached `tick` (readiness by data, not time).
async fn wait_for_tick(ch: &Channel, run_id: &str, tick: u64) {
    let mut stream = TelemetryServiceClient::new(ch.clone())
        .subscribe(pb::SubscribeRequest {
            run_id: run_id.into(),
            decimation: 10,
            fields: vec![],
            from_start: false,
        })
        .await
        .unwrap()
        .into_inner();
    while let Some(m) = stream.message().await.unwrap() {
        match m.message {
            Some(pb::telemetry_message::Message::Batch(b))
                if b.samples.last().is_some_and(|s| s.tick >= tick) =>
            {
                return;
            }
            Some(pb::telemetry_message::Message::End(_)) => {
                panic!("{run_id} ended before tick {tick}")
            }
            _ => {}
        }
    }
}

/// A 5 s REALTIME run of `controller_id` with a step disturbance `force_n` from
/// `from_s`, waited for until it ends.
async fn run_pushed(ch: &Channel, controller_id: &str, force_n: [f64; 2], from_s: f64) -> pb::Run {
    let mut request = realtime(controller_id, 5.0, 60.0);
    request.simulation = Some(pb::SimulationOptions {
        step_force_n: force_n.to_vec(),
        step_start_s: from_s,
        ..Default::default()
    });
    let run = start(ch, request).await.unwrap();
    wait(ch, &run.id).await
}

async fn wait(ch: &Channel, run_id: &str) -> pb::Run {
    RunServiceClient::new(ch.clone())
        .wait_run(pb::WaitRunRequest {
            run_id: run_id.into(),
        })
        .await
        .unwrap()
        .into_inner()
}

async fn recording(ch: &Channel, run_id: &str) -> Vec<pb::Sample> {
    let mut stream = RecordingServiceClient::new(ch.clone())
        .read_recording(pb::ReadRecordingRequest {
            run_id: run_id.into(),
        })
        .await
        .unwrap()
        .into_inner();
    let mut samples = Vec::new();
    while let Some(b) = stream.message().await.unwrap() {
        samples.extend(b.samples);
    }
    samples
}

/// The checks every fault path shares: reason and rule recorded, the recording whole
/// (ticks 0..=halt tick, as many as the run did), the last sample at zero force, within
/// one tick of the trigger. Returns the halt record.
async fn assert_safe_halt(
    ch: &Channel,
    run: &pb::Run,
    reason: pb::EndReason,
    rule: pb::HaltRule,
) -> pb::Halt {
    assert_eq!(run.state, pb::RunState::Ended as i32);
    assert_eq!(run.end_reason, reason as i32, "{run:?}");
    let halt = run
        .halt
        .clone()
        .unwrap_or_else(|| panic!("no halt record: {run:?}"));
    assert_eq!(halt.rule, rule as i32, "{halt:?}");
    assert!(
        halt.tick >= halt.trigger_tick && halt.tick - halt.trigger_tick <= 1,
        "safe state at tick {} for a trigger at tick {}",
        halt.tick,
        halt.trigger_tick
    );
    let samples = recording(ch, &run.id).await;
    assert_eq!(samples.len() as u64, run.ticks_done, "recording complete");
    assert!(
        samples.iter().enumerate().all(|(i, s)| s.tick == i as u64),
        "contiguous ticks"
    );
    let last = samples.last().unwrap();
    assert_eq!(
        last.tick, halt.tick,
        "the last recorded tick is the safe one"
    );
    assert_eq!(last.force_n, vec![0.0, 0.0], "zero force at the safe tick");
    assert!(
        samples[..samples.len() - 1]
            .iter()
            .any(|s| s.force_n.iter().any(|f| *f != 0.0)),
        "the law was pushing before"
    );
    halt
}

/// After a latching end: the rig refuses new runs until ResetRig, then takes one.
async fn assert_latched_until_reset(
    ch: &Channel,
    rig: &str,
    controller_id: &str,
    state: pb::RigState,
) {
    let view = RigServiceClient::new(ch.clone())
        .get_rig(pb::GetRigRequest { rig_id: rig.into() })
        .await
        .unwrap()
        .into_inner();
    assert_eq!(view.state, state as i32, "{view:?}");
    let refused = start(ch, realtime(controller_id, 0.05, 60.0))
        .await
        .unwrap_err();
    assert_eq!(refused.code(), Code::FailedPrecondition);
    assert!(
        refused.message().contains("until ResetRig"),
        "{}",
        refused.message()
    );
    let reset = SafetyServiceClient::new(ch.clone())
        .reset_rig(pb::ResetRigRequest {
            rig_id: rig.into(),
            by: "test".into(),
        })
        .await
        .unwrap()
        .into_inner();
    assert_eq!(reset.state, pb::RigState::Idle as i32, "{reset:?}");
    let again = start(ch, realtime(controller_id, 0.05, 60.0))
        .await
        .unwrap();
    assert_eq!(
        wait(ch, &again.id).await.end_reason,
        pb::EndReason::Completed as i32
    );
}

#[tokio::test]
async fn estop_halts_within_one_tick_latches_and_needs_a_reset() {
    let d = daemon("estop").await;
    let ch = d.channel().await;
    let id = controller(&ch, "sim0").await;
    let run = start(&ch, realtime(&id, 20.0, 60.0)).await.unwrap();
    wait_for_tick(&ch, &run.id, 300).await;
    let reply = SafetyServiceClient::new(ch.clone())
        .e_stop(pb::EStopRequest {
            rig_id: String::new(),
            by: "alice".into(),
        })
        .await
        .unwrap()
        .into_inner();
    assert_eq!(reply.rigs.len(), 4, "an empty rig_id stops every rig");
    let sim0 = reply.rigs.iter().find(|r| r.id == "sim0").unwrap();
    assert_eq!(sim0.state, pb::RigState::Estopped as i32);
    let estop = sim0.estop.clone().unwrap();
    assert_eq!(
        (estop.by.as_str(), estop.run_id.as_str()),
        ("alice", run.id.as_str())
    );
    // EStop returns once the run has applied its safe state.
    let ended = RunServiceClient::new(ch.clone())
        .get_run(pb::GetRunRequest {
            run_id: run.id.clone(),
        })
        .await
        .unwrap()
        .into_inner();
    let halt = assert_safe_halt(&ch, &ended, pb::EndReason::Estop, pb::HaltRule::Estop).await;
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
    let d = daemon("heartbeat").await;
    let ch = d.channel().await;
    let id = controller(&ch, "sim0").await;
    let window_s = 0.2;
    let run = start(&ch, realtime(&id, 20.0, window_s)).await.unwrap();
    assert_eq!(run.heartbeat_window_s, window_s);
    // Heartbeats keep it going well past its window…
    let mut runs = RunServiceClient::new(ch.clone());
    let mut last_beat_tick = 0;
    for _ in 0..30 {
        let beat = runs
            .heartbeat(pb::HeartbeatRequest {
                run_id: run.id.clone(),
            })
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
    let halt = assert_safe_halt(
        &ch,
        &ended,
        pb::EndReason::HeartbeatLost,
        pb::HaltRule::HeartbeatLost,
    )
    .await;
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
    let late = runs
        .heartbeat(pb::HeartbeatRequest {
            run_id: run.id.clone(),
        })
        .await
        .unwrap_err();
    assert_eq!(late.code(), Code::FailedPrecondition);
    assert_latched_until_reset(&ch, "sim0", &id, pb::RigState::Faulted).await;
}

#[tokio::test]
async fn a_lease_not_retained_halts_its_run_and_a_take_over_revokes_it() {
    let d = daemon("lease").await;
    let ch = d.channel().await;
    let id = controller(&ch, "sim0").await;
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
    assert_eq!(refused.code(), Code::FailedPrecondition);
    assert!(refused.message().contains("alice"), "{}", refused.message());
    let no_lease = start(&ch, realtime(&id, 5.0, 60.0)).await.unwrap_err();
    assert_eq!(no_lease.code(), Code::FailedPrecondition);
    assert!(
        no_lease.message().contains("leased by `alice`"),
        "{}",
        no_lease.message()
    );
    // Alice's run, under her lease; she retains it a while, then stops.
    let mut request = realtime(&id, 20.0, 60.0);
    request.lease_id = a.lease_id.clone();
    let run = start(&ch, request).await.unwrap();
    assert_eq!(run.lease_id, a.lease_id);
    for _ in 0..10 {
        safety
            .retain_lease(pb::RetainLeaseRequest {
                lease_id: a.lease_id.clone(),
            })
            .await
            .unwrap();
        tokio::time::sleep(std::time::Duration::from_millis(50)).await;
    }
    let ended = wait(&ch, &run.id).await;
    let halt = assert_safe_halt(
        &ch,
        &ended,
        pb::EndReason::LeaseLost,
        pb::HaltRule::LeaseLost,
    )
    .await;
    assert_eq!(halt.bound, 0.3);
    assert!(
        halt.tick >= 450,
        "retained for 0.5 s, so alive past tick 450: {}",
        halt.tick
    );
    // The stale lease cannot be revived; bob may now acquire without a take-over.
    let stale = safety
        .retain_lease(pb::RetainLeaseRequest {
            lease_id: a.lease_id.clone(),
        })
        .await
        .unwrap_err();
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
    safety
        .reset_rig(pb::ResetRigRequest {
            rig_id: "sim0".into(),
            by: "bob".into(),
        })
        .await
        .unwrap();
    // Bob's run; carol takes the lease over: bob's run halts LEASE_REVOKED, recorded.
    let run = start(&ch, request).await.unwrap();
    wait_for_tick(&ch, &run.id, 100).await;
    let c = safety
        .acquire_lease(acquire("carol", 5.0, true))
        .await
        .unwrap()
        .into_inner();
    assert_eq!(c.taken_over_from, "bob");
    let ended = wait(&ch, &run.id).await;
    assert_safe_halt(
        &ch,
        &ended,
        pb::EndReason::LeaseRevoked,
        pb::HaltRule::LeaseRevoked,
    )
    .await;
    let stop_with_old = RunServiceClient::new(ch.clone())
        .stop_run(pb::StopRunRequest {
            run_id: run.id.clone(),
            lease_id: b.lease_id.clone(),
        })
        .await;
    // The run has ended, so there is nothing to refuse; a new start with bob's lease is.
    assert!(stop_with_old.is_ok());
    let mut request = realtime(&id, 1.0, 60.0);
    request.lease_id = b.lease_id.clone();
    let old = start(&ch, request).await.unwrap_err();
    assert_eq!(old.code(), Code::FailedPrecondition);
    let rig = RigServiceClient::new(ch.clone())
        .get_rig(pb::GetRigRequest {
            rig_id: "sim0".into(),
        })
        .await
        .unwrap()
        .into_inner();
    assert_eq!(rig.lease.unwrap().holder, "carol");
}

#[tokio::test]
async fn a_diverging_plant_trips_the_tracking_limit_at_the_first_tick_beyond_it() {
    let d = daemon("diverge").await;
    let ch = d.channel().await;
    let id = controller(&ch, "tight").await;
    // 60 N on each leg from t = 0.3 s: far more than the law rejects within 2 mm.
    let ended = run_pushed(&ch, &id, [60.0, -60.0], 0.3).await;
    let halt = assert_safe_halt(
        &ch,
        &ended,
        pb::EndReason::LimitTrip,
        pb::HaltRule::TrackingDivergence,
    )
    .await;
    assert!(
        ended.saturated_ticks.iter().all(|n| *n > 0),
        "30 N actuators against 60 N: {:?}",
        ended.saturated_ticks
    );
    assert_eq!(
        halt.tick, halt.trigger_tick,
        "a trip applies zero force at its own tick"
    );
    assert_eq!(halt.bound, 0.002);
    let samples = recording(&ch, &ended.id).await;
    let tripped = samples.last().unwrap();
    let over = |s: &pb::Sample| s.e_m.iter().any(|e| e.abs() > 0.002);
    assert!(over(tripped));
    assert!(
        !samples[..samples.len() - 1].iter().any(over),
        "no earlier tick was beyond the bound"
    );
    assert_eq!(tripped.e_m[halt.joint as usize - 1], halt.value);
    assert!(tripped.t_s >= 0.3);
    assert_latched_until_reset(&ch, "tight", &id, pb::RigState::Faulted).await;
}

#[tokio::test]
async fn a_non_finite_sensor_value_trips_at_once() {
    let d = daemon("nan").await;
    let ch = d.channel().await;
    let id = controller(&ch, "sim0").await;
    let mut request = realtime(&id, 5.0, 60.0);
    request.simulation = Some(pb::SimulationOptions {
        sensor_failure_at_s: Some(0.25),
        ..Default::default()
    });
    let run = start(&ch, request).await.unwrap();
    let ended = wait(&ch, &run.id).await;
    let halt = assert_safe_halt(
        &ch,
        &ended,
        pb::EndReason::LimitTrip,
        pb::HaltRule::NonFinite,
    )
    .await;
    assert_eq!(halt.tick, halt.trigger_tick);
    let samples = recording(&ch, &run.id).await;
    let first_nan = samples
        .iter()
        .position(|s| s.q_m.iter().any(|q| q.is_nan()))
        .unwrap();
    assert_eq!(
        first_nan,
        samples.len() - 1,
        "the first NaN tick is the safe one"
    );
    assert!(
        (samples[first_nan].t_s - 0.25).abs() < 2e-3,
        "{}",
        samples[first_nan].t_s
    );
    assert!(ended.fault.contains("not finite"), "{}", ended.fault);
    assert_latched_until_reset(&ch, "sim0", &id, pb::RigState::Faulted).await;
}

#[tokio::test]
async fn a_velocity_limit_trips_and_the_run_records_it() {
    let d = daemon("velocity").await;
    let ch = d.channel().await;
    let id = controller(&ch, "slow").await;
    // A path that itself needs more speed than the rig allows is refused up front.
    let mut fast = realtime(&id, 2.0, 60.0);
    fast.trajectory = Some(pb::Trajectory {
        kind: Some(pb::trajectory::Kind::Circle(pb::trajectory::Circle {
            center: Some(pb::Point {
                x_m: 0.3683,
                y_m: -0.4183,
            }),
            radius_m: 0.05,
            angular_velocity_rad_s: -3.0 * std::f64::consts::PI * 2.0,
            phase_rad: 0.0,
        })),
    });
    let refused = start(&ch, fast).await.unwrap_err();
    assert_eq!(refused.code(), Code::InvalidArgument);
    assert!(
        refused.message().contains("velocity_max_m_s"),
        "{}",
        refused.message()
    );
    let ended = run_pushed(&ch, &id, [200.0, 200.0], 0.2).await;
    let halt = assert_safe_halt(
        &ch,
        &ended,
        pb::EndReason::LimitTrip,
        pb::HaltRule::Velocity,
    )
    .await;
    assert_eq!(halt.bound, 0.2);
    assert!(halt.value.abs() > 0.2, "{halt:?}");
    assert!(halt.joint == 1 || halt.joint == 2);
    assert_latched_until_reset(&ch, "slow", &id, pb::RigState::Faulted).await;
}

#[tokio::test]
async fn a_hold_policy_holds_the_position_at_the_halt_then_ends() {
    let d = daemon("hold").await;
    let ch = d.channel().await;
    let id = controller(&ch, "held").await;
    let rig = RigServiceClient::new(ch.clone())
        .get_rig(pb::GetRigRequest {
            rig_id: "held".into(),
        })
        .await
        .unwrap()
        .into_inner();
    assert_eq!((rig.safe_state.as_str(), rig.hold_s), ("hold", 0.5));
    let run = start(&ch, realtime(&id, 20.0, 60.0)).await.unwrap();
    wait_for_tick(&ch, &run.id, 300).await;
    SafetyServiceClient::new(ch.clone())
        .e_stop(pb::EStopRequest {
            rig_id: "held".into(),
            by: "test".into(),
        })
        .await
        .unwrap();
    let ended = wait(&ch, &run.id).await;
    assert_eq!(ended.end_reason, pb::EndReason::Estop as i32);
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

#[tokio::test]
async fn runs_beyond_the_tick_cap_are_refused_naming_the_rule() {
    let d = daemon("max-ticks").await;
    let ch = d.channel().await;
    let id = controller(&ch, "sim0").await;
    // 1200 s at L = 9.999e-4 s is 1,200,120 ticks, beyond server.max_ticks = 1,000,000.
    let mut request = realtime(&id, 1200.0, 60.0);
    request.clock = pb::Clock::Accelerated.into();
    let refused = start(&ch, request).await.unwrap_err();
    assert_eq!(refused.code(), Code::InvalidArgument);
    assert!(
        refused.message().starts_with("duration_s: "),
        "{}",
        refused.message()
    );
    assert!(
        refused.message().contains("server.max_ticks (1000000)"),
        "{}",
        refused.message()
    );
    let runs = RunServiceClient::new(ch.clone())
        .list_runs(pb::ListRunsRequest {})
        .await
        .unwrap()
        .into_inner();
    assert!(runs.runs.is_empty(), "nothing started");
}

#[tokio::test]
async fn sigterm_applies_the_safe_state_and_nothing_restarts() {
    let mut d = daemon("sigterm").await;
    let ch = d.channel().await;
    let id = controller(&ch, "sim0").await;
    let run = start(&ch, realtime(&id, 20.0, 60.0)).await.unwrap();
    wait_for_tick(&ch, &run.id, 200).await;
    assert!(d.terminate().success(), "exit 0 on SIGTERM");
    let path = d.data_dir.join("runs").join(format!("{}.jsonl", run.id));
    let rec = ckcm_server::recorder::read(&path).unwrap();
    let end = rec.end.expect("end line written");
    assert_eq!(end.reason, ckcm_server::run::EndReason::Shutdown);
    let halt = end.halt.expect("halt recorded");
    assert!(halt.tick - halt.trigger_tick <= 1, "{halt:?}");
    let last = rec.samples.last().unwrap();
    assert_eq!(
        (last.tick, [last.force[0], last.force[1]]),
        (halt.tick, [0.0, 0.0])
    );
    assert_eq!(rec.samples.len() as u64, end.ticks);
    // A restarted daemon resumes nothing.
    let d2 = daemon("sigterm-restart").await;
    let ch2 = d2.channel().await;
    let runs = RunServiceClient::new(ch2)
        .list_runs(pb::ListRunsRequest {})
        .await
        .unwrap()
        .into_inner();
    assert!(runs.runs.is_empty());
}
