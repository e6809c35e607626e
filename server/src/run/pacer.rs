//! Pacing as a policy: when the run loop may start a tick, and what its lateness was.
//! A [`Pacer`] is one of three modes over a [`Clock`]: periodic (a REALTIME run on a
//! simulated or lockstep rig: absolute deadlines, sleep then spin, overruns and missed
//! ticks counted), rig-paced (a rig-clocked rig's STATEs pace the loop inside the plant;
//! the period error is the STATE inter-arrival's distance from the period) and unpaced
//! (ACCELERATED: never waits, counts nothing).
//!
//! The clock is a type parameter, not a trait object: production's [`MonotonicClock`]
//! inlines to `Instant::now()` and `thread::sleep`, and the tests' [`MockClock`] makes
//! time pass only when told, so overrun and missed-tick accounting are checked with
//! numbers, without sleeping. Nothing here allocates after [`Pacer::new`].

use std::time::{Duration, Instant};

use hdrhistogram::Histogram;

use super::side::SideCounters;
use crate::outcome::TimingStats;

/// The last stretch before a deadline is spun, not slept (sleep overshoots by ~50-100 µs).
const SPIN_WINDOW: Duration = Duration::from_micros(200);

/// A monotonic time source the pacer reads and waits on.
pub(super) trait Clock {
    /// The time now.
    fn now(&self) -> Instant;
    /// Returns at `deadline` or, if it has passed, at once.
    fn wait_until(&self, deadline: Instant);
}

/// The OS's monotonic clock: sleeps to [`SPIN_WINDOW`] before the deadline, then spins.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct MonotonicClock;

impl Clock for MonotonicClock {
    #[inline]
    fn now(&self) -> Instant {
        Instant::now()
    }

    #[inline]
    fn wait_until(&self, deadline: Instant) {
        let now = Instant::now();
        if now + SPIN_WINDOW < deadline {
            std::thread::sleep(deadline - now - SPIN_WINDOW);
        }
        while Instant::now() < deadline {
            std::hint::spin_loop();
        }
    }
}

