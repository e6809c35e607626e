//! Custom laws in the closed loop: a fault halts the run `ControllerFault` at its tick
//! in the safe state; the example Syn-TDE-NFTSMC module tracks the paper's path as the
//! built-in law does; a module swapped in at a tick commands from that tick.

mod common;

use ckcm_control::{Controller, LawFaultKind, LawKind, LawParams};
use ckcm_custom_law::{LawModule, ModuleStore};
use ckcm_engine::{EngineState, HaltRule, RunRecipe, SafeState};
use common::{Fault, custom, example, faulting};

/// The paper's recipe with a custom law of `module` and `params`.
fn custom_recipe(module: &LawModule, params: &[(&str, f64)], duration_s: f64) -> RunRecipe {
    let mut recipe = RunRecipe::paper(LawKind::SynTdeNftsmc, duration_s);
    recipe.controller.law = LawParams::Custom(custom(module.sha256(), params));
    recipe
}

#[test]
fn a_recipe_with_a_custom_law_needs_a_source_of_modules() {
    let module = LawModule::compile(&faulting(Fault::None, 0.0)).unwrap();
    let recipe = custom_recipe(&module, &[], 0.1);
    let error = recipe.engine().err().expect("refused").to_string();
    assert_eq!(
        error,
        "controller: law.custom: needs its module: build with Controller::with_laws"
    );
    let empty = ModuleStore::new();
    let error = recipe
        .engine_on_with(recipe.simulated_plant().unwrap(), &empty)
        .err()
        .expect("refused")
        .to_string();
    assert!(
        error.starts_with("controller: law.custom.module_sha256: no module"),
        "{error}"
    );
}

#[test]
fn each_fault_halts_the_run_at_its_tick_in_the_safe_state() {
    // t_k = k L ≥ 0.05 s first at k = 51 (L = 9.999e-4 s).
    let fault_tick = 51;
    let cases = [
        (Fault::Trap, LawFaultKind::Trap),
        (Fault::Overrun, LawFaultKind::BudgetExceeded),
        (Fault::NanForce, LawFaultKind::NonFinite),
        (Fault::MemoryGrab, LawFaultKind::MemoryLimit),
        (Fault::ReturnCode, LawFaultKind::Trap),
    ];
    for (fault, kind) in cases {
        let mut store = ModuleStore::new();
        let module = store.insert_bytes(&faulting(fault, 0.05)).unwrap();
        let recipe = custom_recipe(&module, &[], 0.2);
        let mut engine = recipe
            .engine_on_with(recipe.simulated_plant().unwrap(), &store)
            .unwrap();
        let mut samples = Vec::new();
        engine.run_to_end(|s| samples.push(*s));
        let EngineState::Halted(halt) = engine.state() else {
            panic!("{fault:?}: expected a halt, got {:?}", engine.state());
        };
        assert_eq!(halt.rule, HaltRule::ControllerFault, "{fault:?}");
        assert_eq!((halt.tick, halt.trigger_tick), (fault_tick, fault_tick));
        assert_eq!(halt.value, f64::from(kind.code()));
        assert_eq!(samples.len() as u64, fault_tick + 1, "{fault:?}");
        let last = samples.last().unwrap();
        assert_eq!(last.force.as_slice(), &[0.0, 0.0], "{fault:?}: zero force");
        assert!(samples[..50].iter().all(|s| s.force[0] != 0.0));
        let detail = engine.controller().last_fault().expect("the fault is kept");
        assert_eq!(detail.kind, kind, "{fault:?}: {detail}");
    }
}

#[test]
fn a_fault_under_a_hold_policy_holds_the_position() {
    let mut store = ModuleStore::new();
    let module = store.insert_bytes(&faulting(Fault::Trap, 0.05)).unwrap();
    let mut recipe = custom_recipe(&module, &[], 0.2);
    recipe.safe_state = SafeState::Hold {
        kp_n_per_m: 500.0,
        kd_n_s_per_m: 20.0,
        ticks: 10,
    };
    let mut engine = recipe
        .engine_on_with(recipe.simulated_plant().unwrap(), &store)
        .unwrap();
    let mut samples = Vec::new();
    engine.run_to_end(|s| samples.push(*s));
    assert_eq!(
        samples.len(),
        51 + 1 + 10,
        "the halt tick, then 10 hold ticks"
    );
    match engine.state() {
        EngineState::Halted(h) => assert_eq!((h.rule, h.tick), (HaltRule::ControllerFault, 51)),
        other => panic!("expected the halt after the hold, got {other:?}"),
    }
    assert!(samples[52..].iter().all(|s| s.q_d == samples[52].q_d));
}

