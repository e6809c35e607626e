//! Telemetry fan-out: the per-run hub that keeps a bounded ring of the most recent
//! samples (`server.live_history_s`, allocated once at run start) for late subscribers
//! catching up, and hands batches to each subscriber's bounded channel without ever
//! waiting; and the type of the lock-free queue the run loop pushes its samples into.
//! History older than the ring comes from the recording file (`crate::daemon`).
//!
//! Depends only on the engine's `Sample`: the drain thread that moves samples from the
//! queue to the recording and here lives with the run threads (`crate::run`).

use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

use crossbeam_queue::ArrayQueue;
use tokio::sync::mpsc;

use ckcm_engine::Sample;

/// One batch for one subscriber.
#[derive(Debug)]
pub struct LiveBatch {
    /// tick / decimation of the first sample.
    pub first_sequence: u64,
    /// The samples (decimated).
    pub samples: Vec<Sample<2>>,
    /// Samples this subscriber lost right before this batch.
    pub lost_before: u64,
    /// Samples this subscriber lost so far.
    pub lost_total: u64,
}

struct Slot {
    decimation: u64,
    tx: mpsc::Sender<LiveBatch>,
    lost_pending: u64,
    lost_total: u64,
}

struct HubInner {
    /// The most recent samples, oldest first; never longer than `capacity`.
    ring: VecDeque<Sample<2>>,
    capacity: usize,
    /// Ticks published so far: the next tick to come.
    next_tick: u64,
    slots: Vec<Slot>,
    closed: bool,
}

/// The ring's length for a run: `history_s` of ticks of `period_s` (at least one), and
/// never more than the run's `total_ticks`.
pub fn ring_ticks(history_s: f64, period_s: f64, total_ticks: u64) -> usize {
    let ticks = (history_s / period_s).ceil();
    let ticks = if ticks.is_finite() { ticks as u64 } else { 1 };
    usize::try_from(ticks.clamp(1, total_ticks.max(1))).unwrap_or(usize::MAX)
}

/// A run's recent samples and subscribers.
///
/// One `Mutex`: the drain thread takes it once per cycle (into the ring, then offer
/// each subscriber its batch with `try_send`, which never waits); a subscriber takes it
/// to register and to copy a batch of the ring while catching up. The control loop
/// never touches it.
pub struct Hub {
    inner: Mutex<HubInner>,
    dropped: AtomicU64,
    /// The run's recording stopped taking samples (a write failed): ticks the ring has
    /// moved past will never reach the file.
    recording_failed: AtomicBool,
}

/// A new live subscription: the channel, and where it starts.
pub struct Subscription {
    /// Live batches; ends when the run's telemetry is complete.
    pub live: mpsc::Receiver<LiveBatch>,
    /// The first tick the live channel carries.
    pub live_from_tick: u64,
    /// The run's telemetry was already complete: nothing will come live (read the
    /// recording instead).
    pub closed: bool,
}

/// What a subscriber catching up from a tick gets from the hub.
pub enum CatchUp {
    /// Ring samples (decimated) from the tick asked for; `next_tick` is where to ask
    /// next.
    Samples {
        /// The samples, at most the number asked for.
        samples: Vec<Sample<2>>,
        /// The tick after the last one looked at.
        next_tick: u64,
    },
    /// The tick asked for is older than the ring, whose first tick is `ring_first`:
    /// read it from the recording.
    Older {
        /// The ring's oldest tick.
        ring_first: u64,
    },
    /// Caught up: the subscriber is registered, live from the tick asked for.
    Live(Subscription),
    /// The run's telemetry is complete: the rest is in the (finished) recording.
    Closed,
}

impl Hub {
    /// An empty hub whose ring holds `ring_capacity` samples (allocated now, once).
    pub fn new(ring_capacity: usize) -> Self {
        let capacity = ring_capacity.max(1);
        Hub {
            inner: Mutex::new(HubInner {
                ring: VecDeque::with_capacity(capacity),
                capacity,
                next_tick: 0,
                slots: Vec::new(),
                closed: false,
            }),
            dropped: AtomicU64::new(0),
            recording_failed: AtomicBool::new(false),
        }
    }

    /// Says that the recording takes no more samples; set before the samples it missed
    /// are published, so a reader waiting on the file for them knows to stop waiting.
    pub fn mark_recording_failed(&self) {
        self.recording_failed.store(true, Ordering::Release);
    }

