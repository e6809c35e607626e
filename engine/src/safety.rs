//! The limits a run is checked against every tick, and the record of why a run was
//! brought to its safe state (a limit trip, or a cause from outside the loop). Checking
//! is allocation-free and runs before the tick's force is applied, so a tripped tick
//! applies zero force itself.

use ckcm_control::{ControlOutput, Vector};
use serde::{Deserialize, Serialize};

/// Per-tick limits of a rig. Infinite bounds disable a check; non-finite values always trip.
/// Serialized (a recording's manifest) with ±∞ kept, as `"inf"` and `"-inf"`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SafetyLimits {
    /// Shortest allowed measured leg length, m.
    #[serde(with = "crate::json_float::bound")]
    pub leg_min_m: f64,
    /// Longest allowed measured leg length, m.
    #[serde(with = "crate::json_float::bound")]
    pub leg_max_m: f64,
    /// Largest allowed |q̇_i|, m/s.
    #[serde(with = "crate::json_float::bound")]
    pub velocity_max_m_s: f64,
    /// Allowed task-space box of the measured end effector, m: x_min, x_max, y_min, y_max.
    #[serde(with = "crate::json_float::bounds4")]
    pub workspace_m: [f64; 4],
    /// Largest allowed condition number of the Jacobian at the measured position.
    #[serde(with = "crate::json_float::bound")]
    pub condition_number_max: f64,
    /// Largest allowed |e_i|, m.
    #[serde(with = "crate::json_float::bound")]
    pub tracking_error_max_m: f64,
    /// Largest allowed |s_i| of a sliding-mode law.
    #[serde(with = "crate::json_float::bound")]
    pub surface_max: f64,
    /// Largest allowed |q̈_i| of a streamed setpoint, m/s² (checked by the setpoint
    /// gate before a point enters the buffer, not per tick; absent: ∞, none).
    #[serde(default = "no_bound", with = "crate::json_float::bound")]
    pub acceleration_max_m_s2: f64,
}

/// An absent bound: none.
fn no_bound() -> f64 {
    f64::INFINITY
}

impl SafetyLimits {
    /// No limit but the finiteness of every value (the offline reproduction's setting).
    pub const fn unlimited() -> Self {
        SafetyLimits {
            leg_min_m: f64::NEG_INFINITY,
            leg_max_m: f64::INFINITY,
            velocity_max_m_s: f64::INFINITY,
            workspace_m: [
                f64::NEG_INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::INFINITY,
            ],
            condition_number_max: f64::INFINITY,
            tracking_error_max_m: f64::INFINITY,
            surface_max: f64::INFINITY,
            acceleration_max_m_s2: f64::INFINITY,
        }
    }

    /// The first task-space coordinate of `x` outside the workspace box, with the bound
    /// it crosses. NaN (no forward kinematics there) is outside any configured box.
    #[inline]
    pub fn outside_workspace<const N: usize>(&self, x: &Vector<N>) -> Option<(usize, f64, f64)> {
        let [x_min, x_max, y_min, y_max] = self.workspace_m;
        for (j, (lo, hi)) in [(x_min, x_max), (y_min, y_max)]
            .into_iter()
            .enumerate()
            .take(N)
        {
            let v = x[j];
            if lo.is_finite() || hi.is_finite() {
                if !(v >= lo) {
                    return Some((j, v, lo));
                }
                if !(v <= hi) {
                    return Some((j, v, hi));
                }
            }
        }
        None
    }

    /// Whether the condition number needs computing.
    pub fn checks_condition_number(&self) -> bool {
        self.condition_number_max.is_finite()
    }
}

/// Why a run was brought to its safe state.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HaltRule {
    /// A measured, computed or commanded value was NaN or infinite.
    NonFinite,
    /// A measured leg length left [leg_min_m, leg_max_m].
    LegLength,
    /// A measured leg velocity exceeded velocity_max_m_s.
    Velocity,
    /// The measured end effector left the configured workspace box.
    Workspace,
    /// The Jacobian's condition number exceeded its bound (near a singularity).
    Singularity,
    /// |e_i| exceeded tracking_error_max_m.
    TrackingDivergence,
    /// |s_i| exceeded surface_max.
    SurfaceDivergence,
    /// An operator pressed the e-stop.
    EStop,
    /// The client session's heartbeat lapsed.
    HeartbeatLost,
    /// The lease the run was started under was not retained in time.
    LeaseLost,
    /// Another operator took the lease over.
    LeaseRevoked,
    /// A client stopped the run.
    Stopped,
    /// The daemon shut down.
    Shutdown,
    /// A sample could not be written to the run's recording (disk full, I/O error).
    RecordingFailed,
    /// A streamed run's setpoint buffer stayed dry for longer than its `max_gap_s`.
    SetpointsStarved,
    /// A custom law trapped, overran its per-tick budget or wrote a non-finite force.
    ControllerFault,
}

