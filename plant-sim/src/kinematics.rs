//! Kinematics of the 2-DOF planar CKCM: inverse (1)-(2), forward (3)-(4) on the y < 0
//! branch, workspace validity, the Jacobian ∂q/∂(x, y) and its condition number.
//!
//! Leg 1 hangs from the pivot (0, 0), leg 2 from (d, 0); the end-effector (x, y) is below
//! the base (y < 0). Joint variables are leg lengths q1, q2, m.

use serde::{Deserialize, Serialize};

use crate::{Mat2, Vec2};

/// A Cartesian position with its first two time derivatives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CartesianState {
    /// (x, y), m.
    pub p: Vec2,
    /// (ẋ, ẏ), m/s.
    pub v: Vec2,
    /// (ẍ, ÿ), m/s².
    pub a: Vec2,
}

/// Joint positions with their first two time derivatives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointState {
    /// (q1, q2), m.
    pub q: Vec2,
    /// (q̇1, q̇2), m/s.
    pub q_dot: Vec2,
    /// (q̈1, q̈2), m/s².
    pub q_ddot: Vec2,
}

/// Travel of each leg, m. The paper gives none; the defaults are ours (see
/// docs/reproduction.md): a leg cannot be shorter than its fixed part l_s = 0.26 m, and
/// 1 m is a generous stroke that (52) stays far inside (0.49 m to 0.63 m).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LegLimits {
    /// Shortest allowed leg length, m.
    pub min_m: f64,
    /// Longest allowed leg length, m.
    pub max_m: f64,
}

impl Default for LegLimits {
    fn default() -> Self {
        LegLimits {
            min_m: 0.26,
            max_m: 1.0,
        }
    }
}

/// Which workspace rule a point breaks.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WorkspaceRule {
    /// A coordinate or length is not finite.
    NonFinite,
    /// The end-effector must be strictly below the base (y < 0, the branch of (4)).
    BelowBase,
    /// The legs and the base must close a proper triangle: q1 + q2 > d and |q1 − q2| < d.
    Triangle,
    /// A leg length is outside [min_m, max_m].
    LegLimits,
}

impl WorkspaceRule {
    /// A sentence stating the rule.
    pub fn describe(self) -> &'static str {
        match self {
            WorkspaceRule::NonFinite => "coordinates must be finite",
            WorkspaceRule::BelowBase => "the end-effector must be below the base (y < 0)",
            WorkspaceRule::Triangle => {
                "the legs must close a triangle with the base (q1 + q2 > d, |q1 − q2| < d)"
            }
            WorkspaceRule::LegLimits => "each leg length must lie within the leg limits",
        }
    }
}

/// The kinematic model: base width d and leg limits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Kinematics {
    /// Distance between the two pivots, m.
    pub d_m: f64,
    /// Travel of each leg.
    pub legs: LegLimits,
}

impl Kinematics {
    /// The kinematics of a base of width `d_m` with leg limits `legs`.
    pub fn new(d_m: f64, legs: LegLimits) -> Self {
        Kinematics { d_m, legs }
    }

    /// Inverse kinematics (1)-(2): leg lengths for the end-effector at `p`.
    #[inline]
    pub fn inverse(&self, p: &Vec2) -> Vec2 {
        let (x, y) = (p.x, p.y);
        Vec2::new(
            (x * x + y * y).sqrt(),
            ((self.d_m - x).powi(2) + y * y).sqrt(),
        )
    }

    /// Forward kinematics (3)-(4), the y < 0 branch. `None` where the legs do not close a
    /// triangle (the root of (4) is not real) or are not finite.
    #[inline]
    pub fn forward(&self, q: &Vec2) -> Option<Vec2> {
        let d = self.d_m;
        let w = q.x * q.x - q.y * q.y + d * d;
        let root = 4.0 * d * d * q.x * q.x - w * w;
        if !(root >= 0.0) || !q.x.is_finite() || !q.y.is_finite() {
            return None;
        }
        Some(Vec2::new(w / (2.0 * d), -root.sqrt() / (2.0 * d)))
    }

