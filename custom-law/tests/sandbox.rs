//! The sandbox: each malformed module is refused at compile with its clear error, each
//! misbehaving law faults at its step with its kind, and the host goes on unharmed.

mod common;

use ckcm_control::{
    Controller, ControllerConfig, ExternalInput, ExternalLaw, ExternalLawSource, JointMeasurement,
    JointReference, LawFaultKind, LawKind, LawParams, Vector,
};
use ckcm_custom_law::{
    DEFAULT_FUEL_PER_TICK, LawModule, MAX_STORED_MODULES, ModuleError, ModuleStore, ParamDecl,
};
use common::{Fault, Shape, custom, faulting, module};
use sha2::{Digest, Sha256};

fn compile_error(shape: Shape) -> String {
    LawModule::compile(&module(&shape))
        .expect_err("the module must be refused")
        .to_string()
}

#[test]
fn a_good_module_declares_its_parameters_and_its_digest() {
    let bytes = module(&Shape::default());
    let law = LawModule::compile(&bytes).unwrap();
    let digest: String = Sha256::digest(&bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    assert_eq!(law.sha256(), digest);
    assert_eq!(law.bytes(), &bytes[..]);
    assert_eq!(
        law.declared_params(),
        &[
            ParamDecl {
                name: "kp".into(),
                default: Some(770.4),
                min: 0.0,
                max: 1e9
            },
            ParamDecl {
                name: "kd".into(),
                default: Some(20.0),
                min: 0.0,
                max: 1e9
            },
        ]
    );
}

#[test]
fn an_oversized_module_is_refused_with_its_size_and_the_cap() {
    let shape = Shape {
        custom_section: vec![0; 1_600_000],
        ..Shape::default()
    };
    let bytes = module(&shape);
    let error = LawModule::compile(&bytes).unwrap_err();
    assert_eq!(error, ModuleError::TooLarge { bytes: bytes.len() });
    assert_eq!(
        error.to_string(),
        "module: 1.5 MiB, the cap is 1 MiB (1048576 bytes)"
    );
}

#[test]
fn a_missing_export_is_named() {
    for name in [
        "ckcm_step",
        "ckcm_init",
        "memory",
        "ckcm_io",
        "ckcm_param_table",
    ] {
        let error = compile_error(Shape {
            omit_export: Some(name),
            ..Shape::default()
        });
        assert!(
            error.starts_with(&format!("module: missing export `{name}`")),
            "{error}"
        );
    }
}

#[test]
fn a_wrong_abi_version_is_refused() {
    let error = compile_error(Shape {
        abi_version: 2,
        ..Shape::default()
    });
    assert_eq!(error, "module: abi version 2, this daemon speaks 1");
}

#[test]
fn an_export_of_the_wrong_type_is_refused() {
    let error = compile_error(Shape {
        step_params: "(param i32)",
        ..Shape::default()
    });
    assert_eq!(
        error,
        "module: export `ckcm_step` must be () -> i32, is (i32) -> i32"
    );
}

#[test]
fn imports_and_non_wasm_bytes_are_refused() {
    let error = compile_error(Shape {
        import: true,
        ..Shape::default()
    });
    assert_eq!(
        error,
        "module: imports `env.pow`; a ckcm-law module may import nothing"
    );
    let error = LawModule::compile(b"(module)").unwrap_err().to_string();
    assert!(error.contains("no `\\0asm` header"), "{error}");
    let mut truncated = module(&Shape::default());
    truncated.truncate(truncated.len() / 2);
    let error = LawModule::compile(&truncated).unwrap_err().to_string();
    assert!(
        error.starts_with("module: not a valid WebAssembly binary"),
        "{error}"
    );
}

#[test]
fn a_memory_above_the_cap_is_refused_at_compile() {
    let error = compile_error(Shape {
        memory_pages: 17,
        ..Shape::default()
    });
    assert!(
        error.starts_with("module: cannot be instantiated")
            && error.contains("memory of 1114112 bytes asked, the cap is 1048576 bytes"),
        "{error}"
    );
}

#[test]
fn parameters_are_checked_against_the_declarations() {
    let mut store = ModuleStore::new();
    let law = store
        .insert_bytes(&module(&Shape {
            required_param: true,
            ..Shape::default()
        }))
        .unwrap();
    let errors = store
        .instantiate(&custom(law.sha256(), &[("kp", -1.0), ("ki", 3.0)]), 2, 1e-3)
        .err()
        .expect("refused");
    let text = errors.to_string();
    assert!(errors.names("params.ki"), "{text}");
    assert!(errors.names("params.kp"), "{text}");
    assert!(errors.names("params.gain"), "{text}");
    assert!(
        text.contains("params.ki: not declared by the module (it declares: kp, kd, gain)"),
        "{text}"
    );
    assert!(
        text.contains("params.kp: must be in [0, 1000000000], got -1"),
        "{text}"
    );
    assert!(
        text.contains("params.gain: required: the module declares no default"),
        "{text}"
    );
    let unknown = store
        .instantiate(&custom(&"0".repeat(64), &[]), 2, 1e-3)
        .err()
        .expect("refused");
    assert!(unknown.names("module_sha256"), "{unknown}");
    store
        .instantiate(&custom(law.sha256(), &[("gain", 0.5)]), 2, 1e-3)
        .expect("all given or defaulted, in range");
}

fn input<'a>(t_s: f64, state: &'a [[f64; 2]; 6]) -> ExternalInput<'a> {
    ExternalInput {
        t_s,
        interval_s: 1e-3,
        q: &state[0],
        q_dot: &state[1],
        q_d: &state[2],
        q_dot_d: &state[3],
        q_ddot_d: &state[4],
        tau_prev: &state[5],
    }
}

