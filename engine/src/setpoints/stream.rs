//! The channel from the API side to the loop, and the loop's log back to the recorder:
//! two bounded lock-free queues (`crossbeam_queue::ArrayQueue`, allocated once) and a
//! few atomics. One [`SetpointSender`] per run (not `Clone`: the single producer the
//! buffer bound relies on); the loop holds the [`SetpointFeed`] inside its
//! [`super::StreamedReference`]; the drain thread pops the [`SetpointLog`].

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU32, AtomicU64, AtomicUsize, Ordering};

use crossbeam_queue::ArrayQueue;

use super::gate::{SetpointGate, SetpointRefusal};
use super::{Setpoint, SetpointEvent};

/// Points a run buffers by default: a client may be this many points ahead of the
/// playback time (41 s of a 100 Hz stream). The memory bound: see
/// [`setpoint_memory_bytes`].
pub const DEFAULT_SETPOINT_CAPACITY: usize = 4096;

/// The largest buffer a stream may be given (a larger request is clamped to it).
pub const MAX_SETPOINT_CAPACITY: usize = 65_536;

/// The bytes a stream of `capacity` points holds, all allocated at its creation: the
/// feed queue, the log queue (one more slot, for the close) and the loop's buffer (one
/// more knot, the start). 4096 points: about 1 MiB.
pub fn setpoint_memory_bytes(capacity: usize) -> usize {
    let capacity = capacity.clamp(1, MAX_SETPOINT_CAPACITY);
    // An ArrayQueue slot is the value and a stamp (a usize).
    let slot = |value: usize| value + std::mem::size_of::<usize>();
    capacity * slot(std::mem::size_of::<Setpoint>())
        + (capacity + 1) * slot(std::mem::size_of::<SetpointEvent>())
        + (capacity + 1) * std::mem::size_of::<super::Knot>()
}

/// What the two sides share.
#[derive(Debug)]
pub(super) struct Shared {
    /// Accepted points on their way to the loop.
    pub(super) feed: ArrayQueue<Setpoint>,
    /// What the loop took, on its way to the recorder.
    pub(super) log: ArrayQueue<SetpointEvent>,
    /// Points pushed and not yet dropped from the loop's buffer (in the feed, or in the
    /// buffer ahead of or just behind the playback time): at most `capacity`.
    pub(super) in_flight: AtomicUsize,
    /// The buffer bound, points.
    pub(super) capacity: usize,
    /// The client ended its stream; set after its last push.
    pub(super) closed: AtomicBool,
    /// The newest pushed point's time, s (f64 bits; −∞ before the first).
    pub(super) newest_sent: AtomicU64,
    /// The loop's playback time τ at its last tick, s (f64 bits; −∞ before the first).
    pub(super) playback: AtomicU64,
    /// The loop's buffer depth at its last tick.
    pub(super) depth: AtomicU32,
}

/// The API side of a run's stream: pushes checked points, closes the stream.
#[derive(Debug)]
pub struct SetpointSender {
    shared: Arc<Shared>,
}

/// The loop's side: handed to [`super::StreamedReference::new`].
#[derive(Debug)]
pub struct SetpointFeed {
    pub(super) shared: Arc<Shared>,
}

/// The recorder's side: the points the loop took and the close, with their ticks.
#[derive(Clone, Debug)]
pub struct SetpointLog {
    shared: Arc<Shared>,
}

/// The playback time the loop published at its last tick (for the gate's "late" rule).
#[derive(Clone, Debug)]
pub struct PlaybackClock {
    shared: Arc<Shared>,
}

/// The buffer holds its bound: the point was not taken (the client should slow down).
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("the setpoint buffer is full ({capacity} points ahead of playback): send more slowly")]
pub struct BufferFull {
    /// The bound, points.
    pub capacity: usize,
}