    /// Whether the recording stopped taking samples ([`Hub::mark_recording_failed`]).
    pub fn recording_failed(&self) -> bool {
        self.recording_failed.load(Ordering::Acquire)
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, HubInner> {
        crate::sync::lock(&self.inner)
    }

    fn register(inner: &mut HubInner, decimation: u64, capacity: usize) -> Subscription {
        let (tx, rx) = mpsc::channel(capacity.max(1));
        let closed = inner.closed;
        if !closed {
            inner.slots.push(Slot {
                decimation,
                tx,
                lost_pending: 0,
                lost_total: 0,
            });
        }
        Subscription {
            live: rx,
            live_from_tick: inner.next_tick,
            closed,
        }
    }

    /// Registers a subscriber for every `decimation`-th tick from now on, with a channel
    /// of `capacity` batches.
    pub fn subscribe(&self, decimation: u64, capacity: usize) -> Subscription {
        Self::register(&mut self.lock(), decimation.max(1), capacity)
    }

    /// One step of a subscriber catching up from `from_tick`: up to `max` ring samples,
    /// or registration once it has reached the newest tick (both under the lock that
    /// publishing takes, so ring batches plus live channel are every tick exactly once),
    /// or word that the tick is older than the ring or that the run's telemetry is over.
    pub fn catch_up(
        &self,
        from_tick: u64,
        decimation: u64,
        max: usize,
        capacity: usize,
    ) -> CatchUp {
        let d = decimation.max(1);
        let mut inner = self.lock();
        if inner.closed {
            return CatchUp::Closed;
        }
        if from_tick >= inner.next_tick {
            return CatchUp::Live(Self::register(&mut inner, d, capacity));
        }
        let ring_first = inner.next_tick - inner.ring.len() as u64;
        if from_tick < ring_first {
            return CatchUp::Older { ring_first };
        }
        let mut samples = Vec::new();
        let mut next_tick = from_tick;
        for s in inner.ring.range((from_tick - ring_first) as usize..) {
            if samples.len() >= max.max(1) {
                break;
            }
            if s.tick.is_multiple_of(d) {
                samples.push(*s);
            }
            next_tick = s.tick + 1;
        }
        CatchUp::Samples { samples, next_tick }
    }

    /// Samples lost by slow subscribers so far (all subscribers together).
    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }

    /// Live subscribers now: registered, their receiver not dropped.
    pub fn subscribers(&self) -> usize {
        self.lock()
            .slots
            .iter()
            .filter(|slot| !slot.tx.is_closed())
            .count()
    }

    /// Whether the run's telemetry is complete (its recording closed).
    pub fn is_closed(&self) -> bool {
        self.lock().closed
    }

    /// The ring's capacity and length (for tests and figures).
    pub fn ring_len(&self) -> (usize, usize) {
        let inner = self.lock();
        (inner.ring.capacity(), inner.ring.len())
    }

    /// Puts `new` (the next ticks, in order) into the ring, dropping the oldest past
    /// its capacity, and offers each subscriber its share.
    pub fn publish(&self, new: &[Sample<2>]) {
        let mut guard = self.lock();
        let inner = &mut *guard;
        for s in new {
            if inner.ring.len() == inner.capacity {
                inner.ring.pop_front();
            }
            inner.ring.push_back(*s);
            inner.next_tick = s.tick + 1;
        }
        let mut dropped = 0;
        inner.slots.retain_mut(|slot| {
            let d = slot.decimation;
            let samples: Vec<Sample<2>> = new
                .iter()
                .filter(|s| s.tick.is_multiple_of(d))
                .copied()
                .collect();
            let Some(first) = samples.first() else {
                return true;
            };
            let n = samples.len() as u64;
            let batch = LiveBatch {
                first_sequence: first.tick / d,
                samples,
                lost_before: slot.lost_pending,
                lost_total: slot.lost_total,
            };
            match slot.tx.try_send(batch) {
                Ok(()) => {
                    slot.lost_pending = 0;
                    true
                }
                Err(mpsc::error::TrySendError::Full(_)) => {
                    slot.lost_pending += n;
                    slot.lost_total += n;
                    dropped += n;
                    true
                }
                Err(mpsc::error::TrySendError::Closed(_)) => false,
            }
        });
        self.dropped.fetch_add(dropped, Ordering::Relaxed);
    }

    /// Ends every live channel and frees the ring: the run's telemetry is complete and
    /// its recording closed, so later readers read the file.
    pub fn close(&self) {
        let mut inner = self.lock();
        inner.closed = true;
        inner.slots.clear();
        inner.ring = VecDeque::new();
    }
}

/// The bounded lock-free queue from the run loop to the drain thread.
pub type SampleQueue = Arc<ArrayQueue<Sample<2>>>;

#[cfg(test)]
mod tests {
    use super::*;
    use ckcm_control::Vector;

    fn sample(tick: u64) -> Sample<2> {
        Sample {
            tick,
            t_s: tick as f64 * 1e-3,
            q_d: Vector::<2>::zeros(),
            q: Vector::<2>::zeros(),
            e: Vector::<2>::zeros(),
            e_s: Vector::<2>::zeros(),
            e_c: Vector::<2>::zeros(),
            s: None,
            force: Vector::<2>::zeros(),
            h_hat: None,
            estimation_error: None,
            x: Vector::<2>::zeros(),
            x_d: Vector::<2>::zeros(),
            link: None,
            setpoints: None,
        }
    }