impl HaltRule {
    /// Every rule, in a fixed order (its index is its code).
    pub const ALL: [HaltRule; 16] = [
        HaltRule::NonFinite,
        HaltRule::LegLength,
        HaltRule::Velocity,
        HaltRule::Workspace,
        HaltRule::Singularity,
        HaltRule::TrackingDivergence,
        HaltRule::SurfaceDivergence,
        HaltRule::EStop,
        HaltRule::HeartbeatLost,
        HaltRule::LeaseLost,
        HaltRule::LeaseRevoked,
        HaltRule::Stopped,
        HaltRule::Shutdown,
        HaltRule::RecordingFailed,
        HaltRule::SetpointsStarved,
        HaltRule::ControllerFault,
    ];

    /// A nonzero code for an atomic cell (0 = none).
    pub fn code(self) -> u8 {
        Self::ALL.iter().position(|r| *r == self).unwrap_or(0) as u8 + 1
    }

    /// The rule of a nonzero code.
    pub fn from_code(code: u8) -> Option<Self> {
        Self::ALL.get(usize::from(code).checked_sub(1)?).copied()
    }

    /// Whether the loop found it (a limit trip) rather than being told.
    pub fn is_trip(self) -> bool {
        matches!(
            self,
            HaltRule::NonFinite
                | HaltRule::LegLength
                | HaltRule::Velocity
                | HaltRule::Workspace
                | HaltRule::Singularity
                | HaltRule::TrackingDivergence
                | HaltRule::SurfaceDivergence
        )
    }

    /// The rule in words, with the configuration key that sets its bound.
    pub fn describe(self) -> &'static str {
        match self {
            HaltRule::NonFinite => "a value was not finite",
            HaltRule::LegLength => "measured leg length outside [legs.min_m, legs.max_m]",
            HaltRule::Velocity => "measured |q̇| above limits.velocity_max_m_s",
            HaltRule::Workspace => "end effector outside limits.workspace_m",
            HaltRule::Singularity => "Jacobian condition number above limits.condition_number_max",
            HaltRule::TrackingDivergence => "|e| above limits.tracking_error_max_m",
            HaltRule::SurfaceDivergence => "|s| above limits.surface_max",
            HaltRule::EStop => "e-stop",
            HaltRule::HeartbeatLost => "heartbeat not received within its window",
            HaltRule::LeaseLost => "lease not retained within its timeout",
            HaltRule::LeaseRevoked => "lease taken over by another operator",
            HaltRule::Stopped => "stopped by a client",
            HaltRule::Shutdown => "daemon shutdown",
            HaltRule::RecordingFailed => "recording could not be written",
            HaltRule::SetpointsStarved => "setpoint buffer dry for longer than max_gap_s",
            HaltRule::ControllerFault => {
                "custom law trapped, overran its budget or wrote a non-finite force"
            }
        }
    }
}

/// The record of a halt: which rule, at which tick the safe state was applied, and the
/// values that tripped it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Halt {
    /// The rule.
    pub rule: HaltRule,
    /// The tick whose sample applied the safe state (zero force).
    pub tick: u64,
    /// The tick the cause arose at: the loop's tick count when an outside request came,
    /// or `tick` for a trip.
    pub trigger_tick: u64,
    /// The joint concerned, if one.
    pub joint: Option<usize>,
    /// The offending value (for a lapsed heartbeat or lease: how late it was noticed, s;
    /// NaN where none applies).
    #[serde(deserialize_with = "crate::json_float::f64_or_nan")]
    pub value: f64,
    /// The bound it broke (for a heartbeat or lease: its window, s; NaN where none
    /// applies).
    #[serde(deserialize_with = "crate::json_float::f64_or_nan")]
    pub bound: f64,
    /// For an outside request (e-stop, stop, lease take-over, shutdown): the wall time it
    /// arrived at the daemon, s since the Unix epoch, with `trigger_tick` the loop's tick
    /// count then; NaN for a trip or a lapsed timer (records older than this field read
    /// as NaN).
    #[serde(
        default = "crate::json_float::nan",
        deserialize_with = "crate::json_float::f64_or_nan"
    )]
    pub requested_unix_s: f64,
}

