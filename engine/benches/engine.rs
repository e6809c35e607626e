//! Benchmarks of the control core: one closed-loop tick per law, the law alone, the plant
//! alone, and the whole 20 s paper run (20,002 ticks, 10 RK4 substeps each).

use std::hint::black_box;
use std::time::{Duration, Instant};

use ckcm_control::{
    Controller, ControllerConfig, JointMeasurement, JointReference, LawKind, Vector,
};
use ckcm_engine::reproduction::{PaperOptions, paper_engine};
use ckcm_plant_interface::Plant;
use ckcm_plant_sim::{SimConfig, SimulatedCkcm};
use criterion::{BatchSize, Criterion, criterion_group, criterion_main};

fn tick(c: &mut Criterion) {
    let options = PaperOptions::default();
    let mut group = c.benchmark_group("tick");
    for kind in LawKind::ALL {
        group.bench_function(kind.name(), |b| {
            b.iter_custom(|iters| {
                let mut elapsed = Duration::ZERO;
                let mut left = iters;
                while left > 0 {
                    let mut engine = paper_engine(kind, &options).expect("valid setup");
                    let n = left.min(engine.total_ticks());
                    let start = Instant::now();
                    for _ in 0..n {
                        black_box(engine.step());
                    }
                    elapsed += start.elapsed();
                    left -= n;
                }
                elapsed
            })
        });
    }
    group.finish();
}

fn law_only(c: &mut Criterion) {
    let mut group = c.benchmark_group("controller_step");
    let measurement = JointMeasurement {
        q: Vector::<2>::new(0.5571, 0.5602),
        q_dot: Some(Vector::<2>::new(-0.11, 0.09)),
    };
    let reference = JointReference {
        q: Vector::<2>::new(0.5572, 0.5600),
        q_dot: Vector::<2>::new(-0.1101, 0.0899),
        q_ddot: Vector::<2>::new(0.3, -0.2),
    };
    for kind in LawKind::ALL {
        let mut controller =
            Controller::<2>::new(&ControllerConfig::paper(kind, 2)).expect("preset");
        group.bench_function(kind.name(), |b| {
            b.iter(|| controller.step(black_box(&measurement), black_box(&reference)))
        });
    }
    group.finish();
}

fn plant_only(c: &mut Criterion) {
    let mut group = c.benchmark_group("plant_advance");
    for substeps in [1, 10] {
        let mut plant = SimulatedCkcm::new(SimConfig {
            substeps,
            ..SimConfig::default()
        })
        .expect("default plant");
        let q0 = Vector::<2>::new(0.5573, 0.5596);
        plant.start_at_rest(&q0).expect("inside the workspace");
        // Hold gravity: the plant stays near q0 however many periods the bench runs.
        let hold = plant.true_model().gravity(&q0);
        plant.apply_force(&hold);
        group.bench_function(format!("{substeps}_rk4_substeps"), |b| {
            b.iter(|| plant.advance(black_box(9.999e-4)))
        });
    }
    group.finish();
}

fn paper_run(c: &mut Criterion) {
    let options = PaperOptions::default();
    let mut group = c.benchmark_group("paper_run_20s");
    group.sample_size(20);
    for kind in LawKind::ALL {
        group.bench_function(kind.name(), |b| {
            b.iter_batched(
                || paper_engine(kind, &options).expect("valid setup"),
                |mut engine| {
                    engine.run_to_end(|s| {
                        black_box(s);
                    });
                    engine.metrics().summary()
                },
                BatchSize::LargeInput,
            )
        });
    }
    group.bench_function("setup (workspace check of 20,002 ticks)", |b| {
        b.iter(|| paper_engine(LawKind::SynTdeNftsmc, &options).expect("valid setup"))
    });
    group.finish();
}

criterion_group!(benches, tick, law_only, plant_only, paper_run);
criterion_main!(benches);
