//! Desired end-effector trajectories, their analytic derivatives, and the check that a
//! whole trajectory stays in the workspace before it may run.

use std::f64::consts::{FRAC_PI_2, PI};

use ckcm_control::{FieldError, FieldErrors};
use serde::{Deserialize, Serialize};

use crate::Vec2;
use crate::kinematics::{CartesianState, JointState, Kinematics, WorkspaceRule};
use crate::streamed::StreamedSpec;

/// One point of a waypoint sequence.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Waypoint {
    /// When the end-effector is to be there, s.
    pub time_s: f64,
    /// Where, (x, y) m.
    pub position_m: [f64; 2],
}

/// A trajectory, as configured.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum TrajectorySpec {
    /// (52) exactly as printed: x = 0.3683 + 0.05 cos(πt + π/2),
    /// y = −0.4183 − 0.05 sin(πt/10 + π/2). Its x and y frequencies differ (π against
    /// π/10), so it is not the circle the text calls it.
    Paper,
    /// A true circle p = c + r (cos θ, sin θ), θ = θ0 + ω t.
    Circle {
        /// Centre, (x, y) m.
        center_m: [f64; 2],
        /// Radius, m.
        radius_m: f64,
        /// ω, rad/s (negative: clockwise).
        angular_velocity_rad_s: f64,
        /// θ0, rad.
        phase_rad: f64,
    },
    /// A straight line at constant speed from `start_m` to `end_m`, then holding `end_m`.
    Line {
        /// Start, (x, y) m.
        start_m: [f64; 2],
        /// End, (x, y) m.
        end_m: [f64; 2],
        /// Travel time, s.
        duration_s: f64,
    },
    /// Minimum-jerk point-to-point motion (rest to rest), then holding `end_m`.
    MinimumJerk {
        /// Start, (x, y) m.
        start_m: [f64; 2],
        /// End, (x, y) m.
        end_m: [f64; 2],
        /// Travel time, s.
        duration_s: f64,
    },
    /// Minimum-jerk segments through waypoints (at rest at each), holding the last one.
    /// The first waypoint is at time 0; times strictly increase.
    Waypoints {
        /// At least two waypoints.
        points: Vec<Waypoint>,
    },
    /// Setpoints streamed by a client while the run goes (`ckcm_engine::setpoints`): no
    /// closed form, so [`Trajectory::new`] refuses it (a sweep, a tuning or a path check
    /// ahead of the run cannot evaluate it).
    Streamed(StreamedSpec),
}

impl TrajectorySpec {
    /// The true circle through the start of (52): centre (0.3683, −0.4183), radius 0.05 m,
    /// period 2 s, with x(t) the same as in (52).
    pub fn paper_circle() -> TrajectorySpec {
        TrajectorySpec::Circle {
            center_m: [0.3683, -0.4183],
            radius_m: 0.05,
            angular_velocity_rad_s: -PI,
            phase_rad: -FRAC_PI_2,
        }
    }
}

/// Why [`Trajectory::new`] refuses a streamed spec: every caller that needs the path
/// ahead of the run (sweeps, tunings, the closed-form reference) reports this.
pub const STREAMED_HAS_NO_CLOSED_FORM: &str = "a `streamed` trajectory has no closed form: its points arrive during the run (StreamSetpoints), so it cannot be swept, tuned or evaluated ahead";

/// Where and how a trajectory leaves the workspace.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error(
    "trajectory: leaves the workspace at t = {time_s} s, (x, y) = ({x_m}, {y_m}) m: {}",
    rule.describe()
)]
pub struct WorkspaceViolation {
    /// The first tick time at which it is outside, s.
    pub time_s: f64,
    /// x there, m.
    pub x_m: f64,
    /// y there, m.
    pub y_m: f64,
    /// The rule broken.
    pub rule: WorkspaceRule,
}

/// A validated trajectory, evaluated in closed form at any time.
#[derive(Clone, Debug, PartialEq)]
pub struct Trajectory {
    spec: TrajectorySpec,
}

