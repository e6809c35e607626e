//! Every size a sweep or a tuning sets has its cap, and every point is held to the caps
//! of a run: substeps, ticks and length past them are refused before anything runs (a
//! plan's axes, a tuning's ranges) and, should one get through, make an invalid point
//! that never runs. A cancel stops a point inside a period's substeps; a tuning never
//! spends more runs than its budget; the floats of a tuning's steps and scores read back
//! whatever they are.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use ckcm_control::LawKind;
use ckcm_sweep::tune::objective::Score;
use ckcm_sweep::tune::space::{Kind, Param, Scale};
use ckcm_sweep::tune::{
    MAX_GENERATION_RUNS, MAX_POPULATION, Step, TuneResult, TuneSpec, check, tune,
};
use ckcm_sweep::{Axis, AxisValues, Outcome, PointCaps, PointSetup, SweepPlan, Value, run_point};

fn numbers(values: &[f64]) -> Option<AxisValues> {
    Some(AxisValues::List {
        values: values.iter().map(|v| Value::Number(*v)).collect(),
    })
}

fn spec(budget: u64) -> TuneSpec {
    TuneSpec {
        base: PointSetup::paper(LawKind::TdeLinear, 0.05),
        params: vec![Param {
            target: "gains.kp".into(),
            low: 1000.0,
            high: 100_000.0,
            scale: Scale::Log,
            kind: Kind::Real,
        }],
        scenario_targets: vec![],
        scenarios: vec![],
        objective: Default::default(),
        budget,
        polish_share: 0.3,
        population: 0,
        seed: 3,
    }
}

fn rules(spec: &TuneSpec) -> Vec<(String, String)> {
    check(spec).map(|_| Vec::new()).unwrap_or_else(|e| {
        e.0.iter()
            .map(|e| (e.field.clone(), e.rule.clone()))
            .collect()
    })
}

#[test]
fn a_sweep_past_the_caps_of_a_run_is_refused_before_it_runs() {
    let plan = SweepPlan::product(
        PointSetup::paper(LawKind::Linear, 0.1),
        vec![Axis {
            target: "substeps".into(),
            values: numbers(&[10.0, 1e9]),
        }],
    )
    .check()
    .unwrap();
    let e = plan.cap_errors();
    assert_eq!(e.len(), 1);
    assert_eq!(e[0].field, "axes[0] (their product's worst point)");
    assert_eq!(
        e[0].rule,
        "plant.substeps: must be ≤ 10000 (the cap of a run), got 1000000000"
    );
    // The point itself, should it be run, is invalid and never runs.
    let point = plan.point(1);
    let setup = plan.setup(&point);
    assert_eq!(
        setup.clone().unwrap_err(),
        "plant.substeps: must be ≤ 10000 (the cap of a run), got 1000000000"
    );
    let row = run_point(
        1,
        point.values,
        setup,
        &Arc::new(AtomicBool::new(false)),
        |_| {},
    )
    .unwrap();
    assert_eq!((row.outcome.word(), row.ticks), ("invalid", 0));

    // A period axis against the length: 0.1 s at 1e-9 s is 1e8 ticks.
    let ticks = SweepPlan::product(
        PointSetup::paper(LawKind::Linear, 0.1),
        vec![
            Axis {
                target: "period_s".into(),
                values: numbers(&[1e-3, 1e-9]),
            },
            Axis {
                target: "mass_scale".into(),
                values: numbers(&[1.0]),
            },
        ],
    )
    .check()
    .unwrap();
    let e = ticks.cap_errors();
    assert_eq!(e[0].field, "axes[0] (their product's worst point)");
    assert!(
        e[0].rule.contains("more than 36000000 (the cap of a run)"),
        "{}",
        e[0].rule
    );
    // A zip names the point; the daemon's own caps apply when given.
    let mut zip = SweepPlan::product(
        PointSetup::paper(LawKind::Linear, 0.1),
        vec![
            Axis {
                target: "duration_s".into(),
                values: numbers(&[0.1, 0.2, 5.0]),
            },
            Axis {
                target: "substeps".into(),
                values: numbers(&[10.0, 20.0, 10.0]),
            },
        ],
    );
    zip.combine = ckcm_sweep::Combine::Zip;
    let zip = zip.check().unwrap().with_caps(PointCaps {
        max_duration_s: 1.0,
        ..PointCaps::default()
    });
    let e = zip.cap_errors();
    assert_eq!(e[0].field, "axes[0], axes[1] (point 2)");
    assert!(
        e[0].rule
            .starts_with("duration_s: must be finite, > 0 and ≤ 1 s"),
        "{}",
        e[0].rule
    );
    // Within the caps, nothing is said.
    let fine = SweepPlan::product(
        PointSetup::paper(LawKind::Linear, 0.1),
        vec![Axis {
            target: "substeps".into(),
            values: numbers(&[10.0, 10_000.0]),
        }],
    )
    .check()
    .unwrap();
    assert!(fine.cap_errors().is_empty());
}