    /// The first workspace rule that joint lengths `q` break, if any.
    pub fn check_joints(&self, q: &Vec2) -> Result<(), WorkspaceRule> {
        if !(q.x.is_finite() && q.y.is_finite()) {
            return Err(WorkspaceRule::NonFinite);
        }
        let d = self.d_m;
        if !(q.x + q.y > d && (q.x - q.y).abs() < d) {
            return Err(WorkspaceRule::Triangle);
        }
        if q.iter()
            .any(|&l| l < self.legs.min_m || l > self.legs.max_m)
        {
            return Err(WorkspaceRule::LegLimits);
        }
        Ok(())
    }

    /// The first workspace rule that the end-effector position `p` breaks, if any.
    pub fn check_point(&self, p: &Vec2) -> Result<(), WorkspaceRule> {
        if !(p.x.is_finite() && p.y.is_finite()) {
            return Err(WorkspaceRule::NonFinite);
        }
        if !(p.y < 0.0) {
            return Err(WorkspaceRule::BelowBase);
        }
        self.check_joints(&self.inverse(p))
    }

    /// The Jacobian J = ∂(q1, q2)/∂(x, y) at `p`; its rows are the legs' unit vectors.
    #[inline]
    pub fn jacobian(&self, p: &Vec2) -> Mat2 {
        let q = self.inverse(p);
        Mat2::new(p.x / q.x, p.y / q.x, (p.x - self.d_m) / q.y, p.y / q.y)
    }

    /// The 2-norm condition number σ_max/σ_min of the Jacobian at `p` (∞ at a singularity,
    /// where the legs are collinear with the base).
    pub fn condition_number(&self, p: &Vec2) -> f64 {
        let j = self.jacobian(p);
        let frob_sq = j.norm_squared();
        let det = j.determinant();
        let disc = (frob_sq * frob_sq - 4.0 * det * det).max(0.0).sqrt();
        let s_max_sq = 0.5 * (frob_sq + disc);
        let s_min_sq = 0.5 * (frob_sq - disc);
        if s_min_sq <= 0.0 {
            f64::INFINITY
        } else {
            (s_max_sq / s_min_sq).sqrt()
        }
    }

