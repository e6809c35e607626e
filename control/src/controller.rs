//! A controller instance: the synchronization subsystem, the TDE history and one law,
//! stepped once per control period.

use crate::external::{
    ExternalInput, ExternalLaw, ExternalLawSource, ExternalOutput, ExternalSlot, LawFault,
    LawFaultKind,
};
use crate::field::{FieldError, FieldErrors};
use crate::laws::{Law, LawInput};
use crate::params::{ControllerConfig, LawKind, VelocitySource, coupling_for, to_vector};
use crate::tde::TimeDelayEstimator;
use crate::{Matrix, Vector};

/// What the plant's sensors gave for one tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointMeasurement<const N: usize> {
    /// Joint positions q, m.
    pub q: Vector<N>,
    /// Joint velocities q̇, m/s, where the plant measures them.
    pub q_dot: Option<Vector<N>>,
}

/// The desired joint motion at one tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointReference<const N: usize> {
    /// q_d, m.
    pub q: Vector<N>,
    /// q̇_d, m/s.
    pub q_dot: Vector<N>,
    /// q̈_d, m/s².
    pub q_ddot: Vector<N>,
}

/// Everything the controller computed in one tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControlOutput<const N: usize> {
    /// The commanded force τ, N (before any saturation by the caller).
    pub force: Vector<N>,
    /// e = q_d − q (9), m.
    pub e: Vector<N>,
    /// ė, m/s.
    pub e_dot: Vector<N>,
    /// e_s = C e (13), m.
    pub e_s: Vector<N>,
    /// e_c = (I + αC) e (14), m (α = 0, so e_c = e, for laws without synchronization).
    pub e_c: Vector<N>,
    /// The sliding variable s, for the sliding-mode laws.
    pub s: Option<Vector<N>>,
    /// The time-delay estimate Ĥ (18), N, for the TDE laws.
    pub h_hat: Option<Vector<N>>,
}

/// One controller: built from a validated [`ControllerConfig`], stepped once per period.
#[derive(Clone, Debug, PartialEq)]
pub struct Controller<const N: usize> {
    config: ControllerConfig,
    kind: LawKind,
    law: Law<N>,
    mbar: Vector<N>,
    sync: Matrix<N>,
    coupling: Matrix<N>,
    velocity: VelocitySource,
    inv_period: f64,
    tde: TimeDelayEstimator<N>,
    /// The custom law's running module, for [`LawKind::Custom`].
    external: Option<ExternalSlot>,
    /// Whether the custom law's Ĥ is reported (it declared the M̄ it estimates with).
    external_reports_h_hat: bool,
    /// The tick the next step is (a custom law reads t = tick · L).
    tick: u64,
    /// The custom law's failure, from the tick it failed until [`Controller::reset`].
    fault: Option<LawFault>,
}

/// The error of a custom law's configuration given without its module.
fn needs_module(how: &str) -> FieldErrors {
    FieldErrors::new("law.custom", format!("needs its module: {how}"))
}

impl<const N: usize> Controller<N> {
    /// Validates `config` for `N` joints and precomputes everything a tick needs. A
    /// custom law is refused here (`law.custom: needs its module`): build it with
    /// [`Controller::with_laws`].
    pub fn new(config: &ControllerConfig) -> Result<Self, FieldErrors> {
        let built = Built::<N>::from_config(config)?;
        if config.law.kind() == LawKind::Custom {
            return Err(needs_module("build with Controller::with_laws"));
        }
        Ok(Self::from_built(config, built, None))
    }

    /// [`Controller::new`], a custom law's module instantiated by `laws` (its errors
    /// named under `law.custom`). A built-in law does not consult `laws`.
    pub fn with_laws(
        config: &ControllerConfig,
        laws: &dyn ExternalLawSource,
    ) -> Result<Self, FieldErrors> {
        let built = Built::<N>::from_config(config)?;
        let external = match &config.law {
            crate::LawParams::Custom(params) => Some(
                laws.instantiate(params, N, config.period_s)
                    .map_err(|e| e.at("law.custom"))?,
            ),
            _ => None,
        };
        Ok(Self::from_built(config, built, external))
    }