#[test]
fn a_cancel_stops_a_point_inside_a_period_of_many_substeps() {
    // 10,000 substeps a period (the cap) for 1,000 periods: about 10 s of work.
    let mut setup = PointSetup::paper(LawKind::Linear, 1.0);
    setup.plant.substeps = 10_000;
    let cancel = Arc::new(AtomicBool::new(false));
    let mut ticks = 0u64;
    let flag = Arc::clone(&cancel);
    let row = run_point(0, vec![], Ok(setup), &cancel, |_| {
        ticks += 1;
        // Raised during the first tick's sample: the second period is stopped in its
        // first substeps, so no second sample comes.
        flag.store(true, Ordering::Relaxed);
    });
    assert_eq!(row, None, "a cancelled point has no row");
    assert_eq!(ticks, 1);
}

#[test]
fn every_size_a_tuning_sets_has_its_cap() {
    let mut s = spec(100);
    s.population = 1 << 32;
    assert!(rules(&s).contains(&(
        "population".into(),
        format!("must be 0 (the default) to {MAX_POPULATION}, got 4294967296")
    )));
    // A 10-run budget cannot pay the base's own 100,000 scenarios.
    let mut s = spec(10);
    s.scenario_targets = vec!["seed".into()];
    s.scenarios = (0..100_000)
        .map(|i| vec![Value::Number(i as f64)])
        .collect();
    let r = rules(&s);
    assert!(
        r.contains(&(
            "scenarios".into(),
            "must list at most 10000 scenarios, got 100000".into()
        )),
        "{r:?}"
    );
    s.scenarios.truncate(50);
    let r = rules(&s);
    assert_eq!(r.len(), 1, "{r:?}");
    assert_eq!(r[0].0, "budget");
    assert!(
        r[0].1
            .starts_with("must be at least the scenarios' count (50)"),
        "{}",
        r[0].1
    );
    // Candidates × scenarios a generation.
    s.budget = 1000;
    s.scenarios = (0..1000).map(|i| vec![Value::Number(i as f64)]).collect();
    s.population = 200;
    assert_eq!(
        rules(&s),
        [(
            "population".to_owned(),
            format!(
                "200 candidates × 1000 scenarios is 200000 runs a generation, more than {MAX_GENERATION_RUNS}"
            )
        )]
    );
    // Too many tuned values.
    let mut s = spec(100);
    s.params = vec![s.params[0].clone(); 65];
    assert!(
        rules(&s)
            .iter()
            .any(|(f, r)| f == "params" && r.contains("at most 64"))
    );
}

#[test]
fn a_tuned_range_past_the_caps_of_a_run_is_refused() {
    let mut s = spec(100);
    s.params.push(Param {
        target: "substeps".into(),
        low: 1.0,
        high: 1e9,
        scale: Scale::Log,
        kind: Kind::Integer,
    });
    assert_eq!(
        rules(&s),
        [(
            "params[1].high".to_owned(),
            "plant.substeps: must be ≤ 10000 (the cap of a run), got 1000000000".to_owned()
        )]
    );
    let mut s = spec(100);
    s.params[0] = Param {
        target: "substeps".into(),
        low: 1.2,
        high: 1.8,
        scale: Scale::Linear,
        kind: Kind::Integer,
    };
    assert_eq!(
        rules(&s),
        [(
            "params[0].high".to_owned(),
            "no integer in [1.2, 1.8]".to_owned()
        )]
    );
}

