//! The tuning study of docs/tuning.md: each of the five laws tuned on the simulation
//! twin with the same budget (by default 2,000 runs of 20 s, the paper's setup: Table 1
//! plant, (52), L = 9.999e-4 s, no saturation), the two sliding-mode laws once with
//! sign(s) and once with a boundary layer sat(s/φ), φ tuned; then every Table 2 and tuned
//! controller under mass scale 0.5-1.5, sensor noise and a step disturbance. Writes the
//! tunings (JSON) and the robustness sweeps (results files) into --out, and prints the
//! tables. Nothing here knows the paper's numbers: the comparison tables come from
//! `ckcm_control::paper`.
//!
//! `cargo run --release -p ckcm-sweep --example study -- --out study`

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use anyhow::{Context, Result};
use ckcm_control::{LawKind, Switching};
use ckcm_sweep::results::{self, ResultsReader};
use ckcm_sweep::tune::objective::Objective;
use ckcm_sweep::tune::space::{Kind, Param, Scale};
use ckcm_sweep::tune::{TuneResult, TuneSpec, tune};
use ckcm_sweep::{PointSetup, SweepPlan, Value, pool};
use clap::Parser;

#[derive(Parser)]
struct Args {
    /// Where the tunings and the robustness results go.
    #[arg(long)]
    out: PathBuf,
    /// Runs each tuning may spend.
    #[arg(long, default_value_t = 2000)]
    budget: u64,
    /// Each run's length, s.
    #[arg(long, default_value_t = 20.0)]
    duration: f64,
    /// Worker threads (default: every core).
    #[arg(long)]
    workers: Option<usize>,
    /// The optimizers' seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

fn p(target: &str, low: f64, high: f64, scale: Scale, kind: Kind) -> Param {
    Param {
        target: target.into(),
        low,
        high,
        scale,
        kind,
    }
}

/// What is tuned for each law: every gain of its table, in wide ranges around Table 2's.
fn params(kind: LawKind, boundary_layer: bool) -> Vec<Param> {
    use Kind::{Odd, Real};
    use Scale::{Linear, Log};
    let mut v = vec![p("gains.mbar", 0.01, 1.0, Log, Real)];
    match kind {
        // A custom law's parameters are its module's; the study tunes the paper's five.
        LawKind::Custom => {}
        LawKind::Linear | LawKind::TdeLinear => {
            v.push(p("gains.kp", 1e2, 1e7, Log, Real));
            v.push(p("gains.kd", 1.0, 1e4, Log, Real));
        }
        LawKind::SynTdeLinear => {
            v.push(p("gains.kp", 1e2, 1e7, Log, Real));
            v.push(p("gains.kd", 1.0, 1e4, Log, Real));
            v.push(p("gains.alpha", 0.01, 0.99, Linear, Real));
        }
        LawKind::SynTdeSmc => {
            v.push(p("gains.k1", 1e-3, 1e3, Log, Real));
            v.push(p("gains.ke", 1e-1, 1e4, Log, Real));
            v.push(p("gains.ksw", 1e-3, 1e3, Log, Real));
            v.push(p("gains.alpha", 0.01, 0.99, Linear, Real));
        }
        LawKind::SynTdeNftsmc => {
            v.push(p("gains.k1", 1e-2, 1e4, Log, Real));
            v.push(p("gains.k2", 1e-2, 1e3, Log, Real));
            v.push(p("gains.k", 1e-3, 1e3, Log, Real));
            v.push(p("gains.ksw", 1e-3, 1e3, Log, Real));
            v.push(p("gains.alpha", 0.01, 0.99, Linear, Real));
            v.push(p("gains.p1", 3.0, 39.0, Linear, Odd));
            v.push(p("gains.q1", 3.0, 39.0, Linear, Odd));
            v.push(p("gains.p2", 3.0, 39.0, Linear, Odd));
            v.push(p("gains.q2", 3.0, 39.0, Linear, Odd));
        }
    }
    if boundary_layer {
        v.push(p("switching.phi", 1e-5, 1.0, Log, Real));
    }
    v
}

fn base(kind: LawKind, duration_s: f64, boundary_layer: bool) -> PointSetup {
    let mut b = PointSetup::paper(kind, duration_s);
    if boundary_layer {
        b.controller.law.set_switching(Switching::Sat { phi: 0.01 });
    }
    b
}

/// The robustness points: their labels, and each one's values of
/// [`ROBUST_TARGETS`] (the base has a step of 0 N at 10 s, so that a point can set it).
const ROBUST_TARGETS: [&str; 4] = [
    "mass_scale",
    "sensor.position_noise_std_m",
    "seed",
    "disturbance.step.force_n",
];

fn robust_points() -> Vec<(String, [f64; 4])> {
    let mut v: Vec<(String, [f64; 4])> = [0.5, 0.75, 1.0, 1.25, 1.5]
        .iter()
        .map(|m| (format!("mass ×{m}"), [*m, 0.0, 0.0, 0.0]))
        .collect();
    v.push(("noise 1 µm".into(), [1.0, 1e-6, 1.0, 0.0]));
    v.push(("step 5 N @10 s".into(), [1.0, 0.0, 0.0, 5.0]));
    v
}

/// Runs `controller`'s robustness points into `path` and returns each point's mean
/// AATE (µm), or its outcome word when it did not complete.
fn robustness(setup: &PointSetup, path: &std::path::Path, workers: usize) -> Result<Vec<String>> {
    let mut base = setup.clone();
    base.plant.disturbance.step = Some(ckcm_plant_sim::disturbance::StepDisturbance {
        start_s: 10.0,
        force_n: [0.0, 0.0],
    });
    let points = robust_points();
    let plan = SweepPlan {
        version: ckcm_sweep::plan::PLAN_VERSION,
        base,
        axes: ROBUST_TARGETS
            .iter()
            .map(|t| ckcm_sweep::Axis {
                target: (*t).into(),
                values: None,
            })
            .collect(),
        combine: ckcm_sweep::Combine::Product,
        points: Some(
            points
                .iter()
                .map(|(_, v)| v.iter().map(|x| Value::Number(*x)).collect())
                .collect(),
        ),
        shards: 1,
    }
    .check()
    .map_err(|e| anyhow::anyhow!("{e}"))?;
    let _ = std::fs::remove_file(path);
    results::run_to_file(
        &plan,
        0..plan.len(),
        workers,
        &Arc::new(AtomicBool::new(false)),
        path,
        |_| {},
    )?;
    let (_, mut reader) = ResultsReader::open(path)?;
    let mut cells = Vec::new();
    while let Some(row) = reader.next_row()? {
        cells.push(match (&row.outcome, &row.metrics) {
            (ckcm_sweep::Outcome::Completed, Some(m)) => {
                format!("{:.3}", (m.aate_mm[0] + m.aate_mm[1]) / 2.0 * 1e3)
            }
            (o, _) => o.word().to_owned(),
        });
    }
    Ok(cells)
}

fn um(v: &[f64]) -> String {
    format!("{:.3} / {:.3}", v[0] * 1e3, v[1] * 1e3)
}

fn main() -> Result<()> {
    let args = Args::parse();
    let workers = args.workers.unwrap_or_else(pool::default_workers);
    std::fs::create_dir_all(&args.out)?;
    let configs: Vec<(LawKind, bool)> = vec![
        (LawKind::Linear, false),
        (LawKind::TdeLinear, false),
        (LawKind::SynTdeLinear, false),
        (LawKind::SynTdeSmc, false),
        (LawKind::SynTdeSmc, true),
        (LawKind::SynTdeNftsmc, false),
        (LawKind::SynTdeNftsmc, true),
    ];
    let mut tuned: Vec<(String, TuneResult)> = Vec::new();
    for (kind, layer) in &configs {
        let name = format!("{}{}", kind.name(), if *layer { "+sat" } else { "" });
        let spec = TuneSpec {
            base: base(*kind, args.duration, *layer),
            params: params(*kind, *layer),
            scenario_targets: vec![],
            scenarios: vec![],
            objective: Objective::default(),
            budget: args.budget,
            polish_share: 0.2,
            population: 0,
            seed: args.seed,
        };
        let started = Instant::now();
        let result = tune(&spec, workers, &Arc::new(AtomicBool::new(false)), |_| {})
            .with_context(|| name.clone())?;
        eprintln!(
            "{name}: {} runs ({} refused) in {:.1} s: AATE {:.4} µm (Table 2: {:.4} µm)",
            result.runs,
            result.refused,
            started.elapsed().as_secs_f64(),
            result.best.aate_mm * 1e3,
            result.start.aate_mm * 1e3
        );
        std::fs::write(
            args.out.join(format!("tuned-{name}.json")),
            serde_json::to_string_pretty(&result)?,
        )?;
        tuned.push((name, result));
    }
    // The tuned gains at the nominal point, next to Table 2's and the printed values.
    println!(
        "| law | tuned (runs) | AATE e1 / e2, µm: Table 2 gains | tuned | printed | AAEE e1 / e2, N: Table 2 gains | tuned | printed | mean abs dtau, N: Table 2 | tuned |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    let mut nominal = Vec::new();
    for ((kind, layer), (name, result)) in configs.iter().zip(&tuned) {
        let run = |setup: &PointSetup| -> Result<ckcm_engine::MetricsSummary> {
            let mut engine = setup.engine().map_err(|e| anyhow::anyhow!("{e}"))?;
            engine.run_to_end(|_| {});
            Ok(engine.metrics().summary())
        };
        let table2 = run(&base(*kind, args.duration, *layer))?;
        let mut tuned_setup = base(*kind, args.duration, *layer);
        tuned_setup.controller = result.controller.clone();
        let tuned_m = run(&tuned_setup)?;
        let printed = ckcm_control::paper::printed_aate_mm(*kind);
        let printed_aaee = ckcm_control::paper::printed_aaee_n(*kind);
        let n = |v: &Option<Vec<f64>>| {
            v.as_ref()
                .map_or("—".into(), |v| format!("{:.4} / {:.4}", v[0], v[1]))
        };
        println!(
            "| {name} | {} | {} | {} | {} | {} | {} | {} | {:.4} | {:.4} |",
            result.runs,
            um(&table2.aate_mm),
            um(&tuned_m.aate_mm),
            um(&printed),
            n(&table2.aaee_n),
            n(&tuned_m.aaee_n),
            printed_aaee.map_or("—".into(), |v| format!("{:.4} / {:.4}", v[0], v[1])),
            (table2.chattering_n[0] + table2.chattering_n[1]) / 2.0,
            (tuned_m.chattering_n[0] + tuned_m.chattering_n[1]) / 2.0,
        );
        nominal.push((
            name.clone(),
            (tuned_m.aate_mm[0] + tuned_m.aate_mm[1]) / 2.0,
            tuned_setup,
        ));
    }
    let mut rank: Vec<_> = nominal.iter().map(|(n, a, _)| (n.clone(), *a)).collect();
    rank.sort_by(|a, b| a.1.total_cmp(&b.1));
    println!();
    println!(
        "Ranked by tuned mean AATE: {}",
        rank.iter()
            .map(|(n, a)| format!("{n} {:.3} µm", a * 1e3))
            .collect::<Vec<_>>()
            .join(", ")
    );
    println!();
    let labels: Vec<String> = robust_points().into_iter().map(|(l, _)| l).collect();
    println!("| controller | {} |", labels.join(" | "));
    println!("|---|{}", "---|".repeat(labels.len()));
    for ((kind, layer), (name, _, tuned_setup)) in configs.iter().zip(&nominal) {
        for (which, setup) in [
            ("Table 2", base(*kind, args.duration, *layer)),
            ("tuned", tuned_setup.clone()),
        ] {
            let path = args
                .out
                .join(format!("robust-{name}-{}.jsonl", which.replace(' ', "")));
            let cells = robustness(&setup, &path, workers)?;
            println!("| {name} ({which}) | {} |", cells.join(" | "));
        }
    }
    Ok(())
}
