//! Streamed setpoints, the daemon's side (docs/setpoints.md): each streamed run's feed —
//! its [`SetpointSender`] and [`SetpointGate`] — waits in the run entry's
//! [`SetpointSlot`]; StreamSetpoints takes it for one stream at a time, after the checks
//! of who may stream (a going, streamed run; the rig's lease as StopRun checks it). Each
//! point of a batch goes through the gate and into the bounded buffer in the API task,
//! never in the loop; a refused point is listed and changes nothing.
//!
//! Ending: [`SetpointStream::close`] (the client half-closed cleanly) closes the feed, and
//! the run ends at its last point; a stream dropped without it (the client gone, a
//! transport error) hands the feed back to the slot unclosed, so the run goes on until it
//! starves (SETPOINTS_STARVED) — or a new stream from the owner takes the feed up again.
//!
//! Locks: the slot's own mutex, held for a take or a give-back only (never by the safety
//! path, never with the registry's held across anything slow); the registry's and the
//! rig's, briefly, at the opening.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::Thread;

use ckcm_control::FieldError;
use ckcm_engine::setpoints::PlaybackClock;
use ckcm_engine::setpoints::SubmitError;
use ckcm_engine::{Setpoint, SetpointGate, SetpointSender};

use super::registry::RunRef;
use super::{Daemon, DaemonError};
use crate::run::RunStatus;

/// Most points one StreamSetpoints message may carry.
pub const MAX_BATCH_POINTS: usize = 1024;

/// A streamed run's feed: the sending side of its buffer and the checks in front of it.
pub struct Feeding {
    /// Pushes checked points; closes the stream.
    pub sender: SetpointSender,
    /// Checks each point against the rig's limits and the last accepted point.
    pub gate: SetpointGate,
    /// The newest accepted point's time, s, over the run's streams.
    pub newest_t_s: Option<f64>,
}

/// Where a streamed run's feed waits between streams.
enum SlotState {
    /// No stream holds it.
    Free(Box<Feeding>),
    /// A StreamSetpoints call holds it.
    Streaming,
    /// A stream ended cleanly: no more points for this run.
    Closed,
}

/// The feed of one streamed run, in its run entry.
pub struct SetpointSlot {
    state: Mutex<SlotState>,
    /// The run's loop thread, woken after each batch (an ACCELERATED run waits for
    /// points parked).
    loop_thread: Mutex<Option<Thread>>,
    /// Totals over the run's streams, for the metrics.
    pub counters: SetpointCounters,
    /// The loop's published buffer depth, for the metrics (read without the slot).
    clock: PlaybackClock,
}

/// Points accepted and refused on a run's streams.
#[derive(Debug, Default)]
pub struct SetpointCounters {
    /// Points that entered the buffer.
    pub accepted: AtomicU64,
    /// Points refused (a rule, a full buffer, a malformed point).
    pub refused: AtomicU64,
}

impl SetpointSlot {
    /// A slot holding `feeding`.
    pub fn new(feeding: Feeding) -> Self {
        SetpointSlot {
            clock: feeding.sender.playback_clock(),
            state: Mutex::new(SlotState::Free(Box::new(feeding))),
            loop_thread: Mutex::new(None),
            counters: SetpointCounters::default(),
        }
    }

    /// Points accepted and refused so far, over the run's streams.
    pub fn counts(&self) -> (u64, u64) {
        (
            self.counters.accepted.load(Ordering::Relaxed),
            self.counters.refused.load(Ordering::Relaxed),
        )
    }

    /// The buffer's depth at the loop's last tick.
    pub fn depth(&self) -> u32 {
        self.clock.depth()
    }

    /// Names the loop thread to wake after each batch.
    pub fn set_loop_thread(&self, thread: Thread) {
        *crate::sync::lock(&self.loop_thread) = Some(thread);
    }

    fn wake_loop(&self) {
        if let Some(t) = crate::sync::lock(&self.loop_thread).as_ref() {
            t.unpark();
        }
    }

