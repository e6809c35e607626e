//! The setpoint path's rules: the gate (each refusal named, nothing changed), the
//! stream's bound, and the reference's playback, starvation and end.

use ckcm_plant_sim::{Interpolation, Kinematics, LegLimits, StreamedSpec, Vec2, WorkspaceRule};

use super::*;
use crate::SafetyLimits;
use crate::reference::{Reference, ReferenceStatus};

const PERIOD: f64 = 1e-3;

fn kinematics() -> Kinematics {
    Kinematics::new(0.74, LegLimits::default())
}

fn rig_limits() -> SafetyLimits {
    SafetyLimits {
        leg_min_m: 0.3,
        leg_max_m: 0.9,
        velocity_max_m_s: 0.5,
        workspace_m: [0.1, 0.6, -0.7, -0.2],
        condition_number_max: 50.0,
        tracking_error_max_m: f64::INFINITY,
        surface_max: f64::INFINITY,
        acceleration_max_m_s2: 20.0,
    }
}

fn spec() -> StreamedSpec {
    StreamedSpec {
        start_m: [0.37, -0.45],
        ..StreamedSpec::default()
    }
}

fn gate() -> SetpointGate {
    SetpointGate::new(&spec(), rig_limits(), kinematics(), PERIOD)
}

#[test]
fn each_gate_rule_is_refused_with_its_field_and_numbers_and_changes_nothing() {
    let mut g = gate();
    g.check(&Setpoint::at(0.01, [0.3701, -0.45])).unwrap();
    let refused = |g: &mut SetpointGate, p: Setpoint| {
        let before = g.clone();
        let refusal = g.check(&p).unwrap_err();
        assert_eq!(g.accepted(), before.accepted(), "a refusal changes nothing");
        refusal
    };
    let r = refused(&mut g, Setpoint::at(f64::NAN, [0.37, -0.45]));
    assert_eq!((r.field.as_str(), r.rule), ("t_s", SetpointRule::NonFinite));
    let r = refused(&mut g, Setpoint::at(0.02, [0.37, f64::INFINITY]));
    assert_eq!(
        (r.field.as_str(), r.rule),
        ("position_m[1]", SetpointRule::NonFinite)
    );
    let r = refused(
        &mut g,
        Setpoint {
            velocity_m_s: Some([f64::NAN, 0.0]),
            ..Setpoint::at(0.02, [0.37, -0.45])
        },
    );
    assert_eq!(r.field, "velocity_m_s[0]");
    // Time: equal to the last accepted is refused, as is earlier.
    let r = refused(&mut g, Setpoint::at(0.01, [0.3702, -0.45]));
    assert_eq!(
        (r.field.as_str(), r.rule, r.value, r.bound),
        ("t_s", SetpointRule::TimeNotIncreasing, 0.01, 0.01)
    );
    assert_eq!(
        r.to_string(),
        "t_s: setpoint times must strictly increase (the start point is at 0 s) (value 0.01, bound 0.01)"
    );
    let r = refused(&mut g, Setpoint::at(0.005, [0.3702, -0.45]));
    assert_eq!(r.rule, SetpointRule::TimeNotIncreasing);
    // Late: not after the next tick's playback time (the last one's + 1 ms).
    let r = g
        .check_at(&Setpoint::at(0.02, [0.3702, -0.45]), 0.03)
        .unwrap_err();
    assert_eq!((r.rule, r.value), (SetpointRule::Late, 0.02));
    assert!((r.bound - 0.031).abs() < 1e-15, "{r}");
    let r = g
        .check_at(&Setpoint::at(0.02, [0.3702, -0.45]), 0.0195)
        .unwrap_err();
    assert_eq!(r.rule, SetpointRule::Late);
    assert!(
        g.check_at(&Setpoint::at(0.02, [0.3702, -0.45]), 0.0185)
            .is_ok()
    );
    // The rig's box: x above 0.6.
    let r = refused(&mut g, Setpoint::at(1.0, [0.65, -0.45]));
    assert_eq!(
        (r.field.as_str(), r.rule, r.value, r.bound),
        ("position_m[0]", SetpointRule::Workspace, 0.65, 0.6)
    );
    // Unreachable by the mechanism (inside an unlimited box): above the base.
    let mut open = SetpointGate::new(&spec(), SafetyLimits::unlimited(), kinematics(), PERIOD);
    let r = open.check(&Setpoint::at(1.0, [0.37, 0.05])).unwrap_err();
    assert_eq!(
        (r.field.as_str(), r.rule),
        (
            "position_m",
            SetpointRule::Unreachable(WorkspaceRule::BelowBase)
        )
    );
    let r = open.check(&Setpoint::at(1.0, [0.37, -1.2])).unwrap_err();
    assert_eq!(r.rule, SetpointRule::Unreachable(WorkspaceRule::LegLimits));
    assert!(r.value > 1.0 && r.bound == 1.0, "{r}");
    // The rig's leg travel [0.3, 0.9]: a point inside the box with a leg of 0.28 m.
    let mut legs = SetpointGate::new(
        &StreamedSpec {
            start_m: [0.2, -0.3],
            ..spec()
        },
        SafetyLimits {
            workspace_m: [0.0, 0.8, -0.9, -0.1],
            condition_number_max: f64::INFINITY,
            ..rig_limits()
        },
        kinematics(),
        PERIOD,
    );
    let r = legs.check(&Setpoint::at(10.0, [0.2, -0.2])).unwrap_err();
    assert_eq!((r.rule, r.bound), (SetpointRule::LegLength, 0.3));
    assert!((r.value - 0.2f64.hypot(0.2)).abs() < 1e-15);
    // Leg speed by finite difference: 1 cm in 10 ms is 1 m/s along the legs' mix.
    let r = refused(&mut g, Setpoint::at(0.02, [0.3801, -0.45]));
    assert_eq!(
        (r.field.as_str(), r.rule, r.bound),
        ("position_m", SetpointRule::JointSpeed, 0.5)
    );
    // …and from a given velocity (here too fast although the position barely moves).
    let r = refused(
        &mut g,
        Setpoint {
            velocity_m_s: Some([0.0, -0.9]),
            ..Setpoint::at(0.02, [0.3702, -0.45])
        },
    );
    assert_eq!(
        (r.field.as_str(), r.rule),
        ("velocity_m_s", SetpointRule::JointSpeed)
    );
    // Acceleration from a given one, then by differences from the last point.
    let r = refused(
        &mut g,
        Setpoint {
            velocity_m_s: Some([0.0, 0.0]),
            acceleration_m_s2: Some([0.0, 30.0]),
            ..Setpoint::at(0.02, [0.3702, -0.45])
        },
    );
    assert_eq!(
        (r.field.as_str(), r.rule, r.bound),
        ("acceleration_m_s2", SetpointRule::JointAcceleration, 20.0)
    );
    let r = refused(&mut g, Setpoint::at(0.011, [0.3704, -0.45]));
    assert_eq!(
        (r.field.as_str(), r.rule),
        ("position_m", SetpointRule::JointAcceleration)
    );
    // Nothing changed: the next point is still judged from the last accepted one.
    g.check(&Setpoint::at(0.02, [0.3702, -0.45])).unwrap();
    assert_eq!(g.accepted(), 2);
    assert_eq!(
        r.at("points[3]").to_string(),
        format!(
            "points[3].position_m: leg acceleration |q̈| above limits.acceleration_max_m_s2 (value {}, bound 20)",
            r.value
        )
    );
}