    fn from_built(
        config: &ControllerConfig,
        built: Built<N>,
        external: Option<Box<dyn ExternalLaw>>,
    ) -> Self {
        let preload = config
            .preload_n
            .as_deref()
            .map(to_vector::<N>)
            .unwrap_or_else(Vector::<N>::zeros);
        let (mbar, external_reports_h_hat) = external_mbar(external.as_deref(), built.mbar);
        Controller {
            config: config.clone(),
            kind: config.law.kind(),
            law: built.law,
            mbar,
            sync: built.sync,
            coupling: built.coupling,
            velocity: config.velocity,
            inv_period: 1.0 / config.period_s,
            tde: TimeDelayEstimator::new(mbar, config.period_s, preload),
            external: external.map(ExternalSlot::new),
            external_reports_h_hat,
            tick: 0,
            fault: None,
        }
    }

    /// The custom law's failure, if it failed (the engine halts the run at that tick with
    /// `ControllerFault`; the daemon reads the detail here for the run's fault text).
    /// Cleared by [`Controller::reset`].
    pub fn last_fault(&self) -> Option<&LawFault> {
        self.fault.as_ref()
    }

    /// Sets the index of the coming tick (a custom law reads t = tick · L). The engine
    /// calls it every tick; a controller stepped on its own counts its steps.
    #[inline]
    pub fn set_tick(&mut self, tick: u64) {
        self.tick = tick;
    }

    /// The configuration this controller runs.
    pub fn config(&self) -> &ControllerConfig {
        &self.config
    }

    /// The law.
    pub fn kind(&self) -> LawKind {
        self.kind
    }

    /// The control period L, s.
    pub fn period_s(&self) -> f64 {
        self.config.period_s
    }

    /// The diagonal of M̄, kg.
    pub fn mbar(&self) -> &Vector<N> {
        &self.mbar
    }

    /// The cross-coupling matrix I + αC in use.
    pub fn coupling(&self) -> &Matrix<N> {
        &self.coupling
    }

    /// Replaces the law and its gains, all at once, keeping the TDE history so that the
    /// next tick continues smoothly. The period, which sets the TDE delay, cannot change.
    /// A rejected configuration changes nothing.
    pub fn reconfigure(&mut self, config: &ControllerConfig) -> Result<(), FieldErrors> {
        if config.law.kind() == LawKind::Custom {
            return Err(needs_module(
                "reconfigure with Controller::reconfigure_with",
            ));
        }
        self.reconfigure_with(config, None)
    }

    /// [`Controller::reconfigure`] for any law: `law` is the new custom law's instance
    /// (built off the loop, e.g. by an [`ExternalLawSource`]), required for a custom
    /// configuration and refused for a built-in one. The law and its module change from
    /// the next tick; the old module is dropped here. A rejected configuration changes
    /// nothing.
    pub fn reconfigure_with(
        &mut self,
        config: &ControllerConfig,
        law: Option<Box<dyn ExternalLaw>>,
    ) -> Result<(), FieldErrors> {
        let mut built = Built::<N>::from_config(config);
        let custom = config.law.kind() == LawKind::Custom;
        let mismatch = match (custom, law.is_some()) {
            (true, false) => Some(needs_module("give its instance to reconfigure_with")),
            (false, true) => Some(FieldErrors::new(
                "law",
                "a custom law's instance was given for a built-in law",
            )),
            _ => None,
        };
        if let Some(error) = mismatch {
            match &mut built {
                Ok(_) => built = Err(error),
                Err(errors) => errors.append(error),
            }
        }
        if config.period_s != self.config.period_s {
            let error = FieldError::new(
                "period_s",
                format!(
                    "cannot change on a running controller (is {}, asked {})",
                    self.config.period_s, config.period_s
                ),
            );
            match &mut built {
                Ok(_) => built = Err(error.into()),
                Err(errors) => errors.extend([error]),
            }
        }
        let built = built?;
        let (mbar, reports_h_hat) = external_mbar(law.as_deref(), built.mbar);
        self.kind = config.law.kind();
        self.law = built.law;
        self.mbar = mbar;
        self.sync = built.sync;
        self.coupling = built.coupling;
        self.velocity = config.velocity;
        self.tde.set_mbar(mbar);
        self.external = law.map(ExternalSlot::new);
        self.external_reports_h_hat = reports_h_hat;
        self.config = config.clone();
        Ok(())
    }

