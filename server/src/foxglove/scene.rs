//! The scene the live view draws of a rig: the CKCM itself as `foxglove.SceneUpdate`
//! entities, from one sample's measured leg lengths through the plant's own forward
//! kinematics (`ckcm_plant_sim::Kinematics::forward`, the y < 0 branch the engine uses
//! for `x`) and its geometry (pivot distance d, each leg's fixed part l_s): the base
//! between the pivots, both legs (each leg's fixed part from its pivot, then its moving
//! part to the end effector), the end effector, its desired point and the desired path.
//!
//! The paper's plane (x to the right, y up, the end effector below the base at y < 0)
//! is the scene's x–z plane, so the 3D panel shows the robot hanging under its base with
//! z up. Every entity is in the frame [`FRAME_ID`] and replaces the one of the same id.

use ckcm_engine::Sample;
use ckcm_plant_sim::{Kinematics, SimConfig, Trajectory, TrajectorySpec, Vec2};
use foxglove::messages::line_primitive::Type as LineType;
use foxglove::messages::{
    Color, KeyValuePair, LinePrimitive, Point3, Pose, Quaternion, SceneEntity, SceneUpdate,
    SpherePrimitive, Timestamp, Vector3,
};

/// The frame of every entity: the base, its first pivot at the origin.
pub const FRAME_ID: &str = "ckcm_base";

/// Entity ids, one per part.
pub mod entity {
    /// The base beam and its two pivots.
    pub const BASE: &str = "base";
    /// Leg 1 (from the pivot at the origin): fixed part, then moving part.
    pub const LEG_1: &str = "leg_1";
    /// Leg 2 (from the pivot at (d, 0)).
    pub const LEG_2: &str = "leg_2";
    /// The measured end effector.
    pub const END_EFFECTOR: &str = "end_effector";
    /// The desired end-effector point of the same tick.
    pub const DESIRED: &str = "desired_point";
    /// The desired path of the whole run.
    pub const PATH: &str = "desired_path";
}

/// Most points of the drawn path (a 1 h run at 25 points a second would be 90,000).
pub const MAX_PATH_POINTS: usize = 512;

/// Path points per second of run time, before [`MAX_PATH_POINTS`] caps them.
const PATH_POINTS_PER_S: f64 = 25.0;

/// The plant geometry a scene is drawn with.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CkcmGeometry {
    /// Pivot distance and leg limits, as the plant computes with them.
    pub kinematics: Kinematics,
    /// Length of each leg's fixed part l_s, m.
    pub fixed_length_m: f64,
}

/// Where the parts of the CKCM are at one configuration, in the paper's plane, m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CkcmPose {
    /// The pivots a₁ = (0, 0) and a₂ = (d, 0).
    pub pivots: [Vec2; 2],
    /// Where each leg's fixed part ends (l_s from its pivot along the leg; the whole leg
    /// if it is shorter).
    pub fixed_ends: [Vec2; 2],
    /// The end effector, where both legs meet.
    pub end_effector: Vec2,
}

impl CkcmGeometry {
    /// The geometry of a run's plant (its manifest's `plant`).
    pub fn of_plant(plant: &SimConfig) -> Self {
        CkcmGeometry {
            kinematics: Kinematics::new(plant.model.d_m, plant.legs),
            fixed_length_m: plant.model.ls_m,
        }
    }

    /// The pose at leg lengths `q`; `None` where the legs do not close a triangle with
    /// the base (the forward kinematics has no real root) or are not finite.
    pub fn pose(&self, q: &Vec2) -> Option<CkcmPose> {
        let end_effector = self.kinematics.forward(q)?;
        let pivots = [Vec2::new(0.0, 0.0), Vec2::new(self.kinematics.d_m, 0.0)];
        let fixed_end = |pivot: Vec2| {
            let leg = end_effector - pivot;
            let length = leg.norm();
            if length > 0.0 {
                pivot + leg * (self.fixed_length_m.min(length) / length)
            } else {
                pivot
            }
        };
        Some(CkcmPose {
            pivots,
            fixed_ends: [fixed_end(pivots[0]), fixed_end(pivots[1])],
            end_effector,
        })
    }
}