#[test]
fn a_point_near_a_singularity_is_refused() {
    let mut g = SetpointGate::new(
        &StreamedSpec {
            start_m: [0.37, -0.05],
            ..spec()
        },
        SafetyLimits {
            workspace_m: [
                f64::NEG_INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::INFINITY,
            ],
            leg_min_m: 0.0,
            ..rig_limits()
        },
        kinematics(),
        PERIOD,
    );
    let r = g.check(&Setpoint::at(1.0, [0.37, -0.004])).unwrap_err();
    assert_eq!(r.rule, SetpointRule::Singularity);
    assert!(r.value > 50.0);
}

#[test]
fn the_stream_holds_its_bound_and_a_submit_refused_changes_nothing() {
    let (sender, feed) = setpoint_stream(3);
    assert_eq!(sender.capacity(), 3);
    let mut g = SetpointGate::new(&spec(), SafetyLimits::unlimited(), kinematics(), PERIOD);
    for k in 1..=3 {
        sender
            .submit(&mut g, &Setpoint::at(f64::from(k) * 0.01, [0.37, -0.45]))
            .unwrap();
    }
    assert_eq!(sender.depth(), 3);
    let fourth = Setpoint::at(0.06, [0.37, -0.45]);
    assert_eq!(
        sender.submit(&mut g, &fourth),
        Err(SubmitError::Full(BufferFull { capacity: 3 }))
    );
    assert_eq!(g.accepted(), 3, "the gate did not move on");
    assert_eq!(
        sender.submit(&mut g, &Setpoint::at(0.02, [0.37, -0.45])),
        Err(SubmitError::Refused(SetpointRefusal {
            field: "t_s".into(),
            rule: SetpointRule::TimeNotIncreasing,
            value: 0.02,
            bound: 0.03,
        }))
    );
    // The loop takes them in and plays past them: two stay for the interpolation.
    let mut r = StreamedReference::new(spec(), kinematics(), 0.01, feed);
    let log = r.log();
    r.advance(0, 0.0);
    assert_eq!(log.len(), 3);
    assert_eq!(sender.depth(), 3);
    r.advance(6, 0.06);
    assert_eq!(
        sender.depth(),
        2,
        "τ = 0.04: the start and the first point dropped"
    );
    sender.submit(&mut g, &fourth).unwrap();
    sender.close();
    assert_eq!(
        sender.submit(&mut g, &Setpoint::at(0.07, [0.37, -0.45])),
        Err(SubmitError::Closed)
    );
    assert!(setpoint_memory_bytes(DEFAULT_SETPOINT_CAPACITY) < 2 << 20);
}

