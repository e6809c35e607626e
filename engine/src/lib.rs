//! ckcm-engine, the closed loop: one tick = measure, compute the law, check the safety
//! limits, saturate, apply, emit one sample. An engine owns a plant, a controller and a
//! reference, never reads a clock and never allocates, blocks or logs per tick; pacing
//! (real time or accelerated) is the caller's. The crate depends on the laws and the
//! plant models only — no tokio, no tonic — so Cargo itself keeps async out of the loop.
//! It also holds the offline reproduction of the paper's Tables 3-5, and the worker pool
//! that runs many engines on every core (sweeps, the reproduction's five laws).

pub mod json_float;
mod metrics;
pub mod pool;
mod recipe;
mod reference;
pub mod reproduction;
mod safety;
mod sample;
pub mod setpoints;
mod simulated;

pub use metrics::{MetricsAccumulator, MetricsSummary};
pub use recipe::RunRecipe;
pub use reference::{Desired, PlanarReference, Reference, ReferenceStatus};
pub use safety::{ExternalHalt, Halt, HaltRule, SafetyLimits, TickValues};
pub use sample::Sample;
pub use setpoints::{
    AcceptedSetpoint, Setpoint, SetpointEvent, SetpointFeed, SetpointGate, SetpointLog,
    SetpointRefusal, SetpointSender, SetpointTick, StreamedReference, StreamedSpec,
    setpoint_stream,
};
pub use simulated::{
    RecipeEngine, SetupError, SimulatedEngine, SimulatedStreamedEngine, StreamedEngine,
    simulated_engine,
};

use ckcm_control::{ControlOutput, Controller, FieldErrors, JointMeasurement, Vector};
use ckcm_plant_interface::{Plant, PlantError};
use ckcm_plant_sim::WorkspaceViolation;

/// How long a run lasts and how hard the actuators may push.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunLimits<const N: usize> {
    /// Run length T, s: the run has round(T / L) ticks at t_k = k L.
    pub duration_s: f64,
    /// |τ_i| is clipped to this, N (∞: no saturation, as in the paper).
    pub force_limit_n: Vector<N>,
    /// What every tick is checked against; a breach applies the safe state at that tick.
    pub safety: SafetyLimits,
    /// What a halted run applies.
    pub safe_state: SafeState,
}

/// The safe state a halt applies, from the halt tick on (serialized as
/// `{"policy": "zero_force"}` or `{"policy": "hold", "kp_n_per_m": …}`).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "policy", rename_all = "snake_case")]
pub enum SafeState {
    /// Zero force; the run ends at the halt tick.
    #[default]
    ZeroForce,
    /// Hold the position measured at the halt with a PD law, τ = kp (q_hold − q) − kd q̇
    /// (clipped to the force limit), for `ticks` ticks after the halt, then end. The halt
    /// tick itself applies −kd q̇. Falls back to zero force on any non-finite value.
    Hold {
        /// Stiffness, N/m.
        kp_n_per_m: f64,
        /// Damping, N·s/m.
        kd_n_s_per_m: f64,
        /// Ticks held after the halt tick.
        ticks: u64,
    },
}

impl<const N: usize> RunLimits<N> {
    /// The limits of a run of `duration_s` seconds on a rig: its force limit per joint
    /// (`None`: no saturation), its per-tick limits and its safe state. The daemon and a
    /// replay of a recording both build a run's limits with this, from the same values.
    pub fn new(
        duration_s: f64,
        force_limit_n: Option<[f64; N]>,
        safety: SafetyLimits,
        safe_state: SafeState,
    ) -> Self {
        RunLimits {
            duration_s,
            force_limit_n: force_limit_n
                .map_or(Vector::<N>::repeat(f64::INFINITY), Vector::<N>::from),
            safety,
            safe_state,
        }
    }

    /// A run of `duration_s` seconds without force saturation.
    pub fn unsaturated(duration_s: f64) -> Self {
        RunLimits {
            duration_s,
            force_limit_n: Vector::<N>::repeat(f64::INFINITY),
            safety: SafetyLimits::unlimited(),
            safe_state: SafeState::ZeroForce,
        }
    }
}

