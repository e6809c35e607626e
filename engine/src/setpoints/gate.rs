//! The checks a streamed point passes before it may enter the buffer (API side, never
//! in the loop): finite values, strictly increasing time not already played, the rig's
//! workspace box, reachability (the mechanism's workspace and the rig's leg travel),
//! the Jacobian's condition number, and the legs' speed and acceleration limits — from
//! the point's own velocity and acceleration where it gives them, else from finite
//! differences to the last accepted point. A refused point changes nothing.
//!
//! The bounds come from the rig: `SafetyLimits` (`[rigs.ID] legs.min_m`/`legs.max_m`,
//! `limits.workspace_m`, `limits.velocity_max_m_s`, `limits.condition_number_max`,
//! `limits.acceleration_max_m_s2`) and the plant model's `Kinematics` (base width and
//! leg limits).

use ckcm_plant_sim::{CartesianState, Kinematics, StreamedSpec, Vec2, WorkspaceRule};

use super::{PlaybackClock, Setpoint};
use crate::SafetyLimits;

/// Which rule a refused point broke.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SetpointRule {
    /// A value is NaN or infinite.
    NonFinite,
    /// Its time is not after the last accepted point's (the start point is at 0 s).
    TimeNotIncreasing,
    /// Its time is not after the next tick's playback time (the last tick's plus one
    /// period): it would be behind the playback before it could be used.
    Late,
    /// Outside the rig's workspace box (`limits.workspace_m`).
    Workspace,
    /// Not reachable by the mechanism (no inverse kinematics within its workspace).
    Unreachable(WorkspaceRule),
    /// A leg length outside the rig's [legs.min_m, legs.max_m].
    LegLength,
    /// Too close to a singularity (`limits.condition_number_max`).
    Singularity,
    /// A leg's speed above `limits.velocity_max_m_s`.
    JointSpeed,
    /// A leg's acceleration above `limits.acceleration_max_m_s2`.
    JointAcceleration,
}

impl SetpointRule {
    /// The rule in words, with the configuration key of its bound.
    pub fn describe(self) -> &'static str {
        match self {
            SetpointRule::NonFinite => "must be finite",
            SetpointRule::TimeNotIncreasing => {
                "setpoint times must strictly increase (the start point is at 0 s)"
            }
            SetpointRule::Late => {
                "late: its time is not after the next tick's playback time (t − lookahead_s)"
            }
            SetpointRule::Workspace => "outside the rig's workspace box (limits.workspace_m)",
            SetpointRule::Unreachable(rule) => rule.describe(),
            SetpointRule::LegLength => "leg length outside [legs.min_m, legs.max_m]",
            SetpointRule::Singularity => {
                "Jacobian condition number above limits.condition_number_max"
            }
            SetpointRule::JointSpeed => "leg speed |q̇| above limits.velocity_max_m_s",
            SetpointRule::JointAcceleration => {
                "leg acceleration |q̈| above limits.acceleration_max_m_s2"
            }
        }
    }
}

/// Why a point was refused: the field (relative to the point: `t_s`, `position_m[1]`,
/// `velocity_m_s`, …), the rule, the value and the bound it broke.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{field}: {} (value {value}, bound {bound})", rule.describe())]
pub struct SetpointRefusal {
    /// The point's field.
    pub field: String,
    /// The rule.
    pub rule: SetpointRule,
    /// The offending value.
    pub value: f64,
    /// The bound it crossed.
    pub bound: f64,
}

impl SetpointRefusal {
    /// As a field error of the point at `path` (`points[3]`: `points[3].position_m`).
    pub fn at(&self, path: &str) -> ckcm_control::FieldError {
        ckcm_control::FieldError::new(
            format!("{path}.{}", self.field),
            format!(
                "{} (value {}, bound {})",
                self.rule.describe(),
                self.value,
                self.bound
            ),
        )
    }
}

/// The state the gate compares the next point with: the last accepted point.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Last {
    t_s: f64,
    q: Vec2,
    q_dot: Vec2,
}

