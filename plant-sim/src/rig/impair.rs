//! Seeded datagram impairment: loss, delay with jitter, duplication and reordering,
//! through a bounded delay line. ckcm-plant applies it to what it sends and receives
//! (fault injection), and the test kit's UDP relay applies it to a link; one code for both
//! so the two cannot drift apart. Nothing here allocates after construction.

use std::net::SocketAddr;
use std::time::{Duration, Instant};

use crate::rng::SplitMix64;

/// Largest datagram a delay line holds; longer ones are cut to this (the rig drops
/// anything above 512 bytes anyway, as too long).
pub const SLOT_BYTES: usize = 2048;
/// Datagrams a delay line holds at once; one more is dropped and counted `overflowed`.
pub const DELAY_LINE_CAPACITY: usize = 64;
/// Extra hold of a reordered datagram beyond its delay: 2 ms (two periods at 1 kHz) plus
/// twice the jitter, so that the datagrams sent just after it overtake it.
pub const REORDER_HOLD: Duration = Duration::from_millis(2);

/// How one direction of a link is impaired. Probabilities are in 0..=1; the default is
/// a perfect link.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Impairment {
    /// Probability that a datagram is lost.
    pub loss: f64,
    /// Delay of every datagram.
    pub delay: Duration,
    /// Each delay is drawn uniformly in `delay ± jitter` (never below 0).
    pub jitter: Duration,
    /// Probability that a datagram is delivered twice (the copy with its own delay).
    pub duplicate: f64,
    /// Probability that a datagram is held back by [`REORDER_HOLD`] + 2 × jitter more, so
    /// later ones overtake it.
    pub reorder: f64,
}

impl Impairment {
    /// Every rule this impairment breaks, as (field, rule) pairs.
    pub fn validate(&self) -> Vec<(&'static str, String)> {
        let mut errors = Vec::new();
        for (field, p) in [
            ("loss", self.loss),
            ("duplicate", self.duplicate),
            ("reorder", self.reorder),
        ] {
            if !(0.0..=1.0).contains(&p) {
                errors.push((field, format!("must be a probability in 0..=1, got {p}")));
            }
        }
        if self.jitter > self.delay {
            errors.push((
                "jitter",
                format!(
                    "must not exceed the delay ({:?}), got {:?}",
                    self.delay, self.jitter
                ),
            ));
        }
        errors
    }

    /// Whether it changes nothing.
    pub fn is_none(&self) -> bool {
        *self == Impairment::default()
    }
}

/// What a delay line did, since it was made.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct ImpairCounters {
    /// Datagrams offered to it.
    pub offered: u64,
    /// Datagrams it delivered (copies included).
    pub forwarded: u64,
    /// Datagrams it lost on purpose.
    pub dropped: u64,
    /// Datagrams (or copies) dropped because the line was full.
    pub overflowed: u64,
    /// Extra copies it made.
    pub duplicated: u64,
    /// Datagrams it held back to be overtaken.
    pub reordered: u64,
    /// Datagrams (or copies) delivered later than offered (delay > 0).
    pub delayed: u64,
}

#[derive(Clone, Copy)]
struct Slot {
    release: Instant,
    /// Order of entry, so that equal release times leave first in, first out.
    order: u64,
    /// Released later than offered.
    delayed: bool,
    to: SocketAddr,
    len: usize,
    bytes: [u8; SLOT_BYTES],
}

/// One direction of an impaired link: datagrams go in with [`DelayLine::offer`] and come
/// out, each at its release time, with [`DelayLine::pop_due`].
pub struct DelayLine {
    spec: Impairment,
    rng: SplitMix64,
    slots: Box<[Option<Slot>]>,
    next_order: u64,
    counters: ImpairCounters,
}

impl DelayLine {
    /// A delay line impairing by `spec`, its draws seeded with `seed`.
    pub fn new(spec: Impairment, seed: u64) -> Self {
        DelayLine {
            spec,
            rng: SplitMix64::new(seed),
            slots: vec![None; DELAY_LINE_CAPACITY].into_boxed_slice(),
            next_order: 0,
            counters: ImpairCounters::default(),
        }
    }

    /// Its counters.
    pub fn counters(&self) -> ImpairCounters {
        self.counters
    }

    /// Datagrams waiting.
    pub fn queued(&self) -> usize {
        self.slots.iter().filter(|s| s.is_some()).count()
    }

    fn chance(&mut self, p: f64) -> bool {
        p > 0.0 && self.rng.next_open_unit() <= p
    }

    fn draw_delay(&mut self) -> Duration {
        let jitter = self.spec.jitter.as_nanos() as f64;
        if jitter == 0.0 {
            return self.spec.delay;
        }
        let offset = (self.rng.next_open_unit() * 2.0 - 1.0) * jitter;
        let ns = (self.spec.delay.as_nanos() as f64 + offset).max(0.0);
        Duration::from_nanos(ns as u64)
    }

    /// Offers one datagram for `to`, received or sent at `now`: lost, or queued (once or
    /// twice) for its release time.
    pub fn offer(&mut self, now: Instant, bytes: &[u8], to: SocketAddr) {
        self.counters.offered += 1;
        if self.chance(self.spec.loss) {
            self.counters.dropped += 1;
            return;
        }
        let copies = if self.chance(self.spec.duplicate) {
            self.counters.duplicated += 1;
            2
        } else {
            1
        };
        for _ in 0..copies {
            let mut delay = self.draw_delay();
            if self.chance(self.spec.reorder) {
                self.counters.reordered += 1;
                delay += REORDER_HOLD + 2 * self.spec.jitter;
            }
            self.enqueue(now, delay, bytes, to);
        }
    }

