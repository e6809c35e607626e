//! The run thread: one named OS thread per run owns the engine (plant and controller),
//! drains its command channel once per tick, paces REALTIME runs with absolute
//! deadlines, and pushes every sample into the lock-free queue without waiting (an
//! ACCELERATED run waits for room instead, since its time can pause). A second thread
//! per run drains the queue into the recording and the telemetry hub.

use std::sync::atomic::{AtomicBool, AtomicU8, AtomicU64, Ordering};
use std::sync::mpsc::Receiver;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use ckcm_control::Controller;
use crossbeam_queue::ArrayQueue;
use hdrhistogram::Histogram;
use tokio::sync::{oneshot, watch};

use super::deadman::Deadman;
use super::recorder::{EndReason, EndRecord, RecordingWriter, TimingStats};
use super::telemetry::{Hub, SampleQueue, drain};
use ckcm_engine::{
    EngineState, ExternalHalt, Halt, HaltRule, MetricsAccumulator, MetricsSummary, SimulatedEngine,
};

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
/// Ticks between two publications of live metrics and timing.
const PUBLISH_EVERY: u64 = 64;
/// Ticks between two recomputations of the timing percentiles (a scan of the
/// histogram's buckets, tens of microseconds: kept rare so it never costs a deadline).
const TIMING_EVERY: u64 = 4096;
/// The last stretch before a deadline is spun, not slept (sleep overshoots by ~50-100 µs).
const SPIN_WINDOW: Duration = Duration::from_micros(200);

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

/// What the loop publishes while it runs (`Copy`: published with `try_lock`, no
/// allocation).
#[derive(Clone, Copy, Debug)]
pub struct LiveSnapshot {
    /// Metrics so far.
    pub metrics: MetricsAccumulator<2>,
    /// Loop timing so far.
    pub timing: TimingStats,
    /// Ticks with a saturated force, per joint.
    pub saturated_ticks: [u64; 2],
}

/// The end of a run, once its recording is closed.
#[derive(Clone, Debug, PartialEq)]
pub struct FinalReport {
    /// Why it ended.
    pub reason: EndReason,
    /// The plant fault, if any.
    pub fault: Option<String>,
    /// Ticks run.
    pub ticks: u64,
    /// Final metrics.
    pub metrics: MetricsSummary,
    /// Loop timing.
    pub timing: TimingStats,
    /// Set if the recording could not be written completely.
    pub recording_error: Option<String>,
    /// Why the safe state was applied, for every end but completion and plant faults.
    pub halt: Option<Halt>,
    /// Ticks with a saturated force, per joint.
    pub saturated_ticks: [u64; 2],
}

/// State shared by the loop, the drain thread and the handlers.
pub struct RunStatus {
    started_unix_s: Mutex<f64>,
    elevated: AtomicBool,
    ticks_done: AtomicU64,
    loop_finished: AtomicBool,
    live: Mutex<LiveSnapshot>,
    ended: watch::Sender<Option<FinalReport>>,
    /// A [`HaltRule::code`] asked from outside (0: none); the first one wins.
    halt_request: AtomicU8,
    /// The loop's tick count when that request came.
    halt_trigger_tick: AtomicU64,
}

impl RunStatus {
    /// Wall-clock time of tick 0's deadline, s since the Unix epoch (0 until the loop starts).
    pub fn started_unix_s(&self) -> f64 {
        *self
            .started_unix_s
            .lock()
            .unwrap_or_else(|p| p.into_inner())
    }

    /// Whether the run thread got SCHED_FIFO priority.
    pub fn elevated(&self) -> bool {
        self.elevated.load(Ordering::Relaxed)
    }

    /// Ticks done so far.
    pub fn ticks_done(&self) -> u64 {
        self.ticks_done.load(Ordering::Relaxed)
    }

    /// Whether the loop has pushed its last sample.
    pub fn loop_finished(&self) -> bool {
        self.loop_finished.load(Ordering::Acquire)
    }