    /// Exchanges every parameter (law, gains, matrices, options) with `other`, keeping
    /// this controller's TDE history, so that a parameter set built and validated
    /// elsewhere takes effect at the next tick. Neither allocates nor frees, so the
    /// control loop can call it; `other` leaves with the old parameters, for the caller
    /// to drop. Returns false, changing nothing, if the periods differ (the TDE delay
    /// cannot change under a running history).
    pub fn swap_parameters(&mut self, other: &mut Controller<N>) -> bool {
        if other.config.period_s != self.config.period_s {
            return false;
        }
        std::mem::swap(&mut self.config, &mut other.config);
        std::mem::swap(&mut self.kind, &mut other.kind);
        std::mem::swap(&mut self.law, &mut other.law);
        std::mem::swap(&mut self.mbar, &mut other.mbar);
        std::mem::swap(&mut self.sync, &mut other.sync);
        std::mem::swap(&mut self.coupling, &mut other.coupling);
        std::mem::swap(&mut self.velocity, &mut other.velocity);
        std::mem::swap(&mut self.external, &mut other.external);
        std::mem::swap(
            &mut self.external_reports_h_hat,
            &mut other.external_reports_h_hat,
        );
        self.tde.set_mbar(self.mbar);
        other.tde.set_mbar(other.mbar);
        true
    }

    /// Forgets the TDE history (and a custom law's state and fault), for a new run.
    pub fn reset(&mut self) {
        self.tde.reset();
        self.tick = 0;
        self.fault = None;
        if let Some(slot) = &mut self.external {
            slot.law_mut().reset();
        }
    }

    /// One control period: errors (9), (13), (14), the law, and τ (A1)-(A4) or (21).
    ///
    /// The force returned is also remembered as τ(t−L) for the next tick; a caller that
    /// saturates it must report what it applied with [`Controller::record_applied`].
    #[inline]
    pub fn step(
        &mut self,
        measurement: &JointMeasurement<N>,
        reference: &JointReference<N>,
    ) -> ControlOutput<N> {
        self.step_over(measurement, reference, self.config.period_s)
    }

    /// One period as [`Controller::step`], with the measurement taken `interval_s` after
    /// the previous one (a rig's own clock): the finite-difference velocity and the TDE's
    /// second difference use the measured intervals instead of L. An interval not above
    /// L/4, or not finite, is not believed and L is used: dividing by it would amplify
    /// noise. A long one is believed, however long: it is time that passed (states lost
    /// in a row), and taking k·L for L would multiply the velocity by k and kick s and Ĥ,
    /// whereas a long interval only shrinks the differences. With `interval_s` = L this is
    /// [`Controller::step`], bit for bit.
    #[inline]
    pub fn step_over(
        &mut self,
        measurement: &JointMeasurement<N>,
        reference: &JointReference<N>,
        interval_s: f64,
    ) -> ControlOutput<N> {
        let period = self.config.period_s;
        let interval_s = if interval_s > 0.25 * period && interval_s.is_finite() {
            interval_s
        } else {
            period
        };
        let q = &measurement.q;
        self.tde.prime(q);
        let q_dot = match (self.velocity, measurement.q_dot) {
            (VelocitySource::Measured, Some(v)) => v,
            _ if interval_s == period => (q - self.tde.previous_position()) * self.inv_period,
            _ => (q - self.tde.previous_position()) / interval_s,
        };
        let e = reference.q - q;
        let e_dot = reference.q_dot - q_dot;
        let e_s = self.sync * e;
        let e_c = self.coupling * e;
        if self.external.is_some() {
            return self.step_external(reference, (q, &q_dot), (e, e_dot, e_s, e_c), interval_s);
        }
        let e_c_dot = self.coupling * e_dot;
        let (u, s) = self.law.command(&LawInput {
            qdd_d: &reference.q_ddot,
            e: &e,
            e_dot: &e_dot,
            e_c: &e_c,
            e_c_dot: &e_c_dot,
        });
        let h_hat = self
            .kind
            .uses_tde()
            .then(|| self.tde.estimate_over(q, interval_s));
        let force = h_hat.unwrap_or_else(Vector::<N>::zeros) + self.mbar.component_mul(&u);
        self.tde.advance_over(q, &force, interval_s);
        ControlOutput {
            force,
            e,
            e_dot,
            e_s,
            e_c,
            s,
            h_hat,
        }
    }

