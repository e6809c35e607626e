//! A streamed-setpoint run through the whole engine: a figure-eight streamed at 100 Hz
//! tracks as well as the same points run as built-in waypoints, a buffer that runs dry
//! halts SETPOINTS_STARVED in the safe state at the tick the rule says, and a closed
//! stream ends the run at its last point.

use std::f64::consts::PI;

use ckcm_control::LawKind;
use ckcm_engine::reproduction::{PaperOptions, paper_controller};
use ckcm_engine::setpoints::{Interpolation, SetpointGate};
use ckcm_engine::{
    EngineState, HaltRule, RunRecipe, SafeState, SafetyLimits, Setpoint, SetpointSender,
    SimulatedStreamedEngine, StreamedSpec, setpoint_stream,
};
use ckcm_plant_sim::trajectory::Waypoint;
use ckcm_plant_sim::{Kinematics, SimConfig, TrajectorySpec};

const CENTER: [f64; 2] = [0.37, -0.45];

/// The figure-eight (a 1:2 Lissajous curve, 5 s a loop) at `t_s`.
fn figure_eight(t_s: f64) -> [f64; 2] {
    let w = 2.0 * PI / 5.0;
    [
        CENTER[0] + 0.04 * (w * t_s).sin(),
        CENTER[1] + 0.02 * (2.0 * w * t_s).sin(),
    ]
}

/// Its points at 100 Hz from 10 ms to `duration_s`.
fn points(duration_s: f64) -> Vec<Setpoint> {
    (1..=(duration_s * 100.0).round() as u32)
        .map(|k| {
            let t_s = f64::from(k) * 0.01;
            Setpoint::at(t_s, figure_eight(t_s))
        })
        .collect()
}

/// A rig's limits the figure-eight keeps well inside.
fn rig_limits() -> SafetyLimits {
    SafetyLimits {
        leg_min_m: 0.26,
        leg_max_m: 1.0,
        velocity_max_m_s: 0.5,
        workspace_m: [0.2, 0.55, -0.6, -0.3],
        condition_number_max: 50.0,
        tracking_error_max_m: 0.02,
        surface_max: f64::INFINITY,
        acceleration_max_m_s2: 50.0,
    }
}

fn recipe(trajectory: TrajectorySpec, duration_s: f64) -> RunRecipe {
    let options = PaperOptions {
        duration_s,
        ..PaperOptions::default()
    };
    RunRecipe {
        controller: paper_controller(LawKind::SynTdeNftsmc, &options),
        plant: SimConfig {
            substeps: options.substeps,
            ..SimConfig::default()
        },
        trajectory,
        duration_s,
        force_limit_n: None,
        safety: rig_limits(),
        safe_state: SafeState::ZeroForce,
    }
}

fn streamed(
    spec: StreamedSpec,
    duration_s: f64,
) -> (SimulatedStreamedEngine, SetpointSender, RunRecipe) {
    let recipe = recipe(TrajectorySpec::Streamed(spec), duration_s);
    let (sender, feed) = setpoint_stream(4096);
    let engine = recipe.streamed_engine(feed).unwrap();
    (engine, sender, recipe)
}

