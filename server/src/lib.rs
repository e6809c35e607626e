//! The ckcm daemon's library: the closed-loop run engine that the daemon, the offline
//! reproduction, the tests and the benchmarks all drive; the reproduction of the paper's
//! Tables 3-5 built on it; and the daemon `ckcmd` itself (configuration, registry, run
//! threads, telemetry, recorder, gRPC services, access control and TLS).

pub mod auth;
pub mod config;
pub mod daemon;
pub mod engine;
pub mod json_float;
pub mod reproduction;
pub mod tls;