/// A reference at 1 kHz, lookahead 20 ms, max gap 50 ms, fed the points given.
fn fed(points: &[Setpoint], interpolation: Interpolation) -> (StreamedReference, SetpointSender) {
    let (sender, feed) = setpoint_stream(64);
    for p in points {
        sender.push(*p).unwrap();
    }
    let spec = StreamedSpec {
        max_gap_s: 0.05,
        interpolation,
        ..spec()
    };
    (
        StreamedReference::new(spec, kinematics(), PERIOD, feed),
        sender,
    )
}

fn line(n: u32) -> Vec<Setpoint> {
    (1..=n)
        .map(|k| Setpoint::at(f64::from(k) * 0.01, [0.37 + 0.001 * f64::from(k), -0.45]))
        .collect()
}

#[test]
fn the_playback_is_lookahead_behind_and_continuous_at_the_knots() {
    let points = line(10);
    for interpolation in [Interpolation::Cubic, Interpolation::Linear] {
        let (mut r, _sender) = fed(&points, interpolation);
        let mut last: Option<Vec2> = None;
        for k in 0..100u64 {
            let t = k as f64 * PERIOD;
            assert_eq!(r.advance(k, t), ReferenceStatus::Going);
            let d = r.desired(t);
            // Before τ = 0 the start is held.
            if t < 0.02 {
                assert_eq!(d.task, Vec2::new(0.37, -0.45));
                assert_eq!(d.joint.q_dot, Vec2::zeros());
            }
            if let Some(p) = last {
                assert!(
                    (d.task - p).norm() < 2e-4,
                    "{interpolation:?} jumps at tick {k}"
                );
            }
            last = Some(d.task);
        }
    }
    // Between ticks, on the buffer as the tick at t = 0.07 (τ = 0.05) left it.
    for interpolation in [Interpolation::Cubic, Interpolation::Linear] {
        let (mut r, _sender) = fed(&points, interpolation);
        for k in 0..=70u64 {
            r.advance(k, k as f64 * PERIOD);
        }
        // At a knot the path is the point; on both sides of it, the same position.
        let at_knot = r.desired(0.07);
        assert!((at_knot.task - Vec2::new(0.375, -0.45)).norm() < 1e-15);
        let (a, b) = (r.desired(0.07 - 1e-9), r.desired(0.07 + 1e-9));
        assert!((a.task - b.task).norm() < 1e-9);
        // Linear: the chord's speed between knots; cubic: the same on a straight line
        // at constant speed (the Catmull-Rom tangents are the chord).
        let mid = r.desired(0.0751);
        assert!(
            (mid.task.x - (0.375 + 0.1 * 0.0051)).abs() < 1e-12,
            "{interpolation:?}"
        );
        assert!((mid.task.y + 0.45).abs() < 1e-15);
        let joint = kinematics().joint_state(&ckcm_plant_sim::CartesianState {
            p: mid.task,
            v: Vec2::new(0.1, 0.0),
            a: Vec2::zeros(),
        });
        assert!(
            (mid.joint.q_dot - joint.q_dot).norm() < 1e-9,
            "{interpolation:?}"
        );
    }
}

