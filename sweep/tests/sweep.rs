//! Sweeps end to end in one process: a grid's rows equal separate engine runs bit for
//! bit, a diverging point is recorded as halted and the sweep completes, an invalid
//! point is never evaluated, and a cancelled sweep keeps its finished rows.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use ckcm_control::{LawKind, LawParams};
use ckcm_engine::{EngineState, HaltRule, MetricsSummary};
use ckcm_sweep::results::{self, ResultsReader};
use ckcm_sweep::{Axis, AxisValues, Outcome, PointSetup, Row, SweepPlan, Value};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ckcm-sweep-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn numbers(values: &[f64]) -> AxisValues {
    AxisValues::List {
        values: values.iter().copied().map(Value::Number).collect(),
    }
}

fn read_rows(path: &std::path::Path) -> Vec<Row> {
    let (_, mut reader) = ResultsReader::open(path).unwrap();
    let mut rows = Vec::new();
    while let Some(row) = reader.next_row().unwrap() {
        rows.push(row);
    }
    rows
}

#[test]
fn a_grid_gives_the_rows_of_separate_runs_bit_for_bit() {
    let kp = [3000.0, 7704.0, 12000.0];
    let mass = [0.5, 1.0, 1.5];
    let base = PointSetup::paper(LawKind::TdeLinear, 0.5);
    let plan = SweepPlan::product(
        base.clone(),
        vec![
            Axis {
                target: "gains.kp".into(),
                values: Some(numbers(&kp)),
            },
            Axis {
                target: "mass_scale".into(),
                values: Some(numbers(&mass)),
            },
        ],
    )
    .check()
    .unwrap();
    let dir = scratch("grid");
    let path = dir.join("results.jsonl");
    let cancel = Arc::new(AtomicBool::new(false));
    let mut streamed = Vec::new();
    let written = results::run_to_file(&plan, 0..plan.len(), 2, &cancel, &path, |r| {
        streamed.push(r.index)
    })
    .unwrap()
    .expect("not cancelled");
    assert_eq!(written, path);
    assert_eq!(streamed, (0..9).collect::<Vec<_>>());
    let rows = read_rows(&path);
    assert_eq!(rows.len(), 9);
    for row in &rows {
        let (i, j) = ((row.index / 3) as usize, (row.index % 3) as usize);
        assert_eq!(
            row.values,
            vec![Value::Number(kp[i]), Value::Number(mass[j])]
        );
        // The same run built by hand, without the sweep's paths.
        let mut alone = base.clone();
        let LawParams::TdeLinear(p) = &mut alone.controller.law else {
            panic!()
        };
        p.kp = vec![kp[i]; 2];
        alone.plant.mass_scale = mass[j];
        let mut engine = alone.engine().unwrap();
        assert_eq!(engine.run_to_end(|_| {}), EngineState::Finished);
        let expected = engine.metrics().summary();
        assert_eq!(row.outcome, Outcome::Completed);
        assert_eq!(row.ticks, 500);
        let got: MetricsSummary = row.metrics.clone().unwrap().into();
        for (a, b) in [
            (&got.aate_mm, &expected.aate_mm),
            (&got.rms_e_mm, &expected.rms_e_mm),
            (&got.chattering_n, &expected.chattering_n),
        ] {
            assert_eq!(
                a.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                b.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                "point {}",
                row.index
            );
        }
        assert_eq!(got, expected, "point {}", row.index);
    }
    // The points differ: a sweep that ignored its axes would give nine equal rows.
    let aate: Vec<f64> = rows
        .iter()
        .map(|r| r.metrics.as_ref().unwrap().aate_mm[0])
        .collect();
    assert!(aate.windows(2).all(|w| w[0] != w[1]), "{aate:?}");
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn a_diverging_point_is_recorded_as_halted_and_the_sweep_completes() {
    // M̄ far above the true inertia makes the TDE loop unstable; the rig's surface limit
    // halts it. Syn-TDE-NFTSMC's s is what the limit watches.
    let mut base = PointSetup::paper(LawKind::SynTdeNftsmc, 1.0);
    base.safety.surface_max = 10.0;
    let plan = SweepPlan::product(
        base,
        vec![Axis {
            target: "gains.mbar".into(),
            values: Some(numbers(&[0.1, 40.0, 0.2])),
        }],
    )
    .check()
    .unwrap();
    let dir = scratch("halt");
    let path = dir.join("results.jsonl");
    let cancel = Arc::new(AtomicBool::new(false));
    results::run_to_file(&plan, 0..3, 2, &cancel, &path, |_| {})
        .unwrap()
        .unwrap();
    let rows = read_rows(&path);
    assert_eq!(
        rows.iter().map(|r| r.outcome.word()).collect::<Vec<_>>(),
        ["completed", "halted", "completed"]
    );
    let Outcome::Halted {
        rule,
        tick,
        value,
        bound,
        ..
    } = &rows[1].outcome
    else {
        unreachable!()
    };
    assert_eq!(*rule, HaltRule::SurfaceDivergence);
    assert_eq!(*bound, 10.0);
    assert!(value.abs() > 10.0 || value.is_nan(), "{value}");
    assert_eq!(rows[1].ticks, tick + 1);
    assert!(rows[1].ticks < 1000);
    assert_eq!((rows[0].ticks, rows[2].ticks), (1000, 1000));
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn an_invalid_point_is_never_evaluated_and_says_why() {
    let plan = SweepPlan::product(
        PointSetup::paper(LawKind::SynTdeNftsmc, 0.2),
        vec![Axis {
            target: "gains.p1".into(),
            values: Some(numbers(&[19.0, 18.0, 21.0])),
        }],
    )
    .check()
    .unwrap();
    let dir = scratch("invalid");
    let path = dir.join("results.jsonl");
    results::run_to_file(
        &plan,
        0..3,
        1,
        &Arc::new(AtomicBool::new(false)),
        &path,
        |_| {},
    )
    .unwrap()
    .unwrap();
    let rows = read_rows(&path);
    assert_eq!(
        rows.iter().map(|r| r.outcome.word()).collect::<Vec<_>>(),
        ["completed", "invalid", "completed"]
    );
    let Outcome::Invalid { error } = &rows[1].outcome else {
        unreachable!()
    };
    assert!(error.contains("p1") && error.contains("odd"), "{error}");
    assert_eq!((rows[1].ticks, rows[1].metrics.is_none()), (0, true));
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn a_cancelled_sweep_keeps_the_rows_it_finished_in_its_partial_file() {
    let plan = SweepPlan::product(
        PointSetup::paper(LawKind::Linear, 0.2),
        vec![Axis {
            target: "gains.kd".into(),
            values: Some(AxisValues::Linear {
                from: 100.0,
                to: 300.0,
                count: 40,
            }),
        }],
    )
    .check()
    .unwrap();
    let dir = scratch("cancel");
    let path = dir.join("results.jsonl");
    let cancel = Arc::new(AtomicBool::new(false));
    let out = results::run_to_file(&plan, 0..40, 2, &cancel, &path, |row| {
        if row.index == 4 {
            cancel.store(true, Ordering::Relaxed);
        }
    })
    .unwrap();
    assert_eq!(out, None);
    assert!(!path.exists());
    let rows = read_rows(&results::partial_path(&path));
    assert!(rows.len() >= 5 && rows.len() < 40, "{} rows", rows.len());
    assert!(
        rows.iter()
            .enumerate()
            .all(|(i, r)| r.index == i as u64 && r.outcome == Outcome::Completed)
    );
    let _ = std::fs::remove_dir_all(dir);
}