    /// The latest live snapshot.
    pub fn live(&self) -> LiveSnapshot {
        *self.live.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// The final report, once the run has ended and its recording is closed.
    pub fn ended(&self) -> Option<FinalReport> {
        self.ended.borrow().clone()
    }

    /// Asks the loop to apply the safe state at its next tick and end with `rule`.
    /// Lock-free and never full; `false` if another cause was asked first.
    pub fn request_halt(&self, rule: HaltRule) -> bool {
        let trigger = self.ticks_done();
        let first = self
            .halt_request
            .compare_exchange(0, rule.code(), Ordering::AcqRel, Ordering::Acquire)
            .is_ok();
        if first {
            self.halt_trigger_tick.store(trigger, Ordering::Release);
        }
        first
    }

    /// The outside cause asked for, if any, with its trigger tick.
    #[inline]
    fn requested_halt(&self) -> Option<(HaltRule, u64)> {
        let rule = HaltRule::from_code(self.halt_request.load(Ordering::Acquire))?;
        Some((rule, self.halt_trigger_tick.load(Ordering::Acquire)))
    }

    /// A receiver that sees the final report when it comes.
    pub fn watch_end(&self) -> watch::Receiver<Option<FinalReport>> {
        self.ended.subscribe()
    }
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

/// The end reason of a halt rule.
pub fn end_reason(rule: HaltRule) -> EndReason {
    match rule {
        HaltRule::EStop => EndReason::Estop,
        HaltRule::HeartbeatLost => EndReason::HeartbeatLost,
        HaltRule::LeaseLost => EndReason::LeaseLost,
        HaltRule::LeaseRevoked => EndReason::LeaseRevoked,
        HaltRule::Stopped => EndReason::Stopped,
        HaltRule::Shutdown => EndReason::Shutdown,
        _ => EndReason::LimitTrip,
    }
}

/// A halt in words: the rule, where, and the values.
pub fn describe_halt(halt: &Halt) -> String {
    let joint = halt
        .joint
        .map(|j| format!(" joint {}", j + 1))
        .unwrap_or_default();
    let values = match halt.rule {
        HaltRule::HeartbeatLost | HaltRule::LeaseLost => format!(
            ": noticed {:.6} s after its {:.3} s window",
            halt.value, halt.bound
        ),
        HaltRule::NonFinite => format!(": value {}", halt.value),
        r if r.is_trip() => format!(": value {}, bound {}", halt.value, halt.bound),
        _ => String::new(),
    };
    format!(
        "{} at tick {} (triggered at tick {}){joint}{values}",
        halt.rule.describe(),
        halt.tick,
        halt.trigger_tick
    )
}

/// Starts the loop and drain threads of a prepared run.
pub fn spawn(
    run_id: &str,
    engine: SimulatedEngine,
    clock: ClockMode,
    realtime_priority: u8,
    writer: RecordingWriter,
    watchdogs: Watchdogs,
) -> std::io::Result<RunHandle> {
    let (commands, rx) = std::sync::mpsc::sync_channel(16);
    let (ended, _) = watch::channel(None);
    let status = Arc::new(RunStatus {
        started_unix_s: Mutex::new(0.0),
        elevated: AtomicBool::new(false),
        ticks_done: AtomicU64::new(0),
        loop_finished: AtomicBool::new(false),
        live: Mutex::new(LiveSnapshot {
            metrics: MetricsAccumulator::new(),
            timing: TimingStats::default(),
            saturated_ticks: [0; 2],
        }),
        ended,
        halt_request: AtomicU8::new(0),
        halt_trigger_tick: AtomicU64::new(0),
    });
    let hub = Arc::new(Hub::new());
    let queue: SampleQueue = Arc::new(ArrayQueue::new(QUEUE_CAPACITY));
    let (outcome_tx, outcome_rx) = std::sync::mpsc::channel::<Outcome>();

    let span = tracing::info_span!("run", run_id = %run_id, law = %engine.controller().kind(), clock = clock.name());
    let loop_status = Arc::clone(&status);
    let loop_queue = Arc::clone(&queue);
    let loop_span = span.clone();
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
            tracing::info!(
                ticks = engine.total_ticks(),
                period_s = engine.period_s(),
                "run started"
            );
            let outcome = run_loop(engine, clock, &rx, &loop_queue, &loop_status, &watchdogs);
            if let Some(halt) = &outcome.halt {
                tracing::warn!(rule = ?halt.rule, tick = halt.tick, trigger_tick = halt.trigger_tick, value = halt.value, bound = halt.bound, "run halted: safe state applied");
            }
            loop_status.loop_finished.store(true, Ordering::Release);
            let _ = outcome_tx.send(outcome);
        })?;

