//! Streamed setpoints: a path that a client sends while the run goes, instead of one
//! known ahead. The API side checks each point ([`SetpointGate`]) and pushes it into a
//! bounded lock-free channel ([`setpoint_stream`]); the loop's [`StreamedReference`]
//! moves what arrived into its own fixed buffer at each tick, logs every point it took
//! with that tick (for the recording and replay), and plays the buffer `lookahead_s`
//! behind the run's time through the interpolation; a buffer dry for longer than
//! `max_gap_s` halts the run (SETPOINTS_STARVED), a closed stream ends it at its last
//! point. docs/setpoints.md describes the whole path.
//!
//! How a daemon wires one run (nothing below allocates, blocks or logs in the loop):
//! - StartRun: `let (sender, feed) = setpoint_stream(DEFAULT_SETPOINT_CAPACITY);`
//!   `let log = feed.log();` `let engine = recipe.streamed_engine_on(plant, feed)?;`
//!   and a `SetpointGate::new(&spec, recipe.safety, kinematics, period).with_clock(
//!   sender.playback_clock())` kept with the sender (one per run, for the one stream).
//! - The stream's handler: `sender.submit(&mut gate, &point)` for each point (a
//!   [`SubmitError`] names the field via [`SetpointRefusal::at`]`("points[i]")`, or
//!   says the buffer is full); `sender.close()` when the client's stream ends cleanly.
//! - The run loop: nothing new per tick (`engine.step_with` advances the reference);
//!   an ACCELERATED loop waits while `!engine.reference().ready(engine.tick())` (with a
//!   wall-clock bound of its own: a silent client must still starve the run).
//! - The drain: `while let Some(e) = log.pop() { writer.setpoint(&e)? }` before it
//!   writes the samples it popped, so each point precedes its tick's sample.

mod buffer;
mod gate;
mod interpolate;
mod reference;
mod stream;

pub use ckcm_plant_sim::{Interpolation, StreamedSpec};
pub use gate::{GatePass, SetpointGate, SetpointRefusal, SetpointRule};
pub use interpolate::{Knot, cubic_hermite, linear};
pub use reference::StreamedReference;
pub use stream::{
    BufferFull, DEFAULT_SETPOINT_CAPACITY, MAX_SETPOINT_CAPACITY, PlaybackClock, SetpointFeed,
    SetpointLog, SetpointSender, SubmitError, setpoint_memory_bytes, setpoint_stream,
};

use serde::{Deserialize, Serialize};

/// The task space's dimension today (x, y of the planar CKCM). The setpoint types are
/// written over [`TaskPoint`] so an N-DOF robot changes this one place.
pub const TASK_DOF: usize = 2;

/// A point (or velocity, acceleration) in the task space, m (m/s, m/s²).
pub type TaskPoint = [f64; TASK_DOF];

/// One streamed setpoint: where the end effector is to be at `t_s` on the run's clock
/// (t = 0 at the run's tick 0), optionally with its velocity and acceleration there.
/// Floats are written so ±∞ and NaN read back (`ckcm_engine::json_float::bound`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Setpoint {
    /// When, s on the run's clock.
    #[serde(with = "crate::json_float::bound")]
    pub t_s: f64,
    /// Where, m.
    #[serde(with = "crate::json_float::bound_pair")]
    pub position_m: TaskPoint,
    /// The velocity there, m/s (absent: the interpolation's tangent).
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        with = "crate::json_float::opt_bound_pair"
    )]
    pub velocity_m_s: Option<TaskPoint>,
    /// The acceleration there, m/s² (absent: finite differences; checked by the gate,
    /// not interpolated: the cubic joins positions and velocities).
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        with = "crate::json_float::opt_bound_pair"
    )]
    pub acceleration_m_s2: Option<TaskPoint>,
}

impl Setpoint {
    /// A point with its position only.
    pub fn at(t_s: f64, position_m: TaskPoint) -> Self {
        Setpoint {
            t_s,
            position_m,
            velocity_m_s: None,
            acceleration_m_s2: None,
        }
    }
}

/// A setpoint the loop moved into its buffer at `tick`: the recording's `/setpoints`
/// message, and what a replay feeds back at the same tick.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AcceptedSetpoint {
    /// The tick whose desired motion first used it.
    pub tick: u64,
    /// The point.
    #[serde(flatten)]
    pub point: Setpoint,
}

/// What the loop logs for the recording, in order: each accepted point, and the tick at
/// which it saw the stream closed (after its last point).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum SetpointEvent {
    /// A point entered the buffer.
    Accepted(AcceptedSetpoint),
    /// The client ended its stream cleanly; the run ends at its last point.
    Closed {
        /// The tick at which the loop saw it.
        tick: u64,
    },
}

impl SetpointEvent {
    /// The tick it takes effect at.
    pub fn tick(&self) -> u64 {
        match self {
            SetpointEvent::Accepted(a) => a.tick,
            SetpointEvent::Closed { tick } => *tick,
        }
    }
}

/// A streamed run's buffer at one tick (in the tick's [`crate::Sample`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SetpointTick {
    /// Points buffered ahead of the playback time (t > τ).
    pub depth: u32,
    /// t − t_newest: the age of the newest point on the run's clock, s (the start
    /// point, at t = 0, until the first one arrives).
    pub newest_age_s: f64,
}

#[cfg(test)]
mod tests;
