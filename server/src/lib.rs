//! The ckcm daemon `ckcmd` as a library: configuration, registry, run threads,
//! telemetry, recorder, gRPC services, access control and TLS, around the closed loop
//! of `ckcm-engine`; [`serve`] runs it all on a bound listener (the binary and the tests).

pub(crate) mod api;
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
pub(crate) mod telemetry;
pub mod wall_clock;

pub use serve::{Listening, SHUTDOWN_GRACE, ServeError, serve, serve_with_ready};

/// What ckcmd prints on its readiness line (the last of its start), before the gRPC
/// address: the one spelling the binary, the testkit and the tests read. (ckcmctl, which
/// speaks only the proto, and the Python client repeat it, each saying so.)
pub const READINESS_PREFIX: &str = "ckcmd listening on ";
/// What ckcmd prints before its readiness line when `[metrics]` serves.
pub const METRICS_PREFIX: &str = "ckcmd metrics on ";
/// What ckcmd prints before its readiness line when `[foxglove]` serves.
pub const FOXGLOVE_PREFIX: &str = "ckcmd foxglove on ";
