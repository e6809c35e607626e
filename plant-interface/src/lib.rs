//! The plant contract: the `Plant` trait the closed-loop engine drives, and what crosses it,
//! implemented alike by the simulator (`ckcm-plant-sim`) and by real hardware (ckcmd's remote
//! rig plant), so neither owns the other's interface.

use nalgebra::SVector;

/// What the sensors report at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measurement<const N: usize> {
    /// Joint positions q, m.
    pub q: SVector<f64, N>,
    /// Joint velocities q̇, m/s, where the plant measures them.
    pub q_dot: Option<SVector<f64, N>>,
}

/// Why a plant could not do what it was asked. `Copy`, so the tick path never allocates.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum PlantError {
    /// The time step was not finite and > 0.
    #[error("time step must be finite and > 0, got {dt_s} s")]
    InvalidStep {
        /// The step asked for.
        dt_s: f64,
    },
    /// A force, position or velocity stopped being finite.
    #[error("plant state is not finite at t = {time_s} s")]
    NonFinite {
        /// Simulated time, s.
        time_s: f64,
    },
    /// The mechanism left the region where its model holds (the legs no longer close a
    /// triangle below the base, or a leg left its travel).
    #[error("plant left its workspace at t = {time_s} s: q = ({q1}, {q2}) m")]
    LeftWorkspace {
        /// Simulated time, s.
        time_s: f64,
        /// Leg 1 length, m.
        q1: f64,
        /// Leg 2 length, m.
        q2: f64,
    },
    /// The plant cannot be placed at the requested rest state.
    #[error("plant cannot start at rest there: {reason}")]
    CannotStart {
        /// Why.
        reason: &'static str,
    },
    /// A remote plant's link is lost: `missing` states in a row did not arrive
    /// (rig-clocked), or none within the lockstep timeout, or the rig latched its safe
    /// state for missed commands (`rig_latched`).
    #[error(
        "rig link lost at t = {time_s} s: {missing} states in a row missing (rig latched: {rig_latched})"
    )]
    LinkLost {
        /// Plant time, s.
        time_s: f64,
        /// Consecutive ticks without a new state when the link was declared lost.
        missing: u32,
        /// Whether the rig reported its own latch for missed commands.
        rig_latched: bool,
    },
    /// A remote rig reported its own emergency stop.
    #[error("rig e-stop pressed at rig time {rig_time_s} s")]
    RigEstop {
        /// The rig's clock, s.
        rig_time_s: f64,
    },
    /// A remote rig reported a fault of its own.
    #[error("rig fault at rig time {rig_time_s} s")]
    RigFault {
        /// The rig's clock, s.
        rig_time_s: f64,
    },
    /// A remote rig did not answer START as the protocol says.
    #[error("rig did not start: {reason}")]
    RigStart {
        /// Why.
        reason: &'static str,
    },
    /// The simulation was stopped between two substeps by its abort flag (a sweep's
    /// point cancelled; see `ckcm_plant_sim::SimulatedCkcm::abort_on`).
    #[error("simulation aborted at t = {time_s} s")]
    Aborted {
        /// Simulated time at the start of the period, s.
        time_s: f64,
    },
}

/// What a remote plant's link did for one tick (the STATE the tick was computed on).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkTick {
    /// The round trip measured from that STATE's echo, s (NaN when it echoed nothing new).
    pub rtt_s: f64,
    /// No new STATE arrived for this tick: the last one was reused.
    pub state_missing: bool,
    /// The rig's time of that STATE, s (the rig's own clock).
    pub rig_time_s: f64,
    /// The force the rig says it applied in answer to this tick's command (the `force`
    /// of the next STATE: the period it closes), N per joint; NaN where no such STATE
    /// came (a missing state, the run's last tick). The engine fills it in once the
    /// plant has advanced (see [`Plant::applied_force`]).
    pub rig_force_n: [f64; 2],
}

/// A plant the engine can drive: force in, time step, measurement out.
///
/// The force applied by [`Plant::apply_force`] is held constant over the next
/// [`Plant::advance`] (zero-order hold). Time only ever moves by the steps passed in.
pub trait Plant<const N: usize> {
    /// Places the plant at rest at joint positions `q` with zero force, at time 0.
    fn start_at_rest(&mut self, q: &SVector<f64, N>) -> Result<(), PlantError>;

    /// Sets the actuator forces, N, held until the next call.
    fn apply_force(&mut self, force: &SVector<f64, N>);

    /// Advances the plant by `dt_s` seconds under the held force.
    fn advance(&mut self, dt_s: f64) -> Result<(), PlantError>;

    /// Reads the sensors.
    fn measure(&mut self) -> Measurement<N>;

    /// Whether [`Plant::measure`] reports velocities.
    fn measures_velocity(&self) -> bool;

    /// The lumped dynamics H(q, q̇, q̈) of (7) for a constant diagonal `mbar`, at the current
    /// state, with q̈ the true acceleration under the force last applied. `None` where the
    /// plant does not know its own model (a real rig).
    fn lumped_dynamics(&self, mbar: &SVector<f64, N>) -> Option<SVector<f64, N>>;

    /// Simulated (or plant) time since the start, s.
    fn time_s(&self) -> f64;

    /// What the link did for the state [`Plant::measure`] returns now; `None` for a
    /// plant in the same process (the default).
    fn link_tick(&self) -> Option<LinkTick> {
        None
    }

    /// The force the plant really applied over the last [`Plant::advance`], where it
    /// reports one (a remote rig's STATE: the rig clips to its own limit, and repeats
    /// its last force over a period without a command); `None` where it applied exactly
    /// what [`Plant::apply_force`] gave it (the default), or it did not say (a missing
    /// state). The engine gives it to the law's time-delay estimate.
    fn applied_force(&self) -> Option<SVector<f64, N>> {
        None
    }

    /// The time between the measurement [`Plant::measure`] returns now and the one before,
    /// on the plant's own clock, s; `None` where the plant moved by exactly the step the
    /// engine passed (an in-process plant, a lockstep rig: the default). The engine gives
    /// it to the laws (ckcm-control's `Controller::step_over`).
    fn sample_interval_s(&self) -> Option<f64> {
        None
    }
}
