//! Telemetry fan-out: the per-run hub that keeps every sample of the run (for late
//! subscribers and recording reads) and hands batches to each subscriber's bounded
//! channel without ever waiting; and the type of the lock-free queue the run loop pushes
//! its samples into.
//!
//! Depends only on the engine's `Sample`: the drain thread that moves samples from the
//! queue to the recording and here lives with the run threads (`crate::run`).

use std::sync::atomic::{AtomicU64, Ordering};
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
    samples: Vec<Sample<2>>,
    slots: Vec<Slot>,
    closed: bool,
}

/// A run's samples and subscribers.
///
/// One `Mutex`: the drain thread takes it once per cycle (append, then offer each
/// subscriber its batch with `try_send`, which never waits); a new subscriber takes it
/// to register and copy its history. The control loop never touches it.
pub struct Hub {
    inner: Mutex<HubInner>,
    dropped: AtomicU64,
}

/// A new subscription: the history it asked for, the live channel, and where the live
/// part starts.
pub struct Subscription {
    /// Live batches; ends when the run's telemetry is complete.
    pub live: mpsc::Receiver<LiveBatch>,
    /// Samples recorded before the subscription; the live channel starts at this tick.
    pub live_from_tick: u64,
    /// With `from_start`: the decimated samples of ticks [0, live_from_tick), copied at
    /// registration.
    pub history: Vec<Sample<2>>,
    /// The run's telemetry was already complete and its samples released: read the
    /// recording instead.
    pub closed: bool,
}

impl Default for Hub {
    fn default() -> Self {
        Self::new()
    }
}

impl Hub {
    /// An empty hub.
    pub fn new() -> Self {
        Hub {
            inner: Mutex::new(HubInner {
                samples: Vec::new(),
                slots: Vec::new(),
                closed: false,
            }),
            dropped: AtomicU64::new(0),
        }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, HubInner> {
        self.inner.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Registers a subscriber for every `decimation`-th tick from now on, with a channel
    /// of `capacity` batches, and (with `from_start`) copies the history before it.
    /// Registration, the copy and the live boundary happen under the lock that
    /// publishing takes, so history plus live channel is every sample exactly once.
    pub fn subscribe(&self, decimation: u64, capacity: usize, from_start: bool) -> Subscription {
        let (tx, rx) = mpsc::channel(capacity.max(1));
        let d = decimation.max(1);
        let mut inner = self.lock();
        let live_from_tick = inner.samples.len() as u64;
        let history = if from_start {
            inner
                .samples
                .iter()
                .filter(|s| s.tick.is_multiple_of(d))
                .copied()
                .collect()
        } else {
            Vec::new()
        };
        let closed = inner.closed;
        if !closed {
            inner.slots.push(Slot {
                decimation: d,
                tx,
                lost_pending: 0,
                lost_total: 0,
            });
        }
        Subscription {
            live: rx,
            live_from_tick,
            history,
            closed,
        }
    }

    /// Samples lost by slow subscribers so far (all subscribers together).
    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }

    /// Appends `new` and offers each subscriber its share.
    pub fn publish(&self, new: &[Sample<2>]) {
        let mut guard = self.lock();
        let inner = &mut *guard;
        inner.samples.extend_from_slice(new);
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

    /// Ends every live channel and frees the samples: the run's telemetry is complete
    /// and its recording closed, so later readers read the file.
    pub fn close(&self) {
        let mut inner = self.lock();
        inner.closed = true;
        inner.slots.clear();
        inner.samples = Vec::new();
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
        }
    }

    #[test]
    fn late_subscriber_gets_history_then_live_with_no_hole_or_duplicate() {
        let hub = Hub::new();
        hub.publish(&(0..10).map(sample).collect::<Vec<_>>());
        let mut sub = hub.subscribe(1, 8, true);
        assert_eq!(sub.live_from_tick, 10);
        hub.publish(&(10..15).map(sample).collect::<Vec<_>>());
        hub.close();
        let mut ticks: Vec<u64> = sub.history.iter().map(|s| s.tick).collect();
        while let Ok(batch) = sub.live.try_recv() {
            ticks.extend(batch.samples.iter().map(|s| s.tick));
        }
        assert_eq!(ticks, (0..15).collect::<Vec<_>>());
    }

    #[test]
    fn a_full_subscriber_loses_samples_and_is_told_while_others_get_everything() {
        let hub = Hub::new();
        let mut slow = hub.subscribe(1, 1, false);
        let mut fast = hub.subscribe(1, 100, false);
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
        let hub = Hub::new();
        hub.publish(&[sample(0), sample(1)]);
        let mut sub = hub.subscribe(3, 10, true);
        assert_eq!(sub.history.iter().map(|s| s.tick).collect::<Vec<_>>(), [0]);
        hub.publish(&(2..10).map(sample).collect::<Vec<_>>());
        let batch = sub.live.try_recv().unwrap();
        let ticks: Vec<u64> = batch.samples.iter().map(|s| s.tick).collect();
        assert_eq!(ticks, [3, 6, 9]);
        assert_eq!(batch.first_sequence, 1);
        hub.close();
        let late = hub.subscribe(3, 10, true);
        assert!(
            late.closed && late.history.is_empty(),
            "after close the samples are freed"
        );
    }
}