    let drain_status = Arc::clone(&status);
    let drain_hub = Arc::clone(&hub);
    std::thread::Builder::new()
        .name(format!("ckcm-drain-{run_id}"))
        .spawn(move || {
            let _enter = span.enter();
            let (writer, mut recording_error) =
                drain(&queue, &drain_status, &drain_hub, Some(writer));
            let Outcome {
                reason,
                fault,
                halt,
            } = outcome_rx.recv().unwrap_or(Outcome {
                reason: EndReason::Fault,
                fault: Some("run thread ended without an outcome".into()),
                halt: None,
            });
            let live = drain_status.live();
            let end = EndRecord {
                reason,
                fault: fault.clone(),
                ticks: drain_status.ticks_done(),
                metrics: live.metrics.summary(),
                timing: live.timing,
                halt,
                saturated_ticks: live.saturated_ticks,
            };
            if let Some(w) = writer
                && let Err(e) = w.finish(&end)
            {
                tracing::error!(error = %e, "recording could not be closed");
                recording_error = Some(e.to_string());
            }
            drain_hub.close();
            tracing::info!(reason = ?reason, ticks = end.ticks, "run ended");
            drain_status.ended.send_replace(Some(FinalReport {
                reason,
                fault,
                ticks: end.ticks,
                metrics: end.metrics,
                timing: end.timing,
                recording_error,
                halt,
                saturated_ticks: live.saturated_ticks,
            }));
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

/// Period-error statistics of a REALTIME loop; fixed-size once created.
struct Timing {
    histogram: Histogram<u64>,
    max_ns: u64,
    overruns: u64,
    missed: u64,
}

impl Timing {
    fn new() -> Self {
        Timing {
            // 1 ns to 100 s at 2 significant digits (1 % resolution): allocated here,
            // never resized.
            histogram: Histogram::new_with_bounds(1, 100_000_000_000, 2).expect("valid bounds"),
            max_ns: 0,
            overruns: 0,
            missed: 0,
        }
    }

    fn record(&mut self, error_ns: u64) {
        self.histogram.saturating_record(error_ns.max(1));
        self.max_ns = self.max_ns.max(error_ns);
    }

    fn stats(&self) -> TimingStats {
        let q = |p: f64| self.histogram.value_at_quantile(p) as f64 * 1e-9;
        TimingStats {
            samples: self.histogram.len(),
            p50_s: q(0.5),
            p99_s: q(0.99),
            p999_s: q(0.999),
            max_s: self.max_ns as f64 * 1e-9,
            overruns: self.overruns,
            missed_ticks: self.missed,
        }
    }
}

/// How a loop ended.
struct Outcome {
    reason: EndReason,
    fault: Option<String>,
    halt: Option<Halt>,
}

impl Outcome {
    fn plain(reason: EndReason, fault: Option<String>) -> Self {
        Outcome {
            reason,
            fault,
            halt: None,
        }
    }
}

fn run_loop(
    mut engine: SimulatedEngine,
    clock: ClockMode,
    commands: &Receiver<RunCommand>,
    queue: &ArrayQueue<ckcm_engine::Sample<2>>,
    status: &RunStatus,
    watchdogs: &Watchdogs,
) -> Outcome {
    let period = Duration::from_secs_f64(engine.period_s());
    let mut timing = Timing::new();
    let start = Instant::now() + period;
    let unix_now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64());
    if let Ok(mut started) = status.started_unix_s.lock() {
        *started = unix_now + (start - Instant::now()).as_secs_f64();
    }
    let mut timing_snapshot = TimingStats::default();
    let mut publish = |engine: &SimulatedEngine, timing: &Timing| {
        if engine.tick().is_multiple_of(TIMING_EVERY) {
            timing_snapshot = timing.stats();
        }
        if let Ok(mut live) = status.live.try_lock() {
            live.metrics = *engine.metrics();
            live.timing = timing_snapshot;
            live.saturated_ticks = engine.saturated_ticks();
        }
    };
    let watched = watchdogs.any();
    let outcome = 'ticks: loop {
        let tick = engine.tick();
        if clock == ClockMode::Realtime {
            let deadline = start + period.mul_f64(tick as f64);
            let now = Instant::now();
            if now + SPIN_WINDOW < deadline {
                std::thread::sleep(deadline - now - SPIN_WINDOW);
            }
            while Instant::now() < deadline {
                std::hint::spin_loop();
            }
            let late = Instant::now() - deadline;
            timing.record(late.as_nanos() as u64);
            if late >= period {
                timing.missed += 1;
            }
        }
        while let Ok(RunCommand::Update {
            mut controller,
            reply,
        }) = commands.try_recv()
        {
            let effective = engine.swap_controller_parameters(&mut controller);
            let _ = reply.send((effective, controller));
        }
        // Outside causes first (an e-stop, a stop), then the timers: one atomic load,
        // and a clock read when a timer is armed.
        let external = match status.requested_halt() {
            Some((rule, trigger_tick)) => Some(ExternalHalt {
                rule,
                trigger_tick,
                value: f64::NAN,
                bound: f64::NAN,
            }),
            None if watched => watchdogs.lapsed(Instant::now(), tick),
            None => None,
        };
        let Some(mut sample) = engine.step_with(external) else {
            break ending(engine.state());
        };
        loop {
            match queue.push(sample) {
                Ok(()) => break,
                Err(back) if clock == ClockMode::Accelerated => {
                    // Simulated time can pause: wait for the drain thread to make room.
                    sample = back;
                    std::thread::yield_now();
                }
                Err(_) => {
                    break 'ticks Outcome::plain(
                        EndReason::Overflow,
                        Some("telemetry queue overflow".into()),
                    );
                }
            }
        }
        status.ticks_done.store(engine.tick(), Ordering::Relaxed);
        if clock == ClockMode::Realtime
            && Instant::now() > start + period.mul_f64(engine.tick() as f64)
        {
            timing.overruns += 1;
        }
        if engine.tick().is_multiple_of(PUBLISH_EVERY) {
            publish(&engine, &timing);
        }
        if !engine.state().is_stepping() {
            break ending(engine.state());
        }
    };
    engine.make_safe();
    status.ticks_done.store(engine.tick(), Ordering::Relaxed);
    // The final snapshot must land: wait for the lock this once.
    if let Ok(mut live) = status.live.lock() {
        live.metrics = *engine.metrics();
        live.timing = timing.stats();
        live.saturated_ticks = engine.saturated_ticks();
    }
    outcome
}

/// The outcome of an engine that stopped running.
fn ending(state: EngineState) -> Outcome {
    match state {
        EngineState::Faulted(fault) => Outcome::plain(EndReason::Fault, Some(fault.to_string())),
        EngineState::Halted(halt) | EngineState::Holding(halt) => Outcome {
            reason: end_reason(halt.rule),
            fault: (halt.rule != HaltRule::Stopped && halt.rule != HaltRule::Shutdown)
                .then(|| describe_halt(&halt)),
            halt: Some(halt),
        },
        EngineState::Running | EngineState::Finished => Outcome::plain(EndReason::Completed, None),
    }
}
