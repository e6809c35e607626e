//! A controller stepping an external law (a plain Rust one here, as the sandboxed
//! modules of ckcm-custom-law are): what it is handed, what it reports, how it is built,
//! cloned, swapped and refused.

use ckcm_control::{
    Controller, ControllerConfig, CustomLawParams, ExternalInput, ExternalLaw, ExternalLawSource,
    ExternalOutput, FieldErrors, JointMeasurement, JointReference, LawFault, LawFaultKind, LawKind,
    LawParams, MAX_JOINTS, Vector,
};

/// τ_i = gain · e_i + (ticks stepped so far); s = e, Ĥ = τ_prev; faults from a given tick.
struct Counting {
    gain: f64,
    steps: u64,
    fault_at: Option<u64>,
    mbar: Option<f64>,
    last_input: Option<[f64; 4]>,
}

impl ExternalLaw for Counting {
    fn step(&mut self, input: &ExternalInput<'_>) -> Result<ExternalOutput, LawFault> {
        if self.fault_at == Some(self.steps) {
            return Err(LawFault::new(LawFaultKind::BudgetExceeded, "out of fuel"));
        }
        let mut out = ExternalOutput {
            n: input.q.len(),
            force: [0.0; MAX_JOINTS],
            s: Some([0.0; MAX_JOINTS]),
            h_hat: Some([0.0; MAX_JOINTS]),
        };
        for i in 0..input.q.len() {
            let e = input.q_d[i] - input.q[i];
            out.force[i] = self.gain * e + self.steps as f64;
            out.s.as_mut().unwrap()[i] = e;
            out.h_hat.as_mut().unwrap()[i] = input.tau_prev[i];
        }
        self.last_input = Some([
            input.t_s,
            input.interval_s,
            input.q_dot[0],
            input.tau_prev[0],
        ]);
        self.steps += 1;
        Ok(out)
    }

    fn reset(&mut self) {
        self.steps = 0;
    }

    fn fresh(&self) -> Result<Box<dyn ExternalLaw>, LawFault> {
        Ok(Box::new(Counting {
            steps: 0,
            last_input: None,
            ..*self
        }))
    }

    fn mbar(&self) -> Option<f64> {
        self.mbar
    }
}

struct Source {
    mbar: Option<f64>,
    fault_at: Option<u64>,
}

impl ExternalLawSource for Source {
    fn instantiate(
        &self,
        params: &CustomLawParams,
        n_joints: usize,
        _period_s: f64,
    ) -> Result<Box<dyn ExternalLaw>, FieldErrors> {
        assert_eq!(n_joints, 2);
        let gain = *params
            .params
            .get("gain")
            .ok_or_else(|| FieldErrors::new("params.gain", "required"))?;
        Ok(Box::new(Counting {
            gain,
            steps: 0,
            fault_at: self.fault_at,
            mbar: self.mbar,
            last_input: None,
        }))
    }
}

fn config(gain: Option<f64>) -> ControllerConfig {
    let mut config = ControllerConfig::paper(LawKind::SynTdeNftsmc, 2);
    config.law = LawParams::Custom(CustomLawParams {
        module_sha256: "ab".repeat(32),
        params: gain.map(|g| ("gain".to_owned(), g)).into_iter().collect(),
        fuel_per_tick: None,
    });
    config.preload_n = Some(vec![1.5, -1.5]);
    config
}

const SOURCE: Source = Source {
    mbar: Some(0.1),
    fault_at: None,
};

fn step(controller: &mut Controller<2>) -> ckcm_control::ControlOutput<2> {
    controller.step(
        &JointMeasurement {
            q: Vector::<2>::new(0.5, 0.6),
            q_dot: Some(Vector::<2>::new(0.25, -0.25)),
        },
        &JointReference {
            q: Vector::<2>::new(0.51, 0.59),
            q_dot: Vector::<2>::zeros(),
            q_ddot: Vector::<2>::zeros(),
        },
    )
}

