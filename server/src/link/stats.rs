//! A run's link statistics, kept by the run thread with no allocation per tick: round
//! trips in a histogram allocated once, counters, and the success of the last 100 ticks
//! as a 128-bit mask.

use hdrhistogram::Histogram;

use crate::outcome::{LinkCounters, LinkMode, LinkSummary, MalformedCounts};
use ckcm_rig_protocol::{DecodeError, State};

/// Ticks the success rate is over (as libfranka's `control_command_success_rate`).
pub const SUCCESS_WINDOW: u32 = 100;

/// What the run thread counts on the link.
pub struct LinkStats {
    mode: LinkMode,
    rtt: Histogram<u64>,
    rtt_max_ns: u64,
    /// STATEs, misses, losses and resent COMMANDs (the malformed datagrams are the
    /// session's: the plant fills them in).
    pub(super) counters: LinkCounters,
    /// Bit i: whether the command of the i-th last tick was applied.
    success: u128,
    ticks: u64,
    rig: (u64, u64, u64),
}

impl LinkStats {
    /// Empty statistics; the histogram (1 ns to 100 s, 2 digits) is allocated here.
    pub fn new(mode: LinkMode) -> Self {
        LinkStats {
            mode,
            rtt: Histogram::new_with_bounds(1, 100_000_000_000, 2).expect("valid bounds"),
            rtt_max_ns: 0,
            counters: LinkCounters::default(),
            success: 0,
            ticks: 0,
            rig: (0, 0, 0),
        }
    }

    /// One round trip, ns.
    pub fn record_rtt(&mut self, ns: u64) {
        self.rtt.saturating_record(ns.max(1));
        self.rtt_max_ns = self.rtt_max_ns.max(ns);
    }

    /// One tick's outcome: whether the rig applied its command.
    pub fn record_tick(&mut self, applied: bool) {
        self.success = (self.success << 1) | u128::from(applied);
        self.ticks += 1;
    }

    /// The rig's own counters, from a STATE.
    pub fn record_rig(&mut self, state: &State) {
        self.rig = (
            u64::from(state.missed_total),
            u64::from(state.late_total),
            u64::from(state.malformed_total),
        );
    }

    /// The share of the last [`SUCCESS_WINDOW`] ticks (fewer at the start) whose command
    /// the rig applied; NaN before the first tick.
    pub fn success_rate(&self) -> f64 {
        let window = self.ticks.min(u64::from(SUCCESS_WINDOW)) as u32;
        if window == 0 {
            return f64::NAN;
        }
        let mask = (1u128 << window) - 1;
        f64::from((self.success & mask).count_ones()) / f64::from(window)
    }

    /// The summary, percentiles included (a scan of the histogram: call it rarely).
    pub fn summary(&self) -> LinkSummary {
        let q = |p: f64| match self.rtt.is_empty() {
            true => f64::NAN,
            false => self.rtt.value_at_quantile(p) as f64 * 1e-9,
        };
        LinkSummary {
            mode: self.mode,
            rtt_samples: self.rtt.len(),
            rtt_p50_s: q(0.5),
            rtt_p99_s: q(0.99),
            rtt_max_s: match self.rtt.is_empty() {
                true => f64::NAN,
                false => self.rtt_max_ns as f64 * 1e-9,
            },
            counters: self.counters,
            rig_missed_total: self.rig.0,
            rig_late_total: self.rig.1,
            rig_malformed_total: self.rig.2,
            success_rate: self.success_rate(),
        }
    }
}

/// Counts a dropped datagram under its kind.
pub fn count_malformed(counts: &mut MalformedCounts, error: &DecodeError) {
    match error {
        DecodeError::TooShort(_) | DecodeError::TooLong(_) => counts.size += 1,
        DecodeError::BadMagic => counts.magic += 1,
        DecodeError::WrongVersion { .. } => counts.version += 1,
        DecodeError::BadCrc { .. } => counts.crc += 1,
        _ => counts.layout += 1,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_success_rate_is_over_the_last_hundred_ticks() {
        let mut s = LinkStats::new(LinkMode::Lockstep);
        assert!(s.success_rate().is_nan());
        s.record_tick(true);
        s.record_tick(false);
        assert_eq!(s.success_rate(), 0.5);
        for _ in 0..100 {
            s.record_tick(true);
        }
        assert_eq!(s.success_rate(), 1.0);
        for _ in 0..25 {
            s.record_tick(false);
        }
        assert_eq!(s.success_rate(), 0.75);
    }

    #[test]
    fn round_trips_give_percentiles_and_an_exact_maximum() {
        let mut s = LinkStats::new(LinkMode::RigClocked);
        assert!(s.summary().rtt_p50_s.is_nan());
        for ns in [50_000, 60_000, 70_000, 1_234_567] {
            s.record_rtt(ns);
        }
        let m = s.summary();
        assert_eq!(m.rtt_samples, 4);
        assert_eq!(m.rtt_max_s, 1_234_567e-9);
        assert!((m.rtt_p50_s - 60e-6).abs() < 1e-6, "{}", m.rtt_p50_s);
        let mut counts = MalformedCounts::default();
        count_malformed(&mut counts, &DecodeError::BadMagic);
        count_malformed(&mut counts, &DecodeError::TooShort(3));
        count_malformed(&mut counts, &DecodeError::UnknownType(99));
        assert_eq!(
            (counts.magic, counts.size, counts.layout, counts.total()),
            (1, 1, 1, 3)
        );
    }
}