    /// Catches up from tick 0 through the hub only (the ring holds every tick here).
    fn catch_up_all(hub: &Hub, d: u64) -> (Vec<u64>, Subscription) {
        let (mut ticks, mut from) = (Vec::new(), 0);
        loop {
            match hub.catch_up(from, d, 4, 8) {
                CatchUp::Samples { samples, next_tick } => {
                    ticks.extend(samples.iter().map(|s| s.tick));
                    from = next_tick;
                }
                CatchUp::Live(sub) => return (ticks, sub),
                CatchUp::Older { .. } | CatchUp::Closed => panic!("the ring has every tick"),
            }
        }
    }

    #[test]
    fn late_subscriber_gets_history_then_live_with_no_hole_or_duplicate() {
        let hub = Hub::new(100);
        hub.publish(&(0..10).map(sample).collect::<Vec<_>>());
        let (mut ticks, mut sub) = catch_up_all(&hub, 1);
        assert_eq!(sub.live_from_tick, 10);
        hub.publish(&(10..15).map(sample).collect::<Vec<_>>());
        hub.close();
        while let Ok(batch) = sub.live.try_recv() {
            ticks.extend(batch.samples.iter().map(|s| s.tick));
        }
        assert_eq!(ticks, (0..15).collect::<Vec<_>>());
    }

    #[test]
    fn the_ring_never_grows_past_its_capacity_and_says_what_it_no_longer_holds() {
        let hub = Hub::new(50);
        let (capacity, _) = hub.ring_len();
        assert!(capacity >= 50);
        for k in 0..40 {
            hub.publish(&(k * 7..k * 7 + 7).map(sample).collect::<Vec<_>>());
            let (now, len) = hub.ring_len();
            assert_eq!(now, capacity, "allocated once");
            assert_eq!(len, 50.min((k as usize + 1) * 7));
        }
        // 280 ticks published: the ring holds 230..280.
        assert!(matches!(
            hub.catch_up(229, 1, 10, 8),
            CatchUp::Older { ring_first: 230 }
        ));
        match hub.catch_up(230, 1, 10, 8) {
            CatchUp::Samples { samples, next_tick } => {
                assert_eq!(
                    samples.iter().map(|s| s.tick).collect::<Vec<_>>(),
                    (230..240).collect::<Vec<_>>()
                );
                assert_eq!(next_tick, 240);
            }
            _ => panic!("ring samples"),
        }
        // A large batch keeps only the newest.
        hub.publish(&(280..1000).map(sample).collect::<Vec<_>>());
        assert_eq!(hub.ring_len(), (capacity, 50));
        assert!(matches!(
            hub.catch_up(0, 1, 10, 8),
            CatchUp::Older { ring_first: 950 }
        ));
        assert!(matches!(hub.catch_up(1000, 1, 10, 8), CatchUp::Live(_)));
        hub.close();
        assert!(matches!(hub.catch_up(0, 1, 10, 8), CatchUp::Closed));
        assert_eq!(hub.ring_len().1, 0, "closing frees the ring");
    }

    #[test]
    fn ring_ticks_follow_the_period_and_the_run_length() {
        assert_eq!(ring_ticks(10.0, 1e-3, 3_600_000), 10_000);
        assert_eq!(ring_ticks(10.0, 1e-3, 500), 500);
        assert_eq!(ring_ticks(1e-9, 1e-3, 500), 1);
        assert_eq!(ring_ticks(10.0, 1e-4, u64::MAX), 100_000);
    }

    #[test]
    fn a_full_subscriber_loses_samples_and_is_told_while_others_get_everything() {
        let hub = Hub::new(100);
        let mut slow = hub.subscribe(1, 1);
        let mut fast = hub.subscribe(1, 100);
        for k in 0..5 {
            hub.publish(&[sample(k)]);
        }
        // The slow one's channel held one batch: ticks 1..5 were lost.
        let first = slow.live.try_recv().unwrap();
        assert_eq!(first.samples[0].tick, 0);
        hub.publish(&[sample(5)]);
        let second = slow.live.try_recv().unwrap();
        assert_eq!(
            (second.first_sequence, second.lost_before, second.lost_total),
            (5, 4, 4)
        );
        assert_eq!(hub.dropped(), 4);
        let mut got = Vec::new();
        while let Ok(b) = fast.live.try_recv() {
            got.extend(b.samples.iter().map(|s| s.tick));
        }
        assert_eq!(got, (0..6).collect::<Vec<_>>());
    }

    #[test]
    fn decimation_keeps_multiples_of_k_with_sequence_tick_over_k() {
        let hub = Hub::new(100);
        hub.publish(&[sample(0), sample(1)]);
        let (history, mut sub) = catch_up_all(&hub, 3);
        assert_eq!(history, [0]);
        hub.publish(&(2..10).map(sample).collect::<Vec<_>>());
        let batch = sub.live.try_recv().unwrap();
        let ticks: Vec<u64> = batch.samples.iter().map(|s| s.tick).collect();
        assert_eq!(ticks, [3, 6, 9]);
        assert_eq!(batch.first_sequence, 1);
        hub.close();
        let late = hub.subscribe(3, 10);
        assert!(late.closed, "after close nothing comes live");
    }
}