#[test]
fn the_law_gets_the_tick_and_the_previous_force_and_reports_s_and_h_hat() {
    let mut controller = Controller::<2>::with_laws(&config(Some(100.0)), &SOURCE).unwrap();
    assert_eq!(controller.kind(), LawKind::Custom);
    let first = step(&mut controller);
    assert_eq!(
        first.force,
        Vector::<2>::new(100.0 * (0.51 - 0.5), 100.0 * (0.59 - 0.6))
    );
    // τ(−L) is the preload; s and Ĥ as written; e_c = e (α is the law's own).
    assert_eq!(first.h_hat, Some(Vector::<2>::new(1.5, -1.5)));
    assert_eq!(first.s, Some(first.e));
    assert_eq!(first.e_c, first.e);
    let second = step(&mut controller);
    assert_eq!(second.h_hat, Some(first.force), "τ_prev is the last force");
    assert_eq!(second.force[0], first.force[0] + 1.0);
    controller.reset();
    assert_eq!(
        step(&mut controller).force,
        first.force,
        "reset: fresh state"
    );
}

#[test]
fn without_its_mbar_the_laws_h_hat_is_not_reported() {
    let source = Source {
        mbar: None,
        fault_at: None,
    };
    let mut controller = Controller::<2>::with_laws(&config(Some(1.0)), &source).unwrap();
    let out = step(&mut controller);
    assert_eq!(out.h_hat, None);
    assert!(out.s.is_some());
}

#[test]
fn a_fault_is_kept_and_the_tick_commands_zero() {
    let source = Source {
        mbar: Some(0.1),
        fault_at: Some(2),
    };
    let mut controller = Controller::<2>::with_laws(&config(Some(1.0)), &source).unwrap();
    step(&mut controller);
    step(&mut controller);
    assert!(controller.last_fault().is_none());
    let out = step(&mut controller);
    assert_eq!(out.force, Vector::<2>::zeros());
    assert_eq!(out.s, None);
    let fault = controller.last_fault().unwrap();
    assert_eq!(fault.kind, LawFaultKind::BudgetExceeded);
    assert_eq!(fault.to_string(), "custom law budget_exceeded: out of fuel");
}

#[test]
fn building_needs_the_module_and_names_the_source_errors() {
    let error = Controller::<2>::new(&config(Some(1.0))).unwrap_err();
    assert_eq!(
        error.to_string(),
        "law.custom: needs its module: build with Controller::with_laws"
    );
    let error = Controller::<2>::with_laws(&config(None), &SOURCE).unwrap_err();
    assert_eq!(error.to_string(), "law.custom.params.gain: required");
    let mut bad = config(Some(1.0));
    if let LawParams::Custom(p) = &mut bad.law {
        p.module_sha256 = "XYZ".into();
    }
    let error = Controller::<2>::with_laws(&bad, &SOURCE).unwrap_err();
    assert!(error.names("law.custom.module_sha256"), "{error}");
}

#[test]
fn a_clone_is_a_fresh_instance_and_equal() {
    let mut controller = Controller::<2>::with_laws(&config(Some(3.0)), &SOURCE).unwrap();
    let first = step(&mut controller);
    step(&mut controller);
    let mut copy = controller.clone();
    assert_eq!(copy, controller);
    // The law's own state starts afresh (its step count is 0 again).
    assert_eq!(step(&mut copy).force, first.force);
}

#[test]
fn reconfigure_with_and_swap_change_the_law_at_once() {
    let builtin = ControllerConfig::paper(LawKind::SynTdeNftsmc, 2);
    let mut controller = Controller::<2>::new(&builtin).unwrap();
    // A custom configuration needs its instance; a built-in one refuses one.
    let error = controller.reconfigure(&config(Some(2.0))).unwrap_err();
    assert!(
        error.to_string().contains("law.custom: needs its module"),
        "{error}"
    );
    let instance = SOURCE.instantiate(
        match &config(Some(2.0)).law {
            LawParams::Custom(p) => p,
            _ => unreachable!(),
        },
        2,
        builtin.period_s,
    );
    let error = controller
        .reconfigure_with(&builtin, Some(instance.unwrap()))
        .unwrap_err();
    assert!(error.names("law"), "{error}");
    assert_eq!(
        controller.kind(),
        LawKind::SynTdeNftsmc,
        "refused: unchanged"
    );
    // The loop's swap moves the module in and the built-in law out.
    let mut incoming = Controller::<2>::with_laws(&config(Some(2.0)), &SOURCE).unwrap();
    assert!(controller.swap_parameters(&mut incoming));
    assert_eq!(controller.kind(), LawKind::Custom);
    assert_eq!(incoming.kind(), LawKind::SynTdeNftsmc);
    assert_eq!(step(&mut controller).force[0], 2.0 * (0.51 - 0.5));
    // And back through reconfigure.
    controller.reconfigure(&builtin).unwrap();
    assert_eq!(controller.kind(), LawKind::SynTdeNftsmc);
}