impl Trajectory {
    /// Validates `spec` (finite values, positive durations, increasing waypoint times).
    pub fn new(spec: TrajectorySpec) -> Result<Self, FieldErrors> {
        let mut errors: Vec<FieldError> = Vec::new();
        let mut check = |field: String, v: f64, positive: bool| {
            if !v.is_finite() || (positive && !(v > 0.0)) {
                let rule = if positive {
                    "must be finite and > 0"
                } else {
                    "must be finite"
                };
                errors.push(FieldError {
                    field,
                    rule: format!("{rule}, got {v}"),
                });
            }
        };
        let point = |check: &mut dyn FnMut(String, f64, bool), name: &str, p: &[f64; 2]| {
            check(format!("trajectory.{name}[0]"), p[0], false);
            check(format!("trajectory.{name}[1]"), p[1], false);
        };
        match &spec {
            TrajectorySpec::Paper => {}
            TrajectorySpec::Streamed(_) => errors.push(FieldError {
                field: "trajectory".into(),
                rule: STREAMED_HAS_NO_CLOSED_FORM.into(),
            }),
            TrajectorySpec::Circle {
                center_m,
                radius_m,
                angular_velocity_rad_s,
                phase_rad,
            } => {
                point(&mut check, "center_m", center_m);
                check("trajectory.radius_m".into(), *radius_m, true);
                check(
                    "trajectory.angular_velocity_rad_s".into(),
                    *angular_velocity_rad_s,
                    false,
                );
                check("trajectory.phase_rad".into(), *phase_rad, false);
            }
            TrajectorySpec::Line {
                start_m,
                end_m,
                duration_s,
            }
            | TrajectorySpec::MinimumJerk {
                start_m,
                end_m,
                duration_s,
            } => {
                point(&mut check, "start_m", start_m);
                point(&mut check, "end_m", end_m);
                check("trajectory.duration_s".into(), *duration_s, true);
            }
            TrajectorySpec::Waypoints { points } => {
                for (i, w) in points.iter().enumerate() {
                    check(format!("trajectory.points[{i}].time_s"), w.time_s, false);
                    point(
                        &mut check,
                        &format!("points[{i}].position_m"),
                        &w.position_m,
                    );
                }
                if points.len() < 2 {
                    errors.push(FieldError {
                        field: "trajectory.points".into(),
                        rule: format!("needs at least 2 waypoints, got {}", points.len()),
                    });
                } else {
                    if points[0].time_s != 0.0 {
                        errors.push(FieldError {
                            field: "trajectory.points[0].time_s".into(),
                            rule: format!(
                                "the first waypoint must be at 0 s, got {}",
                                points[0].time_s
                            ),
                        });
                    }
                    for (i, pair) in points.windows(2).enumerate() {
                        if !(pair[1].time_s > pair[0].time_s) {
                            errors.push(FieldError {
                                field: format!("trajectory.points[{}].time_s", i + 1),
                                rule: format!(
                                    "waypoint times must strictly increase, got {} after {}",
                                    pair[1].time_s, pair[0].time_s
                                ),
                            });
                        }
                    }
                }
            }
        }
        errors.into_iter().collect::<FieldErrors>().into_result()?;
        Ok(Trajectory { spec })
    }

    /// The specification.
    pub fn spec(&self) -> &TrajectorySpec {
        &self.spec
    }