    fn enqueue(&mut self, now: Instant, delay: Duration, bytes: &[u8], to: SocketAddr) {
        let Some(free) = self.slots.iter_mut().find(|s| s.is_none()) else {
            self.counters.overflowed += 1;
            return;
        };
        let len = bytes.len().min(SLOT_BYTES);
        let mut slot = Slot {
            release: now + delay,
            order: self.next_order,
            delayed: !delay.is_zero(),
            to,
            len,
            bytes: [0; SLOT_BYTES],
        };
        slot.bytes[..len].copy_from_slice(&bytes[..len]);
        *free = Some(slot);
        self.next_order += 1;
    }

    /// The earliest release time waiting, if any.
    pub fn next_release(&self) -> Option<Instant> {
        self.slots.iter().flatten().map(|s| s.release).min()
    }

    /// The next datagram due at `now` (earliest release first): copies it into `out` and
    /// returns its length and address.
    pub fn pop_due(&mut self, now: Instant, out: &mut [u8]) -> Option<(usize, SocketAddr)> {
        let index = self
            .slots
            .iter()
            .enumerate()
            .filter_map(|(i, s)| s.as_ref().map(|s| (i, s.release, s.order)))
            .filter(|(_, release, _)| *release <= now)
            .min_by_key(|(_, release, order)| (*release, *order))?
            .0;
        let slot = self.slots[index].take()?;
        if slot.delayed {
            self.counters.delayed += 1;
        }
        let len = slot.len.min(out.len());
        out[..len].copy_from_slice(&slot.bytes[..len]);
        self.counters.forwarded += 1;
        Some((len, slot.to))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn addr() -> SocketAddr {
        "127.0.0.1:9".parse().unwrap()
    }

    #[test]
    fn a_perfect_line_delivers_everything_at_once_in_order() {
        let mut line = DelayLine::new(Impairment::default(), 1);
        let now = Instant::now();
        for i in 0..10u8 {
            line.offer(now, &[i], addr());
        }
        let mut out = [0u8; 8];
        for i in 0..10u8 {
            assert_eq!(line.pop_due(now, &mut out), Some((1, addr())));
            assert_eq!(out[0], i);
        }
        assert_eq!(line.pop_due(now, &mut out), None);
        assert_eq!(line.counters().forwarded, 10);
    }

    #[test]
    fn loss_duplication_and_overflow_are_counted_and_seeded() {
        let spec = Impairment {
            loss: 0.1,
            duplicate: 0.1,
            ..Impairment::default()
        };
        let run = |seed| {
            let mut line = DelayLine::new(spec, seed);
            let now = Instant::now();
            let mut out = [0u8; 8];
            for _ in 0..10_000 {
                line.offer(now, &[1], addr());
                while line.pop_due(now, &mut out).is_some() {}
            }
            line.counters()
        };
        let c = run(7);
        assert_eq!(c, run(7));
        assert_eq!(c.offered, 10_000);
        assert_eq!(c.forwarded, c.offered - c.dropped + c.duplicated);
        assert!((900..1100).contains(&c.dropped), "{c:?}");
        assert!((800..1000).contains(&c.duplicated), "{c:?}");
        let mut full = DelayLine::new(
            Impairment {
                delay: Duration::from_secs(1),
                ..Impairment::default()
            },
            1,
        );
        for _ in 0..DELAY_LINE_CAPACITY + 3 {
            full.offer(Instant::now(), &[1], addr());
        }
        assert_eq!(full.counters().overflowed, 3);
        assert_eq!(full.queued(), DELAY_LINE_CAPACITY);
    }

    #[test]
    fn delays_stay_within_the_jitter_and_reordered_ones_are_overtaken() {
        let spec = Impairment {
            delay: Duration::from_micros(200),
            jitter: Duration::from_micros(50),
            ..Impairment::default()
        };
        let mut line = DelayLine::new(spec, 3);
        let t0 = Instant::now();
        line.offer(t0, &[0], addr());
        let release = line.next_release().unwrap() - t0;
        assert!(release >= Duration::from_micros(150) && release <= Duration::from_micros(250));
        let mut out = [0u8; 4];
        assert_eq!(
            line.pop_due(t0 + Duration::from_micros(149), &mut out),
            None
        );
        assert!(
            line.pop_due(t0 + Duration::from_micros(250), &mut out)
                .is_some()
        );

        let mut line = DelayLine::new(
            Impairment {
                reorder: 1.0,
                ..Impairment::default()
            },
            3,
        );
        line.offer(t0, &[0], addr());
        let mut plain = DelayLine::new(Impairment::default(), 3);
        plain.offer(t0, &[1], addr());
        assert!(line.next_release().unwrap() >= t0 + REORDER_HOLD);
        assert_eq!(line.counters().reordered, 1);
        let errors = Impairment {
            loss: 1.5,
            jitter: Duration::from_millis(1),
            ..Impairment::default()
        }
        .validate();
        assert_eq!(
            errors.iter().map(|e| e.0).collect::<Vec<_>>(),
            ["loss", "jitter"]
        );
    }
}
