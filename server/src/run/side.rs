//! What a run's loop publishes for observers that must never take a lock it takes (the
//! metrics sampler): the period error counted into fixed buckets, tick by tick, and its
//! overruns, missed ticks and link statistics, every few ticks. Plain atomics, written
//! only by the loop thread, read by anyone at any time.
//!
//! The buckets are the exposition's own (`le` bounds in whole nanoseconds), so a
//! Prometheus histogram of them is exact: each tick is counted once, in the bucket its
//! period error falls in, not re-derived from percentiles.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use crate::outcome::LinkSummary;

/// Upper bounds of the period-error buckets, ns (`le`, inclusive); one more bucket
/// above the last holds the rest (+Inf). From 1 µs (a spin-loop deadline's jitter on
/// an idle core) to 100 ms (a whole period missed a hundred times over at 1 kHz).
pub const PERIOD_ERROR_BOUNDS_NS: [u64; 15] = [
    1_000,
    2_500,
    5_000,
    10_000,
    25_000,
    50_000,
    100_000,
    250_000,
    500_000,
    1_000_000,
    2_500_000,
    5_000_000,
    10_000_000,
    25_000_000,
    100_000_000,
];

/// Buckets in all: one per bound, then +Inf.
pub const PERIOD_ERROR_BUCKETS: usize = PERIOD_ERROR_BOUNDS_NS.len() + 1;

/// The bucket `ns` falls in: the first bound it does not exceed, else the last (+Inf).
#[inline]
pub fn period_error_bucket(ns: u64) -> usize {
    // Linear: 15 well-predicted compares, cheaper than a binary search's branches.
    PERIOD_ERROR_BOUNDS_NS
        .iter()
        .position(|&bound| ns <= bound)
        .unwrap_or(PERIOD_ERROR_BOUNDS_NS.len())
}

/// Period errors counted by bucket, with their sum (a plain copy of [`SideCounters`]'s
/// or a sum of several runs').
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PeriodErrorCounts {
    /// Ticks per bucket (not cumulative), the last one above every bound.
    pub buckets: [u64; PERIOD_ERROR_BUCKETS],
    /// Sum of every period error counted, ns.
    pub sum_ns: u64,
}

impl PeriodErrorCounts {
    /// Ticks counted.
    pub fn count(&self) -> u64 {
        self.buckets.iter().sum()
    }

    /// Adds `other`'s counts to these.
    pub fn add(&mut self, other: &PeriodErrorCounts) {
        for (mine, theirs) in self.buckets.iter_mut().zip(&other.buckets) {
            *mine += theirs;
        }
        self.sum_ns += other.sum_ns;
    }
}

/// A remote rig's link statistics as the loop last published them.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LinkCounts {
    /// Round trips measured.
    pub rtt_samples: u64,
    /// Round-trip median, s (NaN before a round trip).
    pub rtt_p50_s: f64,
    /// 99th percentile, s.
    pub rtt_p99_s: f64,
    /// Maximum, s.
    pub rtt_max_s: f64,
    /// STATEs used.
    pub states_received: u64,
    /// Ticks with no new STATE by their deadline.
    pub missing_states: u64,
    /// Sequences skipped.
    pub lost: u64,
    /// STATEs repeating the last sequence.
    pub duplicates: u64,
    /// STATEs older than the last one used.
    pub reordered: u64,
    /// Datagrams dropped by the protocol's checks, every kind.
    pub malformed: u64,
    /// Lockstep COMMANDs sent again.
    pub resent_commands: u64,
    /// Share of the last 100 ticks whose COMMAND the rig applied (NaN before a tick).
    pub success_rate: f64,
}

/// Everything [`SideCounters`] holds, copied out.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SideSnapshot {
    /// Period errors so far (REALTIME; none for ACCELERATED).
    pub period_error: PeriodErrorCounts,
    /// Ticks that ended after the next deadline.
    pub overruns: u64,
    /// Ticks that started a whole period or more late (or, rig-clocked, had no STATE).
    pub missed_ticks: u64,
    /// The link's statistics, on a remote rig.
    pub link: Option<LinkCounts>,
}

/// Stores an f64 in an atomic's bits.
struct AtomicF64(AtomicU64);