const STATE: [[f64; 2]; 6] = [
    [0.5, 0.6],
    [0.01, -0.02],
    [0.51, 0.59],
    [0.0, 0.0],
    [0.0, 0.0],
    [0.0, 0.0],
];

fn law_for(bytes: &[u8]) -> Box<dyn ExternalLaw> {
    let module = LawModule::compile(bytes).unwrap();
    ExternalLawSource::instantiate(&module, &custom(module.sha256(), &[]), 2, 1e-3).unwrap()
}

#[test]
fn a_pd_law_steps_to_its_formula() {
    let mut law = law_for(&module(&Shape::default()));
    let out = law.step(&input(0.0, &STATE)).unwrap();
    for i in 0..2 {
        let expected = 770.4 * (STATE[2][i] - STATE[0][i]) + 20.0 * (STATE[3][i] - STATE[1][i]);
        assert_eq!(out.force[i].to_bits(), expected.to_bits(), "joint {i}");
    }
    assert_eq!((out.n, out.s, out.h_hat), (2, None, None));
}

#[test]
fn each_misbehaviour_faults_with_its_kind_and_the_host_goes_on() {
    let cases = [
        (Fault::Trap, LawFaultKind::Trap, "wasm `unreachable`"),
        (Fault::Overrun, LawFaultKind::BudgetExceeded, "fuel"),
        (
            Fault::MemoryGrab,
            LawFaultKind::MemoryLimit,
            "the cap is 1048576 bytes",
        ),
        (
            Fault::ReturnCode,
            LawFaultKind::Trap,
            "ckcm_step returned 7",
        ),
    ];
    for (fault, kind, detail) in cases {
        let mut law = law_for(&faulting(fault, 0.01));
        let before = law
            .step(&input(0.0, &STATE))
            .expect("no fault before t = 0.01");
        assert!(before.force[0].is_finite());
        let error = law.step(&input(0.02, &STATE)).unwrap_err();
        assert_eq!(error.kind, kind, "{fault:?}: {error}");
        assert!(error.detail.contains(detail), "{fault:?}: {error}");
        // A fresh instance of the same module runs again (the host is unharmed).
        let mut again = law.fresh().unwrap();
        again.step(&input(0.0, &STATE)).unwrap();
        law.reset();
        law.step(&input(0.0, &STATE)).unwrap();
    }
}