    /// One tick of a custom law: the module computes the force; a fault (or a
    /// non-finite output) is kept in [`Controller::last_fault`] and the tick commands
    /// zero force.
    fn step_external(
        &mut self,
        reference: &JointReference<N>,
        (q, q_dot): (&Vector<N>, &Vector<N>),
        (e, e_dot, e_s, e_c): (Vector<N>, Vector<N>, Vector<N>, Vector<N>),
        interval_s: f64,
    ) -> ControlOutput<N> {
        let t_s = self.tick as f64 * self.config.period_s;
        self.tick += 1;
        let stepped = match (&self.fault, &mut self.external) {
            (None, Some(slot)) => Some(slot.law_mut().step(&ExternalInput {
                t_s,
                interval_s,
                q: q.as_slice(),
                q_dot: q_dot.as_slice(),
                q_d: reference.q.as_slice(),
                q_dot_d: reference.q_dot.as_slice(),
                q_ddot_d: reference.q_ddot.as_slice(),
                tau_prev: self.tde.previous_force().as_slice(),
            })),
            _ => None,
        };
        let mut output = ControlOutput {
            force: Vector::<N>::zeros(),
            e,
            e_dot,
            e_s,
            e_c,
            s: None,
            h_hat: None,
        };
        match stepped.map(|r| r.and_then(checked_output)) {
            Some(Ok(out)) => {
                output.force = Vector::<N>::from_fn(|i, _| out.force[i]);
                output.s = out.s.map(|s| Vector::<N>::from_fn(|i, _| s[i]));
                output.h_hat = out
                    .h_hat
                    .filter(|_| self.external_reports_h_hat)
                    .map(|h| Vector::<N>::from_fn(|i, _| h[i]));
            }
            Some(Err(fault)) => self.fault = Some(fault),
            None => {}
        }
        self.tde.advance_over(q, &output.force, interval_s);
        output
    }

    /// Tells the TDE which force was really applied this tick (after saturation).
    #[inline]
    pub fn record_applied(&mut self, applied_force: &Vector<N>) {
        self.tde.set_applied_force(applied_force);
    }
}

/// A custom law's M̄ for the telemetry's H − Ĥ (every joint), and whether its Ĥ is
/// reported at all: only with the M̄ it estimates with (otherwise H − Ĥ means nothing).
fn external_mbar<const N: usize>(
    law: Option<&dyn ExternalLaw>,
    built: Vector<N>,
) -> (Vector<N>, bool) {
    match law.map(|l| l.mbar()) {
        None => (built, true),
        Some(Some(m)) => (Vector::<N>::repeat(m), true),
        Some(None) => (Vector::<N>::zeros(), false),
    }
}

/// A custom law's output with every written value finite, else a `NonFinite` fault
/// naming the first bad one.
fn checked_output(out: ExternalOutput) -> Result<ExternalOutput, LawFault> {
    let n = out.n;
    let arrays = [
        ("force", Some(&out.force)),
        ("s", out.s.as_ref()),
        ("h_hat", out.h_hat.as_ref()),
    ];
    for (name, values) in arrays {
        if let Some(values) = values
            && let Some(i) = values[..n].iter().position(|v| !v.is_finite())
        {
            return Err(LawFault::new(
                LawFaultKind::NonFinite,
                format!("{name}[{i}] = {}", values[i]),
            ));
        }
    }
    Ok(out)
}

/// The fixed-size pieces a configuration builds into.
struct Built<const N: usize> {
    law: Law<N>,
    mbar: Vector<N>,
    sync: Matrix<N>,
    coupling: Matrix<N>,
}

impl<const N: usize> Built<N> {
    fn from_config(config: &ControllerConfig) -> Result<Self, FieldErrors> {
        config.validate(N)?;
        let (sync, coupling) = coupling_for::<N>(config.law.alpha(), config.sync);
        let law = Law::build(&config.law, &coupling).ok_or_else(|| {
            FieldErrors::new(
                "k2",
                "K2 (I + αC) must be invertible, with a finite inverse",
            )
        })?;
        Ok(Built {
            law,
            // A custom law has no M̄ of the controller's (see `external_mbar`).
            mbar: match config.law.mbar() {
                [] => Vector::<N>::zeros(),
                mbar => to_vector(mbar),
            },
            sync,
            coupling,
        })
    }
}
