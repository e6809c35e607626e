//! The run threads. One named OS thread per run owns the engine (plant and controller),
//! drains its command channel once per tick, paces REALTIME runs with absolute
//! deadlines, and pushes every sample into the lock-free queue without waiting (an
//! ACCELERATED run waits for room instead, since its time can pause). A second thread
//! per run drains the queue into the recording and the telemetry hub; the updates the
//! loop takes reach it through a second lock-free queue, as pre-built events whose
//! effective tick the loop fills in.
//!
//! Threads and locks: the loop thread (`pacing`) takes no lock it could wait on while
//! ticking; the drain thread (`drain`) takes the hub's lock once per chunk; handlers
//! reach a run only through its [`RunHandle`]: the bounded command channel, the atomics
//! and `watch` of its [`RunStatus`], and its hub. No run thread touches the daemon's
//! registry.

mod deadman;
mod drain;
mod pacer;
mod pacing;
mod realtime;
mod side;
mod status;

use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::Instant;

use ckcm_control::Controller;
use crossbeam_queue::ArrayQueue;
use tokio::sync::oneshot;

use crate::link::{RigEngine, RigPlant, RigStreamedEngine};
use crate::recorder::UpdateEvent;
use crate::telemetry::{Hub, SampleQueue};
use ckcm_engine::{
    Engine, ExternalHalt, HaltRule, PlanarReference, Reference, SetpointLog, StreamedReference,
};
use ckcm_plant_interface::Plant;

pub use crate::outcome::{EndReason, EndRecord, TimingStats, end_reason};
pub use deadman::Deadman;
pub use drain::SampleSink;
pub use realtime::{Achieved, RealtimePolicy};
pub use side::{
    PERIOD_ERROR_BOUNDS_NS, PERIOD_ERROR_BUCKETS, PeriodErrorCounts, SideCounters, SideSnapshot,
    period_error_bucket,
};
pub use status::{LiveSnapshot, RunStatus};

/// How a run is paced.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ClockMode {
    /// One tick per period of wall-clock time.
    Realtime,
    /// As fast as possible.
    Accelerated,
}

impl ClockMode {
    /// `realtime` or `accelerated`.
    pub fn name(self) -> &'static str {
        match self {
            ClockMode::Realtime => "realtime",
            ClockMode::Accelerated => "accelerated",
        }
    }
}

/// A run's engine: over a path known ahead, or over a client's streamed setpoints.
pub enum RunEngine {
    /// A closed-form path (paper, circle, line, minimum-jerk, waypoints).
    Planar(RigEngine),
    /// The points a StreamSetpoints client sends (docs/setpoints.md).
    Streamed(RigStreamedEngine),
}

impl RunEngine {
    /// The control period, s.
    pub fn period_s(&self) -> f64 {
        match self {
            RunEngine::Planar(e) => e.period_s(),
            RunEngine::Streamed(e) => e.period_s(),
        }
    }

    /// The run's length, ticks.
    pub fn total_ticks(&self) -> u64 {
        match self {
            RunEngine::Planar(e) => e.total_ticks(),
            RunEngine::Streamed(e) => e.total_ticks(),
        }
    }

    /// The plant it drives.
    pub fn plant(&self) -> &RigPlant {
        match self {
            RunEngine::Planar(e) => e.plant(),
            RunEngine::Streamed(e) => e.plant(),
        }
    }

    /// The law's kind, for the run's log span.
    fn law(&self) -> ckcm_control::LawKind {
        match self {
            RunEngine::Planar(e) => e.controller().kind(),
            RunEngine::Streamed(e) => e.controller().kind(),
        }
    }
}

impl From<RigEngine> for RunEngine {
    fn from(engine: RigEngine) -> Self {
        RunEngine::Planar(engine)
    }
}

/// What the loop asks of its reference beyond the engine's [`Reference`]: whether the
/// next tick may be computed now. An ACCELERATED streamed run waits (parked, woken by
/// each batch, at most [`LoopReference::max_wait`]) while its next tick's playback time
/// is beyond the newest point and the stream is open: the client's stream paces it.
pub trait LoopReference: Reference<2> {
    /// Whether tick `next_tick` can run without going dry.
    #[inline]
    fn ready(&self, _next_tick: u64) -> bool {
        true
    }

    /// The longest an ACCELERATED run waits for points before it runs on (and then
    /// starves after `max_gap_s` of run time), wall time.
    fn max_wait(&self) -> std::time::Duration {
        std::time::Duration::ZERO
    }
}

impl LoopReference for PlanarReference {}

impl LoopReference for StreamedReference {
    #[inline]
    fn ready(&self, next_tick: u64) -> bool {
        StreamedReference::ready(self, next_tick)
    }

    fn max_wait(&self) -> std::time::Duration {
        let spec = self.spec();
        std::time::Duration::from_secs_f64(spec.max_gap_s.max(spec.first_point_timeout_s))
    }
}