impl AtomicF64 {
    fn new(v: f64) -> Self {
        AtomicF64(AtomicU64::new(v.to_bits()))
    }
    fn store(&self, v: f64) {
        self.0.store(v.to_bits(), Ordering::Relaxed);
    }
    fn load(&self) -> f64 {
        f64::from_bits(self.0.load(Ordering::Relaxed))
    }
}

/// The link counters' cells.
struct LinkCells {
    present: AtomicBool,
    rtt_samples: AtomicU64,
    rtt_p50_s: AtomicF64,
    rtt_p99_s: AtomicF64,
    rtt_max_s: AtomicF64,
    states_received: AtomicU64,
    missing_states: AtomicU64,
    lost: AtomicU64,
    duplicates: AtomicU64,
    reordered: AtomicU64,
    malformed: AtomicU64,
    resent_commands: AtomicU64,
    success_rate: AtomicF64,
}

/// The run's side counters: written by its loop thread only (relaxed stores and adds on
/// cells no one else writes), read by anyone. Each cell only grows (the gauges of the
/// link aside), so a reader never sees a count go down; cells are not a consistent
/// snapshot of one tick with each other, which a once-a-second reader does not need.
pub struct SideCounters {
    buckets: [AtomicU64; PERIOD_ERROR_BUCKETS],
    sum_ns: AtomicU64,
    overruns: AtomicU64,
    missed_ticks: AtomicU64,
    link: LinkCells,
}

impl Default for SideCounters {
    fn default() -> Self {
        Self::new()
    }
}

impl SideCounters {
    /// Every count zero, no link.
    pub fn new() -> Self {
        SideCounters {
            buckets: std::array::from_fn(|_| AtomicU64::new(0)),
            sum_ns: AtomicU64::new(0),
            overruns: AtomicU64::new(0),
            missed_ticks: AtomicU64::new(0),
            link: LinkCells {
                present: AtomicBool::new(false),
                rtt_samples: AtomicU64::new(0),
                rtt_p50_s: AtomicF64::new(f64::NAN),
                rtt_p99_s: AtomicF64::new(f64::NAN),
                rtt_max_s: AtomicF64::new(f64::NAN),
                states_received: AtomicU64::new(0),
                missing_states: AtomicU64::new(0),
                lost: AtomicU64::new(0),
                duplicates: AtomicU64::new(0),
                reordered: AtomicU64::new(0),
                malformed: AtomicU64::new(0),
                resent_commands: AtomicU64::new(0),
                success_rate: AtomicF64::new(f64::NAN),
            },
        }
    }

    /// Counts one tick's period error, ns (the loop, once per measured tick: two
    /// relaxed adds, no allocation, no lock).
    #[inline]
    pub fn record_period_error(&self, ns: u64) {
        self.buckets[period_error_bucket(ns)].fetch_add(1, Ordering::Relaxed);
        self.sum_ns.fetch_add(ns, Ordering::Relaxed);
    }

    /// Publishes the loop's overrun and missed-tick counts.
    #[inline]
    pub fn publish_timing(&self, overruns: u64, missed_ticks: u64) {
        self.overruns.store(overruns, Ordering::Relaxed);
        self.missed_ticks.store(missed_ticks, Ordering::Relaxed);
    }

    /// Publishes a remote rig's link statistics.
    #[inline]
    pub fn publish_link(&self, link: &LinkSummary) {
        let c = &self.link;
        c.rtt_samples.store(link.rtt_samples, Ordering::Relaxed);
        c.rtt_p50_s.store(link.rtt_p50_s);
        c.rtt_p99_s.store(link.rtt_p99_s);
        c.rtt_max_s.store(link.rtt_max_s);
        c.states_received
            .store(link.states_received, Ordering::Relaxed);
        c.missing_states
            .store(link.missing_states, Ordering::Relaxed);
        c.lost.store(link.lost, Ordering::Relaxed);
        c.duplicates.store(link.duplicates, Ordering::Relaxed);
        c.reordered.store(link.reordered, Ordering::Relaxed);
        c.malformed.store(link.malformed.total(), Ordering::Relaxed);
        c.resent_commands
            .store(link.resent_commands, Ordering::Relaxed);
        c.success_rate.store(link.success_rate);
        c.present.store(true, Ordering::Release);
    }