/// The desired end-effector path of a run of `duration_s` on `trajectory`, sampled
/// evenly from t = 0 to the end (at most [`MAX_PATH_POINTS`]); empty for a trajectory
/// the plant would refuse (the run could not have started).
pub fn desired_path(trajectory: &TrajectorySpec, duration_s: f64) -> Vec<Vec2> {
    let Ok(trajectory) = Trajectory::new(trajectory.clone()) else {
        return Vec::new();
    };
    let wanted = (duration_s * PATH_POINTS_PER_S).ceil();
    let points = if wanted.is_finite() {
        (wanted as usize).clamp(2, MAX_PATH_POINTS)
    } else {
        2
    };
    let duration_s = if duration_s.is_finite() {
        duration_s.max(0.0)
    } else {
        0.0
    };
    (0..points)
        .map(|i| {
            trajectory
                .cartesian(duration_s * i as f64 / (points - 1) as f64)
                .p
        })
        .collect()
}

/// The plane point `p` in the scene (the plane's y is the scene's z).
fn point(p: Vec2) -> Point3 {
    Point3 {
        x: p.x,
        y: 0.0,
        z: p.y,
    }
}

fn identity() -> Option<Pose> {
    Some(Pose {
        position: Some(Vector3 {
            x: 0.0,
            y: 0.0,
            z: 0.0,
        }),
        orientation: Some(Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }),
    })
}

fn color(r: f64, g: f64, b: f64, a: f64) -> Option<Color> {
    Some(Color { r, g, b, a })
}

/// Line segments through `points` (pairs: 0–1, 2–3, …), `thickness_m` wide.
fn segments(points: &[Vec2], thickness_m: f64, rgba: Option<Color>) -> LinePrimitive {
    LinePrimitive {
        r#type: LineType::LineList as i32,
        pose: identity(),
        thickness: thickness_m,
        scale_invariant: false,
        points: points.iter().copied().map(point).collect(),
        color: rgba,
        colors: Vec::new(),
        indices: Vec::new(),
    }
}

fn sphere(at: Vec2, diameter_m: f64, rgba: Option<Color>) -> SpherePrimitive {
    SpherePrimitive {
        pose: Some(Pose {
            position: Some(Vector3 {
                x: at.x,
                y: 0.0,
                z: at.y,
            }),
            ..identity().expect("set")
        }),
        size: Some(Vector3 {
            x: diameter_m,
            y: diameter_m,
            z: diameter_m,
        }),
        color: rgba,
    }
}

/// The Foxglove timestamp of `ns` since the Unix epoch (saturating past 2106).
pub fn timestamp(ns: u64) -> Timestamp {
    let sec = u32::try_from(ns / 1_000_000_000).unwrap_or(u32::MAX);
    Timestamp::new(sec, (ns % 1_000_000_000) as u32)
}

fn entity(id: &str, stamp: Timestamp) -> SceneEntity {
    SceneEntity {
        timestamp: Some(stamp),
        frame_id: FRAME_ID.to_owned(),
        id: id.to_owned(),
        // Zero: the entity stays until the next update of the same id replaces it.
        lifetime: None,
        frame_locked: true,
        ..SceneEntity::default()
    }
}

/// Builds the scene updates of one run.
#[derive(Clone, Debug)]
pub struct SceneBuilder {
    geometry: CkcmGeometry,
    path: Vec<Vec2>,
}

impl SceneBuilder {
    /// The scene of a run on `geometry` whose desired path is `path`.
    pub fn new(geometry: CkcmGeometry, path: Vec<Vec2>) -> Self {
        SceneBuilder { geometry, path }
    }

