//! The closed-loop engine's contract: tick count and times, start at rest on q_d(0),
//! the sample fields, saturation, parameter updates at a tick boundary, and refusals.

use ckcm_control::{Controller, ControllerConfig, LawKind, LawParams, Vector};
use ckcm_engine::reproduction::{PaperOptions, paper_engine};
use ckcm_engine::{Engine, EngineError, EngineState, PlanarReference, RunLimits};
use ckcm_plant_interface::Plant;
use ckcm_plant_sim::{
    Kinematics, LegLimits, SimConfig, SimulatedCkcm, Trajectory, TrajectorySpec, WorkspaceRule,
};

fn reference(spec: TrajectorySpec) -> PlanarReference {
    PlanarReference {
        trajectory: Trajectory::new(spec).unwrap(),
        kinematics: Kinematics::new(0.74, LegLimits::default()),
    }
}

fn engine(
    kind: LawKind,
    spec: TrajectorySpec,
    limits: RunLimits<2>,
) -> Result<Engine<2, SimulatedCkcm, PlanarReference>, EngineError> {
    Engine::new(
        SimulatedCkcm::new(SimConfig::default()).unwrap(),
        Controller::<2>::new(&ControllerConfig::paper(kind, 2)).unwrap(),
        reference(spec),
        limits,
    )
}

#[test]
fn a_run_has_round_t_over_l_ticks_at_k_l_and_starts_at_rest_on_qd0() {
    let mut e = engine(
        LawKind::SynTdeNftsmc,
        TrajectorySpec::Paper,
        RunLimits::unsaturated(0.5),
    )
    .unwrap();
    assert_eq!(e.total_ticks(), (0.5f64 / 9.999e-4).round() as u64);
    let mut samples = Vec::new();
    assert_eq!(e.run_to_end(|s| samples.push(*s)), EngineState::Finished);
    assert_eq!(samples.len() as u64, e.total_ticks());
    for (k, s) in samples.iter().enumerate() {
        assert_eq!(s.tick, k as u64);
        assert_eq!(s.t_s, k as f64 * 9.999e-4);
    }
    let first = samples[0];
    assert_eq!(first.q, first.q_d, "the plant starts on q_d(0)");
    assert_eq!(first.e, Vector::<2>::zeros());
    assert!(
        (first.x - first.x_d).norm() < 1e-12,
        "FK of q_d(0) is x_d(0)"
    );
    assert!((first.x_d - Vector::<2>::new(0.3683, -0.4683)).norm() < 1e-15);
    assert!(e.step().is_none(), "nothing after the last tick");
    assert_eq!(e.metrics().ticks(), samples.len() as u64);
}

#[test]
fn samples_are_consistent_with_the_laws_definitions() {
    let mut e = engine(
        LawKind::SynTdeNftsmc,
        TrajectorySpec::Paper,
        RunLimits::unsaturated(0.3),
    )
    .unwrap();
    let coupling = *e.controller().coupling();
    let mut history: Vec<(Vector<2>, Vector<2>)> = Vec::new();
    let mut max_est: f64 = 0.0;
    let l = e.period_s();
    e.run_to_end(|s| {
        assert!((s.e - (s.q_d - s.q)).norm() < 1e-15);
        assert!((s.e_c - coupling * s.e).norm() < 1e-15);
        assert!((s.e_s[0] - 2.0 * (s.e[0] - s.e[1])).abs() < 1e-15);
        assert!(s.s.is_some());
        // (17)-(18): Ĥ_k = τ_(k−1) − M̄ (q_k − 2q_(k−1) + q_(k−2)) / L², with the
        // pre-history q(−L) = q(−2L) = q(0) and τ(−L) = 0.
        let k = history.len();
        let (q1, tau1) = if k >= 1 {
            history[k - 1]
        } else {
            (s.q, Vector::<2>::zeros())
        };
        let q2 = if k >= 2 { history[k - 2].0 } else { q1 };
        let want = tau1 - (s.q - 2.0 * q1 + q2) * (0.1 / (l * l));
        let h_hat = s.h_hat.unwrap();
        assert!(
            (h_hat - want).norm() < 1e-9 * (1.0 + want.norm()),
            "tick {k}: {h_hat:?} vs {want:?}"
        );
        max_est = max_est.max(s.estimation_error.unwrap().amax());
        history.push((s.q, s.force));
    });
    assert_eq!(history.len(), 300);
    assert!(max_est.is_finite() && max_est > 0.0);
}

