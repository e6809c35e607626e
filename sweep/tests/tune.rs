//! Tuning on the closed loop: on a problem whose optimum is found by exhaustive search
//! (TDE-LINEAR's K_P on a short run, AATE plus a chattering penalty: too little gain
//! tracks badly, too much chatters and then diverges), CMA-ES and Nelder–Mead reach it
//! in a fraction of the runs; candidates that break the law's rules are refused before
//! they run and cost nothing; a tuning repeats with its seed.

use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use ckcm_control::{LawKind, LawParams};
use ckcm_sweep::results::{self, ResultsReader};
use ckcm_sweep::tune::objective::Objective;
use ckcm_sweep::tune::space::{Kind, Param, Scale};
use ckcm_sweep::tune::{Stopped, TuneSpec, tune};
use ckcm_sweep::{Axis, AxisValues, PointSetup, SweepPlan};

fn objective() -> Objective {
    Objective {
        chattering_weight: 0.1,
        ..Objective::default()
    }
}

fn kp_spec(budget: u64) -> TuneSpec {
    TuneSpec {
        base: PointSetup::paper(LawKind::TdeLinear, 0.5),
        params: vec![Param {
            target: "gains.kp".into(),
            low: 1000.0,
            high: 100_000.0,
            scale: Scale::Log,
            kind: Kind::Real,
        }],
        scenario_targets: vec![],
        scenarios: vec![],
        objective: objective(),
        budget,
        polish_share: 0.3,
        population: 0,
        seed: 3,
    }
}

#[test]
fn tuning_k_p_reaches_the_optimum_an_exhaustive_search_finds() {
    // The known optimum: 241 values of K_P, evenly in log over the range.
    let grid = SweepPlan::product(
        PointSetup::paper(LawKind::TdeLinear, 0.5),
        vec![Axis {
            target: "gains.kp".into(),
            values: Some(AxisValues::Log {
                from: 1000.0,
                to: 100_000.0,
                count: 241,
            }),
        }],
    )
    .check()
    .unwrap();
    let dir = std::env::temp_dir().join(format!("ckcm-tune-grid-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("grid.jsonl");
    results::run_to_file(
        &grid,
        0..241,
        2,
        &Arc::new(AtomicBool::new(false)),
        &path,
        |_| {},
    )
    .unwrap()
    .unwrap();
    let (_, mut reader) = ResultsReader::open(&path).unwrap();
    let mut best = (0.0, f64::INFINITY);
    let mut halted = 0;
    while let Some(row) = reader.next_row().unwrap() {
        let score = objective().score(&row, 500).unwrap();
        halted += score.halted;
        let ckcm_sweep::Value::Number(kp) = row.values[0] else {
            unreachable!()
        };
        if score.value < best.1 {
            best = (kp, score.value);
        }
    }
    let _ = std::fs::remove_dir_all(dir);
    assert!(halted > 0, "the range reaches gains that diverge");
    assert!(
        best.0 > 2000.0 && best.0 < 50_000.0,
        "an interior optimum: {best:?}"
    );

    let result = tune(&kp_spec(60), 2, &Arc::new(AtomicBool::new(false)), |_| {}).unwrap();
    assert!(result.runs <= 60, "{} runs", result.runs);
    let kp = result.values[0];
    let LawParams::TdeLinear(p) = &result.controller.law else {
        unreachable!()
    };
    assert_eq!(
        p.kp,
        vec![kp, kp],
        "the preset carries the tuned value on every joint"
    );
    // Within two grid steps of the grid's optimum (a step is a factor 100^(1/240)), its
    // value within 0.1 % of the grid's, in a quarter of the grid's runs.
    let step = 100f64.powf(1.0 / 240.0);
    println!(
        "tuned K_P {kp} (objective {}) in {} runs; grid optimum {} ({}) of 241 runs",
        result.best.value, result.runs, best.0, best.1
    );
    assert!(
        (kp / best.0).ln().abs() < 2.0 * step.ln(),
        "tuned {kp} vs grid {}",
        best.0
    );
    assert!(
        result.best.value <= best.1 * (1.0 + 1e-3),
        "tuned {} vs grid {}",
        result.best.value,
        best.1
    );
    assert!(
        result.best.value < result.start.value,
        "better than Table 2's K_P"
    );
    assert_eq!(result.history[0].phase, "start");
    assert!(
        result.history.iter().any(|s| s.phase == "cma-es")
            && result.history.iter().any(|s| s.phase == "nelder-mead")
    );
    assert!(
        result
            .history
            .windows(2)
            .all(|w| w[1].best <= w[0].best && w[1].runs >= w[0].runs)
    );
    assert_eq!(result.history.last().unwrap().runs, result.runs);
    // The same seed, the same tuning (compared as JSON: NaN marks the steps without a σ).
    let again = tune(&kp_spec(60), 2, &Arc::new(AtomicBool::new(false)), |_| {}).unwrap();
    assert_eq!(
        serde_json::to_string(&again).unwrap(),
        serde_json::to_string(&result).unwrap()
    );
}

#[test]
fn candidates_that_break_the_laws_rules_are_never_run() {
    // p1/q1 must lie in (1, 2) with q1 = 17: only p1 in 19..=33 is allowed, so most of
    // [1, 61] is refused by the law before any tick.
    let spec = TuneSpec {
        base: PointSetup::paper(LawKind::SynTdeNftsmc, 0.2),
        params: vec![Param {
            target: "gains.p1".into(),
            low: 1.0,
            high: 61.0,
            scale: Scale::Linear,
            kind: Kind::Odd,
        }],
        scenario_targets: vec!["mass_scale".into()],
        scenarios: vec![
            vec![ckcm_sweep::Value::Number(0.8)],
            vec![ckcm_sweep::Value::Number(1.2)],
        ],
        objective: Objective::default(),
        budget: 40,
        polish_share: 0.0,
        population: 8,
        seed: 1,
    };
    let mut steps = Vec::new();
    let result = tune(&spec, 2, &Arc::new(AtomicBool::new(false)), |s| {
        steps.push(s.clone())
    })
    .unwrap();
    assert!(result.refused > 0, "the search proposed refused exponents");
    assert_eq!(
        result.runs % 2,
        0,
        "two scenarios a candidate; a refused one costs none"
    );
    assert!(result.runs <= 40);
    let p1 = result.values[0];
    assert!(p1.rem_euclid(2.0) == 1.0 && p1 > 17.0 && p1 < 34.0, "{p1}");
    assert_eq!(result.stopped, Stopped::Budget);
    assert_eq!(steps.len(), result.history.len());
}

#[test]
fn a_bad_tuning_names_the_field_and_runs_nothing() {
    let mut spec = kp_spec(0);
    spec.params.push(Param {
        target: "gains.kq".into(),
        low: 1.0,
        high: 2.0,
        scale: Scale::Linear,
        kind: Kind::Real,
    });
    spec.params.push(Param {
        target: "gains.kd".into(),
        low: 0.0,
        high: 2.0,
        scale: Scale::Log,
        kind: Kind::Real,
    });
    let e = tune(&spec, 1, &Arc::new(AtomicBool::new(false)), |_| {
        panic!("nothing runs")
    })
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("params[2].low: must be > 0 on a log scale, got 0"),
        "{e}"
    );
    assert!(
        e.contains("budget: must be 1 to 10000000 runs, got 0"),
        "{e}"
    );
    assert!(
        e.contains("params[1].target: `controller.law.kq` is not in the base setup"),
        "{e}"
    );
}