/// Why an engine could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EngineError {
    /// The run length is not a finite positive number of at least one period.
    #[error("duration_s: must be finite and at least one period ({period_s} s), got {duration_s}")]
    Duration {
        /// Asked duration, s.
        duration_s: f64,
        /// The controller's period, s.
        period_s: f64,
    },
    /// A force limit is not > 0 (it may be ∞).
    #[error("force_limit_n[{index}]: must be > 0 (∞ for none), got {value}")]
    ForceLimit {
        /// Which joint.
        index: usize,
        /// The value given.
        value: f64,
    },
    /// The trajectory leaves the workspace somewhere in the run.
    #[error(transparent)]
    Workspace(#[from] WorkspaceViolation),
    /// The plant refused to start at q_d(0).
    #[error("plant: {0}")]
    Plant(#[from] PlantError),
    /// A controller update was rejected.
    #[error(transparent)]
    Parameters(#[from] FieldErrors),
    /// The desired path itself breaks a safety limit of the rig.
    #[error(
        "trajectory: the desired path breaks a limit at t = {t_s} s: {rule} (value {value}, bound {bound})"
    )]
    PathBreaksLimit {
        /// When, s.
        t_s: f64,
        /// The rule in words.
        rule: &'static str,
        /// The desired value there.
        value: f64,
        /// The bound.
        bound: f64,
    },
}

/// Refuses a run whose desired motion itself would trip a limit (velocity, workspace box,
/// singularity): it would start only to be halted.
fn check_path_limits<const N: usize, R: Reference<N>>(
    reference: &R,
    safety: &SafetyLimits,
    period_s: f64,
    ticks: u64,
) -> Result<(), EngineError> {
    for k in 0..ticks {
        let t_s = k as f64 * period_s;
        let d = reference.desired(t_s);
        let broken = |rule: HaltRule, value: f64, bound: f64| EngineError::PathBreaksLimit {
            t_s,
            rule: rule.describe(),
            value,
            bound,
        };
        if let Some(v) = d
            .joint
            .q_dot
            .iter()
            .find(|v| v.abs() > safety.velocity_max_m_s)
        {
            return Err(broken(HaltRule::Velocity, *v, safety.velocity_max_m_s));
        }
        if let Some((_, x, bound)) = safety.outside_workspace(&d.task) {
            return Err(broken(HaltRule::Workspace, x, bound));
        }
        if safety.checks_condition_number() {
            let c = reference.condition_number(&d.joint.q);
            if !(c <= safety.condition_number_max) {
                return Err(broken(
                    HaltRule::Singularity,
                    c,
                    safety.condition_number_max,
                ));
            }
        }
    }
    Ok(())
}

/// Where a run is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum EngineState {
    /// More ticks to go.
    Running,
    /// All ticks done.
    Finished,
    /// The plant failed; the last sample was the last tick.
    Faulted(PlantError),
    /// A limit tripped or an outside cause halted the run; the halt tick applied the safe
    /// state, and the run has ended.
    Halted(Halt),
    /// Halted, and the [`SafeState::Hold`] goes on: each step holds the position.
    Holding(Halt),
}

impl EngineState {
    /// Whether [`Engine::step_with`] still produces samples.
    pub fn is_stepping(self) -> bool {
        matches!(self, EngineState::Running | EngineState::Holding(_))
    }
}

/// One closed-loop run.
pub struct Engine<const N: usize, P: Plant<N>, R: Reference<N>> {
    plant: P,
    controller: Controller<N>,
    reference: R,
    period_s: f64,
    ticks: u64,
    tick: u64,
    force_limit: Vector<N>,
    safety: SafetyLimits,
    safe_state: SafeState,
    /// Where a hold holds, and how many hold ticks are left.
    hold: (Vector<N>, u64),
    saturated_ticks: [u64; N],
    metrics: MetricsAccumulator<N>,
    state: EngineState,
    /// The law's output of the last tick that had a new measurement: a tick whose remote
    /// plant reports its state missing reuses it (see [`Engine::step_with`]).
    last_output: Option<ControlOutput<N>>,
}