#[test]
fn a_nan_force_is_a_non_finite_fault_of_the_controller() {
    let bytes = faulting(Fault::NanForce, 0.0);
    let module = LawModule::compile(&bytes).unwrap();
    let mut config = ControllerConfig::paper(LawKind::Linear, 2);
    config.law = LawParams::Custom(custom(module.sha256(), &[]));
    let refused = Controller::<2>::new(&config).unwrap_err().to_string();
    assert_eq!(
        refused,
        "law.custom: needs its module: build with Controller::with_laws"
    );
    let mut controller = Controller::<2>::with_laws(&config, &module).unwrap();
    let q = Vector::<2>::new(0.5, 0.6);
    let out = controller.step(
        &JointMeasurement {
            q,
            q_dot: Some(Vector::<2>::zeros()),
        },
        &JointReference {
            q,
            q_dot: Vector::<2>::zeros(),
            q_ddot: Vector::<2>::zeros(),
        },
    );
    assert_eq!(
        out.force,
        Vector::<2>::zeros(),
        "a faulted tick commands zero"
    );
    let fault = controller.last_fault().expect("faulted");
    assert_eq!(fault.kind, LawFaultKind::NonFinite);
    assert_eq!(fault.detail, "force[1] = NaN");
    controller.reset();
    assert!(controller.last_fault().is_none());
}

#[test]
fn the_budget_is_counted_in_fuel_the_same_way_every_time() {
    let bytes = faulting(Fault::Busy, 0.0);
    let module = LawModule::compile(&bytes).unwrap();
    let params = custom(module.sha256(), &[]);
    let mut a = module.instantiate(&params, 2, 1e-3).unwrap();
    let mut b = module.instantiate(&params, 2, 1e-3).unwrap();
    a.step(&input(0.0, &STATE)).unwrap();
    b.step(&input(0.0, &STATE)).unwrap();
    let used = a.fuel_used_last_step().unwrap();
    assert!(used > 1000 && used < DEFAULT_FUEL_PER_TICK / 10, "{used}");
    assert_eq!(b.fuel_used_last_step(), Some(used));
    // A budget well below what the step needs overruns (fuel is checked at function
    // entries and loop heads, so straight-line code a few units short may finish).
    let mut tight = params.clone();
    tight.fuel_per_tick = Some(used / 4);
    let mut law = module.instantiate(&tight, 2, 1e-3).unwrap();
    let error = law.step(&input(0.0, &STATE)).unwrap_err();
    assert_eq!(error.kind, LawFaultKind::BudgetExceeded);
}

#[test]
fn the_store_is_bounded_and_keeps_one_copy_per_digest() {
    let mut store = ModuleStore::new();
    for k in 0..MAX_STORED_MODULES {
        let shape = Shape {
            custom_section: (k as u32).to_le_bytes().to_vec(),
            ..Shape::default()
        };
        store.insert_bytes(&module(&shape)).unwrap();
    }
    assert_eq!(store.len(), MAX_STORED_MODULES);
    let first = module(&Shape {
        custom_section: 0u32.to_le_bytes().to_vec(),
        ..Shape::default()
    });
    store
        .insert_bytes(&first)
        .expect("already kept: no room needed");
    let one_more = module(&Shape {
        custom_section: u32::MAX.to_le_bytes().to_vec(),
        ..Shape::default()
    });
    let error = store.insert_bytes(&one_more).unwrap_err();
    assert_eq!(error, ModuleError::StoreFull(MAX_STORED_MODULES));
    let sha = LawModule::compile(&first).unwrap().sha256().to_owned();
    assert!(store.remove(&sha).is_some());
    store.insert_bytes(&one_more).unwrap();
    assert_eq!(store.len(), MAX_STORED_MODULES);
}
