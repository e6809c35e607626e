//! The loop's own buffer of knots: a ring allocated once at the run's start, never
//! grown (pushing into a full ring is refused, which the stream's bound rules out).

use super::Knot;

/// A fixed-capacity ring of knots in time order.
#[derive(Clone, Debug)]
pub(super) struct KnotRing {
    slots: Box<[Knot]>,
    head: usize,
    len: usize,
}

impl KnotRing {
    /// A ring of `capacity` knots (≥ 1), allocated now.
    pub(super) fn new(capacity: usize, fill: Knot) -> Self {
        KnotRing {
            slots: vec![fill; capacity.max(1)].into_boxed_slice(),
            head: 0,
            len: 0,
        }
    }

    pub(super) fn len(&self) -> usize {
        self.len
    }

    #[cfg(test)]
    pub(super) fn capacity(&self) -> usize {
        self.slots.len()
    }

    /// The i-th oldest knot.
    #[inline]
    pub(super) fn get(&self, i: usize) -> Option<&Knot> {
        (i < self.len).then(|| &self.slots[(self.head + i) % self.slots.len()])
    }

    /// The newest knot.
    #[inline]
    pub(super) fn last(&self) -> Option<&Knot> {
        self.len.checked_sub(1).and_then(|i| self.get(i))
    }

    /// Appends `knot`; `false` (nothing changed) when full.
    #[inline]
    pub(super) fn push(&mut self, knot: Knot) -> bool {
        if self.len == self.slots.len() {
            return false;
        }
        let at = (self.head + self.len) % self.slots.len();
        self.slots[at] = knot;
        self.len += 1;
        true
    }

    /// Drops the oldest knot.
    #[inline]
    pub(super) fn pop_front(&mut self) {
        if self.len > 0 {
            self.head = (self.head + 1) % self.slots.len();
            self.len -= 1;
        }
    }

    /// The number of knots with t ≤ `t_s` (they come first: times increase).
    #[inline]
    pub(super) fn count_at_or_before(&self, t_s: f64) -> usize {
        let (mut lo, mut hi) = (0, self.len);
        while lo < hi {
            let mid = (lo + hi) / 2;
            if self.get(mid).is_some_and(|k| k.t_s <= t_s) {
                lo = mid + 1;
            } else {
                hi = mid;
            }
        }
        lo
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ckcm_plant_sim::Vec2;

    fn knot(t_s: f64) -> Knot {
        Knot {
            t_s,
            p: Vec2::zeros(),
            v: None,
        }
    }

    #[test]
    fn the_ring_holds_its_bound_and_wraps_in_order() {
        let mut ring = KnotRing::new(3, knot(0.0));
        assert!(ring.push(knot(1.0)) && ring.push(knot(2.0)) && ring.push(knot(3.0)));
        assert!(!ring.push(knot(4.0)), "full: refused");
        assert_eq!(ring.len(), 3);
        ring.pop_front();
        assert!(ring.push(knot(4.0)));
        let times: Vec<_> = (0..ring.len()).map(|i| ring.get(i).unwrap().t_s).collect();
        assert_eq!(times, [2.0, 3.0, 4.0]);
        assert_eq!(ring.last().unwrap().t_s, 4.0);
        assert_eq!(ring.count_at_or_before(1.0), 0);
        assert_eq!(ring.count_at_or_before(3.0), 2);
        assert_eq!(ring.count_at_or_before(9.0), 3);
        assert_eq!(ring.capacity(), 3);
    }
}
