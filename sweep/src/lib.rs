//! ckcm-sweep: many closed-loop runs of one base setup, each point varying some of its
//! values (a gain, the switching function, the mass scale, a disturbance, sensor noise, a
//! seed). A [`SweepPlan`] names the base and the axes and expands to numbered points;
//! [`pool::run_ordered`] runs them on every core and hands each row over in point order;
//! [`results`] writes, reads, shards and reduces the results files; [`tune`] searches a
//! law's gains with CMA-ES and Nelder–Mead over the same runs. Every point is a
//! plain `ckcm_engine` run (the one the daemon runs ACCELERATED), never a second copy of
//! the loop.

pub mod axis;
pub mod plan;
pub mod point;
pub mod priority;
pub mod results;
pub mod row;
pub mod setup;
pub mod target;
pub mod tune;

pub use ckcm_engine::pool;

pub use axis::{Axis, AxisValues, Value};
pub use plan::{Combine, PlanError, Point, SweepPlan};
pub use point::run_point;
pub use row::{Outcome, Row, RowMetrics};
pub use setup::{PointCaps, PointSetup};