#[test]
fn linear_law_has_no_estimate_or_surface() {
    let mut e = engine(
        LawKind::Linear,
        TrajectorySpec::Paper,
        RunLimits::unsaturated(0.05),
    )
    .unwrap();
    let s = e.step().unwrap();
    assert_eq!((s.h_hat, s.estimation_error, s.s), (None, None, None));
    e.run_to_end(|_| {});
    assert_eq!(e.metrics().summary().aaee_n, None);
}

#[test]
fn forces_are_saturated_and_the_estimator_sees_the_applied_force() {
    let limit = 4.0;
    let mut e = engine(
        LawKind::TdeLinear,
        TrajectorySpec::Paper,
        RunLimits {
            duration_s: 0.2,
            force_limit_n: Vector::<2>::repeat(limit),
            ..RunLimits::unsaturated(0.2)
        },
    )
    .unwrap();
    let mut saturated = 0;
    let mut previous: Option<Vector<2>> = None;
    e.run_to_end(|s| {
        assert!(s.force.amax() <= limit);
        if s.force.amax() == limit {
            saturated += 1;
        }
        // Ĥ_k = τ_(k−1) − M̄ q̈: the delayed force inside the estimate is the applied one.
        if let (Some(prev), Some(h)) = (previous, s.h_hat) {
            assert!(
                h.iter()
                    .zip(prev.iter())
                    .all(|(h, p)| h.is_finite() && p.abs() <= limit)
            );
        }
        previous = Some(s.force);
    });
    assert!(
        saturated > 10,
        "4 N cannot hold 11 N of gravity: expected saturation, got {saturated}"
    );
    assert_eq!(e.metrics().summary().max_abs_force_n, limit);
}

#[test]
fn a_parameter_update_takes_effect_at_the_tick_it_reports() {
    let options = PaperOptions {
        duration_s: 1.0,
        ..PaperOptions::default()
    };
    let mut e = paper_engine(LawKind::SynTdeNftsmc, &options).unwrap();
    let mut twin = paper_engine(LawKind::SynTdeNftsmc, &options).unwrap();
    for _ in 0..300 {
        assert_eq!(e.step(), twin.step());
    }
    let mut config = ControllerConfig::paper(LawKind::SynTdeNftsmc, 2);
    if let LawParams::SynTdeNftsmc(p) = &mut config.law {
        p.ksw = vec![40.0, 40.0];
    }
    let at = e.update_controller(&config).unwrap();
    assert_eq!(at, 300);
    let changed = e.step().unwrap();
    let unchanged = twin.step().unwrap();
    assert_eq!(changed.tick, at);
    assert_eq!(changed.q, unchanged.q, "same state at the boundary");
    assert_ne!(
        changed.force, unchanged.force,
        "the new gains act from tick {at} on"
    );
    // A rejected update changes nothing.
    let mut bad = config.clone();
    if let LawParams::SynTdeNftsmc(p) = &mut bad.law {
        p.k2 = vec![f64::NAN, 5.0];
    }
    let before = e.controller().clone();
    match e.update_controller(&bad) {
        Err(EngineError::Parameters(errors)) => assert!(errors.names("k2[0]"), "{errors}"),
        other => panic!("expected a parameter error, got {other:?}"),
    }
    assert_eq!(e.controller(), &before);
}

