//! The streamed reference the loop drives: at each tick it moves the points that
//! arrived from the feed into its fixed ring (logging each with the tick), drops the
//! knots the interpolation no longer needs, and gives the desired motion at the playback
//! time τ = t − lookahead_s through the interpolation, mapped to the legs by the
//! inverse kinematics with analytic derivatives (as [`crate::PlanarReference`]).

use std::sync::atomic::Ordering;

use ckcm_control::{JointReference, Vector};
use ckcm_plant_sim::{CartesianState, Interpolation, Kinematics, StreamedSpec, Vec2};

use super::buffer::KnotRing;
use super::interpolate::{cubic_hermite, linear, rest, tangent};
use super::{AcceptedSetpoint, Knot, SetpointEvent, SetpointFeed, SetpointLog, SetpointTick};
use crate::reference::{Desired, Reference, ReferenceStatus};

/// A [`Reference<2>`] over a run's [`SetpointFeed`].
#[derive(Debug)]
pub struct StreamedReference {
    spec: StreamedSpec,
    kinematics: Kinematics,
    period_s: f64,
    feed: SetpointFeed,
    /// The start knot (while it is still needed) and every streamed point not yet
    /// dropped; allocated once, for the stream's bound plus the start.
    ring: KnotRing,
    start_in_ring: bool,
    streamed_any: bool,
    closed: bool,
    tick_info: SetpointTick,
}

impl StreamedReference {
    /// The reference of a run of `spec` at control period `period_s` on a mechanism of
    /// `kinematics`, fed by `feed`: it starts at rest on `spec.start_m` (its knot at
    /// t = 0). Allocates its ring now.
    pub fn new(
        spec: StreamedSpec,
        kinematics: Kinematics,
        period_s: f64,
        feed: SetpointFeed,
    ) -> Self {
        let start = Knot {
            t_s: 0.0,
            p: Vec2::from(spec.start_m),
            v: Some(Vec2::zeros()),
        };
        let mut ring = KnotRing::new(feed.shared.capacity + 1, start);
        ring.push(start);
        StreamedReference {
            spec,
            kinematics,
            period_s,
            feed,
            ring,
            start_in_ring: true,
            streamed_any: false,
            closed: false,
            tick_info: SetpointTick {
                depth: 0,
                newest_age_s: 0.0,
            },
        }
    }

    /// The settings.
    pub fn spec(&self) -> &StreamedSpec {
        &self.spec
    }

    /// The playback time of `tick`, s: t − lookahead_s, as [`Reference::advance`]
    /// computes it.
    #[inline]
    pub fn playback_s(&self, tick: u64) -> f64 {
        tick as f64 * self.period_s - self.spec.lookahead_s
    }

    /// Whether tick `next_tick` can run without going dry: its playback time is covered
    /// by a point pushed already, or the stream is closed. An ACCELERATED run waits
    /// while this is `false` (the client's stream paces it); a REALTIME run never waits.
    #[inline]
    pub fn ready(&self, next_tick: u64) -> bool {
        let shared = &self.feed.shared;
        let tau = self.playback_s(next_tick);
        shared.closed.load(Ordering::Acquire)
            || tau <= f64::from_bits(shared.newest_sent.load(Ordering::Acquire))
            || self.ring.last().is_some_and(|k| tau <= k.t_s)
    }

    /// Whether the loop has seen the stream closed (after its last point).
    pub fn is_closed(&self) -> bool {
        self.closed
    }

    /// The log the recorder drains.
    pub fn log(&self) -> SetpointLog {
        self.feed.log()
    }

    /// The knot after `knot_index`'s neighbours: the tangent there.
    #[inline]
    fn tangent_at(&self, i: usize) -> Vec2 {
        let before = i.checked_sub(1).and_then(|b| self.ring.get(b));
        let knot = self.ring.get(i).expect("an index inside the ring");
        tangent(before, knot, self.ring.get(i + 1))
    }

    /// The Cartesian motion at playback time `tau`.
    #[inline]
    fn cartesian(&self, tau: f64) -> CartesianState {
        let n = self.ring.count_at_or_before(tau);
        let (Some(k0), Some(k1)) = (
            n.checked_sub(1).and_then(|i| self.ring.get(i)),
            self.ring.get(n),
        ) else {
            // Before the first knot: hold it; past the newest: hold it (dry or ended).
            let k = if n == 0 {
                self.ring.get(0)
            } else {
                self.ring.last()
            };
            return rest(k.map_or(Vec2::from(self.spec.start_m), |k| k.p));
        };
        match self.spec.interpolation {
            Interpolation::Linear => linear((k0.t_s, k0.p), (k1.t_s, k1.p), tau),
            Interpolation::Cubic => cubic_hermite(
                (k0.t_s, k0.p, self.tangent_at(n - 1)),
                (k1.t_s, k1.p, self.tangent_at(n)),
                tau,
            ),
        }
    }
}