/// AATE of a run, per joint, mm, and its forces.
fn run(recipe: &RunRecipe, laws: Option<&ModuleStore>) -> (Vec<f64>, Vec<[f64; 2]>) {
    let plant = recipe.simulated_plant().unwrap();
    let mut engine = match laws {
        Some(laws) => recipe.engine_on_with(plant, laws).unwrap(),
        None => recipe.engine_on(plant).unwrap(),
    };
    let expected = if laws.is_some() {
        LawKind::Custom
    } else {
        LawKind::SynTdeNftsmc
    };
    assert_eq!(engine.controller().kind(), expected);
    let mut forces = Vec::new();
    let state = engine.run_to_end(|s| forces.push([s.force[0], s.force[1]]));
    assert_eq!(state, EngineState::Finished);
    (engine.metrics().summary().aate_mm, forces)
}

#[test]
fn the_example_syn_tde_nftsmc_module_tracks_as_the_built_in_law() {
    let mut store = ModuleStore::new();
    let module = store.insert_bytes(&example("syn_tde_nftsmc")).unwrap();
    let duration_s = 2.0;
    let builtin = RunRecipe::paper(LawKind::SynTdeNftsmc, duration_s);
    let (aate_builtin, force_builtin) = run(&builtin, None);
    let (aate_custom, force_custom) = run(&custom_recipe(&module, &[], duration_s), Some(&store));
    let mut max_dtau: f64 = 0.0;
    let mut identical = 0;
    for (a, b) in force_builtin.iter().zip(&force_custom) {
        for i in 0..2 {
            max_dtau = max_dtau.max((a[i] - b[i]).abs());
            identical += usize::from(a[i].to_bits() == b[i].to_bits());
        }
    }
    eprintln!(
        "AATE built-in {aate_builtin:?} mm, module {aate_custom:?} mm; max |Δτ| {max_dtau:e} N; \
         {identical} of {} force values bit for bit",
        2 * force_builtin.len()
    );
    for i in 0..2 {
        let ratio = aate_custom[i] / aate_builtin[i];
        assert!(
            (ratio - 1.0).abs() < 0.01,
            "joint {i}: module AATE {} mm against built-in {} mm",
            aate_custom[i],
            aate_builtin[i]
        );
    }
    assert_eq!(force_custom.len(), force_builtin.len());
}

/// Forces of the two runs compared: the largest |Δτ| and how many values are equal bit
/// for bit.
fn compare(a: &[[f64; 2]], b: &[[f64; 2]]) -> (f64, usize) {
    let mut max_dtau: f64 = 0.0;
    let mut identical = 0;
    for (a, b) in a.iter().zip(b) {
        for i in 0..2 {
            max_dtau = max_dtau.max((a[i] - b[i]).abs());
            identical += usize::from(a[i].to_bits() == b[i].to_bits());
        }
    }
    (max_dtau, identical)
}

#[test]
fn over_the_whole_paper_run_the_module_tracks_as_the_built_in_law() {
    // 20 s of (52), with sign(s) as printed and with a boundary layer sat(s/φ).
    let mut store = ModuleStore::new();
    let module = store.insert_bytes(&example("syn_tde_nftsmc")).unwrap();
    for (switching, phi, tolerance) in [(0.0, None, 0.01_f64), (1.0, Some(0.01), 1e-9)] {
        let mut builtin = RunRecipe::paper(LawKind::SynTdeNftsmc, 20.0);
        if let Some(phi) = phi {
            builtin
                .controller
                .law
                .set_switching(ckcm_control::Switching::Sat { phi });
        }
        let (aate_builtin, force_builtin) = run(&builtin, None);
        let params = [("switching", switching), ("phi", phi.unwrap_or(0.01))];
        let (aate_custom, force_custom) = run(&custom_recipe(&module, &params, 20.0), Some(&store));
        let (max_dtau, identical) = compare(&force_builtin, &force_custom);
        // The baseline: the built-in law against itself with K_sw one ulp larger, what
        // a last-bit difference does to this closed loop.
        let mut nudged = builtin.clone();
        if let LawParams::SynTdeNftsmc(p) = &mut nudged.controller.law {
            p.ksw = p
                .ksw
                .iter()
                .map(|k| f64::from_bits(k.to_bits() + 1))
                .collect();
        }
        let (aate_nudged, _) = run(&nudged, None);
        eprintln!(
            "20 s, switching {switching}: built-in with K_sw + 1 ulp: AATE {aate_nudged:?} mm \
             (ratio {:?})",
            [
                aate_nudged[0] / aate_builtin[0],
                aate_nudged[1] / aate_builtin[1]
            ]
        );
        eprintln!(
            "20 s, switching {switching}: AATE built-in {aate_builtin:?} mm, module \
             {aate_custom:?} mm; max |Δτ| {max_dtau:e} N; {identical} of {} force values \
             bit for bit",
            2 * force_builtin.len()
        );
        // The module within the tolerance, or within twice what one ulp does to the
        // built-in law itself (sign(s) chattering makes the 20 s AATE that sensitive).
        for i in 0..2 {
            let ratio = aate_custom[i] / aate_builtin[i];
            let own = (aate_nudged[i] / aate_builtin[i] - 1.0).abs();
            assert!(
                (ratio - 1.0).abs() <= tolerance.max(2.0 * own),
                "switching {switching}, joint {i}: ratio {ratio}, one ulp's {own}"
            );
        }
    }
}

