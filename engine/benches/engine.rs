//! Benchmarks of the control core: one closed-loop tick per law, the law alone, the plant
//! alone, the reference alone (the paper's closed form against a streamed buffer), and
//! the whole 20 s paper run (20,002 ticks, 10 RK4 substeps each).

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

/// One tick's reference work: the paper's closed form (the baseline) against a streamed
/// buffer of 100 Hz points (take in what arrived, drop what is played, interpolate, map
/// to the legs), cubic and linear.
fn reference_per_tick(c: &mut Criterion) {
    use ckcm_engine::setpoints::{Interpolation, StreamedReference};
    use ckcm_engine::{PlanarReference, Reference, Setpoint, StreamedSpec, setpoint_stream};
    use ckcm_plant_sim::{Kinematics, LegLimits, Trajectory, TrajectorySpec};

    const PERIOD: f64 = 1e-3;
    let kinematics = Kinematics::new(0.74, LegLimits::default());
    let mut group = c.benchmark_group("reference_per_tick");
    let planar = PlanarReference {
        trajectory: Trajectory::new(TrajectorySpec::Paper).expect("the paper's path"),
        kinematics,
    };
    group.bench_function("planar_paper", |b| {
        let mut k = 0u64;
        b.iter(|| {
            k += 1;
            black_box(planar.desired(black_box(k as f64 * PERIOD)))
        })
    });
    for interpolation in [Interpolation::Cubic, Interpolation::Linear] {
        // 40 s of points fed ahead: 40,000 ticks per reference, then a fresh one.
        let fresh = || {
            let (sender, feed) = setpoint_stream(4096);
            for k in 1..=4000u32 {
                let t_s = f64::from(k) * 0.01;
                let p = [
                    0.37 + 0.04 * (1.2 * t_s).sin(),
                    -0.45 + 0.02 * (2.4 * t_s).sin(),
                ];
                sender.push(Setpoint::at(t_s, p)).expect("within the bound");
            }
            let spec = StreamedSpec {
                interpolation,
                start_m: [0.37, -0.45],
                ..StreamedSpec::default()
            };
            (
                StreamedReference::new(spec, kinematics, PERIOD, feed),
                sender,
            )
        };
        group.bench_function(
            format!("streamed_{interpolation:?}_100hz").to_lowercase(),
            |b| {
                b.iter_custom(|iters| {
                    let mut elapsed = Duration::ZERO;
                    let mut left = iters;
                    while left > 0 {
                        let (mut reference, _sender) = fresh();
                        let n = left.min(40_000);
                        let start = Instant::now();
                        for k in 0..n {
                            let t_s = k as f64 * PERIOD;
                            black_box(reference.advance(k, t_s));
                            black_box(reference.desired(t_s));
                        }
                        elapsed += start.elapsed();
                        left -= n;
                    }
                    elapsed
                })
            },
        );
    }
    group.finish();
}

criterion_group!(
    benches,
    tick,
    law_only,
    plant_only,
    paper_run,
    reference_per_tick
);
criterion_main!(benches);