    /// The geometry it draws with.
    pub fn geometry(&self) -> &CkcmGeometry {
        &self.geometry
    }

    /// The CKCM at `sample` (its measured q through the forward kinematics, its desired
    /// point x_d), stamped `log_time_ns`; with the desired path when `with_path` (the
    /// path does not move, so it is sent now and then, not every time). Where the legs
    /// do not meet, the legs are left out and the end effector is the sample's `x`.
    pub fn update(&self, sample: &Sample<2>, log_time_ns: u64, with_path: bool) -> SceneUpdate {
        let stamp = timestamp(log_time_ns);
        let q = Vec2::new(sample.q[0], sample.q[1]);
        let pose = self.geometry.pose(&q);
        let d = self.geometry.kinematics.d_m;
        let pivots = [Vec2::new(0.0, 0.0), Vec2::new(d, 0.0)];
        let mut entities = Vec::with_capacity(6);

        let mut base = entity(entity::BASE, stamp);
        base.lines
            .push(segments(&pivots, 0.02, color(0.55, 0.55, 0.6, 1.0)));
        base.spheres = pivots
            .iter()
            .map(|&p| sphere(p, 0.035, color(0.3, 0.3, 0.35, 1.0)))
            .collect();
        entities.push(base);

        let end_effector = pose.map_or(Vec2::new(sample.x[0], sample.x[1]), |p| p.end_effector);
        for (i, id) in [entity::LEG_1, entity::LEG_2].into_iter().enumerate() {
            let mut leg = entity(id, stamp);
            leg.metadata.push(KeyValuePair {
                key: "q_m".into(),
                value: format!("{}", sample.q[i]),
            });
            if let Some(pose) = &pose {
                // The fixed part (the cylinder, l_s), then the moving part (the rod).
                leg.lines.push(segments(
                    &[pose.pivots[i], pose.fixed_ends[i]],
                    0.03,
                    color(0.2, 0.45, 0.8, 1.0),
                ));
                leg.lines.push(segments(
                    &[pose.fixed_ends[i], pose.end_effector],
                    0.012,
                    color(0.75, 0.8, 0.9, 1.0),
                ));
            }
            entities.push(leg);
        }

        let mut ee = entity(entity::END_EFFECTOR, stamp);
        ee.spheres
            .push(sphere(end_effector, 0.025, color(0.95, 0.45, 0.1, 1.0)));
        entities.push(ee);

        let mut desired = entity(entity::DESIRED, stamp);
        desired.spheres.push(sphere(
            Vec2::new(sample.x_d[0], sample.x_d[1]),
            0.018,
            color(0.2, 0.8, 0.3, 0.8),
        ));
        entities.push(desired);

        if with_path && self.path.len() >= 2 {
            let mut path = entity(entity::PATH, stamp);
            path.lines.push(LinePrimitive {
                r#type: LineType::LineStrip as i32,
                ..segments(&self.path, 0.004, color(0.2, 0.8, 0.3, 0.6))
            });
            entities.push(path);
        }
        SceneUpdate {
            deletions: Vec::new(),
            entities,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ckcm_control::Vector;

    fn paper_geometry() -> CkcmGeometry {
        CkcmGeometry::of_plant(&SimConfig::default())
    }

    fn sample_at(q: Vec2, x_d: Vec2) -> Sample<2> {
        Sample {
            tick: 0,
            t_s: 0.0,
            q_d: Vector::<2>::zeros(),
            q: Vector::<2>::new(q.x, q.y),
            e: Vector::<2>::zeros(),
            e_s: Vector::<2>::zeros(),
            e_c: Vector::<2>::zeros(),
            s: None,
            force: Vector::<2>::zeros(),
            h_hat: None,
            estimation_error: None,
            x: Vector::<2>::new(f64::NAN, f64::NAN),
            x_d: Vector::<2>::new(x_d.x, x_d.y),
            link: None,
            setpoints: None,
        }
    }

    #[test]
    fn the_pose_of_equal_legs_is_symmetric_under_the_middle_of_the_base() {
        let g = paper_geometry();
        assert_eq!((g.kinematics.d_m, g.fixed_length_m), (0.74, 0.26));
        // q1 = q2 = 0.5 m: x = d/2, y = −√(0.25 − 0.37²) = −0.336303 m.
        let pose = g.pose(&Vec2::new(0.5, 0.5)).unwrap();
        let y = -(0.25f64 - 0.37 * 0.37).sqrt();
        assert!((pose.end_effector - Vec2::new(0.37, y)).norm() < 1e-12);
        assert!((y - -0.336303).abs() < 1e-6);
        assert_eq!(pose.pivots, [Vec2::new(0.0, 0.0), Vec2::new(0.74, 0.0)]);
        // Each fixed part is l_s = 0.26 m along its leg: 0.52 of the way to the end effector.
        let f = 0.26 / 0.5;
        assert!((pose.fixed_ends[0] - Vec2::new(0.37 * f, y * f)).norm() < 1e-12);
        assert!((pose.fixed_ends[1] - Vec2::new(0.74 - 0.37 * f, y * f)).norm() < 1e-12);
        for i in 0..2 {
            assert!(((pose.fixed_ends[i] - pose.pivots[i]).norm() - 0.26).abs() < 1e-12);
            assert!(((pose.end_effector - pose.pivots[i]).norm() - 0.5).abs() < 1e-12);
        }
    }

    #[test]
    fn the_pose_inverts_the_plants_inverse_kinematics_at_the_paper_start_point() {
        let g = paper_geometry();
        // The paper's path starts at (0.3683, −0.4683) (its (52) at t = 0).
        let p = Vec2::new(0.3683, -0.4683);
        let q = g.kinematics.inverse(&p);
        let pose = g.pose(&q).unwrap();
        assert!(
            (pose.end_effector - p).norm() < 1e-9,
            "{:?}",
            pose.end_effector
        );
        // Unequal legs: q1 = 0.6, q2 = 0.45 (a triangle with d = 0.74).
        let pose = g.pose(&Vec2::new(0.6, 0.45)).unwrap();
        let x = (0.36 - 0.2025 + 0.74 * 0.74) / (2.0 * 0.74);
        assert!((pose.end_effector.x - x).abs() < 1e-12);
        assert!((pose.end_effector.norm() - 0.6).abs() < 1e-12);
        assert!(pose.end_effector.y < 0.0);
    }

    #[test]
    fn legs_that_do_not_meet_have_no_pose_and_the_scene_falls_back_to_the_samples_x() {
        let g = paper_geometry();
        assert_eq!(g.pose(&Vec2::new(0.1, 0.1)), None);
        assert_eq!(g.pose(&Vec2::new(f64::NAN, 0.5)), None);
        let mut s = sample_at(Vec2::new(0.1, 0.1), Vec2::new(0.37, -0.4));
        s.x = Vector::<2>::new(0.3, -0.2);
        let scene = SceneBuilder::new(g, Vec::new()).update(&s, 0, false);
        let leg = scene
            .entities
            .iter()
            .find(|e| e.id == entity::LEG_1)
            .unwrap();
        assert!(leg.lines.is_empty());
        let ee = scene
            .entities
            .iter()
            .find(|e| e.id == entity::END_EFFECTOR)
            .unwrap();
        let at = ee.spheres[0].pose.unwrap().position.unwrap();
        assert_eq!((at.x, at.y, at.z), (0.3, 0.0, -0.2));
    }

    #[test]
    fn a_scene_draws_base_legs_end_effector_and_desired_point_in_the_x_z_plane() {
        let g = paper_geometry();
        let path = desired_path(&TrajectorySpec::Paper, 20.0);
        let builder = SceneBuilder::new(g, path);
        let s = sample_at(Vec2::new(0.5, 0.5), Vec2::new(0.3683, -0.4683));
        let ns = 1_700_000_000_123_456_789;
        let scene = builder.update(&s, ns, true);
        let ids: Vec<&str> = scene.entities.iter().map(|e| e.id.as_str()).collect();
        assert_eq!(
            ids,
            [
                entity::BASE,
                entity::LEG_1,
                entity::LEG_2,
                entity::END_EFFECTOR,
                entity::DESIRED,
                entity::PATH
            ]
        );
        for e in &scene.entities {
            assert_eq!(e.frame_id, FRAME_ID);
            assert_eq!(
                e.timestamp,
                Some(Timestamp::new(1_700_000_000, 123_456_789))
            );
        }
        // Leg 2: fixed part from (0.74, 0, 0), moving part to the end effector.
        let leg2 = &scene.entities[2];
        assert_eq!(leg2.lines.len(), 2);
        let fixed = &leg2.lines[0].points;
        assert_eq!((fixed[0].x, fixed[0].y, fixed[0].z), (0.74, 0.0, 0.0));
        let moving = &leg2.lines[1].points;
        let y = -(0.25f64 - 0.37 * 0.37).sqrt();
        assert!((moving[1].x - 0.37).abs() < 1e-12 && (moving[1].z - y).abs() < 1e-12);
        assert_eq!(moving[1].y, 0.0);
        assert_eq!(leg2.metadata[0].value, "0.5");
        let desired = scene.entities[4].spheres[0].pose.unwrap().position.unwrap();
        assert_eq!((desired.x, desired.z), (0.3683, -0.4683));
        // Without the path, five entities.
        assert_eq!(builder.update(&s, ns, false).entities.len(), 5);
    }

    #[test]
    fn the_desired_path_follows_the_trajectory_and_is_capped() {
        // (52) at t = 0: (0.3683, −0.4683); at t = 20 s: the same point (both periods divide 20 s).
        let path = desired_path(&TrajectorySpec::Paper, 20.0);
        assert_eq!(path.len(), 500);
        assert!((path[0] - Vec2::new(0.3683, -0.4683)).norm() < 1e-12);
        assert!((path[499] - path[0]).norm() < 1e-9);
        // Every point on the path is within the paper's 5 cm of its centre in x and y.
        assert!(
            path.iter()
                .all(|p| (p.x - 0.3683).abs() <= 0.05 + 1e-12
                    && (p.y + 0.4183).abs() <= 0.05 + 1e-12)
        );
        assert_eq!(
            desired_path(&TrajectorySpec::Paper, 3600.0).len(),
            MAX_PATH_POINTS
        );
        assert_eq!(desired_path(&TrajectorySpec::Paper, 0.01).len(), 2);
    }

    #[test]
    fn a_scene_is_small_and_the_longest_path_bounds_the_largest() {
        use prost::Message as _;
        let g = paper_geometry();
        let s = sample_at(Vec2::new(0.5, 0.5), Vec2::new(0.3683, -0.4683));
        let longest = SceneBuilder::new(g, desired_path(&TrajectorySpec::Paper, 3600.0));
        let (plain, with_path) = (
            longest.update(&s, 1, false).encoded_len(),
            longest.update(&s, 1, true).encoded_len(),
        );
        // A Syn-TDE-NFTSMC sample with every optional signal: the largest there is.
        let mut full = s;
        full.s = Some(full.q);
        full.h_hat = Some(full.q);
        full.estimation_error = Some(full.q);
        full.tick = 3_600_000;
        let sample = crate::recorder::sample_to_proto(&full).encoded_len();
        eprintln!(
            "bytes: scene {plain} without the path, {with_path} with {MAX_PATH_POINTS} points; sample {sample}"
        );
        assert!(plain < 2_000, "{plain}");
        assert!(with_path < plain + MAX_PATH_POINTS * 32, "{with_path}");
        assert!(sample < 300, "{sample}");
    }
}