#[test]
fn the_example_pd_module_runs_the_paper_path() {
    let mut store = ModuleStore::new();
    let module = store.insert_bytes(&example("pd")).unwrap();
    let (aate, forces) = run(&custom_recipe(&module, &[], 1.0), Some(&store));
    assert_eq!(forces.len(), 1000);
    // A PD without feedforward tracks, if loosely: millimetres, not metres.
    assert!(aate.iter().all(|a| a.is_finite() && *a < 20.0), "{aate:?}");
}

#[test]
fn a_module_swapped_in_at_a_tick_commands_from_that_tick() {
    let mut store = ModuleStore::new();
    let module = store.insert_bytes(&faulting(Fault::None, 0.0)).unwrap();
    let builtin = RunRecipe::paper(LawKind::SynTdeNftsmc, 0.5);
    let mut reference = builtin.engine().unwrap();
    let mut engine = builtin.engine().unwrap();
    let swap_tick = 200;
    let mut config = builtin.controller.clone();
    config.law = LawParams::Custom(custom(module.sha256(), &[("kp", 300.0), ("kd", 0.0)]));
    let mut incoming = Controller::<2>::with_laws(&config, &store).unwrap();
    for k in 0..400u64 {
        if k == swap_tick {
            assert_eq!(engine.swap_controller_parameters(&mut incoming), Some(k));
            assert_eq!(engine.controller().kind(), LawKind::Custom);
        }
        let sample = engine.step().unwrap();
        let before = reference.step().unwrap();
        if k < swap_tick {
            assert_eq!(format!("{sample:?}"), format!("{before:?}"), "tick {k}");
        } else {
            for i in 0..2 {
                // kd = 0: τ = kp e, in the same floating-point operations.
                let expected = 300.0 * sample.e[i];
                assert_eq!(sample.force[i].to_bits(), expected.to_bits(), "tick {k}");
            }
        }
    }
    // The old law left with `incoming`, to be dropped off the loop.
    assert_eq!(incoming.kind(), LawKind::SynTdeNftsmc);
    // A custom configuration without its instance is refused, changing nothing.
    let refused = engine.update_controller(&config).unwrap_err().to_string();
    assert!(
        refused.contains("law.custom: needs its module"),
        "{refused}"
    );
    assert_eq!(engine.controller().kind(), LawKind::Custom);
}

#[test]
fn the_default_budget_is_ten_times_what_the_example_law_needs() {
    use ckcm_control::{ExternalInput, ExternalLaw};
    let module = LawModule::compile(&example("syn_tde_nftsmc")).unwrap();
    let mut law = module
        .instantiate(&custom(module.sha256(), &[]), 2, 9.999e-4)
        .unwrap();
    let mut most = 0;
    for k in 0..100 {
        let t = k as f64 * 9.999e-4;
        let q = [0.5571 + 1e-4 * t, 0.5602 - 1e-4 * t];
        let state = [
            [-0.11, 0.09],
            [0.5572, 0.56],
            [-0.1101, 0.0899],
            [0.3, -0.2],
            [1.0, -1.0],
        ];
        let out = law
            .step(&ExternalInput {
                t_s: t,
                interval_s: 9.999e-4,
                q: &q,
                q_dot: &state[0],
                q_d: &state[1],
                q_dot_d: &state[2],
                q_ddot_d: &state[3],
                tau_prev: &state[4],
            })
            .unwrap();
        assert!(out.s.is_some() && out.h_hat.is_some());
        most = most.max(law.fuel_used_last_step().unwrap());
    }
    eprintln!(
        "syn_tde_nftsmc uses at most {most} fuel a tick; the default budget is {}",
        ckcm_custom_law::DEFAULT_FUEL_PER_TICK
    );
    assert!(
        most > 0 && 10 * most <= ckcm_custom_law::DEFAULT_FUEL_PER_TICK,
        "{most}"
    );
}