impl<const N: usize, P: Plant<N>, R: Reference<N>> Engine<N, P, R> {
    /// Prepares a run: checks the limits and the whole path against the workspace, puts
    /// the plant at rest at q_d(0) and clears the controller's history.
    pub fn new(
        mut plant: P,
        mut controller: Controller<N>,
        reference: R,
        limits: RunLimits<N>,
    ) -> Result<Self, EngineError> {
        let period_s = controller.period_s();
        let ticks_f = (limits.duration_s / period_s).round();
        if !(limits.duration_s.is_finite() && ticks_f >= 1.0 && ticks_f < u64::MAX as f64) {
            return Err(EngineError::Duration {
                duration_s: limits.duration_s,
                period_s,
            });
        }
        if let Some((index, &value)) = limits
            .force_limit_n
            .iter()
            .enumerate()
            .find(|(_, v)| !(**v > 0.0))
        {
            return Err(EngineError::ForceLimit { index, value });
        }
        let ticks = ticks_f as u64;
        // A streamed path is not known yet: the setpoint gate checks each of its points
        // against the same workspace and limits as it arrives, before it may be used.
        if reference.is_known_ahead() {
            reference.check_path(period_s, ticks)?;
            check_path_limits(&reference, &limits.safety, period_s, ticks)?;
        }
        plant.start_at_rest(&reference.desired(0.0).joint.q)?;
        controller.reset();
        Ok(Engine {
            plant,
            controller,
            reference,
            period_s,
            ticks,
            tick: 0,
            force_limit: limits.force_limit_n,
            safety: limits.safety,
            safe_state: limits.safe_state,
            hold: (Vector::<N>::zeros(), 0),
            saturated_ticks: [0; N],
            metrics: MetricsAccumulator::new(),
            state: EngineState::Running,
            last_output: None,
        })
    }

    /// One tick: measure, compute the law, saturate, apply, advance the plant by one
    /// period, and return the sample. `None` once the run is finished, faulted or halted.
    #[inline]
    pub fn step(&mut self) -> Option<Sample<N>> {
        self.step_with(None)
    }

