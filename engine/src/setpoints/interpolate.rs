//! The interpolation between two buffered points: cubic Hermite (positions and
//! tangents at both ends) or linear, with the analytic first and second derivatives the
//! reference maps to joint space. Pure functions of the knots, so a replay recomputes
//! them bit for bit.

use ckcm_plant_sim::{CartesianState, Vec2};

/// One point of the loop's buffer: its time, position and tangent.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Knot {
    /// When, s on the run's clock.
    pub t_s: f64,
    /// Where, m.
    pub p: Vec2,
    /// The velocity the point gave, m/s (`None`: the tangent is computed).
    pub v: Option<Vec2>,
}

/// The cubic Hermite segment from `(t0, p0, m0)` to `(t1, p1, m1)` at `t` in [t0, t1]:
/// position, velocity and acceleration.
#[inline]
pub fn cubic_hermite(k0: (f64, Vec2, Vec2), k1: (f64, Vec2, Vec2), t: f64) -> CartesianState {
    let (t0, p0, m0) = k0;
    let (t1, p1, m1) = k1;
    let h = t1 - t0;
    let s = (t - t0) / h;
    let (s2, s3) = (s * s, s * s * s);
    let (hm0, hm1) = (m0 * h, m1 * h);
    let p = p0 * (2.0 * s3 - 3.0 * s2 + 1.0)
        + hm0 * (s3 - 2.0 * s2 + s)
        + p1 * (-2.0 * s3 + 3.0 * s2)
        + hm1 * (s3 - s2);
    let v = (p0 * (6.0 * s2 - 6.0 * s)
        + hm0 * (3.0 * s2 - 4.0 * s + 1.0)
        + p1 * (-6.0 * s2 + 6.0 * s)
        + hm1 * (3.0 * s2 - 2.0 * s))
        / h;
    let a = (p0 * (12.0 * s - 6.0)
        + hm0 * (6.0 * s - 4.0)
        + p1 * (-12.0 * s + 6.0)
        + hm1 * (6.0 * s - 2.0))
        / (h * h);
    CartesianState { p, v, a }
}

/// The straight segment from `(t0, p0)` to `(t1, p1)` at `t`: constant velocity, zero
/// acceleration.
#[inline]
pub fn linear(k0: (f64, Vec2), k1: (f64, Vec2), t: f64) -> CartesianState {
    let (t0, p0) = k0;
    let (t1, p1) = k1;
    let h = t1 - t0;
    let v = (p1 - p0) / h;
    CartesianState {
        p: p0 + (p1 - p0) * ((t - t0) / h),
        v,
        a: Vec2::zeros(),
    }
}

/// At rest at `p`.
#[inline]
pub(super) fn rest(p: Vec2) -> CartesianState {
    CartesianState {
        p,
        v: Vec2::zeros(),
        a: Vec2::zeros(),
    }
}

/// The tangent at `knot` between its neighbours: the given velocity, else the
/// Catmull-Rom (non-uniform: the chord over both intervals) tangent, else the one-sided
/// difference at the newest or oldest point, else zero.
#[inline]
pub(super) fn tangent(before: Option<&Knot>, knot: &Knot, after: Option<&Knot>) -> Vec2 {
    if let Some(v) = knot.v {
        return v;
    }
    match (before, after) {
        (Some(b), Some(a)) => (a.p - b.p) / (a.t_s - b.t_s),
        (Some(b), None) => (knot.p - b.p) / (knot.t_s - b.t_s),
        (None, Some(a)) => (a.p - knot.p) / (a.t_s - knot.t_s),
        (None, None) => Vec2::zeros(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// p(t) = c0 + c1 t + c2 t² + c3 t³ per axis, and its derivatives.
    fn cubic(t: f64) -> CartesianState {
        let c = [
            Vec2::new(0.3, -0.45),
            Vec2::new(0.2, -0.1),
            Vec2::new(-0.7, 0.4),
            Vec2::new(1.3, -0.9),
        ];
        CartesianState {
            p: c[0] + c[1] * t + c[2] * t * t + c[3] * t * t * t,
            v: c[1] + c[2] * (2.0 * t) + c[3] * (3.0 * t * t),
            a: c[2] * 2.0 + c[3] * (6.0 * t),
        }
    }

    #[test]
    fn cubic_hermite_reproduces_a_cubic_from_its_ends() {
        let (t0, t1) = (0.13, 0.41);
        let (a, b) = (cubic(t0), cubic(t1));
        for i in 0..=20 {
            let t = t0 + (t1 - t0) * f64::from(i) / 20.0;
            let got = cubic_hermite((t0, a.p, a.v), (t1, b.p, b.v), t);
            let want = cubic(t);
            assert!((got.p - want.p).norm() < 1e-12, "p at {t}");
            assert!((got.v - want.v).norm() < 1e-12, "v at {t}");
            assert!((got.a - want.a).norm() < 1e-10, "a at {t}");
        }
        // The ends are the knots exactly.
        assert_eq!(cubic_hermite((t0, a.p, a.v), (t1, b.p, b.v), t0).p, a.p);
        let end = cubic_hermite((t0, a.p, a.v), (t1, b.p, b.v), t1);
        assert!((end.p - b.p).norm() < 1e-15);
    }

    #[test]
    fn linear_is_the_chord_at_constant_speed() {
        let (p0, p1) = (Vec2::new(0.3, -0.4), Vec2::new(0.34, -0.42));
        let mid = linear((1.0, p0), (1.5, p1), 1.25);
        assert!((mid.p - Vec2::new(0.32, -0.41)).norm() < 1e-15);
        assert!((mid.v - Vec2::new(0.08, -0.04)).norm() < 1e-15);
        assert_eq!(mid.a, Vec2::zeros());
    }

    #[test]
    fn catmull_rom_tangents_are_the_neighbours_chord() {
        let k = |t_s: f64, x: f64| Knot {
            t_s,
            p: Vec2::new(x, -0.4),
            v: None,
        };
        let (a, b, c) = (k(0.0, 0.30), k(0.01, 0.31), k(0.03, 0.35));
        assert!((tangent(Some(&a), &b, Some(&c)) - Vec2::new(5.0 / 3.0, 0.0)).norm() < 1e-12);
        assert!((tangent(Some(&b), &c, None) - Vec2::new(2.0, 0.0)).norm() < 1e-12);
        let given = Knot {
            v: Some(Vec2::new(0.5, 0.25)),
            ..b
        };
        assert_eq!(tangent(Some(&a), &given, Some(&c)), Vec2::new(0.5, 0.25));
    }
}
