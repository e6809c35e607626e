//! The ckcm daemon `ckcmd` as a library: configuration, registry, run threads,
//! telemetry, recorder, gRPC services, access control and TLS, around the closed loop
//! of `ckcm-engine`; [`serve`] runs it all on a bound listener (the binary and the tests).

pub mod api;
pub mod auth;
pub mod config;
pub mod cpu_latency;
pub mod daemon;
pub mod foxglove;
pub mod link;
pub mod memory;
pub mod metrics;
mod outcome;
pub mod recorder;
pub mod router;
pub mod run;
mod serve;
mod sync;
pub mod telemetry;
pub mod wall_clock;

pub use serve::{Listening, SHUTDOWN_GRACE, ServeError, serve, serve_with_ready};