    /// Position, velocity and acceleration at time `t_s`.
    #[inline]
    pub fn cartesian(&self, t_s: f64) -> CartesianState {
        match &self.spec {
            TrajectorySpec::Paper => {
                let (wx, wy) = (PI, PI / 10.0);
                let (ax, ay) = (wx * t_s + FRAC_PI_2, wy * t_s + FRAC_PI_2);
                let (sx, cx) = ax.sin_cos();
                let (sy, cy) = ay.sin_cos();
                CartesianState {
                    p: Vec2::new(0.3683 + 0.05 * cx, -0.4183 - 0.05 * sy),
                    v: Vec2::new(-0.05 * wx * sx, -0.05 * wy * cy),
                    a: Vec2::new(-0.05 * wx * wx * cx, 0.05 * wy * wy * sy),
                }
            }
            TrajectorySpec::Circle {
                center_m,
                radius_m,
                angular_velocity_rad_s,
                phase_rad,
            } => {
                let (r, w) = (*radius_m, *angular_velocity_rad_s);
                let (s, c) = (phase_rad + w * t_s).sin_cos();
                CartesianState {
                    p: Vec2::new(center_m[0] + r * c, center_m[1] + r * s),
                    v: Vec2::new(-r * w * s, r * w * c),
                    a: Vec2::new(-r * w * w * c, -r * w * w * s),
                }
            }
            TrajectorySpec::Line {
                start_m,
                end_m,
                duration_s,
            } => {
                let (a, b) = (Vec2::from(*start_m), Vec2::from(*end_m));
                if t_s < *duration_s {
                    let t = t_s.max(0.0);
                    CartesianState {
                        p: a + (b - a) * (t / duration_s),
                        v: (b - a) / *duration_s,
                        a: Vec2::zeros(),
                    }
                } else {
                    rest(b)
                }
            }
            TrajectorySpec::MinimumJerk {
                start_m,
                end_m,
                duration_s,
            } => minimum_jerk(Vec2::from(*start_m), Vec2::from(*end_m), t_s, *duration_s),
            TrajectorySpec::Waypoints { points } => {
                // The segment whose start time is the last one ≤ t.
                let after = points.partition_point(|w| w.time_s <= t_s);
                if after == 0 {
                    return rest(Vec2::from(points[0].position_m));
                }
                if after == points.len() {
                    return rest(Vec2::from(points[after - 1].position_m));
                }
                let (w0, w1) = (points[after - 1], points[after]);
                minimum_jerk(
                    Vec2::from(w0.position_m),
                    Vec2::from(w1.position_m),
                    t_s - w0.time_s,
                    w1.time_s - w0.time_s,
                )
            }
            // Never built (`new` refuses it); its start is the one point known ahead.
            TrajectorySpec::Streamed(spec) => rest(Vec2::from(spec.start_m)),
        }
    }

    /// The desired joint motion at `t_s` through the inverse kinematics, analytically.
    #[inline]
    pub fn joint(&self, kinematics: &Kinematics, t_s: f64) -> JointState {
        kinematics.joint_state(&self.cartesian(t_s))
    }

    /// Checks every tick time t_k = k·period, k = 0..ticks, against the workspace and leg
    /// limits; the error names the first time and point outside and the rule.
    pub fn check_workspace(
        &self,
        kinematics: &Kinematics,
        period_s: f64,
        ticks: u64,
    ) -> Result<(), WorkspaceViolation> {
        for k in 0..ticks {
            let t = k as f64 * period_s;
            let p = self.cartesian(t).p;
            if let Err(rule) = kinematics.check_point(&p) {
                return Err(WorkspaceViolation {
                    time_s: t,
                    x_m: p.x,
                    y_m: p.y,
                    rule,
                });
            }
        }
        Ok(())
    }
}

fn rest(p: Vec2) -> CartesianState {
    CartesianState {
        p,
        v: Vec2::zeros(),
        a: Vec2::zeros(),
    }
}