    /// One tick as [`Engine::step`], after checking it against the safety limits. A
    /// breach, or an `external` cause, makes this tick apply zero force (the safe state)
    /// instead of the law's, the plant is not advanced further, and the run ends
    /// [`EngineState::Halted`]; the returned sample shows the zero force.
    #[inline]
    pub fn step_with(&mut self, external: Option<ExternalHalt>) -> Option<Sample<N>> {
        if let EngineState::Holding(halt) = self.state {
            return Some(self.hold_step(halt));
        }
        if self.state != EngineState::Running {
            return None;
        }
        let t_s = self.tick as f64 * self.period_s;
        // Streamed setpoints: what arrived for this tick enters the buffer first.
        let reference_status = self.reference.advance(self.tick, t_s);
        let measured = self.plant.measure();
        let measurement = JointMeasurement {
            q: measured.q,
            q_dot: measured.q_dot,
        };
        let desired = self.reference.desired(t_s);
        // A tick without a new state from a remote rig reuses the last output: the law
        // run on the old measurement again would see a joint at rest (a zero difference)
        // and a TDE would take that for an acceleration. The next new state's interval
        // (two periods or more on the rig's clock) keeps the difference right.
        let state_missing = self.plant.link_tick().is_some_and(|l| l.state_missing);
        let out = match self.last_output {
            Some(last) if state_missing => last,
            _ => match self.plant.sample_interval_s() {
                Some(interval_s) => {
                    self.controller
                        .step_over(&measurement, &desired.joint, interval_s)
                }
                None => self.controller.step(&measurement, &desired.joint),
            },
        };
        self.last_output = Some(out);
        let mut force = out
            .force
            .zip_map(&self.force_limit, |f, lim| f.clamp(-lim, lim));
        for i in 0..N {
            if force[i] != out.force[i] && !out.force[i].is_nan() {
                self.saturated_ticks[i] += 1;
            }
        }
        let x = self.reference.task_position(&measurement.q);
        // Measured where the plant measures it, else what the law used: q̇_d − ė.
        let q_dot = measured
            .q_dot
            .unwrap_or_else(|| desired.joint.q_dot - out.e_dot);
        let halt = match (external, reference_status) {
            (Some(cause), _) => Some(Halt {
                rule: cause.rule,
                tick: self.tick,
                trigger_tick: cause.trigger_tick,
                joint: None,
                value: cause.value,
                bound: cause.bound,
                requested_unix_s: cause.requested_unix_s,
            }),
            // Streamed setpoints: a buffer dry for too long halts here, as a limit would.
            (None, ReferenceStatus::Starved { gap_s, bound_s }) => Some(Halt {
                rule: HaltRule::SetpointsStarved,
                tick: self.tick,
                trigger_tick: self.tick,
                joint: None,
                value: gap_s,
                bound: bound_s,
                requested_unix_s: f64::NAN,
            }),
            (None, _) => {
                let condition_number = if self.safety.checks_condition_number() {
                    self.reference.condition_number(&measurement.q)
                } else {
                    f64::NAN
                };
                self.safety.check(
                    self.tick,
                    &TickValues {
                        q: &measurement.q,
                        q_dot: &q_dot,
                        out: &out,
                        force: &force,
                        x: &x,
                        condition_number,
                    },
                )
            }
        };
        let mut holding = false;
        if halt.is_some() {
            force = Vector::<N>::zeros();
            if let SafeState::Hold {
                kd_n_s_per_m,
                ticks,
                ..
            } = self.safe_state
            {
                let damping = self.clip(&(-q_dot * kd_n_s_per_m));
                if damping.iter().all(|f| f.is_finite())
                    && measurement.q.iter().all(|q| q.is_finite())
                    && ticks > 0
                {
                    force = damping;
                    self.hold = (measurement.q, ticks);
                    holding = true;
                }
            }
        }
        if force != out.force {
            self.controller.record_applied(&force);
        }
        self.plant.apply_force(&force);
        let estimation_error = match out.h_hat {
            Some(h_hat) => self
                .plant
                .lumped_dynamics(self.controller.mbar())
                .map(|h| h - h_hat),
            None => None,
        };
        let mut sample = Sample {
            tick: self.tick,
            t_s,
            q_d: desired.joint.q,
            q: measurement.q,
            e: out.e,
            e_s: out.e_s,
            e_c: out.e_c,
            s: out.s,
            force,
            h_hat: out.h_hat,
            estimation_error,
            x,
            x_d: desired.task,
            link: self.plant.link_tick(),
            setpoints: self.reference.setpoint_tick(),
        };
        // A non-finite tick would turn every average into NaN; its sample is recorded,
        // its values stay out of the metrics.
        if !halt.is_some_and(|h| h.rule == HaltRule::NonFinite) {
            self.metrics.add(&sample);
        }
        self.tick += 1;
        let advanced = halt.is_none() || holding;
        if let Some(halt) = halt {
            self.state = EngineState::Halted(halt);
            if holding {
                if self.plant.advance(self.period_s).is_ok() {
                    self.state = EngineState::Holding(halt);
                } else {
                    self.make_safe();
                }
            }
        } else if let Err(fault) = self.plant.advance(self.period_s) {
            self.state = EngineState::Faulted(fault);
        } else if self.tick == self.ticks || reference_status == ReferenceStatus::Last {
            self.state = EngineState::Finished;
        }
        self.take_rig_answer(&mut sample.link, advanced);
        Some(sample)
    }

    /// A remote rig's answer to this tick's command, once the plant advanced: the force
    /// its next STATE says it applied goes into the sample next to the commanded one
    /// (NaN where the plant was not advanced or said nothing), and to the law's
    /// time-delay estimate as the force really applied.
    fn take_rig_answer(
        &mut self,
        link: &mut Option<ckcm_plant_interface::LinkTick>,
        advanced: bool,
    ) {
        if advanced && let Some(applied) = self.plant.applied_force() {
            self.controller.record_applied(&applied);
        }
        if let Some(link) = link {
            link.rig_force_n = match self.plant.link_tick() {
                Some(after) if advanced => after.rig_force_n,
                _ => [f64::NAN; 2],
            };
        }
    }

    fn clip(&self, force: &Vector<N>) -> Vector<N> {
        force.zip_map(&self.force_limit, |f, lim| f.clamp(-lim, lim))
    }

