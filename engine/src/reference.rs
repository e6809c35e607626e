//! What the engine tracks: the desired joint motion at any time, and the map from joint
//! to task space for reporting. A path known ahead ([`PlanarReference`]) is a function
//! of time; a streamed one ([`crate::setpoints::StreamedReference`]) also takes in, at
//! each tick, what arrived for it ([`Reference::advance`]) and may end or starve the run.

use ckcm_control::{JointReference, Vector};
use ckcm_plant_sim::{Kinematics, Trajectory, WorkspaceViolation};

/// The desired motion at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Desired<const N: usize> {
    /// q_d, q̇_d, q̈_d.
    pub joint: JointReference<N>,
    /// The desired task-space position, m.
    pub task: Vector<N>,
}

/// What a reference says of a tick, once it took in what arrived for it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ReferenceStatus {
    /// The run goes on.
    Going,
    /// This tick is the path's last: the run finishes after it (a closed stream whose
    /// last point is reached).
    Last,
    /// The path ran dry for longer than it may: the run halts SETPOINTS_STARVED at
    /// this tick.
    Starved {
        /// How long it has been dry, s of playback time.
        gap_s: f64,
        /// How long it may be, s.
        bound_s: f64,
    },
}

/// A source of desired motion for an N-joint mechanism.
pub trait Reference<const N: usize> {
    /// The desired motion at `t_s`.
    fn desired(&self, t_s: f64) -> Desired<N>;

    /// Takes in what arrived for tick `tick` (at run time `t_s`), before its
    /// [`Reference::desired`]; a path known ahead has nothing to take in. Never
    /// allocates, blocks or logs: the loop calls it every tick.
    #[inline]
    fn advance(&mut self, tick: u64, t_s: f64) -> ReferenceStatus {
        let _ = (tick, t_s);
        ReferenceStatus::Going
    }

    /// The streamed buffer's state at the last [`Reference::advance`] (`None`: not
    /// streamed).
    #[inline]
    fn setpoint_tick(&self) -> Option<crate::setpoints::SetpointTick> {
        None
    }

    /// Whether the whole path is known when the run is built, so that
    /// [`crate::Engine::new`] checks it against the workspace and the limits ahead.
    fn is_known_ahead(&self) -> bool {
        true
    }

    /// The task-space position of joint positions `q` (NaN where it has none).
    fn task_position(&self, q: &Vector<N>) -> Vector<N>;

    /// The condition number of the Jacobian at joint positions `q` (∞ where there is no
    /// forward kinematics or at a singularity).
    fn condition_number(&self, q: &Vector<N>) -> f64;

    /// Checks every tick t_k = k·period, k < ticks, against the workspace.
    fn check_path(&self, period_s: f64, ticks: u64) -> Result<(), WorkspaceViolation>;
}

/// A planar trajectory tracked by the 2-DOF CKCM, mapped to joints by its inverse
/// kinematics (analytic derivatives).
#[derive(Clone, Debug, PartialEq)]
pub struct PlanarReference {
    /// The Cartesian trajectory.
    pub trajectory: Trajectory,
    /// The mechanism's kinematics.
    pub kinematics: Kinematics,
}

impl Reference<2> for PlanarReference {
    #[inline]
    fn desired(&self, t_s: f64) -> Desired<2> {
        let c = self.trajectory.cartesian(t_s);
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

    fn check_path(&self, period_s: f64, ticks: u64) -> Result<(), WorkspaceViolation> {
        self.trajectory
            .check_workspace(&self.kinematics, period_s, ticks)
    }
}
