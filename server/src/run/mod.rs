//! The run threads. One named OS thread per run owns the engine (plant and controller),
//! drains its command channel once per tick, paces REALTIME runs with absolute
//! deadlines, and pushes every sample into the lock-free queue without waiting (an
//! ACCELERATED run waits for room instead, since its time can pause). A second thread
//! per run drains the queue into the recording and the telemetry hub.
//!
//! Threads and locks: the loop thread (`pacing`) takes no lock it could wait on while
//! ticking; the drain thread (`drain`) takes the hub's lock once per chunk; handlers
//! reach a run only through its [`RunHandle`]: the bounded command channel, the atomics
//! and `watch` of its [`RunStatus`], and its hub. No run thread touches the daemon's
//! registry.

mod deadman;
mod drain;
mod pacing;
mod status;

use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::Instant;

use ckcm_control::Controller;
use crossbeam_queue::ArrayQueue;
use tokio::sync::oneshot;

use crate::telemetry::{Hub, SampleQueue};
use ckcm_engine::{ExternalHalt, HaltRule, SimulatedEngine};

pub use crate::outcome::{EndReason, EndRecord, TimingStats, describe_halt, end_reason};
pub use deadman::Deadman;
pub use drain::SampleSink;
pub use status::{FinalReport, LiveSnapshot, RunStatus};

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

/// Capacity of the loop → drain queue: 32 s of samples at 1 kHz.
pub const QUEUE_CAPACITY: usize = 1 << 15;

/// A message to a running loop, handled at the next tick boundary. (Stopping goes through
/// [`RunStatus::request_halt`], which cannot be full.)
pub enum RunCommand {
    /// Swap in a validated controller; the reply gives the effective tick (or `None` if
    /// the period differs) and hands back the box with the old parameters, so the loop
    /// never frees memory.
    Update {
        /// The new parameters, built off the loop.
        controller: Box<Controller<2>>,
        /// Where the answer goes.
        reply: oneshot::Sender<(Option<u64>, Box<Controller<2>>)>,
    },
}

/// What the daemon keeps of a started run.
pub struct RunHandle {
    /// Commands to the loop (bounded).
    pub commands: std::sync::mpsc::SyncSender<RunCommand>,
    /// Shared status.
    pub status: Arc<RunStatus>,
    /// Samples and subscribers.
    pub hub: Arc<Hub>,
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
            })
        };
        check(&self.heartbeat, HaltRule::HeartbeatLost)
            .or_else(|| check(&self.lease, HaltRule::LeaseLost))
    }

    fn any(&self) -> bool {
        self.heartbeat.is_some() || self.lease.is_some()
    }
}

/// Starts the loop and drain threads of a prepared run; `writer` gets every sample (the
/// recording: [`crate::recorder::RecordingWriter`]); the hub keeps the last
/// `ring_capacity` samples.
pub fn spawn(
    run_id: &str,
    engine: SimulatedEngine,
    clock: ClockMode,
    realtime_priority: u8,
    writer: impl SampleSink,
    watchdogs: Watchdogs,
    ring_capacity: usize,
) -> std::io::Result<RunHandle> {
    let (commands, rx) = std::sync::mpsc::sync_channel(16);
    let status = Arc::new(RunStatus::new());
    let hub = Arc::new(Hub::new(ring_capacity));
    let queue: SampleQueue = Arc::new(ArrayQueue::new(QUEUE_CAPACITY));
    let (outcome_tx, outcome_rx) = std::sync::mpsc::channel::<pacing::Outcome>();

    let span = tracing::info_span!("run", run_id = %run_id, law = %engine.controller().kind(), clock = clock.name());
    let loop_status = Arc::clone(&status);
    let loop_queue = Arc::clone(&queue);
    let loop_span = span.clone();
    // The loop thread says once it has tried SCHED_FIFO, so that the run StartRun
    // returns already tells whether it got it (as GetRun does later).
    let (tried_tx, tried_rx) = std::sync::mpsc::sync_channel::<()>(1);
    std::thread::Builder::new()
        .name(format!("ckcm-run-{run_id}"))
        .spawn(move || {
            let _enter = loop_span.enter();
            if clock == ClockMode::Realtime && realtime_priority > 0 {
                match elevate(realtime_priority) {
                    Ok(()) => loop_status.elevated.store(true, Ordering::Relaxed),
                    Err(e) => tracing::warn!(
                        priority = realtime_priority,
                        error = %e,
                        "cannot give the run thread SCHED_FIFO priority (needs CAP_SYS_NICE); it runs at normal priority and may miss deadlines under load"
                    ),
                }
            }
            let _ = tried_tx.send(());
            tracing::info!(
                ticks = engine.total_ticks(),
                period_s = engine.period_s(),
                "run started"
            );
            let outcome =
                pacing::run_loop(engine, clock, &rx, &loop_queue, &loop_status, &watchdogs);
            if let Some(halt) = &outcome.halt {
                tracing::warn!(rule = ?halt.rule, tick = halt.tick, trigger_tick = halt.trigger_tick, value = halt.value, bound = halt.bound, "run halted: safe state applied");
            }
            loop_status.loop_finished.store(true, Ordering::Release);
            let _ = outcome_tx.send(outcome);
        })?;

    // Bounded: a thread that cannot be scheduled for a second reports false, not a hang.
    let _ = tried_rx.recv_timeout(std::time::Duration::from_secs(1));
    let drain_status = Arc::clone(&status);
    let drain_hub = Arc::clone(&hub);
    std::thread::Builder::new()
        .name(format!("ckcm-drain-{run_id}"))
        .spawn(move || {
            let _enter = span.enter();
            drain::drain_and_finish(&queue, &drain_status, &drain_hub, writer, &outcome_rx);
        })?;
    Ok(RunHandle {
        commands,
        status,
        hub,
    })
}

/// Gives the calling thread SCHED_FIFO priority `priority` (1-99), so that the
/// scheduler runs it ahead of the daemon's other threads and the clients on the machine.
fn elevate(priority: u8) -> Result<(), String> {
    use thread_priority::{
        RealtimeThreadSchedulePolicy, ThreadPriority, ThreadPriorityValue, ThreadSchedulePolicy,
        set_thread_priority_and_policy, thread_native_id,
    };
    let value = ThreadPriorityValue::try_from(priority).map_err(|e| e.to_string())?;
    set_thread_priority_and_policy(
        thread_native_id(),
        ThreadPriority::Crossplatform(value),
        ThreadSchedulePolicy::Realtime(RealtimeThreadSchedulePolicy::Fifo),
    )
    .map_err(|e| format!("{e:?}"))
}

#[cfg(test)]
mod tests;