/// Capacity of the loop → drain queue: 32 s of samples at 1 kHz.
pub const QUEUE_CAPACITY: usize = 1 << 15;

/// Capacity of the loop → drain queue of update events: updates taken but not yet
/// written. A loop whose queue is full refuses the next update (before swapping it in),
/// so no update is ever taken without being recorded.
pub const EVENT_QUEUE_CAPACITY: usize = 64;

/// The loop → drain queue of the updates the loop took, each with its effective tick.
pub type EventQueue = ArrayQueue<Box<UpdateEvent>>;

/// Capacity of the handler → drain queue of custom-law modules an update brings in.
pub const MODULE_QUEUE_CAPACITY: usize = 8;

/// The handler → drain queue of custom-law modules an update is about to swap in: each
/// is put here before its update is sent to the loop, and the drain attaches it to the
/// recording before it writes any update it pops after it (so a replay has the module
/// when it reaches the update).
pub type ModuleQueue = ArrayQueue<ckcm_custom_law::LawModule>;

/// A message to a running loop, handled at the next tick boundary. (Stopping goes through
/// [`RunStatus::request_halt`], which cannot be full.)
pub enum RunCommand {
    /// Swap in a validated controller and record it; see [`apply_command`].
    Update {
        /// The new parameters, built off the loop.
        controller: Box<Controller<2>>,
        /// Its event (caller and the whole spec), built off the loop; the loop fills in
        /// the tick and the sequence number.
        event: Box<UpdateEvent>,
        /// Where the answer goes.
        reply: oneshot::Sender<UpdateReply>,
    },
}

/// Why a loop did not take an update (nothing changed).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UpdateRefused {
    /// The new period is not the run's.
    PeriodDiffers,
    /// [`EVENT_QUEUE_CAPACITY`] updates wait to be recorded.
    EventQueueFull,
}

/// The loop's answer to an update: every box goes back to the handler, so the loop
/// never frees memory.
pub struct UpdateReply {
    /// The first tick computed with the new parameters, or why they were refused.
    pub effective: Result<u64, UpdateRefused>,
    /// The old parameters (taken), or the refused new ones.
    pub controller: Box<Controller<2>>,
    /// The event, when refused (taken: it went to the drain thread).
    pub event: Option<Box<UpdateEvent>>,
}

/// Handles one command at a tick boundary, before the tick is computed: an update whose
/// period is the run's is dated (the engine's next tick, the run's `taken + 1`-th
/// update), queued for the recording, then swapped in; refused if the event queue is
/// full. Allocation-free (pointer moves and field writes), for the run thread.
#[inline]
pub fn apply_command<P: Plant<2>, R: Reference<2>>(
    engine: &mut Engine<2, P, R>,
    events: &EventQueue,
    taken: &mut u64,
    command: RunCommand,
) {
    let RunCommand::Update {
        mut controller,
        mut event,
        reply,
    } = command;
    let answer = if controller.period_s() != engine.period_s() {
        UpdateReply {
            effective: Err(UpdateRefused::PeriodDiffers),
            controller,
            event: Some(event),
        }
    } else {
        event.tick = engine.tick();
        event.sequence = *taken + 1;
        // Queued before the swap: if there is no room the update is refused unchanged.
        match events.push(event) {
            Err(event) => UpdateReply {
                effective: Err(UpdateRefused::EventQueueFull),
                controller,
                event: Some(event),
            },
            Ok(()) => {
                // Same period, so the swap happens; the tick is the event's.
                let effective = engine
                    .swap_controller_parameters(&mut controller)
                    .ok_or(UpdateRefused::PeriodDiffers);
                *taken += 1;
                UpdateReply {
                    effective,
                    controller,
                    event: None,
                }
            }
        }
    };
    let _ = reply.send(answer);
}

/// What the daemon keeps of a started run.
pub struct RunHandle {
    /// Commands to the loop (bounded).
    pub commands: std::sync::mpsc::SyncSender<RunCommand>,
    /// Shared status.
    pub status: Arc<RunStatus>,
    /// Samples and subscribers.
    pub hub: Arc<Hub>,
    /// The loop's thread (a streamed ACCELERATED run parks on it waiting for points;
    /// each batch unparks it).
    pub loop_thread: std::thread::Thread,
    /// Modules for the recording, put before the update that brings them in.
    pub modules: Arc<ModuleQueue>,
}

/// The timers a run is halted by when they lapse.
#[derive(Clone, Debug, Default)]
pub struct Watchdogs {
    /// The client session's heartbeat (reason HEARTBEAT_LOST).
    pub heartbeat: Option<Arc<Deadman>>,
    /// The lease the run was started under (reason LEASE_LOST).
    pub lease: Option<Arc<Deadman>>,
}

