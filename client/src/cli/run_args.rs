//! The command-line form of a run's trajectory and simulation options, shared by
//! `runs start` and `paper`, and its translation to the API's messages. Ranges are the
//! daemon's to check (it names the field); this layer only rejects what it cannot parse
//! or what is missing.

use ckcm_proto::v1 as pb;

use super::values::{Interpolation, TrajectoryKind};
use crate::failure::Failure;

/// The desired path of a run.
#[derive(clap::Args, Debug, Clone)]
pub struct TrajectoryArgs {
    /// Desired path.
    #[arg(long, value_enum, default_value_t = TrajectoryKind::Paper)]
    pub trajectory: TrajectoryKind,
    /// circle: centre X,Y, m.
    #[arg(
        long,
        value_name = "X,Y",
        allow_hyphen_values = true,
        default_value = "0.3683,-0.4183"
    )]
    pub center: String,
    /// circle: radius, m.
    #[arg(long, default_value_t = 0.05)]
    pub radius: f64,
    /// circle: angular velocity, rad/s (negative: clockwise, as (52)).
    #[arg(long, default_value_t = -std::f64::consts::PI, allow_negative_numbers = true)]
    pub angular_velocity: f64,
    /// circle: phase at t = 0, rad.
    #[arg(long, default_value_t = -std::f64::consts::FRAC_PI_2, allow_negative_numbers = true)]
    pub phase: f64,
    /// line, minimum-jerk: start point X,Y, m.
    #[arg(long, value_name = "X,Y", allow_hyphen_values = true)]
    pub from: Option<String>,
    /// line, minimum-jerk: end point X,Y, m.
    #[arg(long, value_name = "X,Y", allow_hyphen_values = true)]
    pub to: Option<String>,
    /// line, minimum-jerk: time to go from --from to --to, s (then hold).
    #[arg(long, default_value_t = 2.0)]
    pub move_duration: f64,
    /// waypoints: T:X,Y (s: m,m), repeated, the first at T = 0.
    #[arg(long = "waypoint", value_name = "T:X,Y", allow_hyphen_values = true)]
    pub waypoints: Vec<String>,
    /// streamed: playback delay behind the run's clock, s (default 0.02).
    #[arg(long = "lookahead-s", value_name = "S")]
    pub lookahead_s: Option<f64>,
    /// streamed: longest the buffer may run dry before SETPOINTS_STARVED, s (default 0.1).
    #[arg(long = "max-gap-s", value_name = "S")]
    pub max_gap_s: Option<f64>,
    /// streamed: how the points are joined.
    #[arg(long, value_enum, default_value_t = Interpolation::Cubic)]
    pub interpolation: Interpolation,
    /// streamed: where the end-effector starts at rest, X,Y m (default 0.3683,-0.4683).
    #[arg(long, value_name = "X,Y", allow_hyphen_values = true)]
    pub start: Option<String>,
    /// streamed: how long the run waits at --start for its first point, s (default 5).
    #[arg(long = "first-point-timeout-s", value_name = "S")]
    pub first_point_timeout_s: Option<f64>,
}

/// Options of a simulated rig for the run (all off by default).
#[derive(clap::Args, Debug, Clone, Default)]
pub struct SimulationArgs {
    /// True masses = nominal × this factor.
    #[arg(long)]
    pub mass_scale: Option<f64>,
    /// Step disturbance force per joint, N (F1,F2).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub step_force: Vec<f64>,
    /// When the step disturbance starts, s.
    #[arg(long, default_value_t = 0.0)]
    pub step_start: f64,
    /// Sine disturbance amplitude per joint, N (A1,A2).
    #[arg(long, value_delimiter = ',')]
    pub sine_amplitude: Vec<f64>,
    /// Sine disturbance frequency, Hz.
    #[arg(long, default_value_t = 0.0)]
    pub sine_frequency: f64,
    /// Sine disturbance phase, rad.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub sine_phase: f64,
    /// Seeded Gaussian force noise, standard deviation per joint, N.
    #[arg(long, value_delimiter = ',')]
    pub noise_std: Vec<f64>,
    /// Position sensor quantization step, m.
    #[arg(long, default_value_t = 0.0)]
    pub position_resolution: f64,
    /// Position sensor noise standard deviation, m.
    #[arg(long, default_value_t = 0.0)]
    pub position_noise: f64,
    /// Velocity sensor noise standard deviation, m/s.
    #[arg(long, default_value_t = 0.0)]
    pub velocity_noise: f64,
    /// Seed of every random source of the run.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// RK4 substeps per control period (default: the rig's).
    #[arg(long)]
    pub substeps: Option<u32>,
    /// Fault injection: the position sensor reads NaN from this run time on, s (the
    /// loop's non-finite rule then halts the run and latches the rig).
    #[arg(long)]
    pub sensor_failure_at: Option<f64>,
}