    /// The feed for a new stream of run `run_id`, or why not.
    fn take(self: &Arc<Self>, run_id: &str) -> Result<Box<Feeding>, DaemonError> {
        let mut state = crate::sync::lock(&self.state);
        match std::mem::replace(&mut *state, SlotState::Streaming) {
            SlotState::Free(feeding) => Ok(feeding),
            SlotState::Streaming => Err(DaemonError::FailedPrecondition(format!(
                "run `{run_id}` is already fed by another StreamSetpoints stream; one stream per run (end that one first)"
            ))),
            SlotState::Closed => {
                *state = SlotState::Closed;
                Err(DaemonError::FailedPrecondition(format!(
                    "run `{run_id}`: its setpoint stream was closed (the run ends at its last point); no more points can be sent"
                )))
            }
        }
    }
}

/// A point's refusal in an ack: its index in the message, the field, the rule.
#[derive(Clone, Debug, PartialEq)]
pub struct PointRefusal {
    /// Index in the message's `points`.
    pub index: u32,
    /// `points[3].position_m[1]`, …
    pub field: String,
    /// The rule, with the value and the bound.
    pub rule: String,
}

/// The answer to one message.
#[derive(Clone, Debug, PartialEq)]
pub struct BatchAck {
    /// The message's number on this stream, from 0.
    pub sequence: u64,
    /// Points of the message accepted.
    pub accepted: u32,
    /// Points refused, in order.
    pub refused: Vec<PointRefusal>,
    /// Points buffered and not yet consumed.
    pub buffer_depth: u32,
    /// The buffer's bound, points.
    pub buffer_capacity: u32,
    /// The newest accepted point's time (any stream of the run), s.
    pub newest_t_s: Option<f64>,
    /// The loop's playback time at its last tick, s.
    pub playback_t_s: f64,
    /// Points accepted on this stream.
    pub accepted_total: u64,
    /// Points refused on this stream.
    pub refused_total: u64,
}

/// One StreamSetpoints call's hold on a run's feed.
pub struct SetpointStream {
    run_id: String,
    status: Arc<RunStatus>,
    slot: Arc<SetpointSlot>,
    feeding: Option<Box<Feeding>>,
    sequence: u64,
    accepted_total: u64,
    refused_total: u64,
}

impl Daemon {
    /// Opens a stream into run `run_id` under `lease_id`: NOT_FOUND for an unknown run;
    /// FAILED_PRECONDITION for an ended run, a run not started `streamed`, a rig leased
    /// by someone else (the lease is checked as StopRun checks it), a run another stream
    /// feeds, or one whose stream was closed.
    pub fn open_setpoint_stream(
        &self,
        run_id: &str,
        lease_id: Option<&str>,
    ) -> Result<SetpointStream, DaemonError> {
        let reg = self.registry();
        let run = match reg.lookup(run_id)? {
            RunRef::Going(run) => run,
            RunRef::Ended(_) => {
                return Err(DaemonError::FailedPrecondition(format!(
                    "run `{run_id}` has ended; it takes no more setpoints"
                )));
            }
        };
        if let Some(end) = run.handle.status.ended() {
            return Err(DaemonError::FailedPrecondition(format!(
                "run `{run_id}` has ended ({:?}); it takes no more setpoints",
                end.reason
            )));
        }
        let Some(slot) = &run.setpoints else {
            return Err(DaemonError::FailedPrecondition(format!(
                "run `{run_id}` was not started with a `streamed` trajectory; only a streamed run takes setpoints"
            )));
        };
        // Registry → rig: the lock order of every call.
        reg.rig(&run.rig_id)?
            .safety
            .lock()
            .check_lease(&run.rig_id, lease_id)?;
        let slot = Arc::clone(slot);
        let status = Arc::clone(&run.handle.status);
        drop(reg);
        let feeding = slot.take(run_id)?;
        Ok(SetpointStream {
            run_id: run_id.to_owned(),
            status,
            slot,
            feeding: Some(feeding),
            sequence: 0,
            accepted_total: 0,
            refused_total: 0,
        })
    }
}