impl Reference<2> for StreamedReference {
    #[inline]
    fn desired(&self, t_s: f64) -> Desired<2> {
        let c = self.cartesian(t_s - self.spec.lookahead_s);
        let j = self.kinematics.joint_state(&c);
        Desired {
            joint: JointReference {
                q: j.q,
                q_dot: j.q_dot,
                q_ddot: j.q_ddot,
            },
            task: c.p,
        }
    }

    fn advance(&mut self, tick: u64, t_s: f64) -> ReferenceStatus {
        let shared = &self.feed.shared;
        // Read before the feed: a close is stored after the stream's last push, so once
        // it is seen every point is in the feed.
        let closed_seen = shared.closed.load(Ordering::Acquire);
        // One log slot stays free for the close. A point waits in the feed while the
        // log is full (the recorder is behind), so no record is ever lost; it enters at
        // a later tick, which is the tick recorded.
        while shared.log.len() + 1 < shared.log.capacity() {
            let Some(point) = shared.feed.pop() else {
                break;
            };
            // The ring holds the bound plus the start, and `in_flight` (≤ the bound)
            // counts every streamed knot not dropped: there is always room.
            let pushed = self.ring.push(Knot {
                t_s: point.t_s,
                p: Vec2::from(point.position_m),
                v: point.velocity_m_s.map(Vec2::from),
            });
            debug_assert!(pushed, "the stream's bound keeps a slot free");
            let _ = shared
                .log
                .push(SetpointEvent::Accepted(AcceptedSetpoint { tick, point }));
            self.streamed_any = true;
        }
        if closed_seen && !self.closed && shared.feed.is_empty() && !shared.log.is_full() {
            self.closed = true;
            let _ = shared.log.push(SetpointEvent::Closed { tick });
        }
        let tau = t_s - self.spec.lookahead_s;
        // Keep the segment's start and the knot before it (its tangent); drop older.
        let at_or_before = self.ring.count_at_or_before(tau);
        for _ in 0..at_or_before.saturating_sub(2) {
            self.ring.pop_front();
            if self.start_in_ring {
                self.start_in_ring = false;
            } else {
                shared.in_flight.fetch_sub(1, Ordering::AcqRel);
            }
        }
        let at_or_before = self.ring.count_at_or_before(tau);
        let newest = self.ring.last().map_or(0.0, |k| k.t_s);
        let depth = u32::try_from(self.ring.len() - at_or_before).unwrap_or(u32::MAX);
        self.tick_info = SetpointTick {
            depth,
            newest_age_s: t_s - newest,
        };
        shared.playback.store(tau.to_bits(), Ordering::Release);
        shared.depth.store(depth, Ordering::Release);
        if tau < newest {
            return ReferenceStatus::Going;
        }
        if self.closed {
            return ReferenceStatus::Last;
        }
        let gap_s = tau - newest;
        let bound_s = if self.streamed_any {
            self.spec.max_gap_s
        } else {
            self.spec.first_point_timeout_s
        };
        if gap_s > bound_s {
            ReferenceStatus::Starved { gap_s, bound_s }
        } else {
            ReferenceStatus::Going
        }
    }

    #[inline]
    fn setpoint_tick(&self) -> Option<SetpointTick> {
        Some(self.tick_info)
    }

    fn is_known_ahead(&self) -> bool {
        false
    }

    #[inline]
    fn task_position(&self, q: &Vector<2>) -> Vector<2> {
        self.kinematics
            .forward(q)
            .unwrap_or_else(|| Vector::<2>::repeat(f64::NAN))
    }

    fn condition_number(&self, q: &Vector<2>) -> f64 {
        self.kinematics
            .forward(q)
            .map_or(f64::INFINITY, |p| self.kinematics.condition_number(&p))
    }

    fn check_path(
        &self,
        _period_s: f64,
        _ticks: u64,
    ) -> Result<(), ckcm_plant_sim::WorkspaceViolation> {
        // Its points are checked one by one by the gate as they arrive.
        Ok(())
    }
}
