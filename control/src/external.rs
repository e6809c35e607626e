//! Custom laws: the parameters a run manifest records for a law that lives outside this
//! crate (a sandboxed WebAssembly module, `ckcm-custom-law`), and the traits through
//! which a [`crate::Controller`] steps it once per tick without knowing how it runs.
//!
//! A custom law computes the whole force itself (its own TDE if it wants one): the
//! controller hands it the tick's measurement, reference, interval and the previous
//! applied force, and takes back the force (and, optionally, s and Ĥ for telemetry).
//! The gains, TDE and synchronization options of [`crate::ControllerConfig`] do not
//! shape that force; `sync` only shapes the reported e_s = C e (and e_c = e, as α is
//! the module's own).

use std::collections::BTreeMap;
use std::fmt;

use serde::{Deserialize, Serialize};

use crate::field::FieldErrors;

/// The most joints a custom law is stepped for (the size of its fixed I/O arrays).
pub const MAX_JOINTS: usize = 16;

/// The most named parameters a custom law may declare and be given.
pub const MAX_PARAMS: usize = 32;

/// The most per-tick fuel a custom law may be given (`fuel_per_tick`): 10⁹ units, about a
/// second of interpreted work even at the fastest, far beyond any 1 kHz period.
pub const MAX_FUEL_PER_TICK: u64 = 1_000_000_000;

/// A custom law as a run's manifest records it: which module (by content), with which
/// parameter values, under which per-tick budget.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CustomLawParams {
    /// SHA-256 of the module's bytes, 64 lowercase hex digits.
    pub module_sha256: String,
    /// Parameter values by name; a declared parameter left out takes its default.
    #[serde(default)]
    pub params: BTreeMap<String, f64>,
    /// Fuel per tick (absent: the runtime's default); at most [`MAX_FUEL_PER_TICK`].
    #[serde(default)]
    pub fuel_per_tick: Option<u64>,
}

impl CustomLawParams {
    /// Checks what can be checked without the module: the digest's form, the number and
    /// finiteness of the parameters, the budget's range. Fields are named relative to
    /// the custom law (`module_sha256`, `params.NAME`, `fuel_per_tick`).
    pub fn validate(&self) -> Result<(), FieldErrors> {
        let mut errors = FieldErrors::none();
        let hex = self.module_sha256.len() == 64
            && self
                .module_sha256
                .bytes()
                .all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b));
        if !hex {
            errors.push(
                "module_sha256",
                format!(
                    "must be 64 lowercase hex digits (the module's SHA-256), got `{}`",
                    self.module_sha256.chars().take(80).collect::<String>()
                ),
            );
        }
        if self.params.len() > MAX_PARAMS {
            errors.push(
                "params",
                format!("at most {MAX_PARAMS} parameters, got {}", self.params.len()),
            );
        }
        for (name, value) in &self.params {
            if !value.is_finite() {
                errors.push(
                    format!("params.{name}"),
                    format!("must be finite, got {value}"),
                );
            }
        }
        if let Some(fuel) = self.fuel_per_tick
            && !(1..=MAX_FUEL_PER_TICK).contains(&fuel)
        {
            errors.push(
                "fuel_per_tick",
                format!("must be in [1, {MAX_FUEL_PER_TICK}], got {fuel}"),
            );
        }
        errors.into_result()
    }
}

/// What a custom law reads at one tick; every slice has one entry per joint.
#[derive(Clone, Copy, Debug)]
pub struct ExternalInput<'a> {
    /// The tick's time on the run's clock, s.
    pub t_s: f64,
    /// The time since the previous measurement, s: the period L, or what a remote rig's
    /// clock measured (as [`crate::Controller::step_over`] takes it).
    pub interval_s: f64,
    /// Measured q, m.
    pub q: &'a [f64],
    /// q̇, m/s: measured, or the backward difference, as the config's `velocity` says.
    pub q_dot: &'a [f64],
    /// q_d, m.
    pub q_d: &'a [f64],
    /// q̇_d, m/s.
    pub q_dot_d: &'a [f64],
    /// q̈_d, m/s².
    pub q_ddot_d: &'a [f64],
    /// τ(t−L), the force really applied at the previous tick (after saturation), N.
    pub tau_prev: &'a [f64],
}

/// What a custom law wrote at one tick, in fixed arrays (no allocation): entries
/// `0..n` count.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExternalOutput {
    /// The number of joints.
    pub n: usize,
    /// The commanded force τ, N.
    pub force: [f64; MAX_JOINTS],
    /// The sliding variable s, if the law wrote one.
    pub s: Option<[f64; MAX_JOINTS]>,
    /// Its time-delay estimate Ĥ, N, if the law wrote one.
    pub h_hat: Option<[f64; MAX_JOINTS]>,
}

/// How a custom law failed at a tick.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LawFaultKind {
    /// The module trapped (unreachable, out-of-bounds access, division by zero, a
    /// nonzero return code of `ckcm_step`, stack overflow, …).
    Trap,
    /// The tick's fuel ran out before `ckcm_step` returned.
    BudgetExceeded,
    /// The module wrote a NaN or infinite force (or s, or Ĥ).
    NonFinite,
    /// The module tried to grow its memory (or a table) past the cap.
    MemoryLimit,
}

