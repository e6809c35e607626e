//! What a run's loop publishes for observers that must never take a lock it takes (the
//! metrics sampler): the period error counted into fixed buckets, tick by tick, and its
//! overruns, missed ticks and link statistics, every few ticks. Plain atomics, written
//! only by the loop thread, read by anyone at any time.
//!
//! The buckets are the exposition's own (`le` bounds in whole nanoseconds), so a
//! Prometheus histogram of them is exact: each tick is counted once, in the bucket its
//! period error falls in, not re-derived from percentiles.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use crate::outcome::{LinkCounters, LinkMode, LinkSummary, MalformedCounts};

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
    pub link: Option<LinkSummary>,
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

/// A [`LinkCounters`]' cells.
#[derive(Default)]
struct CounterCells {
    states_received: AtomicU64,
    missing_states: AtomicU64,
    lost: AtomicU64,
    duplicates: AtomicU64,
    reordered: AtomicU64,
    malformed: [AtomicU64; 7],
    resent_commands: AtomicU64,
}

impl CounterCells {
    fn store(&self, c: &LinkCounters) {
        let m = &c.malformed;
        let malformed = [
            m.size, m.magic, m.version, m.crc, m.layout, m.stale, m.foreign,
        ];
        for (cell, v) in self.malformed.iter().zip(malformed) {
            cell.store(v, Ordering::Relaxed);
        }
        self.states_received
            .store(c.states_received, Ordering::Relaxed);
        self.missing_states
            .store(c.missing_states, Ordering::Relaxed);
        self.lost.store(c.lost, Ordering::Relaxed);
        self.duplicates.store(c.duplicates, Ordering::Relaxed);
        self.reordered.store(c.reordered, Ordering::Relaxed);
        self.resent_commands
            .store(c.resent_commands, Ordering::Relaxed);
    }

    fn load(&self) -> LinkCounters {
        let [size, magic, version, crc, layout, stale, foreign] =
            std::array::from_fn(|i| self.malformed[i].load(Ordering::Relaxed));
        LinkCounters {
            states_received: self.states_received.load(Ordering::Relaxed),
            missing_states: self.missing_states.load(Ordering::Relaxed),
            lost: self.lost.load(Ordering::Relaxed),
            duplicates: self.duplicates.load(Ordering::Relaxed),
            reordered: self.reordered.load(Ordering::Relaxed),
            malformed: MalformedCounts {
                size,
                magic,
                version,
                crc,
                layout,
                stale,
                foreign,
            },
            resent_commands: self.resent_commands.load(Ordering::Relaxed),
        }
    }
}

/// A [`LinkSummary`]'s cells (`present` once one was published).
struct LinkCells {
    present: AtomicBool,
    lockstep: AtomicBool,
    rtt_samples: AtomicU64,
    rtt_p50_s: AtomicF64,
    rtt_p99_s: AtomicF64,
    rtt_max_s: AtomicF64,
    counters: CounterCells,
    rig_totals: [AtomicU64; 3],
    success_rate: AtomicF64,
}

impl LinkCells {
    fn new() -> Self {
        LinkCells {
            present: AtomicBool::new(false),
            lockstep: AtomicBool::new(false),
            rtt_samples: AtomicU64::new(0),
            rtt_p50_s: AtomicF64::new(f64::NAN),
            rtt_p99_s: AtomicF64::new(f64::NAN),
            rtt_max_s: AtomicF64::new(f64::NAN),
            counters: CounterCells::default(),
            rig_totals: std::array::from_fn(|_| AtomicU64::new(0)),
            success_rate: AtomicF64::new(f64::NAN),
        }
    }

    fn store(&self, link: &LinkSummary) {
        self.lockstep
            .store(link.mode == LinkMode::Lockstep, Ordering::Relaxed);
        self.rtt_samples.store(link.rtt_samples, Ordering::Relaxed);
        self.rtt_p50_s.store(link.rtt_p50_s);
        self.rtt_p99_s.store(link.rtt_p99_s);
        self.rtt_max_s.store(link.rtt_max_s);
        self.counters.store(&link.counters);
        let rig = [
            link.rig_missed_total,
            link.rig_late_total,
            link.rig_malformed_total,
        ];
        for (cell, v) in self.rig_totals.iter().zip(rig) {
            cell.store(v, Ordering::Relaxed);
        }
        self.success_rate.store(link.success_rate);
        self.present.store(true, Ordering::Release);
    }

    fn load(&self) -> Option<LinkSummary> {
        if !self.present.load(Ordering::Acquire) {
            return None;
        }
        let [rig_missed_total, rig_late_total, rig_malformed_total] =
            std::array::from_fn(|i| self.rig_totals[i].load(Ordering::Relaxed));
        Some(LinkSummary {
            mode: if self.lockstep.load(Ordering::Relaxed) {
                LinkMode::Lockstep
            } else {
                LinkMode::RigClocked
            },
            rtt_samples: self.rtt_samples.load(Ordering::Relaxed),
            rtt_p50_s: self.rtt_p50_s.load(),
            rtt_p99_s: self.rtt_p99_s.load(),
            rtt_max_s: self.rtt_max_s.load(),
            counters: self.counters.load(),
            rig_missed_total,
            rig_late_total,
            rig_malformed_total,
            success_rate: self.success_rate.load(),
        })
    }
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
            link: LinkCells::new(),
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
        self.link.store(link);
    }

    /// The counts now.
    pub fn snapshot(&self) -> SideSnapshot {
        SideSnapshot {
            period_error: PeriodErrorCounts {
                buckets: std::array::from_fn(|i| self.buckets[i].load(Ordering::Relaxed)),
                sum_ns: self.sum_ns.load(Ordering::Relaxed),
            },
            overruns: self.overruns.load(Ordering::Relaxed),
            missed_ticks: self.missed_ticks.load(Ordering::Relaxed),
            link: self.link.load(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
    fn link_statistics_appear_once_published_whole() {
        let side = SideCounters::new();
        let published = LinkSummary {
            mode: LinkMode::Lockstep,
            rtt_samples: 7,
            rtt_p50_s: 50e-6,
            rtt_p99_s: 90e-6,
            rtt_max_s: 1e-3,
            counters: LinkCounters {
                states_received: 7,
                missing_states: 3,
                lost: 2,
                duplicates: 1,
                reordered: 1,
                malformed: MalformedCounts {
                    crc: 2,
                    magic: 1,
                    foreign: 5,
                    ..MalformedCounts::default()
                },
                resent_commands: 4,
            },
            rig_missed_total: 9,
            rig_late_total: 8,
            rig_malformed_total: 6,
            success_rate: 0.7,
        };
        side.publish_link(&published);
        let link = side.snapshot().link.expect("published");
        assert_eq!(link, published, "every field goes through the cells");
        assert_eq!(link.counters.malformed.total(), 8);
    }
}