#[test]
fn bad_runs_are_refused_with_the_reason() {
    for duration in [0.0, -1.0, f64::NAN, f64::INFINITY, 1e-4] {
        match engine(
            LawKind::Linear,
            TrajectorySpec::Paper,
            RunLimits::unsaturated(duration),
        ) {
            Err(EngineError::Duration { .. }) => {}
            other => panic!("duration {duration}: {:?}", other.err()),
        }
    }
    let mut limits = RunLimits::<2>::unsaturated(1.0);
    limits.force_limit_n[1] = 0.0;
    match engine(LawKind::Linear, TrajectorySpec::Paper, limits) {
        Err(err @ EngineError::ForceLimit { index: 1, .. }) => {
            assert!(err.to_string().starts_with("force_limit_n[1]"), "{err}")
        }
        other => panic!("{:?}", other.err()),
    }
    // A path that climbs above the base at t = 0.8 s is refused before anything moves.
    let climb = TrajectorySpec::Line {
        start_m: [0.37, -0.40],
        end_m: [0.37, 0.10],
        duration_s: 1.0,
    };
    match engine(LawKind::SynTdeNftsmc, climb, RunLimits::unsaturated(2.0)) {
        Err(EngineError::Workspace(v)) => {
            assert_eq!(v.rule, WorkspaceRule::BelowBase);
            assert!((v.time_s - 0.8).abs() < 2e-3, "{v}");
        }
        other => panic!("{:?}", other.err()),
    }
    // Only the ticks that run are checked: the same path for 0.5 s is fine.
    let climb = TrajectorySpec::Line {
        start_m: [0.37, -0.40],
        end_m: [0.37, 0.10],
        duration_s: 1.0,
    };
    assert!(engine(LawKind::SynTdeNftsmc, climb, RunLimits::unsaturated(0.5)).is_ok());
}

#[test]
fn a_plant_fault_ends_the_run_after_its_sample() {
    // With 1 mN of force the plant cannot hold itself up: its legs run past their travel
    // (0.7 m here; with the default 1 m, Coulomb friction catches it at 0.84 m).
    let legs = LegLimits {
        min_m: 0.26,
        max_m: 0.7,
    };
    let mut e = Engine::new(
        SimulatedCkcm::new(SimConfig {
            legs,
            ..SimConfig::default()
        })
        .unwrap(),
        Controller::<2>::new(&ControllerConfig::paper(LawKind::Linear, 2)).unwrap(),
        PlanarReference {
            trajectory: Trajectory::new(TrajectorySpec::Paper).unwrap(),
            kinematics: Kinematics::new(0.74, legs),
        },
        RunLimits {
            duration_s: 20.0,
            force_limit_n: Vector::<2>::repeat(1e-3),
            ..RunLimits::unsaturated(20.0)
        },
    )
    .unwrap();
    let state = e.run_to_end(|_| {});
    match state {
        EngineState::Faulted(fault) => {
            assert!(fault.to_string().contains("left its workspace"), "{fault}");
            assert!(e.tick() < e.total_ticks());
            assert_eq!(e.metrics().ticks(), e.tick());
            assert!(e.step().is_none());
            // The plant keeps its last valid state, inside the travel.
            let q = e.plant().state().q;
            assert_eq!(e.plant().kinematics().check_joints(&q), Ok(()));
            assert!((e.plant().time_s() - e.tick() as f64 * e.period_s()).abs() < 1e-9);
        }
        other => panic!("an unpowered plant falls past its leg travel, got {other:?}"),
    }
}

mod simulated_options {
    use ckcm_control::{ControllerConfig, LawKind, Vector};
    use ckcm_engine::{RunLimits, Sample, SetupError, simulated_engine};
    use ckcm_plant_sim::disturbance::StepDisturbance;
    use ckcm_plant_sim::{DisturbanceSpec, SensorSpec, SimConfig, TrajectorySpec};

    fn run(sim: SimConfig, kind: LawKind, duration_s: f64) -> Vec<Sample<2>> {
        let mut engine = simulated_engine(
            sim,
            &ControllerConfig::paper(kind, 2),
            TrajectorySpec::Paper,
            RunLimits::unsaturated(duration_s),
        )
        .unwrap();
        let mut samples = Vec::new();
        engine.run_to_end(|s| samples.push(*s));
        samples
    }