#[test]
fn a_dry_buffer_starves_at_max_gap_plus_one_tick_and_the_depth_and_age_are_reported() {
    let (mut r, _sender) = fed(&line(10), Interpolation::Cubic);
    // Newest point at 0.10 s: dry once τ = t − 0.02 > 0.10, starved once the gap
    // τ − 0.10 exceeds 0.05, i.e. at the first tick with t > 0.17.
    let mut starved = None;
    for k in 0..400u64 {
        let t = k as f64 * PERIOD;
        match r.advance(k, t) {
            ReferenceStatus::Going => {}
            ReferenceStatus::Starved { gap_s, bound_s } => {
                starved = Some((k, gap_s, bound_s));
                break;
            }
            ReferenceStatus::Last => panic!("the stream is open"),
        }
        if k == 50 {
            let info = r.setpoint_tick().unwrap();
            // τ = 0.03: the points at 0.04 … 0.10 are ahead.
            assert_eq!(info.depth, 7);
            assert!((info.newest_age_s - (0.05 - 0.10)).abs() < 1e-15);
        }
        if k == 150 {
            // Dry: the newest point held, at rest.
            let d = r.desired(t);
            assert_eq!(d.task, Vec2::new(0.38, -0.45));
            assert_eq!(d.joint.q_dot, Vec2::zeros());
        }
    }
    let (k, gap_s, bound_s) = starved.expect("starved");
    // The first tick whose gap, computed as the loop computes it, exceeds 0.05 s: t =
    // 0.170 s in exact arithmetic gives 0.05 itself, in doubles a hair more.
    let gap = |k: u64| k as f64 * PERIOD - 0.02 - 0.10;
    let first = (0..400u64).find(|&k| gap(k) > 0.05).unwrap();
    assert_eq!(k, first);
    assert!((170..=171).contains(&k), "{k}");
    assert!(gap_s > 0.05 && gap_s <= 0.05 + PERIOD + 1e-12, "{gap_s}");
    assert_eq!(bound_s, 0.05);
}

#[test]
fn without_any_point_the_first_point_timeout_applies() {
    let (sender, feed) = setpoint_stream(8);
    let spec = StreamedSpec {
        first_point_timeout_s: 0.5,
        ..spec()
    };
    let mut r = StreamedReference::new(spec, kinematics(), PERIOD, feed);
    let k = (0..2000u64)
        .find(|&k| {
            matches!(
                r.advance(k, k as f64 * PERIOD),
                ReferenceStatus::Starved { .. }
            )
        })
        .unwrap();
    assert_eq!(k, 521, "τ = t − 0.02 > 0.5");
    drop(sender);
}