impl Watchdogs {
    /// The first lapsed timer at `now`, as a halt cause at `tick`.
    #[inline]
    fn lapsed(&self, now: Instant, tick: u64) -> Option<ExternalHalt> {
        let check = |timer: &Option<Arc<Deadman>>, rule| {
            let timer = timer.as_ref()?;
            let late = timer.lapsed(now)?;
            Some(ExternalHalt {
                rule,
                trigger_tick: tick,
                value: late.as_secs_f64(),
                bound: timer.window().as_secs_f64(),
                requested_unix_s: f64::NAN,
            })
        };
        check(&self.heartbeat, HaltRule::HeartbeatLost)
            .or_else(|| check(&self.lease, HaltRule::LeaseLost))
    }

    fn any(&self) -> bool {
        self.heartbeat.is_some() || self.lease.is_some()
    }
}

/// Starts the loop and drain threads of the prepared run `run_id` on `status` (made by the daemon
/// when it reserved the rig, so a halt asked before the threads start is taken at the
/// first tick); `writer` gets every sample (the
/// recording: [`crate::recorder::RecordingWriter`]); the hub keeps the last
/// `ring_capacity` samples.
pub fn spawn(
    (run_id, status): (&str, Arc<RunStatus>),
    engine: RunEngine,
    clock: ClockMode,
    realtime: RealtimePolicy,
    writer: impl SampleSink,
    watchdogs: Watchdogs,
    ring_capacity: usize,
) -> std::io::Result<RunHandle> {
    let (commands, rx) = std::sync::mpsc::sync_channel(16);
    // A run on a remote rig shows its link (mode, STATE 0) from the StartRun reply on.
    crate::sync::lock(&status.live).link = engine.plant().remote().map(|p| p.summary());
    let hub = Arc::new(Hub::new(ring_capacity));
    let queue: SampleQueue = Arc::new(ArrayQueue::new(QUEUE_CAPACITY));
    let events: Arc<EventQueue> = Arc::new(ArrayQueue::new(EVENT_QUEUE_CAPACITY));
    let modules: Arc<ModuleQueue> = Arc::new(ArrayQueue::new(MODULE_QUEUE_CAPACITY));
    let drain_modules = Arc::clone(&modules);
    let (outcome_tx, outcome_rx) = std::sync::mpsc::channel::<EndRecord>();

    let span =
        tracing::info_span!("run", run_id = %run_id, law = %engine.law(), clock = clock.name());
    let loop_status = Arc::clone(&status);
    let loop_queue = Arc::clone(&queue);
    let loop_events = Arc::clone(&events);
    let loop_span = span.clone();
    // The loop thread says once it has tried SCHED_FIFO and pinning, so that the run
    // StartRun returns already tells what it got (as GetRun does later).
    let (tried_tx, tried_rx) = std::sync::mpsc::sync_channel::<()>(1);
    // A streamed run's log of the points its loop took, for the recording.
    let setpoints: Option<SetpointLog> = match &engine {
        RunEngine::Planar(_) => None,
        RunEngine::Streamed(e) => Some(e.reference().log()),
    };
    let loop_thread = std::thread::Builder::new()
        .name(format!("ckcm-run-{run_id}"))
        .spawn(move || {
            let _enter = loop_span.enter();
            if clock == ClockMode::Realtime {
                let achieved = realtime.apply_to_current_thread();
                loop_status
                    .elevated
                    .store(achieved.elevated, Ordering::Relaxed);
                let _ = loop_status.pinned_cpus.set(achieved.pinned_cpus);
            }
            let _ = tried_tx.send(());
            tracing::info!(
                ticks = engine.total_ticks(),
                period_s = engine.period_s(),
                "run started"
            );
            let queues = (&*loop_queue, &*loop_events);
            let end = match engine {
                RunEngine::Planar(e) => {
                    pacing::run_loop(e, clock, &rx, queues, &loop_status, &watchdogs)
                }
                RunEngine::Streamed(e) => {
                    pacing::run_loop(e, clock, &rx, queues, &loop_status, &watchdogs)
                }
            };
            if let Some(halt) = &end.halt {
                tracing::warn!(rule = ?halt.rule, tick = halt.tick, trigger_tick = halt.trigger_tick, value = halt.value, bound = halt.bound, "run halted: safe state applied");
            }
            loop_status.loop_finished.store(true, Ordering::Release);
            let _ = outcome_tx.send(end);
        })?
        .thread()
        .clone();

    // Bounded: a thread that cannot be scheduled for a second reports false, not a hang.
    let _ = tried_rx.recv_timeout(std::time::Duration::from_secs(1));
    let drain_status = Arc::clone(&status);
    let drain_hub = Arc::clone(&hub);
    std::thread::Builder::new()
        .name(format!("ckcm-drain-{run_id}"))
        .spawn(move || {
            let _enter = span.enter();
            drain::drain_and_finish(
                (&queue, &events, setpoints.as_ref(), &drain_modules),
                &drain_status,
                &drain_hub,
                writer,
                &outcome_rx,
            );
        })?;
    Ok(RunHandle {
        commands,
        status,
        hub,
        loop_thread,
        modules,
    })
}

#[cfg(test)]
mod tests;
