//! Plant models of ckcm: the 2-DOF planar CKCM of the paper (kinematics (1)-(4), repaired
//! dynamics (46)-(51)), a fixed-step RK4 simulation with disturbances and a sensor model,
//! and the desired trajectories with their analytic joint-space derivatives.
//!
//! Nothing here reads a clock: simulated time advances only by the steps passed in.

pub mod disturbance;
pub mod dynamics;
pub mod integrator;
pub mod kinematics;
pub mod rig;
pub mod rng;
pub mod sensor;
pub mod sim;
pub mod streamed;
pub mod trajectory;

pub use disturbance::DisturbanceSpec;
pub use dynamics::{Dynamics, ModelParams};
pub use kinematics::{CartesianState, JointState, Kinematics, LegLimits, WorkspaceRule};
pub use sensor::SensorSpec;
pub use sim::{ABORT_CHECK_SUBSTEPS, SimConfig, SimulatedCkcm};
pub use streamed::{Interpolation, StreamedSpec};
pub use trajectory::{STREAMED_HAS_NO_CLOSED_FORM, Trajectory, TrajectorySpec, WorkspaceViolation};

/// A planar point or vector (x, y), m (or m/s, m/s²).
pub type Vec2 = nalgebra::Vector2<f64>;
/// A 2 × 2 matrix.
pub type Mat2 = nalgebra::Matrix2<f64>;