/// A point that passed [`SetpointGate::check_at`]: committing it moves the gate on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GatePass {
    last: Last,
}

/// Checks a run's streamed points in order (one gate per run, on the API side).
#[derive(Clone, Debug)]
pub struct SetpointGate {
    period_s: f64,
    limits: SafetyLimits,
    kinematics: Kinematics,
    clock: Option<PlaybackClock>,
    last: Last,
    accepted: u64,
}

impl SetpointGate {
    /// A gate for a run of `spec` on a rig with these `limits` and `kinematics`; the
    /// first point is compared with the start point (`spec.start_m` at rest at 0 s).
    /// `period_s` is the run's control period: a point enters the buffer at the next
    /// tick at the earliest, whose playback time is one period after the last one.
    pub fn new(
        spec: &StreamedSpec,
        limits: SafetyLimits,
        kinematics: Kinematics,
        period_s: f64,
    ) -> Self {
        let start = Vec2::from(spec.start_m);
        SetpointGate {
            period_s,
            limits,
            kinematics,
            clock: None,
            last: Last {
                t_s: 0.0,
                q: kinematics.inverse(&start),
                q_dot: Vec2::zeros(),
            },
            accepted: 0,
        }
    }

    /// This gate, refusing points already behind the playback time `clock` reads.
    pub fn with_clock(mut self, clock: PlaybackClock) -> Self {
        self.clock = Some(clock);
        self
    }

    /// Points accepted so far.
    pub fn accepted(&self) -> u64 {
        self.accepted
    }

    /// Checks `point` and, if it passes, accepts it (the gate's clock, if any, gives
    /// the playback time).
    pub fn check(&mut self, point: &Setpoint) -> Result<(), SetpointRefusal> {
        let playback = self
            .clock
            .as_ref()
            .map_or(f64::NEG_INFINITY, PlaybackClock::playback_s);
        let pass = self.check_at(point, playback)?;
        self.commit(pass);
        Ok(())
    }

    /// Moves the gate on to a point that passed.
    pub fn commit(&mut self, pass: GatePass) {
        self.last = pass.last;
        self.accepted += 1;
    }

    /// Checks a position alone (the workspace box, reachability, the rig's leg travel,
    /// the condition number) and returns its leg lengths; the run's start point is
    /// checked with this too.
    pub fn check_position(&self, p: &Vec2) -> Result<Vec2, SetpointRefusal> {
        let p = *p;
        let refuse = |field: String, rule: SetpointRule, value: f64, bound: f64| SetpointRefusal {
            field,
            rule,
            value,
            bound,
        };
        if let Some(i) = (0..2).find(|&i| !p[i].is_finite()) {
            return Err(refuse(
                format!("position_m[{i}]"),
                SetpointRule::NonFinite,
                p[i],
                f64::NAN,
            ));
        }
        if let Some((j, x, bound)) = self.limits.outside_workspace(&p) {
            return Err(refuse(
                format!("position_m[{j}]"),
                SetpointRule::Workspace,
                x,
                bound,
            ));
        }
        let q = self.kinematics.inverse(&p);
        if let Err(rule) = self.kinematics.check_point(&p) {
            let (value, bound) = match rule {
                WorkspaceRule::BelowBase => (p.y, 0.0),
                WorkspaceRule::LegLimits => {
                    let legs = self.kinematics.legs;
                    let i = usize::from(!(q.x < legs.min_m || q.x > legs.max_m));
                    let bound = if q[i] < legs.min_m {
                        legs.min_m
                    } else {
                        legs.max_m
                    };
                    (q[i], bound)
                }
                _ => (f64::NAN, f64::NAN),
            };
            return Err(refuse(
                "position_m".into(),
                SetpointRule::Unreachable(rule),
                value,
                bound,
            ));
        }
        let (leg_min, leg_max) = (self.limits.leg_min_m, self.limits.leg_max_m);
        if let Some(i) = (0..2).find(|&i| !(q[i] >= leg_min && q[i] <= leg_max)) {
            let bound = if q[i] < leg_min { leg_min } else { leg_max };
            return Err(refuse(
                "position_m".into(),
                SetpointRule::LegLength,
                q[i],
                bound,
            ));
        }
        if self.limits.checks_condition_number() {
            let c = self.kinematics.condition_number(&p);
            if !(c <= self.limits.condition_number_max) {
                return Err(refuse(
                    "position_m".into(),
                    SetpointRule::Singularity,
                    c,
                    self.limits.condition_number_max,
                ));
            }
        }
        Ok(q)
    }

