//! Trajectories: the proto's oneof of paths to the plant-sim specification, validated
//! by plant-sim (finite values, positive durations, increasing waypoint times; the
//! workspace is the daemon's check), with errors renamed to the request's fields.

use ckcm_plant_sim::trajectory::Waypoint;
use ckcm_plant_sim::{Interpolation, StreamedSpec, Trajectory, TrajectorySpec};
use ckcm_proto::v1 as pb;
use pb::trajectory::Kind;

use super::{AtField, FieldErrors, FromProto, required};

/// A point; absent is refused.
impl FromProto<Option<pb::Point>> for [f64; 2] {
    fn from_proto(p: Option<pb::Point>) -> Result<Self, FieldErrors> {
        let pb::Point { x_m, y_m } = required(p)?;
        Ok([x_m, y_m])
    }
}

/// The Trajectory field of a plant-sim trajectory field: `trajectory.center_m[0]` of a
/// circle is `circle.center.x_m`, `trajectory.points[2].time_s` is
/// `waypoints.points[2].time_s`.
fn trajectory_field(kind: &str, field: &str) -> String {
    let rest = field.strip_prefix("trajectory.").unwrap_or(field);
    let rest = rest.replace("_m[0]", ".x_m").replace("_m[1]", ".y_m");
    format!("{kind}.{rest}")
}

fn waypoints(points: Vec<pb::Waypoint>) -> Result<Vec<Waypoint>, FieldErrors> {
    points
        .into_iter()
        .enumerate()
        .map(|(i, pb::Waypoint { time_s, position })| {
            Ok(Waypoint {
                time_s,
                position_m: <[f64; 2]>::from_proto(position)
                    .at(&format!("waypoints.points[{i}].position"))?,
            })
        })
        .collect()
}

/// A streamed trajectory's settings; 0 (or absent) asks each one's default.
fn streamed_spec(s: pb::trajectory::Streamed) -> Result<TrajectorySpec, FieldErrors> {
    use pb::trajectory::Interpolation as P;
    let pb::trajectory::Streamed {
        lookahead_s,
        max_gap_s,
        interpolation,
        start,
        first_point_timeout_s,
    } = s;
    let defaults = StreamedSpec::default();
    let or_default = |v: f64, d: f64| if v == 0.0 { d } else { v };
    let interpolation = match P::try_from(interpolation) {
        Ok(P::Unspecified | P::Cubic) => Interpolation::Cubic,
        Ok(P::Linear) => Interpolation::Linear,
        Err(_) => {
            return Err(FieldErrors::new(
                "streamed.interpolation",
                format!("unknown value {interpolation}; expected CUBIC (1) or LINEAR (2)"),
            ));
        }
    };
    let start_m = match start {
        Some(p) => <[f64; 2]>::from_proto(Some(p)).at("streamed.start")?,
        None => defaults.start_m,
    };
    Ok(TrajectorySpec::Streamed(StreamedSpec {
        lookahead_s: or_default(lookahead_s, defaults.lookahead_s),
        max_gap_s: or_default(max_gap_s, defaults.max_gap_s),
        first_point_timeout_s: first_point_timeout_s.unwrap_or(defaults.first_point_timeout_s),
        interpolation,
        start_m,
    }))
}