impl LawFaultKind {
    /// The kind's name (`trap`, `budget_exceeded`, `non_finite`, `memory_limit`).
    pub fn name(self) -> &'static str {
        match self {
            LawFaultKind::Trap => "trap",
            LawFaultKind::BudgetExceeded => "budget_exceeded",
            LawFaultKind::NonFinite => "non_finite",
            LawFaultKind::MemoryLimit => "memory_limit",
        }
    }

    /// A small nonzero code (1 trap, 2 budget, 3 non-finite, 4 memory): the value of
    /// the engine's `ControllerFault` halt.
    pub fn code(self) -> u8 {
        match self {
            LawFaultKind::Trap => 1,
            LawFaultKind::BudgetExceeded => 2,
            LawFaultKind::NonFinite => 3,
            LawFaultKind::MemoryLimit => 4,
        }
    }
}

/// A custom law's failure at a tick: the run ends there, in the safe state.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("custom law {}: {detail}", kind.name())]
pub struct LawFault {
    /// What kind of failure.
    pub kind: LawFaultKind,
    /// What happened, in words (the trap message, the joint and value, …).
    pub detail: String,
}

impl LawFault {
    /// A fault of `kind` with `detail`.
    pub fn new(kind: LawFaultKind, detail: impl Into<String>) -> Self {
        LawFault {
            kind,
            detail: detail.into(),
        }
    }
}

/// One running instance of a custom law, stepped by the control loop.
pub trait ExternalLaw: Send {
    /// One tick. Must not allocate, block or log on the `Ok` path.
    fn step(&mut self, input: &ExternalInput<'_>) -> Result<ExternalOutput, LawFault>;

    /// Fresh state for a new run (the module as just initialised). Called off the loop;
    /// a failure here shows as a fault at the next step.
    fn reset(&mut self);

    /// A new instance of the same module with the same parameters, in fresh state (a
    /// [`crate::Controller`]'s `Clone`).
    fn fresh(&self) -> Result<Box<dyn ExternalLaw>, LawFault>;

    /// The M̄ (kg, every joint) the law's Ĥ is estimated with, for the telemetry's
    /// H − Ĥ; `None`: its Ĥ is not reported.
    fn mbar(&self) -> Option<f64> {
        None
    }
}

/// Where a controller for a custom law gets its module: turns the manifest's
/// [`CustomLawParams`] into a running instance for `n_joints` joints at `period_s`.
pub trait ExternalLawSource {
    /// A new instance, or every rule broken (unknown module, `params.NAME` unknown, out
    /// of range, missing without default), fields named relative to the custom law.
    fn instantiate(
        &self,
        params: &CustomLawParams,
        n_joints: usize,
        period_s: f64,
    ) -> Result<Box<dyn ExternalLaw>, FieldErrors>;
}

/// A boxed custom law as a field of a `Clone + PartialEq` controller: a clone is a fresh
/// instance of the same module (its state is not copied: a cloned controller starts as a
/// new run does); two are equal whatever their state, since the configuration beside
/// them (the module's digest and parameters) says which law they are.
pub struct ExternalSlot {
    law: Box<dyn ExternalLaw>,
}

impl ExternalSlot {
    /// Holds `law`.
    pub fn new(law: Box<dyn ExternalLaw>) -> Self {
        ExternalSlot { law }
    }

    /// The law.
    pub fn law_mut(&mut self) -> &mut dyn ExternalLaw {
        self.law.as_mut()
    }
}

impl Clone for ExternalSlot {
    fn clone(&self) -> Self {
        match self.law.fresh() {
            Ok(law) => ExternalSlot { law },
            Err(fault) => ExternalSlot {
                law: Box::new(FaultedLaw(fault)),
            },
        }
    }
}

impl PartialEq for ExternalSlot {
    fn eq(&self, _other: &Self) -> bool {
        true
    }
}

impl fmt::Debug for ExternalSlot {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("ExternalSlot(..)")
    }
}

/// A law whose instantiation failed (a clone that could not instantiate its module):
/// faults at its first step, with the reason.
struct FaultedLaw(LawFault);

impl ExternalLaw for FaultedLaw {
    fn step(&mut self, _input: &ExternalInput<'_>) -> Result<ExternalOutput, LawFault> {
        Err(self.0.clone())
    }

    fn reset(&mut self) {}

    fn fresh(&self) -> Result<Box<dyn ExternalLaw>, LawFault> {
        Err(self.0.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn custom_params_name_each_broken_rule() {
        let mut params = CustomLawParams {
            module_sha256: "ABC".into(),
            params: BTreeMap::from([("k".to_owned(), f64::NAN)]),
            fuel_per_tick: Some(0),
        };
        let errors = params.validate().unwrap_err();
        assert!(errors.names("module_sha256"), "{errors}");
        assert!(errors.names("params.k"), "{errors}");
        assert!(errors.names("fuel_per_tick"), "{errors}");
        params.module_sha256 = "a".repeat(64);
        params.params.insert("k".into(), 2.0);
        params.fuel_per_tick = None;
        params.validate().unwrap();
    }

    #[test]
    fn custom_params_refuse_unknown_fields() {
        let json = format!(r#"{{"module_sha256":"{}","fuel":3}}"#, "0".repeat(64));
        let error = serde_json::from_str::<CustomLawParams>(&json).unwrap_err();
        assert!(
            error.to_string().contains("unknown field `fuel`"),
            "{error}"
        );
    }
}
