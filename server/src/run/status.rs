//! What a run shares between its loop thread, its drain thread and the request
//! handlers: progress counters, the live snapshot, the run's end, and the halt cell.
//!
//! Locking: the counters and the halt cell are atomics. The loop publishes the live
//! snapshot with `try_lock` (it never waits on a handler), except once at its end; the
//! start time's lock is taken once by the loop, before its first tick. The end record
//! goes out through a `watch` channel, which handlers await. Observers that must take no
//! lock the loop takes read its [`SideCounters`] instead of the live snapshot.

use std::sync::atomic::{AtomicBool, AtomicU8, AtomicU64, Ordering};
use std::sync::{Mutex, OnceLock};

use tokio::sync::watch;

use super::side::{SideCounters, SideSnapshot};
use crate::outcome::{EndRecord, LinkSummary, TimingStats};
use ckcm_engine::{HaltRule, MetricsAccumulator};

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
    /// Link statistics on a remote rig.
    pub link: Option<LinkSummary>,
}

/// State shared by the loop, the drain thread and the handlers.
pub struct RunStatus {
    pub(super) started_unix_s: Mutex<f64>,
    pub(super) elevated: AtomicBool,
    /// The CPUs the loop thread was pinned to (set once, before its first tick).
    pub(super) pinned_cpus: OnceLock<Vec<u32>>,
    pub(super) ticks_done: AtomicU64,
    pub(super) loop_finished: AtomicBool,
    pub(super) live: Mutex<LiveSnapshot>,
    /// Period-error buckets, overruns and link counts, lock-free (see [`super::side`]).
    pub(super) side: SideCounters,
    pub(super) ended: watch::Sender<Option<EndRecord>>,
    /// A [`HaltRule::code`] asked from outside (0: none); the first one wins.
    halt_request: AtomicU8,
    /// The loop's tick count when that request came.
    halt_trigger_tick: AtomicU64,
    /// The wall time that request arrived at the daemon, as `f64` bits (NaN: not given).
    halt_requested_unix_bits: AtomicU64,
    /// Called once by the drain thread after the end record is out (the daemon's
    /// janitor bell): set before the threads start.
    end_hook: OnceLock<Box<dyn Fn() + Send + Sync>>,
}

impl Default for RunStatus {
    fn default() -> Self {
        Self::new()
    }
}

impl RunStatus {
    /// The status of a run that has not started: nothing done, nothing asked. The daemon
    /// makes it when it reserves the rig, so that an e-stop during the start reaches it.
    pub fn new() -> Self {
        let (ended, _) = watch::channel(None);
        RunStatus {
            started_unix_s: Mutex::new(0.0),
            elevated: AtomicBool::new(false),
            pinned_cpus: OnceLock::new(),
            ticks_done: AtomicU64::new(0),
            loop_finished: AtomicBool::new(false),
            live: Mutex::new(LiveSnapshot {
                metrics: MetricsAccumulator::new(),
                timing: TimingStats::default(),
                saturated_ticks: [0; 2],
                link: None,
            }),
            side: SideCounters::new(),
            ended,
            halt_request: AtomicU8::new(0),
            halt_trigger_tick: AtomicU64::new(0),
            halt_requested_unix_bits: AtomicU64::new(f64::NAN.to_bits()),
            end_hook: OnceLock::new(),
        }
    }

    /// Sets what the drain thread calls once the run has ended (its end record out);
    /// `false` if one was set already.
    pub fn set_end_hook(&self, hook: Box<dyn Fn() + Send + Sync>) -> bool {
        self.end_hook.set(hook).is_ok()
    }

    /// Rings the end hook, if one was set.
    pub(super) fn ring_end_hook(&self) {
        if let Some(hook) = self.end_hook.get() {
            hook();
        }
    }

    /// Wall-clock time of tick 0's deadline, s since the Unix epoch (0 until the loop starts).
    pub fn started_unix_s(&self) -> f64 {
        *crate::sync::lock(&self.started_unix_s)
    }

    /// Whether the run thread got SCHED_FIFO priority.
    pub fn elevated(&self) -> bool {
        self.elevated.load(Ordering::Relaxed)
    }

    /// The CPUs the run thread is pinned to (`server.cpu_affinity`); empty: not pinned.
    pub fn pinned_cpus(&self) -> &[u32] {
        self.pinned_cpus.get().map_or(&[], Vec::as_slice)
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
        *crate::sync::lock(&self.live)
    }

    /// The loop's side counters now (atomics only: never waits, never makes the loop
    /// skip a publication).
    pub fn side(&self) -> SideSnapshot {
        self.side.snapshot()
    }

    /// The end record, once the run has ended and its recording is closed.
    pub fn ended(&self) -> Option<EndRecord> {
        self.ended.borrow().clone()
    }

    /// Asks the loop to apply the safe state at its next tick and end with `rule`.
    /// Lock-free and never full; `false` if another cause was asked first.
    pub fn request_halt(&self, rule: HaltRule) -> bool {
        self.request_halt_at(rule, f64::NAN)
    }

    /// [`Self::request_halt`] for a request that arrived at the daemon at
    /// `requested_unix_s` (s since the Unix epoch): the halt record keeps that time and
    /// the tick count now, next to the tick the loop acts at, so a late halt shows.
    pub fn request_halt_at(&self, rule: HaltRule, requested_unix_s: f64) -> bool {
        let trigger = self.ticks_done();
        // The trigger tick and time go in before the rule: a loop that sees the rule
        // (Acquire) sees them too.
        if self.halt_request.load(Ordering::Acquire) != 0 {
            return false;
        }
        self.halt_trigger_tick.store(trigger, Ordering::Release);
        self.halt_requested_unix_bits
            .store(requested_unix_s.to_bits(), Ordering::Release);
        self.halt_request
            .compare_exchange(0, rule.code(), Ordering::AcqRel, Ordering::Acquire)
            .is_ok()
    }

    /// Whether an outside cause was asked for (the daemon's start checks it between its
    /// slow steps).
    pub fn halt_requested(&self) -> Option<HaltRule> {
        HaltRule::from_code(self.halt_request.load(Ordering::Acquire))
    }

    /// The outside cause asked for, if any, with its trigger tick and the wall time it
    /// arrived (NaN: not given).
    #[inline]
    pub(super) fn requested_halt(&self) -> Option<(HaltRule, u64, f64)> {
        let rule = HaltRule::from_code(self.halt_request.load(Ordering::Acquire))?;
        Some((
            rule,
            self.halt_trigger_tick.load(Ordering::Acquire),
            f64::from_bits(self.halt_requested_unix_bits.load(Ordering::Acquire)),
        ))
    }

    /// A receiver that sees the end record when it comes.
    pub fn watch_end(&self) -> watch::Receiver<Option<EndRecord>> {
        self.ended.subscribe()
    }
}
