//! The per-tick cost of a custom law: the example Syn-TDE-NFTSMC module (built by
//! examples/custom-laws/build.sh) against the built-in law, in the same closed loop on the
//! simulated plant (paper setup, 10 RK4 substeps) and as the controller step alone.
//!
//!   cargo bench -p ckcm-custom-law --bench custom_law

use std::hint::black_box;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use ckcm_control::{
    Controller, ControllerConfig, CustomLawParams, JointMeasurement, JointReference, LawKind,
    LawParams, Vector,
};
use ckcm_custom_law::ModuleStore;
use ckcm_engine::RunRecipe;
use criterion::{Criterion, criterion_group, criterion_main};

fn store_and_law() -> (ModuleStore, LawParams) {
    let path = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../target"))
        .join("custom-laws/syn_tde_nftsmc.wasm");
    let bytes = std::fs::read(&path).unwrap_or_else(|e| {
        panic!(
            "{} missing ({e}): run scripts/test --setup-only",
            path.display()
        )
    });
    let mut store = ModuleStore::new();
    let module = store
        .insert_bytes(&bytes)
        .expect("the example module compiles");
    let law = LawParams::Custom(CustomLawParams {
        module_sha256: module.sha256().to_owned(),
        params: Default::default(),
        fuel_per_tick: None,
    });
    (store, law)
}

fn tick(c: &mut Criterion) {
    let (store, law) = store_and_law();
    let builtin = RunRecipe::paper(LawKind::SynTdeNftsmc, 20.0);
    let mut custom = builtin.clone();
    custom.controller.law = law;
    let mut group = c.benchmark_group("tick");
    for (name, recipe, laws) in [
        ("builtin_syn_tde_nftsmc", &builtin, None),
        ("module_syn_tde_nftsmc", &custom, Some(&store)),
    ] {
        group.bench_function(name, |b| {
            b.iter_custom(|iters| {
                let mut elapsed = Duration::ZERO;
                let mut left = iters;
                while left > 0 {
                    let plant = recipe.simulated_plant().expect("valid plant");
                    let mut engine = match laws {
                        Some(laws) => recipe.engine_on_with(plant, laws),
                        None => recipe.engine_on(plant),
                    }
                    .expect("valid setup");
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
    let (store, law) = store_and_law();
    let measurement = JointMeasurement {
        q: Vector::<2>::new(0.5571, 0.5602),
        q_dot: Some(Vector::<2>::new(-0.11, 0.09)),
    };
    let reference = JointReference {
        q: Vector::<2>::new(0.5572, 0.5600),
        q_dot: Vector::<2>::new(-0.1101, 0.0899),
        q_ddot: Vector::<2>::new(0.3, -0.2),
    };
    let builtin = ControllerConfig::paper(LawKind::SynTdeNftsmc, 2);
    let mut custom = builtin.clone();
    custom.law = law;
    let mut group = c.benchmark_group("controller_step");
    for (name, config) in [
        ("builtin_syn_tde_nftsmc", &builtin),
        ("module_syn_tde_nftsmc", &custom),
    ] {
        let mut controller = Controller::<2>::with_laws(config, &store).expect("valid");
        group.bench_function(name, |b| {
            b.iter(|| controller.step(black_box(&measurement), black_box(&reference)))
        });
        assert!(controller.last_fault().is_none());
    }
    group.finish();
}

criterion_group!(benches, tick, law_only);
criterion_main!(benches);