/// A path, validated.
impl FromProto<pb::Trajectory> for TrajectorySpec {
    fn from_proto(t: pb::Trajectory) -> Result<Self, FieldErrors> {
        let pb::Trajectory { kind } = t;
        let kind = kind.ok_or_else(|| {
            FieldErrors::new(
                "",
                "one of paper, circle, line, minimum_jerk, waypoints or streamed is required",
            )
        })?;
        let point = <[f64; 2]>::from_proto;
        let (name, spec) = match kind {
            Kind::Paper(pb::trajectory::Paper {}) => ("paper", TrajectorySpec::Paper),
            Kind::Circle(pb::trajectory::Circle {
                center,
                radius_m,
                angular_velocity_rad_s,
                phase_rad,
            }) => (
                "circle",
                TrajectorySpec::Circle {
                    center_m: point(center).at("circle.center")?,
                    radius_m,
                    angular_velocity_rad_s,
                    phase_rad,
                },
            ),
            Kind::Line(pb::trajectory::Line {
                start,
                end,
                duration_s,
            }) => (
                "line",
                TrajectorySpec::Line {
                    start_m: point(start).at("line.start")?,
                    end_m: point(end).at("line.end")?,
                    duration_s,
                },
            ),
            Kind::MinimumJerk(pb::trajectory::MinimumJerk {
                start,
                end,
                duration_s,
            }) => (
                "minimum_jerk",
                TrajectorySpec::MinimumJerk {
                    start_m: point(start).at("minimum_jerk.start")?,
                    end_m: point(end).at("minimum_jerk.end")?,
                    duration_s,
                },
            ),
            Kind::Waypoints(pb::trajectory::Waypoints { points }) => (
                "waypoints",
                TrajectorySpec::Waypoints {
                    points: waypoints(points)?,
                },
            ),
            // No closed form to check here: its ranges depend on the control period
            // (checked when the engine is built), its points on the gate.
            Kind::Streamed(streamed) => return streamed_spec(streamed),
        };
        if let Err(errors) = Trajectory::new(spec.clone()) {
            FieldErrors::all(
                errors
                    .into_iter()
                    .map(|e| (trajectory_field(name, &e.field), e.rule)),
            )?;
        }
        Ok(spec)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trajectory_errors_name_request_fields() {
        let p = |x_m: f64, y_m: f64| Some(pb::Point { x_m, y_m });
        let check = |kind: Kind, expected: &[&str]| {
            let t = pb::Trajectory { kind: Some(kind) };
            let m = TrajectorySpec::from_proto(t)
                .at("trajectory")
                .unwrap_err()
                .to_string();
            let fields: Vec<_> = m
                .split("; ")
                .map(|part| part.split_once(": ").unwrap().0)
                .collect();
            assert_eq!(fields, expected, "{m}");
        };
        check(
            Kind::Circle(pb::trajectory::Circle {
                center: p(f64::NAN, -0.4),
                radius_m: -1.0,
                angular_velocity_rad_s: f64::INFINITY,
                phase_rad: 0.0,
            }),
            &[
                "trajectory.circle.center.x_m",
                "trajectory.circle.radius_m",
                "trajectory.circle.angular_velocity_rad_s",
            ],
        );
        check(
            Kind::MinimumJerk(pb::trajectory::MinimumJerk {
                start: p(0.3, -0.4),
                end: p(0.3, f64::NEG_INFINITY),
                duration_s: 0.0,
            }),
            &[
                "trajectory.minimum_jerk.end.y_m",
                "trajectory.minimum_jerk.duration_s",
            ],
        );
        let w = |time_s: f64, y: f64| pb::Waypoint {
            time_s,
            position: p(0.3, y),
        };
        check(
            Kind::Waypoints(pb::trajectory::Waypoints {
                points: vec![w(0.0, -0.4), w(1.0, f64::NAN), w(1.0, -0.4)],
            }),
            &[
                "trajectory.waypoints.points[1].position.y_m",
                "trajectory.waypoints.points[2].time_s",
            ],
        );
        check(
            Kind::Waypoints(pb::trajectory::Waypoints {
                points: vec![w(0.0, -0.4)],
            }),
            &["trajectory.waypoints.points"],
        );
        check(
            Kind::Line(pb::trajectory::Line {
                start: None,
                end: p(0.3, -0.4),
                duration_s: 1.0,
            }),
            &["trajectory.line.start"],
        );
        let none = TrajectorySpec::from_proto(pb::Trajectory::default()).at("trajectory");
        assert_eq!(
            none.unwrap_err().to_string(),
            "trajectory: one of paper, circle, line, minimum_jerk, waypoints or streamed is required"
        );
    }
}