impl SetpointStream {
    /// The run fed.
    pub fn run_id(&self) -> &str {
        &self.run_id
    }

    /// Puts one message's points through the gate into the buffer, in order; a point
    /// that fails (its conversion, a rule, a full buffer) is listed and changes nothing.
    /// Wakes the loop after the batch. FAILED_PRECONDITION once the run has ended.
    pub fn submit(
        &mut self,
        points: impl IntoIterator<Item = Result<Setpoint, FieldError>>,
    ) -> Result<BatchAck, DaemonError> {
        if let Some(end) = self.status.ended() {
            return Err(DaemonError::FailedPrecondition(format!(
                "run `{}` has ended ({:?}); it takes no more setpoints",
                self.run_id, end.reason
            )));
        }
        let feeding = self.feeding.as_mut().expect("held until close or drop");
        let mut accepted = 0u32;
        let mut refused = Vec::new();
        for (i, point) in points.into_iter().enumerate() {
            let at = format!("points[{i}]");
            let outcome = match point {
                Ok(point) => feeding
                    .sender
                    .submit(&mut feeding.gate, &point)
                    .map(|()| point.t_s)
                    .map_err(|e| submit_refusal(&e, &at)),
                Err(e) => Err(e),
            };
            match outcome {
                Ok(t_s) => {
                    accepted += 1;
                    feeding.newest_t_s = Some(t_s);
                }
                Err(e) => refused.push(PointRefusal {
                    index: i as u32,
                    field: e.field,
                    rule: e.rule,
                }),
            }
        }
        if accepted > 0 {
            self.slot.wake_loop();
        }
        let counters = &self.slot.counters;
        counters
            .accepted
            .fetch_add(u64::from(accepted), Ordering::Relaxed);
        counters
            .refused
            .fetch_add(refused.len() as u64, Ordering::Relaxed);
        self.accepted_total += u64::from(accepted);
        self.refused_total += refused.len() as u64;
        let ack = BatchAck {
            sequence: self.sequence,
            accepted,
            refused,
            buffer_depth: feeding.sender.depth() as u32,
            buffer_capacity: feeding.sender.capacity() as u32,
            newest_t_s: feeding.newest_t_s,
            playback_t_s: feeding.sender.playback_s(),
            accepted_total: self.accepted_total,
            refused_total: self.refused_total,
        };
        self.sequence += 1;
        Ok(ack)
    }

    /// The client ended its stream cleanly: no more points; the run ends when its
    /// playback reaches the last one.
    pub fn close(mut self) {
        if let Some(feeding) = self.feeding.take() {
            feeding.sender.close();
            *crate::sync::lock(&self.slot.state) = SlotState::Closed;
            self.slot.wake_loop();
        }
    }
}

impl Drop for SetpointStream {
    /// A stream that ends without [`SetpointStream::close`] (broken) leaves the feed
    /// open: the run goes on to its last point and then starves, unless the owner opens
    /// a new stream first.
    fn drop(&mut self) {
        if let Some(feeding) = self.feeding.take() {
            *crate::sync::lock(&self.slot.state) = SlotState::Free(feeding);
        }
    }
}

/// A submit error as a field error of the point at `at` (`points[3]`).
fn submit_refusal(e: &SubmitError, at: &str) -> FieldError {
    match e {
        SubmitError::Refused(r) => r.at(at),
        SubmitError::Full(full) => FieldError::new(
            at.to_owned(),
            format!(
                "the setpoint buffer is full (its bound is {} points ahead of playback): send more slowly, or wait for the acks' buffer_depth to fall",
                full.capacity
            ),
        ),
        SubmitError::Closed => FieldError::new(
            at.to_owned(),
            "the setpoint stream is closed; no more points are taken",
        ),
    }
}