/// A halt in words: the rule, where, and the values (the API's `Halt.description`, a
/// run's fault).
impl std::fmt::Display for Halt {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} at tick {} (triggered at tick {}",
            self.rule.describe(),
            self.tick,
            self.trigger_tick
        )?;
        if self.requested_unix_s.is_finite() {
            write!(
                f,
                ", requested at {:.6} s since the Unix epoch",
                self.requested_unix_s
            )?;
        }
        f.write_str(")")?;
        if let Some(j) = self.joint {
            write!(f, " joint {}", j + 1)?;
        }
        match self.rule {
            HaltRule::HeartbeatLost | HaltRule::LeaseLost => write!(
                f,
                ": noticed {:.6} s after its {:.3} s window",
                self.value, self.bound
            ),
            HaltRule::NonFinite => write!(f, ": value {}", self.value),
            r if r.is_trip() => write!(f, ": value {}, bound {}", self.value, self.bound),
            _ => Ok(()),
        }
    }
}

/// An outside cause handed to a tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExternalHalt {
    /// The rule.
    pub rule: HaltRule,
    /// When it arose, in the loop's ticks.
    pub trigger_tick: u64,
    /// Value and bound to record.
    pub value: f64,
    /// Bound to record.
    pub bound: f64,
    /// The wall time the request arrived, s since the Unix epoch (NaN: not a request).
    pub requested_unix_s: f64,
}

/// What a tick's check sees.
pub struct TickValues<'a, const N: usize> {
    /// Measured q, m.
    pub q: &'a Vector<N>,
    /// Measured q̇, m/s.
    pub q_dot: &'a Vector<N>,
    /// The law's output.
    pub out: &'a ControlOutput<N>,
    /// The saturated force, N.
    pub force: &'a Vector<N>,
    /// Task-space position of q, m.
    pub x: &'a Vector<N>,
    /// Jacobian condition number at q (NaN when not computed).
    pub condition_number: f64,
}

fn first_nonfinite<const N: usize>(v: &Vector<N>) -> Option<(usize, f64)> {
    v.iter()
        .enumerate()
        .find(|(_, x)| !x.is_finite())
        .map(|(i, x)| (i, *x))
}

fn first_above<const N: usize>(v: &Vector<N>, bound: f64) -> Option<(usize, f64)> {
    v.iter()
        .enumerate()
        .find(|(_, x)| x.abs() > bound)
        .map(|(i, x)| (i, *x))
}