    /// The counts now.
    pub fn snapshot(&self) -> SideSnapshot {
        let c = &self.link;
        let link = c.present.load(Ordering::Acquire).then(|| LinkCounts {
            rtt_samples: c.rtt_samples.load(Ordering::Relaxed),
            rtt_p50_s: c.rtt_p50_s.load(),
            rtt_p99_s: c.rtt_p99_s.load(),
            rtt_max_s: c.rtt_max_s.load(),
            states_received: c.states_received.load(Ordering::Relaxed),
            missing_states: c.missing_states.load(Ordering::Relaxed),
            lost: c.lost.load(Ordering::Relaxed),
            duplicates: c.duplicates.load(Ordering::Relaxed),
            reordered: c.reordered.load(Ordering::Relaxed),
            malformed: c.malformed.load(Ordering::Relaxed),
            resent_commands: c.resent_commands.load(Ordering::Relaxed),
            success_rate: c.success_rate.load(),
        });
        SideSnapshot {
            period_error: PeriodErrorCounts {
                buckets: std::array::from_fn(|i| self.buckets[i].load(Ordering::Relaxed)),
                sum_ns: self.sum_ns.load(Ordering::Relaxed),
            },
            overruns: self.overruns.load(Ordering::Relaxed),
            missed_ticks: self.missed_ticks.load(Ordering::Relaxed),
            link,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::outcome::{LinkMode, MalformedCounts};

    #[test]
    fn each_error_lands_in_the_first_bucket_whose_bound_it_does_not_exceed() {
        assert_eq!(period_error_bucket(0), 0);
        assert_eq!(period_error_bucket(1_000), 0, "bounds are inclusive (le)");
        assert_eq!(period_error_bucket(1_001), 1);
        assert_eq!(period_error_bucket(99_999), 6);
        assert_eq!(period_error_bucket(100_000_000), 14);
        assert_eq!(period_error_bucket(100_000_001), 15, "+Inf");
        assert_eq!(period_error_bucket(u64::MAX), PERIOD_ERROR_BUCKETS - 1);
        assert!(PERIOD_ERROR_BOUNDS_NS.windows(2).all(|w| w[0] < w[1]));
    }

    #[test]
    fn counts_sum_and_snapshot_what_the_loop_recorded() {
        let side = SideCounters::new();
        for ns in [500, 1_000, 3_000, 3_000, 200_000_000] {
            side.record_period_error(ns);
        }
        side.publish_timing(2, 1);
        let s = side.snapshot();
        assert_eq!(s.period_error.count(), 5);
        assert_eq!(s.period_error.sum_ns, 200_007_500);
        assert_eq!(s.period_error.buckets[0], 2);
        assert_eq!(s.period_error.buckets[2], 2);
        assert_eq!(s.period_error.buckets[PERIOD_ERROR_BUCKETS - 1], 1);
        assert_eq!((s.overruns, s.missed_ticks), (2, 1));
        assert_eq!(s.link, None);
        let mut total = s.period_error;
        total.add(&s.period_error);
        assert_eq!((total.count(), total.sum_ns), (10, 400_015_000));
    }

    #[test]
    fn link_statistics_appear_once_published() {
        let side = SideCounters::new();
        side.publish_link(&LinkSummary {
            mode: LinkMode::RigClocked,
            rtt_samples: 7,
            rtt_p50_s: 50e-6,
            rtt_p99_s: 90e-6,
            rtt_max_s: 1e-3,
            states_received: 7,
            missing_states: 3,
            lost: 2,
            duplicates: 1,
            reordered: 1,
            malformed: MalformedCounts {
                crc: 2,
                magic: 1,
                ..MalformedCounts::default()
            },
            rig_missed_total: 0,
            rig_late_total: 0,
            rig_malformed_total: 0,
            success_rate: 0.7,
            resent_commands: 4,
        });
        let link = side.snapshot().link.expect("published");
        assert_eq!(
            (
                link.rtt_samples,
                link.missing_states,
                link.lost,
                link.malformed
            ),
            (7, 3, 2, 3)
        );
        assert_eq!((link.rtt_p99_s, link.success_rate), (90e-6, 0.7));
        assert_eq!(link.resent_commands, 4);
    }
}