/// Why [`SetpointSender::submit`] did not take a point; nothing changed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SubmitError {
    /// The point breaks a rule of the gate.
    #[error(transparent)]
    Refused(#[from] SetpointRefusal),
    /// No room.
    #[error(transparent)]
    Full(#[from] BufferFull),
    /// The stream was closed already.
    #[error("the setpoint stream is closed")]
    Closed,
}

/// A run's stream of `capacity` points (clamped to [1, [`MAX_SETPOINT_CAPACITY`]]),
/// every queue allocated now.
pub fn setpoint_stream(capacity: usize) -> (SetpointSender, SetpointFeed) {
    let capacity = capacity.clamp(1, MAX_SETPOINT_CAPACITY);
    let shared = Arc::new(Shared {
        feed: ArrayQueue::new(capacity),
        log: ArrayQueue::new(capacity + 1),
        in_flight: AtomicUsize::new(0),
        capacity,
        closed: AtomicBool::new(false),
        newest_sent: AtomicU64::new(f64::NEG_INFINITY.to_bits()),
        playback: AtomicU64::new(f64::NEG_INFINITY.to_bits()),
        depth: AtomicU32::new(0),
    });
    (
        SetpointSender {
            shared: shared.clone(),
        },
        SetpointFeed { shared },
    )
}

impl SetpointSender {
    /// Pushes a point as it is, without the gate's checks (a replay feeding recorded
    /// points; the API goes through [`SetpointSender::submit`]).
    pub fn push(&self, point: Setpoint) -> Result<(), BufferFull> {
        let shared = &self.shared;
        let full = BufferFull {
            capacity: shared.capacity,
        };
        // The one producer: only the loop changes `in_flight` meanwhile, downwards.
        if shared.in_flight.load(Ordering::Acquire) >= shared.capacity {
            return Err(full);
        }
        // Counted before it is visible, so the loop never drops it before the count.
        shared.in_flight.fetch_add(1, Ordering::AcqRel);
        if shared.feed.push(point).is_err() {
            shared.in_flight.fetch_sub(1, Ordering::AcqRel);
            return Err(full);
        }
        shared
            .newest_sent
            .store(point.t_s.to_bits(), Ordering::Release);
        Ok(())
    }

    /// Checks `point` with `gate`, then pushes it and moves the gate on; on any error
    /// nothing changes (neither the gate nor the buffer).
    pub fn submit(&self, gate: &mut SetpointGate, point: &Setpoint) -> Result<(), SubmitError> {
        if self.is_closed() {
            return Err(SubmitError::Closed);
        }
        let pass = gate.check_at(point, self.playback_s())?;
        self.push(*point)?;
        gate.commit(pass);
        Ok(())
    }

    /// Ends the stream cleanly: the run ends when its playback reaches the last point.
    pub fn close(&self) {
        self.shared.closed.store(true, Ordering::Release);
    }

    /// Whether [`SetpointSender::close`] was called.
    pub fn is_closed(&self) -> bool {
        self.shared.closed.load(Ordering::Acquire)
    }

    /// Points pushed and still in the daemon (queued, buffered ahead of playback, or
    /// the two just behind it that the interpolation still uses).
    pub fn depth(&self) -> usize {
        self.shared.in_flight.load(Ordering::Acquire)
    }

    /// The bound, points.
    pub fn capacity(&self) -> usize {
        self.shared.capacity
    }

    /// The loop's playback time at its last tick, s (−∞ before the first tick).
    pub fn playback_s(&self) -> f64 {
        f64::from_bits(self.shared.playback.load(Ordering::Acquire))
    }

    /// The playback clock, for a gate.
    pub fn playback_clock(&self) -> PlaybackClock {
        PlaybackClock {
            shared: self.shared.clone(),
        }
    }

    /// The log the recorder drains.
    pub fn log(&self) -> SetpointLog {
        SetpointLog {
            shared: self.shared.clone(),
        }
    }
}

impl SetpointFeed {
    /// The log the recorder drains.
    pub fn log(&self) -> SetpointLog {
        SetpointLog {
            shared: self.shared.clone(),
        }
    }
}

impl SetpointLog {
    /// The next event the loop logged, in order; `None` when it is empty for now.
    pub fn pop(&self) -> Option<SetpointEvent> {
        self.shared.log.pop()
    }

    /// Events waiting.
    pub fn len(&self) -> usize {
        self.shared.log.len()
    }

    /// Whether none wait.
    pub fn is_empty(&self) -> bool {
        self.shared.log.is_empty()
    }
}

impl PlaybackClock {
    /// The loop's playback time at its last tick, s (−∞ before the first tick).
    pub fn playback_s(&self) -> f64 {
        f64::from_bits(self.shared.playback.load(Ordering::Acquire))
    }

    /// The buffer's depth at the last tick.
    pub fn depth(&self) -> u32 {
        self.shared.depth.load(Ordering::Acquire)
    }
}