fn parse_point(text: &str, flag: &str) -> Result<pb::Point, Failure> {
    let bad = || Failure::Usage(format!("{flag}: expected X,Y in metres, got `{text}`"));
    let (x, y) = text.split_once(',').ok_or_else(bad)?;
    Ok(pb::Point {
        x_m: x.trim().parse().map_err(|_| bad())?,
        y_m: y.trim().parse().map_err(|_| bad())?,
    })
}

fn endpoints(a: &TrajectoryArgs) -> Result<(pb::Point, pb::Point), Failure> {
    let need = |v: &Option<String>, flag: &str| {
        v.as_deref()
            .ok_or_else(|| {
                Failure::Usage(format!(
                    "{flag}: required with --trajectory {}",
                    a.trajectory
                ))
            })
            .and_then(|t| parse_point(t, flag))
    };
    Ok((need(&a.from, "--from")?, need(&a.to, "--to")?))
}

impl TrajectoryArgs {
    /// The API's trajectory.
    pub fn to_proto(&self) -> Result<pb::Trajectory, Failure> {
        use pb::trajectory::{Circle, Kind, Line, MinimumJerk, Paper, Streamed, Waypoints};
        let streamed_only = [
            ("--lookahead-s", self.lookahead_s.is_some()),
            ("--max-gap-s", self.max_gap_s.is_some()),
            ("--start", self.start.is_some()),
            (
                "--first-point-timeout-s",
                self.first_point_timeout_s.is_some(),
            ),
        ];
        if self.trajectory != TrajectoryKind::Streamed
            && let Some((flag, _)) = streamed_only.iter().find(|(_, set)| *set)
        {
            return Err(Failure::Usage(format!(
                "{flag}: only with --trajectory streamed (got --trajectory {})",
                self.trajectory
            )));
        }
        let kind = match self.trajectory {
            TrajectoryKind::Paper => Kind::Paper(Paper {}),
            TrajectoryKind::Circle => Kind::Circle(Circle {
                center: Some(parse_point(&self.center, "--center")?),
                radius_m: self.radius,
                angular_velocity_rad_s: self.angular_velocity,
                phase_rad: self.phase,
            }),
            TrajectoryKind::Line => {
                let (start, end) = endpoints(self)?;
                Kind::Line(Line {
                    start: Some(start),
                    end: Some(end),
                    duration_s: self.move_duration,
                })
            }
            TrajectoryKind::MinimumJerk => {
                let (start, end) = endpoints(self)?;
                Kind::MinimumJerk(MinimumJerk {
                    start: Some(start),
                    end: Some(end),
                    duration_s: self.move_duration,
                })
            }
            TrajectoryKind::Waypoints => {
                if self.waypoints.is_empty() {
                    return Err(Failure::Usage(
                        "--waypoint: at least one T:X,Y is required with --trajectory waypoints"
                            .into(),
                    ));
                }
                let points = self
                    .waypoints
                    .iter()
                    .map(|w| {
                        let bad = || {
                            Failure::Usage(format!(
                                "--waypoint: expected T:X,Y (s: m,m), got `{w}`"
                            ))
                        };
                        let (t, p) = w.split_once(':').ok_or_else(bad)?;
                        Ok(pb::Waypoint {
                            time_s: t.trim().parse().map_err(|_| bad())?,
                            position: Some(parse_point(p, "--waypoint")?),
                        })
                    })
                    .collect::<Result<Vec<_>, Failure>>()?;
                Kind::Waypoints(Waypoints { points })
            }
            TrajectoryKind::Streamed => Kind::Streamed(Streamed {
                // 0 asks the daemon's default.
                lookahead_s: self.lookahead_s.unwrap_or(0.0),
                max_gap_s: self.max_gap_s.unwrap_or(0.0),
                interpolation: self.interpolation.to_proto().into(),
                start: self
                    .start
                    .as_deref()
                    .map(|t| parse_point(t, "--start"))
                    .transpose()?,
                first_point_timeout_s: self.first_point_timeout_s,
            }),
        };
        Ok(pb::Trajectory { kind: Some(kind) })
    }
}

