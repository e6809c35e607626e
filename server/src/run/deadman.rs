//! A deadman timer shared between a client-facing handler, which resets it (a heartbeat,
//! a lease keep-alive), and a run loop, which reads it once per tick without locking.

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// Lapses when `beat` has not been called for longer than its window.
#[derive(Debug)]
pub struct Deadman {
    base: Instant,
    window: Duration,
    /// Nanoseconds after `base` of the latest beat.
    last_ns: AtomicU64,
}

impl Deadman {
    /// A timer with `window`, beaten now.
    pub fn new(window: Duration) -> Self {
        Deadman {
            base: Instant::now(),
            window,
            last_ns: AtomicU64::new(0),
        }
    }

    /// Resets the timer; `false` (and no reset) once it has lapsed, so a lapse stays one.
    pub fn beat(&self) -> bool {
        let now = Instant::now();
        if self.lapsed(now).is_some() {
            return false;
        }
        let ns = now.saturating_duration_since(self.base).as_nanos() as u64;
        self.last_ns.fetch_max(ns, Ordering::Release);
        true
    }

    /// The window.
    pub fn window(&self) -> Duration {
        self.window
    }

    /// Time since the latest beat.
    pub fn since_last(&self, now: Instant) -> Duration {
        let last = self.base + Duration::from_nanos(self.last_ns.load(Ordering::Acquire));
        now.saturating_duration_since(last)
    }

    /// How far past its window the timer is at `now`, if it has lapsed.
    #[inline]
    pub fn lapsed(&self, now: Instant) -> Option<Duration> {
        let since = self.since_last(now);
        (since > self.window).then(|| since - self.window)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lapses_after_its_window_and_stays_lapsed() {
        let d = Deadman::new(Duration::from_millis(50));
        let t0 = Instant::now();
        assert_eq!(d.lapsed(t0), None);
        assert!(d.beat());
        let later = Instant::now() + Duration::from_millis(80);
        let late = d.lapsed(later).expect("lapsed 30 ms after its window");
        assert!(
            late >= Duration::from_millis(25) && late <= Duration::from_millis(80),
            "{late:?}"
        );
        // A beat after the lapse does not revive it.
        let lapsed = Deadman::new(Duration::from_nanos(1));
        while lapsed.lapsed(Instant::now()).is_none() {}
        assert!(!lapsed.beat());
        assert!(lapsed.lapsed(Instant::now()).is_some());
    }
}