/// The minimum-jerk profile s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ from `a` to `b` over `duration`.
fn minimum_jerk(a: Vec2, b: Vec2, t: f64, duration: f64) -> CartesianState {
    if t <= 0.0 {
        return rest(a);
    }
    if t >= duration {
        return rest(b);
    }
    let tau = t / duration;
    let (t2, t3) = (tau * tau, tau * tau * tau);
    let s = t3 * (10.0 - 15.0 * tau + 6.0 * t2);
    let ds = 30.0 * t2 * (1.0 - tau) * (1.0 - tau) / duration;
    let dds = 60.0 * tau * (1.0 - 3.0 * tau + 2.0 * t2) / (duration * duration);
    CartesianState {
        p: a + (b - a) * s,
        v: (b - a) * ds,
        a: (b - a) * dds,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::LegLimits;

    fn kin() -> Kinematics {
        Kinematics::new(0.74, LegLimits::default())
    }

    fn all_kinds() -> Vec<TrajectorySpec> {
        vec![
            TrajectorySpec::Paper,
            TrajectorySpec::paper_circle(),
            TrajectorySpec::Line {
                start_m: [0.30, -0.40],
                end_m: [0.45, -0.45],
                duration_s: 3.0,
            },
            TrajectorySpec::MinimumJerk {
                start_m: [0.30, -0.40],
                end_m: [0.45, -0.45],
                duration_s: 2.0,
            },
            TrajectorySpec::Waypoints {
                points: vec![
                    Waypoint {
                        time_s: 0.0,
                        position_m: [0.35, -0.40],
                    },
                    Waypoint {
                        time_s: 1.0,
                        position_m: [0.40, -0.45],
                    },
                    Waypoint {
                        time_s: 2.5,
                        position_m: [0.30, -0.42],
                    },
                ],
            },
        ]
    }

    #[test]
    fn derivatives_match_finite_differences_in_cartesian_and_joint_space() {
        let k = kin();
        let h = 1e-5;
        for spec in all_kinds() {
            let tr = Trajectory::new(spec.clone()).unwrap();
            for &t in &[0.13, 0.77, 1.41, 2.2] {
                let c = tr.cartesian(t);
                let fd_v = (tr.cartesian(t + h).p - tr.cartesian(t - h).p) / (2.0 * h);
                let fd_a = (tr.cartesian(t + h).v - tr.cartesian(t - h).v) / (2.0 * h);
                assert!((c.v - fd_v).norm() < 1e-8, "{spec:?} v at {t}");
                assert!((c.a - fd_a).norm() < 1e-6, "{spec:?} a at {t}");
                let j = tr.joint(&k, t);
                let fd_qd = (tr.joint(&k, t + h).q - tr.joint(&k, t - h).q) / (2.0 * h);
                let fd_qdd = (tr.joint(&k, t + h).q_dot - tr.joint(&k, t - h).q_dot) / (2.0 * h);
                assert!((j.q_dot - fd_qd).norm() < 1e-8, "{spec:?} q̇ at {t}");
                assert!((j.q_ddot - fd_qdd).norm() < 1e-6, "{spec:?} q̈ at {t}");
            }
        }
    }

    #[test]
    fn paper_trajectory_is_as_printed_and_not_a_circle() {
        let tr = Trajectory::new(TrajectorySpec::Paper).unwrap();
        let p0 = tr.cartesian(0.0).p;
        assert!((p0 - Vec2::new(0.3683, -0.4683)).norm() < 1e-15);
        // At t = 1 s, x has done half a turn, y only a twentieth.
        let p1 = tr.cartesian(1.0).p;
        assert!((p1.x - (0.3683 + 0.05 * (PI + FRAC_PI_2).cos())).abs() < 1e-15);
        assert!((p1.y - (-0.4183 - 0.05 * (PI / 10.0 + FRAC_PI_2).sin())).abs() < 1e-15);
        let r = |t: f64| (tr.cartesian(t).p - Vec2::new(0.3683, -0.4183)).norm();
        assert!(
            (r(0.5) - r(0.0)).abs() > 0.01,
            "radius varies: not a circle"
        );
        let circle = Trajectory::new(TrajectorySpec::paper_circle()).unwrap();
        let rc = |t: f64| (circle.cartesian(t).p - Vec2::new(0.3683, -0.4183)).norm();
        for t in [0.0, 0.3, 1.1, 7.0] {
            assert!((rc(t) - 0.05).abs() < 1e-15);
            assert!((circle.cartesian(t).p.x - tr.cartesian(t).p.x).abs() < 1e-15);
        }
        assert!((circle.cartesian(0.0).p - p0).norm() < 1e-15);
    }

    #[test]
    fn minimum_jerk_starts_and_ends_at_rest() {
        let tr = Trajectory::new(TrajectorySpec::MinimumJerk {
            start_m: [0.3, -0.4],
            end_m: [0.4, -0.5],
            duration_s: 2.0,
        })
        .unwrap();
        let mid = tr.cartesian(1.0);
        assert!((mid.p - Vec2::new(0.35, -0.45)).norm() < 1e-15);
        // Peak speed of minimum jerk: 1.875 × distance / duration.
        assert!((mid.v.norm() - 1.875 * 0.1f64.hypot(0.1) / 2.0).abs() < 1e-12);
        assert_eq!(tr.cartesian(2.0).v, Vec2::zeros());
        assert!(tr.cartesian(1e-9).v.norm() < 1e-12);
        assert_eq!(tr.cartesian(5.0).p, Vec2::new(0.4, -0.5));
    }

    #[test]
    fn leaving_the_workspace_is_refused_with_time_and_point() {
        let k = kin();
        let tr = Trajectory::new(TrajectorySpec::Line {
            start_m: [0.37, -0.40],
            end_m: [0.37, 0.10],
            duration_s: 1.0,
        })
        .unwrap();
        let err = tr.check_workspace(&k, 1e-3, 2000).unwrap_err();
        assert_eq!(err.rule, WorkspaceRule::BelowBase);
        // y = −0.4 + 0.5 t reaches 0 at t = 0.8 s.
        assert!((err.time_s - 0.8).abs() < 1.5e-3, "{err}");
        assert!(err.y_m >= 0.0 && err.y_m < 1e-3);
        let text = err.to_string();
        assert!(text.contains("t = 0.8") && text.contains("y < 0"), "{text}");
        let paper = Trajectory::new(TrajectorySpec::Paper).unwrap();
        assert_eq!(paper.check_workspace(&k, 9.999e-4, 20_002), Ok(()));
        let far = Trajectory::new(TrajectorySpec::Circle {
            center_m: [0.37, -0.6],
            radius_m: 0.5,
            angular_velocity_rad_s: 1.0,
            phase_rad: 0.0,
        })
        .unwrap();
        let err = far.check_workspace(&k, 1e-3, 10_000).unwrap_err();
        assert_eq!(err.time_s, 0.0);
        assert_eq!(err.rule, WorkspaceRule::LegLimits);
    }

    #[test]
    fn invalid_specifications_name_the_field() {
        let errors = Trajectory::new(TrajectorySpec::Circle {
            center_m: [f64::NAN, -0.4],
            radius_m: -1.0,
            angular_velocity_rad_s: 1.0,
            phase_rad: 0.0,
        })
        .unwrap_err();
        let fields: Vec<_> = errors.iter().map(|e| e.field.as_str()).collect();
        assert_eq!(fields, ["trajectory.center_m[0]", "trajectory.radius_m"]);
        let errors = Trajectory::new(TrajectorySpec::Waypoints {
            points: vec![
                Waypoint {
                    time_s: 0.5,
                    position_m: [0.3, -0.4],
                },
                Waypoint {
                    time_s: 0.5,
                    position_m: [0.3, -0.4],
                },
            ],
        })
        .unwrap_err();
        let fields: Vec<_> = errors.iter().map(|e| e.field.as_str()).collect();
        assert_eq!(
            fields,
            ["trajectory.points[0].time_s", "trajectory.points[1].time_s"]
        );
        let errors = Trajectory::new(TrajectorySpec::Line {
            start_m: [0.3, -0.4],
            end_m: [0.3, -0.5],
            duration_s: 0.0,
        })
        .unwrap_err();
        assert_eq!(errors[0].field, "trajectory.duration_s");
        assert!(errors[0].rule.contains("> 0"));
    }

    #[test]
    fn specification_round_trips_through_json() {
        for spec in all_kinds() {
            let text = serde_json::to_string(&spec).unwrap();
            let back: TrajectorySpec = serde_json::from_str(&text).unwrap();
            assert_eq!(back, spec, "{text}");
        }
        let paper: TrajectorySpec = serde_json::from_str(r#"{"kind":"paper"}"#).unwrap();
        assert_eq!(paper, TrajectorySpec::Paper);
        let streamed = TrajectorySpec::Streamed(StreamedSpec {
            lookahead_s: 0.05,
            ..StreamedSpec::default()
        });
        let text = serde_json::to_string(&streamed).unwrap();
        assert!(
            text.starts_with(r#"{"kind":"streamed","lookahead_s":0.05"#),
            "{text}"
        );
        assert_eq!(
            serde_json::from_str::<TrajectorySpec>(&text).unwrap(),
            streamed
        );
        let bare: TrajectorySpec = serde_json::from_str(r#"{"kind":"streamed"}"#).unwrap();
        assert_eq!(bare, TrajectorySpec::Streamed(StreamedSpec::default()));
    }

    #[test]
    fn a_streamed_spec_has_no_closed_form() {
        let errors =
            Trajectory::new(TrajectorySpec::Streamed(StreamedSpec::default())).unwrap_err();
        assert_eq!(errors.len(), 1);
        assert_eq!(errors[0].field, "trajectory");
        assert!(
            errors[0].rule.contains("cannot be swept"),
            "{}",
            errors[0].rule
        );
    }
}