#[test]
fn a_tuning_never_spends_more_runs_than_its_budget() {
    let mut s = spec(12);
    s.scenario_targets = vec!["seed".into()];
    s.scenarios = (0..5).map(|i| vec![Value::Number(i as f64)]).collect();
    let r = tune(&s, 2, &Arc::new(AtomicBool::new(false)), |_| {}).unwrap();
    assert!(r.runs <= 12, "spent {} runs of a 12-run budget", r.runs);
    assert_eq!(r.runs % 5, 0, "whole candidates only: {}", r.runs);
}

#[test]
fn a_tunings_steps_and_scores_read_back_with_infinities_and_nan() {
    let score = Score {
        value: f64::INFINITY,
        aate_mm: f64::NAN,
        chattering_n: f64::NEG_INFINITY,
        saturated_fraction: 0.25,
        halted: 1,
    };
    let step = Step {
        phase: "cma-es".into(),
        runs: 7,
        best: f64::NEG_INFINITY,
        step_best: f64::INFINITY,
        sigma: f64::NAN,
    };
    let result = TuneResult {
        values: vec![f64::INFINITY, f64::NAN, -0.5],
        best: score,
        start: score,
        controller: PointSetup::paper(LawKind::Linear, 0.1).controller,
        history: vec![step.clone()],
        runs: 7,
        refused: 0,
        stopped: ckcm_sweep::tune::Stopped::Budget,
    };
    let text = serde_json::to_string(&result).unwrap();
    assert!(text.contains(r#""step_best":"inf""#), "{text}");
    let back: TuneResult = serde_json::from_str(&text).unwrap();
    assert_eq!(back.history[0].step_best, f64::INFINITY);
    assert_eq!(back.history[0].best, f64::NEG_INFINITY);
    assert!(back.history[0].sigma.is_nan());
    assert_eq!(back.best.value, f64::INFINITY);
    assert!(back.best.aate_mm.is_nan());
    assert_eq!(back.best.chattering_n, f64::NEG_INFINITY);
    assert_eq!(back.values[0], f64::INFINITY);
    assert!(back.values[1].is_nan());
    assert_eq!(serde_json::to_string(&back).unwrap(), text);
    // A spec's floats too (its objective's, its ranges').
    let mut s = spec(10);
    s.objective.halt_penalty = f64::INFINITY;
    s.params[0].low = f64::NEG_INFINITY;
    let text = serde_json::to_string(&s).unwrap();
    let back: TuneSpec = serde_json::from_str(&text).unwrap();
    assert_eq!(back.objective.halt_penalty, f64::INFINITY);
    assert_eq!(back.params[0].low, f64::NEG_INFINITY);
}

#[test]
fn a_non_finite_listed_point_and_a_long_target_are_refused_briefly() {
    let mut plan = SweepPlan::product(
        PointSetup::paper(LawKind::Linear, 0.1),
        vec![Axis {
            target: "mass_scale".into(),
            values: None,
        }],
    );
    plan.points = Some(vec![
        vec![Value::Number(1.0)],
        vec![Value::Number(f64::NAN)],
    ]);
    let e = plan.check().unwrap_err();
    assert_eq!(
        e.0,
        ckcm_control::FieldErrors::new("points[1][0]", "must be finite, got NaN")
    );
    let long = "x".repeat(4 << 20);
    let plan = SweepPlan::product(
        PointSetup::paper(LawKind::Linear, 0.1),
        vec![Axis {
            target: long,
            values: numbers(&[1.0]),
        }],
    );
    let message = plan.check().unwrap_err().to_string();
    assert!(message.len() < 400, "{} bytes", message.len());
    assert!(
        message.ends_with("…`: is 4194304 characters, more than 256"),
        "{message}"
    );
    let _ = Outcome::Completed;
}