impl SafetyLimits {
    /// The first rule the tick breaks, in a fixed order: non-finite values, legs,
    /// velocity, workspace, singularity, tracking error, sliding surface.
    pub fn check<const N: usize>(&self, tick: u64, v: &TickValues<'_, N>) -> Option<Halt> {
        let halt = |rule, joint, value, bound| {
            Some(Halt {
                rule,
                tick,
                trigger_tick: tick,
                joint,
                value,
                bound,
                requested_unix_s: f64::NAN,
            })
        };
        let out = v.out;
        for vector in [v.q, v.q_dot, &out.force, v.force, &out.e] {
            if let Some((j, x)) = first_nonfinite(vector) {
                return halt(HaltRule::NonFinite, Some(j), x, f64::NAN);
            }
        }
        for vector in [out.s.as_ref(), out.h_hat.as_ref()].into_iter().flatten() {
            if let Some((j, x)) = first_nonfinite(vector) {
                return halt(HaltRule::NonFinite, Some(j), x, f64::NAN);
            }
        }
        for (j, &q) in v.q.iter().enumerate() {
            if q < self.leg_min_m {
                return halt(HaltRule::LegLength, Some(j), q, self.leg_min_m);
            }
            if q > self.leg_max_m {
                return halt(HaltRule::LegLength, Some(j), q, self.leg_max_m);
            }
        }
        if let Some((j, x)) = first_above(v.q_dot, self.velocity_max_m_s) {
            return halt(HaltRule::Velocity, Some(j), x, self.velocity_max_m_s);
        }
        if let Some((j, x, bound)) = self.outside_workspace(v.x) {
            return halt(HaltRule::Workspace, Some(j), x, bound);
        }
        if self.checks_condition_number() && !(v.condition_number <= self.condition_number_max) {
            return halt(
                HaltRule::Singularity,
                None,
                v.condition_number,
                self.condition_number_max,
            );
        }
        if let Some((j, x)) = first_above(&out.e, self.tracking_error_max_m) {
            return halt(
                HaltRule::TrackingDivergence,
                Some(j),
                x,
                self.tracking_error_max_m,
            );
        }
        if let Some(s) = &out.s
            && let Some((j, x)) = first_above(s, self.surface_max)
        {
            return halt(HaltRule::SurfaceDivergence, Some(j), x, self.surface_max);
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn output(e: [f64; 2], s: Option<[f64; 2]>) -> ControlOutput<2> {
        ControlOutput {
            force: Vector::<2>::zeros(),
            e: e.into(),
            e_dot: Vector::<2>::zeros(),
            e_s: Vector::<2>::zeros(),
            e_c: Vector::<2>::zeros(),
            s: s.map(Into::into),
            h_hat: None,
        }
    }

    fn check(
        limits: &SafetyLimits,
        q: [f64; 2],
        q_dot: [f64; 2],
        out: &ControlOutput<2>,
        x: [f64; 2],
        cond: f64,
    ) -> Option<Halt> {
        let (q, q_dot, x) = (q.into(), q_dot.into(), x.into());
        let force = out.force;
        limits.check(
            7,
            &TickValues {
                q: &q,
                q_dot: &q_dot,
                out,
                force: &force,
                x: &x,
                condition_number: cond,
            },
        )
    }

    fn limits() -> SafetyLimits {
        SafetyLimits {
            leg_min_m: 0.26,
            leg_max_m: 1.0,
            velocity_max_m_s: 1.0,
            workspace_m: [0.0, 0.8, -0.9, -0.1],
            condition_number_max: 50.0,
            tracking_error_max_m: 0.05,
            surface_max: 10.0,
            acceleration_max_m_s2: f64::INFINITY,
        }
    }

    #[test]
    fn each_rule_trips_with_its_joint_value_and_bound() {
        let l = limits();
        let ok = output([0.0, 0.0], Some([0.0, 0.0]));
        let good = ([0.5, 0.5], [0.1, 0.1], [0.37, -0.4], 3.0);
        assert_eq!(check(&l, good.0, good.1, &ok, good.2, good.3), None);
        let h = check(&l, [0.5, f64::NAN], good.1, &ok, good.2, good.3).unwrap();
        assert_eq!(
            (h.rule, h.joint, h.tick, h.trigger_tick),
            (HaltRule::NonFinite, Some(1), 7, 7)
        );
        let h = check(&l, [0.2, 0.5], good.1, &ok, good.2, good.3).unwrap();
        assert_eq!(
            (h.rule, h.joint, h.value, h.bound),
            (HaltRule::LegLength, Some(0), 0.2, 0.26)
        );
        let h = check(&l, [0.5, 1.2], good.1, &ok, good.2, good.3).unwrap();
        assert_eq!(
            (h.rule, h.joint, h.bound),
            (HaltRule::LegLength, Some(1), 1.0)
        );
        let h = check(&l, good.0, [0.1, -1.5], &ok, good.2, good.3).unwrap();
        assert_eq!(
            (h.rule, h.joint, h.value),
            (HaltRule::Velocity, Some(1), -1.5)
        );
        let h = check(&l, good.0, good.1, &ok, [0.9, -0.4], good.3).unwrap();
        assert_eq!(
            (h.rule, h.joint, h.bound),
            (HaltRule::Workspace, Some(0), 0.8)
        );
        let h = check(&l, good.0, good.1, &ok, [0.3, f64::NAN], good.3).unwrap();
        assert_eq!((h.rule, h.joint), (HaltRule::Workspace, Some(1)));
        let h = check(&l, good.0, good.1, &ok, good.2, 80.0).unwrap();
        assert_eq!(
            (h.rule, h.value, h.bound),
            (HaltRule::Singularity, 80.0, 50.0)
        );
        let h = check(
            &l,
            good.0,
            good.1,
            &output([0.0, -0.06], None),
            good.2,
            good.3,
        )
        .unwrap();
        assert_eq!(
            (h.rule, h.joint, h.value),
            (HaltRule::TrackingDivergence, Some(1), -0.06)
        );
        let h = check(
            &l,
            good.0,
            good.1,
            &output([0.0, 0.0], Some([11.0, 0.0])),
            good.2,
            good.3,
        )
        .unwrap();
        assert_eq!((h.rule, h.joint), (HaltRule::SurfaceDivergence, Some(0)));
        let inf_s = output([0.0, 0.0], Some([f64::INFINITY, 0.0]));
        assert_eq!(
            check(&l, good.0, good.1, &inf_s, good.2, good.3)
                .unwrap()
                .rule,
            HaltRule::NonFinite
        );
    }

    #[test]
    fn unlimited_checks_only_finiteness() {
        let l = SafetyLimits::unlimited();
        let wild = output([5.0, -5.0], Some([1e9, 1e9]));
        assert_eq!(
            check(
                &l,
                [9.0, -3.0],
                [100.0, 100.0],
                &wild,
                [f64::NAN, 2.0],
                f64::INFINITY
            ),
            None
        );
        let nan = output([f64::NAN, 0.0], None);
        assert_eq!(
            check(&l, [0.5, 0.5], [0.0, 0.0], &nan, [0.0, 0.0], 1.0)
                .unwrap()
                .rule,
            HaltRule::NonFinite
        );
    }

    #[test]
    fn codes_round_trip() {
        for rule in HaltRule::ALL {
            assert_eq!(HaltRule::from_code(rule.code()), Some(rule));
        }
        assert_eq!(HaltRule::from_code(0), None);
        assert_eq!(HaltRule::from_code(200), None);
    }
}