/// How a run is paced.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Pacing {
    /// Every tick at its absolute deadline, `start + tick × period`.
    Periodic,
    /// The rig's STATEs pace the loop (the plant waits for them).
    RigPaced,
    /// As fast as the loop goes.
    Unpaced,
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

    /// Records one tick's period error here and in the run's side buckets.
    #[inline]
    fn record(&mut self, error_ns: u64, side: &SideCounters) {
        self.histogram.saturating_record(error_ns.max(1));
        self.max_ns = self.max_ns.max(error_ns);
        side.record_period_error(error_ns);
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

/// One run's pacing policy over clock `C`, with the period-error statistics it keeps.
pub(super) struct Pacer<C: Clock> {
    clock: C,
    mode: Pacing,
    /// Tick 0's deadline: one period after the pacer was made.
    start: Instant,
    period_ns: u64,
    timing: Timing,
}

impl<C: Clock> Pacer<C> {
    /// A pacer of `period` whose tick 0 is due one period from now.
    pub(super) fn new(clock: C, mode: Pacing, period: Duration) -> Self {
        let start = clock.now() + period;
        Pacer {
            clock,
            mode,
            start,
            period_ns: u64::try_from(period.as_nanos()).unwrap_or(u64::MAX),
            timing: Timing::new(),
        }
    }

    /// Tick 0's deadline.
    pub(super) fn start(&self) -> Instant {
        self.start
    }

    /// The clock's time now.
    #[inline]
    pub(super) fn now(&self) -> Instant {
        self.clock.now()
    }

    /// The absolute deadline of `tick`: never derived from the previous tick's end, so
    /// lateness does not accumulate.
    #[inline]
    fn deadline(&self, tick: u64) -> Instant {
        self.start + Duration::from_nanos(self.period_ns.saturating_mul(tick))
    }

    /// Before tick `tick`: a periodic pacer waits for its deadline and counts how late
    /// it started (a whole period or more: a missed tick); the others return at once.
    #[inline]
    pub(super) fn wait(&mut self, tick: u64, side: &SideCounters) {
        if self.mode != Pacing::Periodic {
            return;
        }
        let deadline = self.deadline(tick);
        self.clock.wait_until(deadline);
        let late = self.clock.now().saturating_duration_since(deadline);
        let late_ns = u64::try_from(late.as_nanos()).unwrap_or(u64::MAX);
        self.timing.record(late_ns, side);
        if late_ns >= self.period_ns {
            self.timing.missed += 1;
        }
    }

    /// After a tick, `next_tick` being the engine's count now: a periodic pacer counts
    /// an overrun if the tick ended after the next deadline; a rig-paced one records the
    /// STATE inter-arrival `interarrival_ns` gives (no new STATE: a missed tick).
    #[inline]
    pub(super) fn done(
        &mut self,
        next_tick: u64,
        interarrival_ns: impl FnOnce() -> Option<u64>,
        side: &SideCounters,
    ) {
        match self.mode {
            Pacing::Periodic => {
                if self.clock.now() > self.deadline(next_tick) {
                    self.timing.overruns += 1;
                }
            }
            Pacing::RigPaced => match interarrival_ns() {
                Some(ns) => self.timing.record(ns.abs_diff(self.period_ns), side),
                None => self.timing.missed += 1,
            },
            Pacing::Unpaced => {}
        }
    }

    /// Ticks that ended after the next deadline, and ticks missed.
    pub(super) fn counts(&self) -> (u64, u64) {
        (self.timing.overruns, self.timing.missed)
    }

    /// The statistics so far, percentiles included (a scan of the histogram's buckets:
    /// call it rarely).
    pub(super) fn stats(&self) -> TimingStats {
        self.timing.stats()
    }
}

/// A clock whose time moves only when a test advances it or a pacer waits on it (the
/// wait jumps to the deadline), as copper-rs's `RobotClock::mock()`.
#[cfg(test)]
#[derive(Clone, Debug)]
pub(super) struct MockClock {
    now: std::rc::Rc<std::cell::Cell<Instant>>,
    /// Every deadline waited on, in order.
    waits: std::rc::Rc<std::cell::RefCell<Vec<Instant>>>,
}

#[cfg(test)]
impl MockClock {
    pub(super) fn new() -> Self {
        MockClock {
            now: std::rc::Rc::new(std::cell::Cell::new(Instant::now())),
            waits: std::rc::Rc::default(),
        }
    }

    /// Lets `d` pass (a tick's work).
    pub(super) fn advance(&self, d: Duration) {
        self.now.set(self.now.get() + d);
    }

    /// The deadlines waited on so far.
    pub(super) fn waits(&self) -> Vec<Instant> {
        self.waits.borrow().clone()
    }
}

#[cfg(test)]
impl Clock for MockClock {
    fn now(&self) -> Instant {
        self.now.get()
    }

    fn wait_until(&self, deadline: Instant) {
        self.waits.borrow_mut().push(deadline);
        if self.now.get() < deadline {
            self.now.set(deadline);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PERIOD: Duration = Duration::from_millis(1);

    /// `ticks` ticks of a pacer, each taking `work(tick)`.
    fn run(
        mode: Pacing,
        ticks: u64,
        work: impl Fn(u64) -> Duration,
        interarrival: impl Fn(u64) -> Option<u64>,
    ) -> (Pacer<MockClock>, MockClock, SideCounters) {
        let clock = MockClock::new();
        let side = SideCounters::new();
        let mut pacer = Pacer::new(clock.clone(), mode, PERIOD);
        for tick in 0..ticks {
            pacer.wait(tick, &side);
            clock.advance(work(tick));
            pacer.done(tick + 1, || interarrival(tick), &side);
        }
        (pacer, clock, side)
    }

    #[test]
    fn ticks_on_time_start_at_their_deadlines_and_count_nothing_late() {
        let (pacer, clock, side) = run(Pacing::Periodic, 5, |_| PERIOD / 4, |_| None);
        let start = pacer.start();
        let expected: Vec<Instant> = (0..5).map(|t| start + PERIOD * t).collect();
        assert_eq!(clock.waits(), expected);
        let stats = pacer.stats();
        assert_eq!(
            (stats.samples, stats.overruns, stats.missed_ticks),
            (5, 0, 0)
        );
        assert_eq!(stats.max_s, 0.0, "the mock wakes exactly at the deadline");
        assert_eq!(side.snapshot().period_error.count(), 5);
        // The last tick ended a quarter period after its start.
        assert_eq!(clock.now(), start + PERIOD * 4 + PERIOD / 4);
    }

    #[test]
    fn an_overrun_is_counted_and_the_next_deadlines_stay_absolute() {
        // Tick 1 takes 1.5 periods: it ends after tick 2's deadline.
        let work = |tick| match tick {
            1 => PERIOD * 3 / 2,
            _ => PERIOD / 10,
        };
        let (pacer, clock, side) = run(Pacing::Periodic, 5, work, |_| None);
        let start = pacer.start();
        let waits = clock.waits();
        // No drift: tick 3 is still due at start + 3 periods, not a period after tick 2.
        assert_eq!(waits[2], start + PERIOD * 2);
        assert_eq!(waits[3], start + PERIOD * 3);
        assert_eq!(waits[4], start + PERIOD * 4);
        let stats = pacer.stats();
        assert_eq!(pacer.counts(), (1, 0));
        assert_eq!(stats.overruns, 1);
        // Tick 2 started half a period late (its error), tick 3 on time.
        assert!((stats.max_s - 0.5e-3).abs() < 1e-5, "{}", stats.max_s);
        assert_eq!(stats.missed_ticks, 0);
        assert_eq!(side.snapshot().period_error.sum_ns, 500_000);
    }

    #[test]
    fn a_tick_started_a_whole_period_late_is_missed() {
        // Tick 0 takes 2.5 periods: tick 1 starts 1.5 periods late (missed) and, taking
        // no time, still ends after tick 2's deadline (both overran); tick 2 starts half
        // a period late (not missed), tick 3 on time.
        let work = |tick| match tick {
            0 => PERIOD * 5 / 2,
            _ => Duration::ZERO,
        };
        let (pacer, _clock, side) = run(Pacing::Periodic, 4, work, |_| None);
        let stats = pacer.stats();
        assert_eq!((stats.overruns, stats.missed_ticks), (2, 1));
        assert_eq!(stats.samples, 4);
        assert_eq!(side.snapshot().period_error.sum_ns, 1_500_000 + 500_000);
    }

    #[test]
    fn an_unpaced_loop_never_waits_and_counts_nothing() {
        let (pacer, clock, side) = run(Pacing::Unpaced, 100, |_| PERIOD * 3, |_| None);
        assert!(clock.waits().is_empty());
        assert_eq!(clock.now(), pacer.start() - PERIOD + PERIOD * 300);
        assert_eq!(pacer.stats(), TimingStats::default());
        assert_eq!(side.snapshot().period_error.count(), 0);
    }

    #[test]
    fn a_rig_paced_loop_measures_state_interarrivals_and_misses_absent_states() {
        // STATEs 1 ms apart, one 40 µs late, one tick without a STATE.
        let interarrival = |tick| match tick {
            2 => Some(1_040_000),
            3 => None,
            _ => Some(1_000_000),
        };
        let (pacer, clock, _side) = run(Pacing::RigPaced, 5, |_| PERIOD, interarrival);
        assert!(clock.waits().is_empty(), "the plant waits, not the pacer");
        let stats = pacer.stats();
        assert_eq!(
            (stats.samples, stats.missed_ticks, stats.overruns),
            (4, 1, 0)
        );
        assert!((stats.max_s - 40e-6).abs() < 1e-6, "{}", stats.max_s);
    }
}