    /// Joint positions, velocities and accelerations for a Cartesian motion, analytically:
    /// q_i = |p − a_i|, q̇_i = (p − a_i)·ṗ / q_i, q̈_i = (|ṗ|² + (p − a_i)·p̈ − q̇_i²) / q_i,
    /// with a_1 = (0, 0) and a_2 = (d, 0) the pivots.
    #[inline]
    pub fn joint_state(&self, c: &CartesianState) -> JointState {
        let mut out = JointState {
            q: Vec2::zeros(),
            q_dot: Vec2::zeros(),
            q_ddot: Vec2::zeros(),
        };
        let speed_sq = c.v.norm_squared();
        for (i, pivot_x) in [0.0, self.d_m].into_iter().enumerate() {
            let r = Vec2::new(c.p.x - pivot_x, c.p.y);
            let q = r.norm();
            let q_dot = r.dot(&c.v) / q;
            out.q[i] = q;
            out.q_dot[i] = q_dot;
            out.q_ddot[i] = (speed_sq + r.dot(&c.a) - q_dot * q_dot) / q;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper() -> Kinematics {
        Kinematics::new(0.74, LegLimits::default())
    }

    #[test]
    fn inverse_then_forward_round_trips_within_1e_12_on_a_grid() {
        let k = paper();
        let mut checked = 0;
        for i in 0..=60 {
            for j in 0..=60 {
                let p = Vec2::new(-0.2 + 1.14 * i as f64 / 60.0, -0.9 + 0.88 * j as f64 / 60.0);
                if k.check_point(&p).is_err() {
                    continue;
                }
                let back = k.forward(&k.inverse(&p)).expect("inside the workspace");
                assert!((back - p).norm() < 1e-12, "{p:?} -> {back:?}");
                checked += 1;
            }
        }
        assert!(checked > 1500, "grid covered only {checked} points");
    }

    #[test]
    fn forward_refuses_legs_that_do_not_meet() {
        let k = paper();
        assert_eq!(k.forward(&Vec2::new(0.2, 0.2)), None);
        assert_eq!(k.forward(&Vec2::new(f64::NAN, 0.5)), None);
        assert_eq!(
            k.check_joints(&Vec2::new(0.2, 0.2)),
            Err(WorkspaceRule::Triangle)
        );
        assert_eq!(
            k.check_joints(&Vec2::new(0.3, 1.05)),
            Err(WorkspaceRule::Triangle)
        );
        assert_eq!(k.check_joints(&Vec2::new(0.4, 0.45)), Ok(()));
        assert_eq!(
            k.check_joints(&Vec2::new(1.2, 1.3)),
            Err(WorkspaceRule::LegLimits)
        );
        assert_eq!(
            k.check_point(&Vec2::new(0.37, 0.1)),
            Err(WorkspaceRule::BelowBase)
        );
        assert_eq!(
            k.check_point(&Vec2::new(0.37, 0.0)),
            Err(WorkspaceRule::BelowBase)
        );
        assert_eq!(
            k.check_point(&Vec2::new(0.37, -0.95)),
            Err(WorkspaceRule::LegLimits)
        );
        assert_eq!(
            k.check_point(&Vec2::new(f64::INFINITY, -0.4)),
            Err(WorkspaceRule::NonFinite)
        );
    }

    #[test]
    fn jacobian_matches_central_differences() {
        let k = paper();
        let h = 1e-6;
        for p in [
            Vec2::new(0.3683, -0.4183),
            Vec2::new(0.1, -0.7),
            Vec2::new(0.6, -0.3),
        ] {
            let j = k.jacobian(&p);
            for col in 0..2 {
                let mut dp = Vec2::zeros();
                dp[col] = h;
                let fd = (k.inverse(&(p + dp)) - k.inverse(&(p - dp))) / (2.0 * h);
                for row in 0..2 {
                    assert!(
                        (j[(row, col)] - fd[row]).abs() < 1e-8,
                        "J[{row},{col}] at {p:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn condition_number_is_one_for_orthogonal_legs_and_grows_near_the_base_line() {
        let k = paper();
        // Legs at right angles: the end-effector on the circle with the base as diameter.
        let p = Vec2::new(0.37, -0.37);
        assert!((k.condition_number(&p) - 1.0).abs() < 1e-9);
        let near = k.condition_number(&Vec2::new(0.37, -1e-4));
        assert!(near > 1e3, "{near}");
        let c = k.condition_number(&Vec2::new(0.3683, -0.4183));
        assert!(c > 1.0 && c < 2.0, "{c}");
    }

    #[test]
    fn joint_state_matches_finite_differences_of_the_inverse() {
        let k = paper();
        // A curved motion p(t) with known derivatives.
        let motion = |t: f64| CartesianState {
            p: Vec2::new(
                0.35 + 0.04 * (2.0 * t).sin(),
                -0.42 + 0.03 * (3.0 * t).cos(),
            ),
            v: Vec2::new(0.08 * (2.0 * t).cos(), -0.09 * (3.0 * t).sin()),
            a: Vec2::new(-0.16 * (2.0 * t).sin(), -0.27 * (3.0 * t).cos()),
        };
        let h = 1e-5;
        for &t in &[0.0, 0.4, 1.3] {
            let js = k.joint_state(&motion(t));
            let q = |t: f64| k.inverse(&motion(t).p);
            let fd_v = (q(t + h) - q(t - h)) / (2.0 * h);
            let fd_a = (q(t + h) - 2.0 * q(t) + q(t - h)) / (h * h);
            assert!((js.q - q(t)).norm() < 1e-15);
            assert!(
                (js.q_dot - fd_v).norm() < 1e-9,
                "{:?} vs {fd_v:?}",
                js.q_dot
            );
            assert!(
                (js.q_ddot - fd_a).norm() < 1e-4,
                "{:?} vs {fd_a:?}",
                js.q_ddot
            );
        }
    }
}