    /// Checks `point` against every rule, the loop's last playback time being
    /// `playback_s` (−∞: no tick yet); changes nothing.
    pub fn check_at(&self, point: &Setpoint, playback_s: f64) -> Result<GatePass, SetpointRefusal> {
        let refuse = |field: String, rule: SetpointRule, value: f64, bound: f64| SetpointRefusal {
            field,
            rule,
            value,
            bound,
        };
        let finite = |name: &str, v: Option<[f64; 2]>| -> Result<(), SetpointRefusal> {
            match v.and_then(|v| v.iter().position(|x| !x.is_finite()).map(|i| (i, v[i]))) {
                Some((i, x)) => Err(refuse(
                    format!("{name}[{i}]"),
                    SetpointRule::NonFinite,
                    x,
                    f64::NAN,
                )),
                None => Ok(()),
            }
        };
        if !point.t_s.is_finite() {
            return Err(refuse(
                "t_s".into(),
                SetpointRule::NonFinite,
                point.t_s,
                f64::NAN,
            ));
        }
        finite("position_m", Some(point.position_m))?;
        finite("velocity_m_s", point.velocity_m_s)?;
        finite("acceleration_m_s2", point.acceleration_m_s2)?;
        let last = self.last;
        if !(point.t_s > last.t_s) {
            return Err(refuse(
                "t_s".into(),
                SetpointRule::TimeNotIncreasing,
                point.t_s,
                last.t_s,
            ));
        }
        let next_playback_s = playback_s + self.period_s;
        if !(point.t_s > next_playback_s) {
            return Err(refuse(
                "t_s".into(),
                SetpointRule::Late,
                point.t_s,
                next_playback_s,
            ));
        }
        let p = Vec2::from(point.position_m);
        let q = self.check_position(&p)?;
        let dt = point.t_s - last.t_s;
        let given = |v: Option<[f64; 2]>| v.map_or(Vec2::zeros(), Vec2::from);
        let joint = self.kinematics.joint_state(&CartesianState {
            p,
            v: given(point.velocity_m_s),
            a: given(point.acceleration_m_s2),
        });
        let (q_dot, speed_field) = match point.velocity_m_s {
            Some(_) => (joint.q_dot, "velocity_m_s"),
            None => ((q - last.q) / dt, "position_m"),
        };
        let speed_max = self.limits.velocity_max_m_s;
        if let Some(i) = (0..2).find(|&i| !(q_dot[i].abs() <= speed_max)) {
            return Err(refuse(
                speed_field.into(),
                SetpointRule::JointSpeed,
                q_dot[i],
                speed_max,
            ));
        }
        let (q_ddot, acceleration_field) = match (point.velocity_m_s, point.acceleration_m_s2) {
            (Some(_), Some(_)) => (joint.q_ddot, "acceleration_m_s2"),
            _ => ((q_dot - last.q_dot) / dt, "position_m"),
        };
        let acceleration_max = self.limits.acceleration_max_m_s2;
        if let Some(i) = (0..2).find(|&i| !(q_ddot[i].abs() <= acceleration_max)) {
            return Err(refuse(
                acceleration_field.into(),
                SetpointRule::JointAcceleration,
                q_ddot[i],
                acceleration_max,
            ));
        }
        Ok(GatePass {
            last: Last {
                t_s: point.t_s,
                q,
                q_dot,
            },
        })
    }
}
