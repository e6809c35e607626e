//! The ckcm daemon `ckcmd` as a library: configuration, registry, run threads,
//! telemetry, recorder, gRPC services, access control and TLS, around the closed loop
//! of `ckcm-engine`.

pub mod api;
pub mod auth;
pub mod config;
pub mod daemon;
mod outcome;
pub mod recorder;
pub mod run;
pub mod telemetry;
pub mod wall_clock;