    #[test]
    fn a_step_disturbance_shows_in_the_estimation_error_for_one_tick() {
        // τ_d switches on between tick 250 and 251 (away from the velocity reversals of
        // (52) at t = 0, 0.5, 1, … s, where Coulomb friction makes its own spike); H
        // includes it at once, Ĥ only from the next tick.
        let start_s = 250.5 * 9.999e-4;
        let sim = SimConfig {
            disturbance: DisturbanceSpec {
                step: Some(StepDisturbance {
                    start_s,
                    force_n: [3.0, -2.0],
                }),
                ..DisturbanceSpec::default()
            },
            ..SimConfig::default()
        };
        let samples = run(sim, LawKind::TdeLinear, 0.8);
        let est = |k: usize| samples[k].estimation_error.unwrap();
        // Before the step the estimate is good to a few tens of mN.
        assert!(est(249).amax() < 0.1, "{:?}", est(249));
        // The first tick under the step: with τ_k fixed, H = τ_k − M̄ q̈_k and τ_d lowers
        // q̈ by τ_d / M, so H − Ĥ jumps by (M̄ / M) τ_d = (0.1 / 0.59) (3, −2) N.
        let jump = est(251) - est(250);
        let want = Vector::<2>::new(3.0, -2.0) * (0.1 / 0.59);
        assert!(
            (jump - want).amax() < 0.15 * want.amax(),
            "{jump:?} vs {want:?}"
        );
        // Then the TDE catches up: within a dozen ticks (12 ms) the error is under a
        // quarter of that jump and stays there (until the velocity reversal at 0.5 s).
        for k in 262..480 {
            assert!(est(k).amax() < 0.25 * jump.amax(), "tick {k}: {:?}", est(k));
        }
        let hold_before = samples[249].force;
        let hold_after = samples[300].force;
        assert!(
            hold_after[0] - hold_before[0] > 1.0,
            "{hold_before:?} → {hold_after:?}"
        );
    }

    #[test]
    fn tde_tolerates_a_fifty_percent_heavier_plant_where_linear_does_not() {
        let heavy = SimConfig {
            mass_scale: 1.5,
            ..SimConfig::default()
        };
        let aate = |samples: &[Sample<2>]| {
            samples.iter().map(|s| s.e.abs()).sum::<Vector<2>>() / samples.len() as f64 * 1e3
        };
        let tde_nominal = aate(&run(SimConfig::default(), LawKind::TdeLinear, 4.0));
        let tde_heavy = aate(&run(heavy, LawKind::TdeLinear, 4.0));
        let linear_nominal = aate(&run(SimConfig::default(), LawKind::Linear, 4.0));
        let linear_heavy = aate(&run(heavy, LawKind::Linear, 4.0));
        // LINEAR's gravity sag grows with the mass (≈ ×1.5); TDE's error stays within 2×.
        assert!(
            linear_heavy.min() > 1.3 * linear_nominal.max(),
            "{linear_nominal:?} → {linear_heavy:?}"
        );
        assert!(
            tde_heavy.max() < 2.0 * tde_nominal.max(),
            "{tde_nominal:?} → {tde_heavy:?}"
        );
        assert!(
            tde_heavy.max() < 0.1,
            "TDE-LINEAR still tracks within 0.1 mm: {tde_heavy:?}"
        );
    }

    #[test]
    fn sensor_quantization_reaches_the_controller() {
        let sim = SimConfig {
            sensor: SensorSpec {
                position_resolution_m: 1e-5,
                ..SensorSpec::default()
            },
            ..SimConfig::default()
        };
        for s in run(sim, LawKind::SynTdeLinear, 0.2) {
            for q in s.q.iter() {
                let steps = q / 1e-5;
                assert!(
                    (steps - steps.round()).abs() < 1e-6,
                    "q = {q} is not on the 10 µm grid"
                );
            }
        }
    }

    #[test]
    fn every_bad_field_is_listed_before_anything_runs() {
        let sim = SimConfig {
            substeps: 0,
            mass_scale: f64::NAN,
            ..SimConfig::default()
        };
        match simulated_engine(
            sim,
            &ControllerConfig::paper(LawKind::Linear, 2),
            TrajectorySpec::Paper,
            RunLimits::unsaturated(1.0),
        ) {
            Err(SetupError::Plant(errors)) => {
                let fields: Vec<_> = errors.iter().map(|e| e.field.as_str()).collect();
                assert_eq!(fields, ["substeps", "mass_scale"]);
            }
            other => panic!("{:?}", other.err()),
        }
        let bad_circle = TrajectorySpec::Circle {
            center_m: [0.37, -0.4],
            radius_m: 0.0,
            angular_velocity_rad_s: f64::INFINITY,
            phase_rad: 0.0,
        };
        let err = simulated_engine(
            SimConfig::default(),
            &ControllerConfig::paper(LawKind::Linear, 2),
            bad_circle,
            RunLimits::unsaturated(1.0),
        )
        .err()
        .unwrap();
        let text = err.to_string();
        assert!(
            text.contains("trajectory.radius_m")
                && text.contains("trajectory.angular_velocity_rad_s"),
            "{text}"
        );
    }
}
