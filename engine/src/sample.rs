//! The one record a tick emits: every signal of the loop at t_k.

use ckcm_control::Vector;
use ckcm_plant_interface::LinkTick;

/// Everything the loop saw and did at one tick (`Copy`: emitting it never allocates).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample<const N: usize> {
    /// Tick index k.
    pub tick: u64,
    /// Run time t_k = k L, s.
    pub t_s: f64,
    /// Desired joint positions q_d, m.
    pub q_d: Vector<N>,
    /// Measured joint positions q, m.
    pub q: Vector<N>,
    /// Tracking error e = q_d − q, m.
    pub e: Vector<N>,
    /// Synchronization error e_s = C e, m.
    pub e_s: Vector<N>,
    /// Cross-coupling error e_c = (I + αC) e, m (= e for laws without synchronization).
    pub e_c: Vector<N>,
    /// Sliding variable s, for the sliding-mode laws.
    pub s: Option<Vector<N>>,
    /// Force applied (after saturation), N.
    pub force: Vector<N>,
    /// Time-delay estimate Ĥ, N, for the TDE laws.
    pub h_hat: Option<Vector<N>>,
    /// H − Ĥ, N, where the law estimates H and the plant knows its true H.
    pub estimation_error: Option<Vector<N>>,
    /// Task-space position from the measured q, (x, y) m for the planar CKCM.
    pub x: Vector<N>,
    /// Desired task-space position, m.
    pub x_d: Vector<N>,
    /// What a remote plant's link did for this tick (round trip, missing state, rig
    /// time); `None` for a plant in the process.
    pub link: Option<LinkTick>,
    /// A streamed run's buffer at this tick (depth, age of the newest point); `None`
    /// for a path known ahead.
    pub setpoints: Option<crate::setpoints::SetpointTick>,
}
