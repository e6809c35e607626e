//! The control laws of ckcm as pure code: the paper's Syn-TDE-NFTSMC and its four baselines.
//!
//! Nothing here does I/O, reads a clock, or allocates per step: a [`Controller`] is built
//! (and its parameters validated) once, then [`Controller::step`] turns one measurement and
//! one reference into one force vector. Every vector is a stack-allocated
//! [`nalgebra::SVector`] of the number of joints `N` (N ≥ 2).
//!
//! Equation numbers in the documentation refer to `paper.md` (Duong, Nguyen, Tran:
//! "Synchronization Sliding Mode Control of Closed-Kinematic Chain Robot Manipulators
//! with Time-Delay Estimation").

pub mod controller;
pub mod external;
pub mod field;
pub mod laws;
pub mod paper;
pub mod params;
pub mod power;
pub mod sync;
pub mod tde;

pub use controller::{ControlOutput, Controller, JointMeasurement, JointReference};
pub use external::{
    CustomLawParams, ExternalInput, ExternalLaw, ExternalLawSource, ExternalOutput, ExternalSlot,
    LawFault, LawFaultKind, MAX_JOINTS,
};
pub use field::{AtField, FieldError, FieldErrors};
pub use params::{
    ControllerConfig, LawKind, LawParams, LinearParams, NftsmcParams, SmcParams, SynLinearParams,
    VelocitySource,
};
pub use power::Switching;
pub use sync::SyncKind;

/// A column vector with one entry per joint.
pub type Vector<const N: usize> = nalgebra::SVector<f64, N>;
/// An N × N matrix over the joints.
pub type Matrix<const N: usize> = nalgebra::SMatrix<f64, N, N>;
