//! Limit trips (tracking divergence, a non-finite sensor value, velocity) and the
//! tick cap refused up front.

use ckcm_proto::v1 as pb;
use ckcm_testkit::grpc::{list_runs, recording, start_run as start};
use pb::{EndReason as Reason, HaltRule as Rule};
use tonic::Code;

use crate::{
    assert_latched_until_reset, assert_refused, assert_safe_halt, daemon_with_controller, realtime,
    run_pushed, run_simulated,
};

#[tokio::test]
async fn a_diverging_plant_trips_the_tracking_limit_at_the_first_tick_beyond_it() {
    let (_daemon, ch, id) = daemon_with_controller("diverge", "tight").await;
    // 60 N on each leg from t = 0.3 s: far more than the law rejects within 2 mm.
    let ended = run_pushed(&ch, &id, [60.0, -60.0], 0.3).await;
    let halt = assert_safe_halt(&ch, &ended, Reason::LimitTrip, Rule::TrackingDivergence).await;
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
    let (_daemon, ch, id) = daemon_with_controller("nan", "sim0").await;
    let failing = pb::SimulationOptions {
        sensor_failure_at_s: Some(0.25),
        ..Default::default()
    };
    let ended = run_simulated(&ch, &id, failing).await;
    let halt = assert_safe_halt(&ch, &ended, Reason::LimitTrip, Rule::NonFinite).await;
    assert_eq!(halt.tick, halt.trigger_tick);
    let samples = recording(&ch, &ended.id).await;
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
    let (_daemon, ch, id) = daemon_with_controller("velocity", "slow").await;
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
    assert_refused(&refused, Code::InvalidArgument, "velocity_max_m_s");
    let ended = run_pushed(&ch, &id, [200.0, 200.0], 0.2).await;
    let halt = assert_safe_halt(&ch, &ended, Reason::LimitTrip, Rule::Velocity).await;
    assert_eq!(halt.bound, 0.2);
    assert!(halt.value.abs() > 0.2, "{halt:?}");
    assert!(halt.joint == 1 || halt.joint == 2);
    assert_latched_until_reset(&ch, "slow", &id, pb::RigState::Faulted).await;
}

#[tokio::test]
async fn runs_beyond_the_tick_cap_are_refused_naming_the_rule() {
    let (_daemon, ch, id) = daemon_with_controller("max-ticks", "sim0").await;
    // 1200 s at L = 9.999e-4 s is 1,200,120 ticks, beyond server.max_ticks = 1,000,000.
    let mut request = realtime(&id, 1200.0, 60.0);
    request.clock = pb::Clock::Accelerated.into();
    let refused = start(&ch, request).await.unwrap_err();
    assert_refused(
        &refused,
        Code::InvalidArgument,
        "server.max_ticks (1000000)",
    );
    let message = refused.message();
    assert!(message.starts_with("duration_s: "), "{message}");
    assert!(list_runs(&ch).await.is_empty(), "nothing started");
}