fn spec() -> StreamedSpec {
    StreamedSpec {
        start_m: CENTER,
        ..StreamedSpec::default()
    }
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

#[test]
fn a_figure_eight_streamed_at_100_hz_tracks_like_the_same_points_as_waypoints() {
    let duration_s = 20.0;
    let points = points(duration_s);
    // Every point passes the rig's gate, as the API would check it.
    let (mut engine, sender, recipe) = streamed(spec(), duration_s + 0.1);
    let mut gate = SetpointGate::new(
        &spec(),
        recipe.safety,
        Kinematics::new(recipe.plant.model.d_m, recipe.plant.legs),
        recipe.period_s(),
    )
    .with_clock(sender.playback_clock());
    for p in &points {
        sender.submit(&mut gate, p).unwrap();
    }
    sender.close();
    let mut streamed_samples = Vec::new();
    let end = engine.run_to_end(|s| streamed_samples.push(*s));
    assert_eq!(end, EngineState::Finished);
    // It ends at the last point: τ = t − 0.02 reaches 20 s.
    let last = streamed_samples.last().unwrap();
    assert!((last.t_s - 20.02).abs() < 1.5e-3, "ended at {}", last.t_s);
    assert!(engine.tick() < engine.total_ticks());
    let streamed_aate = mean(&engine.metrics().summary().aate_mm);

    let mut waypoints = vec![Waypoint {
        time_s: 0.0,
        position_m: CENTER,
    }];
    waypoints.extend(points.iter().map(|p| Waypoint {
        time_s: p.t_s,
        position_m: p.position_m,
    }));
    let mut built_in = recipe_waypoints(waypoints, duration_s);
    assert_eq!(built_in.run_to_end(|_| {}), EngineState::Finished);
    let built_in_aate = mean(&built_in.metrics().summary().aate_mm);
    println!("AATE streamed {streamed_aate:.6} mm, built-in waypoints {built_in_aate:.6} mm");
    assert!(streamed_aate.is_finite() && streamed_aate > 0.0);
    assert!(
        streamed_aate <= 1.5 * built_in_aate,
        "streamed {streamed_aate} mm against waypoints {built_in_aate} mm"
    );
    // The playback is the figure-eight itself 20 ms late, at every knot.
    for s in streamed_samples
        .iter()
        .filter(|s| s.tick % 500 == 0 && s.t_s > 0.05)
    {
        let tau = s.t_s - 0.02;
        let want = figure_eight(tau);
        let err = ((s.x_d[0] - want[0]).powi(2) + (s.x_d[1] - want[1]).powi(2)).sqrt();
        assert!(err < 2e-6, "x_d at t = {} is {err} m off the curve", s.t_s);
        let buffer = s.setpoints.unwrap();
        assert!(buffer.newest_age_s < 0.0, "points were streamed ahead");
    }
}

fn recipe_waypoints(points: Vec<Waypoint>, duration_s: f64) -> ckcm_engine::SimulatedEngine {
    recipe(TrajectorySpec::Waypoints { points }, duration_s)
        .engine()
        .unwrap()
}

#[test]
fn a_stream_that_stops_halts_setpoints_starved_in_the_safe_state() {
    let spec = StreamedSpec {
        max_gap_s: 0.05,
        interpolation: Interpolation::Linear,
        ..spec()
    };
    let (mut engine, sender, _) = streamed(spec, 5.0);
    for p in points(0.5) {
        sender.push(p).unwrap();
    }
    let mut samples = Vec::new();
    let end = engine.run_to_end(|s| samples.push(*s));
    let EngineState::Halted(halt) = end else {
        panic!("expected the starvation halt, got {end:?}")
    };
    assert_eq!(halt.rule, HaltRule::SetpointsStarved);
    let period = engine.period_s();
    // The gap is τ − 0.5 with τ = k L − 0.02: the first tick past 0.05 s.
    let first = (0..10_000u64)
        .find(|&k| k as f64 * period - 0.02 - 0.5 > 0.05)
        .unwrap();
    assert_eq!(halt.tick, first);
    assert!(
        halt.value > 0.05 && halt.value <= 0.05 + period,
        "{}",
        halt.value
    );
    assert_eq!(halt.bound, 0.05);
    let last = samples.last().unwrap();
    assert_eq!(last.tick, halt.tick);
    assert_eq!(
        last.force.as_slice(),
        [0.0, 0.0],
        "the halt tick applies zero force"
    );
    assert!(engine.step().is_none());
    // Not starved earlier: within max_gap_s + one tick of going dry.
    let dry_from = samples.iter().find(|s| s.t_s - 0.02 > 0.5).unwrap().t_s;
    assert!(last.t_s - dry_from <= 0.05 + period + 1e-12);
}

#[test]
fn a_closed_stream_finishes_at_its_last_point_and_duration_stays_a_bound() {
    let (mut engine, sender, _) = streamed(spec(), 5.0);
    for p in points(1.0) {
        sender.push(p).unwrap();
    }
    sender.close();
    let mut ticks = 0;
    assert_eq!(engine.run_to_end(|_| ticks += 1), EngineState::Finished);
    let period = engine.period_s();
    let last = (0..10_000u64)
        .find(|&k| k as f64 * period - 0.02 >= 1.0)
        .unwrap();
    assert_eq!(ticks, last + 1);
    // An open stream that keeps ahead runs to its duration.
    let (mut engine, sender, _) = streamed(spec(), 0.5);
    for p in points(1.0) {
        sender.push(p).unwrap();
    }
    assert_eq!(engine.run_to_end(|_| {}), EngineState::Finished);
    assert_eq!(engine.tick(), engine.total_ticks());
}

#[test]
fn a_streamed_recipe_is_refused_by_the_closed_form_builder_and_vice_versa() {
    let streamed = recipe(TrajectorySpec::Streamed(spec()), 1.0);
    let error = streamed.engine().err().unwrap().to_string();
    assert!(error.contains("cannot be swept"), "{error}");
    let paper = recipe(TrajectorySpec::Paper, 1.0);
    let (_, feed) = setpoint_stream(8);
    let error = paper.streamed_engine(feed).err().unwrap().to_string();
    assert!(error.contains("trajectory.kind"), "{error}");
    let bad = recipe(
        TrajectorySpec::Streamed(StreamedSpec {
            lookahead_s: 2.0,
            ..spec()
        }),
        1.0,
    );
    let (_, feed) = setpoint_stream(8);
    let error = bad.streamed_engine(feed).err().unwrap().to_string();
    assert!(error.contains("trajectory.streamed.lookahead_s"), "{error}");
    // The start point is held to the rig's box like every point.
    let outside = recipe(
        TrajectorySpec::Streamed(StreamedSpec {
            start_m: [0.6, -0.45],
            ..spec()
        }),
        1.0,
    );
    let (_, feed) = setpoint_stream(8);
    let error = outside.streamed_engine(feed).err().unwrap().to_string();
    assert_eq!(
        error,
        "trajectory.streamed.start_m: outside the rig's workspace box (limits.workspace_m) (value 0.6, bound 0.55)"
    );
}
