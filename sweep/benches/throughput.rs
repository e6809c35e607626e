//! Sweep throughput in closed-loop ticks per second: the bare engine stepping the same
//! points one after another on one thread (the baseline), then the sweep pool writing
//! its results file on 1 worker and on every core. Each is measured `ROUNDS` times,
//! alternating, and the median is printed with its ratio to the baseline.
//! `cargo bench -p ckcm-sweep --bench throughput`.

use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use ckcm_control::LawKind;
use ckcm_sweep::plan::CheckedPlan;
use ckcm_sweep::{Axis, AxisValues, PointSetup, SweepPlan, pool, results};

const ROUNDS: usize = 5;

fn plan(kind: LawKind, points: u64, duration_s: f64) -> CheckedPlan {
    SweepPlan::product(
        PointSetup::paper(kind, duration_s),
        vec![Axis {
            target: "mass_scale".into(),
            values: Some(AxisValues::Random {
                from: 0.5,
                to: 1.5,
                count: points,
                seed: 1,
                log: false,
            }),
        }],
    )
    .check()
    .expect("a valid plan")
}

fn bare(plan: &CheckedPlan) -> (u64, f64) {
    let started = Instant::now();
    let mut ticks = 0;
    for i in 0..plan.len() {
        let setup = plan.setup(&plan.point(i)).expect("a valid point");
        let mut engine = setup.engine().expect("an engine");
        engine.run_to_end(|_| {});
        ticks += engine.tick();
    }
    (ticks, started.elapsed().as_secs_f64())
}

fn pooled(plan: &CheckedPlan, workers: usize, round: usize) -> (u64, f64) {
    let dir = std::env::temp_dir().join(format!(
        "ckcm-bench-sweep-{}-{workers}-{round}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("a scratch dir");
    let mut ticks = 0;
    let started = Instant::now();
    results::run_to_file(
        plan,
        0..plan.len(),
        workers,
        &Arc::new(AtomicBool::new(false)),
        &dir.join("r.jsonl"),
        |row| ticks += row.ticks,
    )
    .expect("written")
    .expect("not cancelled");
    let seconds = started.elapsed().as_secs_f64();
    let _ = std::fs::remove_dir_all(&dir);
    (ticks, seconds)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let cores = pool::default_workers();
    println!("sweep throughput: {ROUNDS} rounds each, medians; {cores} cores");
    for (kind, points, duration) in [(LawKind::SynTdeNftsmc, 16, 2.0), (LawKind::Linear, 16, 2.0)] {
        let plan = plan(kind, points, duration);
        let (mut b, mut one, mut all) = (Vec::new(), Vec::new(), Vec::new());
        for round in 0..ROUNDS {
            let (t, s) = bare(&plan);
            b.push(t as f64 / s);
            let (t, s) = pooled(&plan, 1, round);
            one.push(t as f64 / s);
            let (t, s) = pooled(&plan, cores, round);
            all.push(t as f64 / s);
        }
        let (b, one, all) = (median(b), median(one), median(all));
        println!(
            "{:<16} {points} points x {duration} s: bare engine {:.3} M ticks/s | pool 1 worker {:.3} M ticks/s ({:.2}x bare) | pool {cores} workers {:.3} M ticks/s total, {:.3} per core ({:.2}x bare, {:.2}x 1 worker)",
            kind.name(),
            b / 1e6,
            one / 1e6,
            one / b,
            all / 1e6,
            all / cores as f64 / 1e6,
            all / b,
            all / one
        );
    }
}