    /// One tick of a [`SafeState::Hold`]: PD on the held position, no law, no metrics.
    fn hold_step(&mut self, halt: Halt) -> Sample<N> {
        let SafeState::Hold {
            kp_n_per_m,
            kd_n_s_per_m,
            ..
        } = self.safe_state
        else {
            unreachable!("holding only under a hold policy")
        };
        let (q_hold, remaining) = self.hold;
        let t_s = self.tick as f64 * self.period_s;
        let measured = self.plant.measure();
        let q_dot = measured.q_dot.unwrap_or_else(Vector::<N>::zeros);
        let e = q_hold - measured.q;
        let mut force = self.clip(&(e * kp_n_per_m - q_dot * kd_n_s_per_m));
        let finite = force.iter().all(|f| f.is_finite());
        if !finite {
            force = Vector::<N>::zeros();
        }
        self.plant.apply_force(&force);
        let sample = Sample {
            tick: self.tick,
            t_s,
            q_d: q_hold,
            q: measured.q,
            e,
            e_s: e,
            e_c: e,
            s: None,
            force,
            h_hat: None,
            estimation_error: None,
            x: self.reference.task_position(&measured.q),
            x_d: self.reference.task_position(&q_hold),
            link: self.plant.link_tick(),
            setpoints: None,
        };
        self.tick += 1;
        self.hold.1 = remaining.saturating_sub(1);
        if !finite || self.hold.1 == 0 || self.plant.advance(self.period_s).is_err() {
            self.make_safe();
            self.state = EngineState::Halted(halt);
        }
        sample
    }

    /// Ticks on which the law's force was clipped to the force limit, per joint.
    pub fn saturated_ticks(&self) -> [u64; N] {
        self.saturated_ticks
    }

    /// Runs every remaining tick, handing each sample to `sink`.
    pub fn run_to_end(&mut self, mut sink: impl FnMut(&Sample<N>)) -> EngineState {
        while let Some(sample) = self.step() {
            sink(&sample);
        }
        self.state
    }

    /// Applies a new controller configuration before the next tick, all fields at once.
    /// Returns the tick at which it takes effect; a rejected update changes nothing.
    pub fn update_controller(
        &mut self,
        config: &ckcm_control::ControllerConfig,
    ) -> Result<u64, EngineError> {
        self.controller.reconfigure(config)?;
        Ok(self.tick)
    }

    /// Exchanges the controller's parameters with `incoming` before the next tick
    /// (see [`Controller::swap_parameters`]); `incoming` leaves with the old ones. Returns
    /// the tick at which the new parameters take effect, or `None` (nothing changed) if
    /// the periods differ. Allocation-free, for the run thread.
    pub fn swap_controller_parameters(&mut self, incoming: &mut Controller<N>) -> Option<u64> {
        self.controller
            .swap_parameters(incoming)
            .then_some(self.tick)
    }

    /// Brings the plant to its safe state: zero force.
    pub fn make_safe(&mut self) {
        self.plant.apply_force(&Vector::<N>::zeros());
    }

    /// Where the run is.
    pub fn state(&self) -> EngineState {
        self.state
    }

    /// The next tick's index (= ticks done so far).
    pub fn tick(&self) -> u64 {
        self.tick
    }

    /// Total ticks of the run, round(T / L).
    pub fn total_ticks(&self) -> u64 {
        self.ticks
    }

    /// The control period L, s.
    pub fn period_s(&self) -> f64 {
        self.period_s
    }

    /// The online metrics so far.
    pub fn metrics(&self) -> &MetricsAccumulator<N> {
        &self.metrics
    }

    /// The plant.
    pub fn plant(&self) -> &P {
        &self.plant
    }

    /// The same engine on its plant wrapped by `wrap` (the daemon runs every rig's
    /// plant behind one enum). The plant's state is untouched.
    pub fn map_plant<Q: Plant<N>>(self, wrap: impl FnOnce(P) -> Q) -> Engine<N, Q, R> {
        Engine {
            plant: wrap(self.plant),
            controller: self.controller,
            reference: self.reference,
            period_s: self.period_s,
            ticks: self.ticks,
            tick: self.tick,
            force_limit: self.force_limit,
            safety: self.safety,
            safe_state: self.safe_state,
            hold: self.hold,
            saturated_ticks: self.saturated_ticks,
            metrics: self.metrics,
            state: self.state,
            last_output: self.last_output,
        }
    }

    /// The reference (a streamed one's [`StreamedReference::ready`] paces an
    /// ACCELERATED run).
    pub fn reference(&self) -> &R {
        &self.reference
    }

    /// The controller.
    pub fn controller(&self) -> &Controller<N> {
        &self.controller
    }
}
