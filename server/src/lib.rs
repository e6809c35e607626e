//! The ckcm daemon `ckcmd` as a library: configuration, registry, run threads,
//! telemetry, recorder, gRPC services, access control and TLS, around the closed loop
//! of `ckcm-engine`; [`serve`] runs it all on a bound listener (the binary and the tests).

pub mod auth;
pub mod config;
pub mod daemon;
pub mod router;
mod serve;
pub mod tls;

pub use serve::{SHUTDOWN_GRACE, ServeError, serve, serve_with_ready};