#[test]
fn a_closed_stream_ends_at_its_last_point_and_logs_the_close() {
    let (mut r, sender) = fed(&line(5), Interpolation::Cubic);
    let log = r.log();
    assert!(r.ready(40), "τ(40) = 0.02 is covered");
    assert!(
        !r.ready(71),
        "τ(71) = 0.051 is past the newest point and the stream is open"
    );
    sender.close();
    assert!(r.ready(71));
    let last = (0..200u64)
        .find(|&k| r.advance(k, k as f64 * PERIOD) == ReferenceStatus::Last)
        .unwrap();
    assert_eq!(last, 70, "τ = 0.05 reaches the last point");
    let events: Vec<_> = std::iter::from_fn(|| log.pop()).collect();
    assert_eq!(events.len(), 6);
    assert!(
        events[..5]
            .iter()
            .all(|e| matches!(e, SetpointEvent::Accepted(a) if a.tick == 0))
    );
    assert_eq!(events[5], SetpointEvent::Closed { tick: 0 });
    assert!(r.is_closed());
}

#[test]
fn a_full_log_keeps_points_in_the_feed_and_loses_none() {
    let (sender, feed) = setpoint_stream(4);
    let mut r = StreamedReference::new(spec(), kinematics(), PERIOD, feed);
    let log = r.log();
    for p in line(4) {
        sender.push(p).unwrap();
    }
    // The log (4 + 1 slots, one kept for the close) takes all four.
    r.advance(0, 0.0);
    assert_eq!(log.len(), 4);
    // The recorder is behind: the loop consumes points but the log is full, so new ones
    // wait in the feed…
    for k in 1..=60u64 {
        r.advance(k, k as f64 * PERIOD);
    }
    sender.push(Setpoint::at(0.05, [0.375, -0.45])).unwrap();
    r.advance(61, 0.061);
    assert_eq!(log.len(), 4);
    assert_eq!(r.setpoint_tick().unwrap().depth, 0, "not taken in yet");
    // …and enter, with their own tick, once it drains.
    while log.pop().is_some() {}
    r.advance(62, 0.062);
    assert_eq!(
        log.pop(),
        Some(SetpointEvent::Accepted(AcceptedSetpoint {
            tick: 62,
            point: Setpoint::at(0.05, [0.375, -0.45]),
        }))
    );
}

#[test]
fn setpoints_and_their_log_round_trip_through_json_with_non_finite_values() {
    let event = SetpointEvent::Accepted(AcceptedSetpoint {
        tick: 7,
        point: Setpoint {
            t_s: 0.25,
            position_m: [0.1 + 0.2, -0.45],
            velocity_m_s: Some([f64::INFINITY, f64::NEG_INFINITY]),
            acceleration_m_s2: Some([f64::NAN, 1.0 / 3.0]),
        },
    });
    let text = serde_json::to_string(&event).unwrap();
    assert_eq!(
        text,
        r#"{"kind":"accepted","tick":7,"t_s":0.25,"position_m":[0.30000000000000004,-0.45],"velocity_m_s":["inf","-inf"],"acceleration_m_s2":["nan",0.3333333333333333]}"#
    );
    let back: SetpointEvent = serde_json::from_str(&text).unwrap();
    let SetpointEvent::Accepted(a) = back else {
        panic!("{back:?}")
    };
    assert_eq!(a.point.position_m[0].to_bits(), (0.1f64 + 0.2).to_bits());
    assert_eq!(
        a.point.velocity_m_s,
        Some([f64::INFINITY, f64::NEG_INFINITY])
    );
    assert!(a.point.acceleration_m_s2.unwrap()[0].is_nan());
    let closed: SetpointEvent = serde_json::from_str(r#"{"kind":"closed","tick":9}"#).unwrap();
    assert_eq!(closed, SetpointEvent::Closed { tick: 9 });
    let bare: Setpoint = serde_json::from_str(r#"{"t_s":1,"position_m":[0.3,-0.4]}"#).unwrap();
    assert_eq!(bare, Setpoint::at(1.0, [0.3, -0.4]));
}