impl SimulationArgs {
    /// The API's simulation options.
    pub fn to_proto(&self) -> Result<pb::SimulationOptions, Failure> {
        let substeps = match self.substeps {
            Some(0) => return Err(Failure::Usage("--substeps: must be at least 1".into())),
            Some(n) => n,
            None => 0,
        };
        Ok(pb::SimulationOptions {
            mass_scale: self.mass_scale.unwrap_or(0.0),
            step_force_n: self.step_force.clone(),
            step_start_s: self.step_start,
            sine_amplitude_n: self.sine_amplitude.clone(),
            sine_frequency_hz: self.sine_frequency,
            sine_phase_rad: self.sine_phase,
            noise_std_n: self.noise_std.clone(),
            position_resolution_m: self.position_resolution,
            position_noise_std_m: self.position_noise,
            velocity_noise_std_m_s: self.velocity_noise,
            seed: self.seed,
            substeps,
            sensor_failure_at_s: self.sensor_failure_at,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Probe {
        #[command(flatten)]
        trajectory: TrajectoryArgs,
        #[command(flatten)]
        simulation: SimulationArgs,
    }

    fn probe(args: &[&str]) -> Probe {
        Probe::try_parse_from(std::iter::once("probe").chain(args.iter().copied())).expect("parses")
    }

    fn usage(r: Result<impl std::fmt::Debug, Failure>) -> String {
        match r {
            Err(Failure::Usage(m)) => m,
            other => panic!("expected a usage error, got {:?}", other.map(|_| ())),
        }
    }

    #[test]
    fn every_kind_translates() {
        use pb::trajectory::Kind;
        let p = probe(&[]);
        assert!(matches!(
            p.trajectory.to_proto().unwrap().kind,
            Some(Kind::Paper(_))
        ));
        let p = probe(&["--trajectory", "circle", "--radius", "0.04"]);
        let Some(Kind::Circle(c)) = p.trajectory.to_proto().unwrap().kind else {
            panic!("not a circle")
        };
        assert_eq!(c.radius_m, 0.04);
        assert_eq!(c.center.unwrap().y_m, -0.4183);
        let p = probe(&[
            "--trajectory",
            "minimum-jerk",
            "--from",
            "0.35,-0.45",
            "--to",
            "0.40,-0.40",
            "--move-duration",
            "1.5",
        ]);
        let Some(Kind::MinimumJerk(m)) = p.trajectory.to_proto().unwrap().kind else {
            panic!("not minimum-jerk")
        };
        assert_eq!((m.end.unwrap().x_m, m.duration_s), (0.40, 1.5));
        let p = probe(&[
            "--trajectory",
            "waypoints",
            "--waypoint",
            "0:0.35,-0.45",
            "--waypoint",
            "1.5:0.4,-0.4",
        ]);
        let Some(Kind::Waypoints(w)) = p.trajectory.to_proto().unwrap().kind else {
            panic!("not waypoints")
        };
        assert_eq!(w.points.len(), 2);
        assert_eq!(w.points[1].time_s, 1.5);
    }

    #[test]
    fn missing_or_malformed_parts_are_usage_errors_naming_the_flag() {
        let m = usage(
            probe(&["--trajectory", "line", "--to", "0.4,-0.4"])
                .trajectory
                .to_proto(),
        );
        assert!(m.starts_with("--from: required"), "{m}");
        let m = usage(
            probe(&["--trajectory", "line", "--from", "0.4", "--to", "0.4,-0.4"])
                .trajectory
                .to_proto(),
        );
        assert!(m.starts_with("--from: expected X,Y"), "{m}");
        let m = usage(probe(&["--trajectory", "waypoints"]).trajectory.to_proto());
        assert!(m.starts_with("--waypoint: at least one"), "{m}");
        // An unknown kind does not even parse (clap's usage error, exit 2).
        let e = Probe::try_parse_from(["probe", "--trajectory", "spiral"])
            .err()
            .expect("spiral is no trajectory");
        assert_eq!(e.kind(), clap::error::ErrorKind::InvalidValue);
        let m = usage(probe(&["--substeps", "0"]).simulation.to_proto());
        assert!(m.starts_with("--substeps"), "{m}");
    }

    #[test]
    fn simulation_options_pass_through() {
        let s = probe(&[
            "--mass-scale",
            "1.2",
            "--step-force",
            "-3,4",
            "--noise-std",
            "0.1,0.1",
            "--seed",
            "7",
            "--substeps",
            "4",
        ])
        .simulation
        .to_proto()
        .unwrap();
        assert_eq!(s.mass_scale, 1.2);
        assert_eq!(s.step_force_n, [-3.0, 4.0]);
        assert_eq!(s.noise_std_n, [0.1, 0.1]);
        assert_eq!((s.seed, s.substeps), (7, 4));
        assert_eq!(
            probe(&[]).simulation.to_proto().unwrap(),
            Default::default()
        );
    }
}
