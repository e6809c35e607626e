//! The engine's controller-fault halt: an external law that fails (or writes a NaN
//! force) at a tick halts the run `ControllerFault` at that tick, in the safe state,
//! never `NonFinite`.

use ckcm_control::{
    CustomLawParams, ExternalInput, ExternalLaw, ExternalLawSource, ExternalOutput, FieldErrors,
    LawFault, LawFaultKind, LawKind, LawParams, MAX_JOINTS,
};
use ckcm_engine::{EngineState, HaltRule, RunRecipe};

/// A PD law whose force turns to NaN at tick `nan_at`.
struct NanAt {
    nan_at: u64,
    tick: u64,
}

impl ExternalLaw for NanAt {
    fn step(&mut self, input: &ExternalInput<'_>) -> Result<ExternalOutput, LawFault> {
        let mut force = [0.0; MAX_JOINTS];
        for i in 0..input.q.len() {
            force[i] =
                800.0 * (input.q_d[i] - input.q[i]) + 20.0 * (input.q_dot_d[i] - input.q_dot[i]);
        }
        if self.tick == self.nan_at {
            force[1] = f64::NAN;
        }
        self.tick += 1;
        Ok(ExternalOutput {
            n: input.q.len(),
            force,
            s: None,
            h_hat: None,
        })
    }

    fn reset(&mut self) {
        self.tick = 0;
    }

    fn fresh(&self) -> Result<Box<dyn ExternalLaw>, LawFault> {
        Ok(Box::new(NanAt {
            nan_at: self.nan_at,
            tick: 0,
        }))
    }
}

struct Source;

impl ExternalLawSource for Source {
    fn instantiate(
        &self,
        _params: &CustomLawParams,
        _n_joints: usize,
        _period_s: f64,
    ) -> Result<Box<dyn ExternalLaw>, FieldErrors> {
        Ok(Box::new(NanAt {
            nan_at: 120,
            tick: 0,
        }))
    }
}

#[test]
fn a_nan_force_of_a_custom_law_halts_controller_fault_at_its_tick() {
    let mut recipe = RunRecipe::paper(LawKind::SynTdeNftsmc, 0.5);
    recipe.controller.law = LawParams::Custom(CustomLawParams {
        module_sha256: "0".repeat(64),
        ..CustomLawParams::default()
    });
    let mut engine = recipe
        .engine_on_with(recipe.simulated_plant().unwrap(), &Source)
        .unwrap();
    let mut samples = Vec::new();
    engine.run_to_end(|s| samples.push(*s));
    let EngineState::Halted(halt) = engine.state() else {
        panic!("expected a halt, got {:?}", engine.state());
    };
    assert_eq!(halt.rule, HaltRule::ControllerFault);
    assert_eq!((halt.tick, halt.trigger_tick), (120, 120));
    assert_eq!(halt.value, f64::from(LawFaultKind::NonFinite.code()));
    assert_eq!(samples.len(), 121);
    assert_eq!(samples[120].force.as_slice(), &[0.0, 0.0]);
    assert!(
        samples
            .iter()
            .all(|s| s.force.iter().all(|f| f.is_finite()))
    );
    let fault = engine.controller().last_fault().unwrap();
    assert_eq!(fault.to_string(), "custom law non_finite: force[1] = NaN");
    // The metrics took the halt tick's finite values (a NonFinite trip would not).
    assert_eq!(engine.metrics().ticks(), 121);
}
