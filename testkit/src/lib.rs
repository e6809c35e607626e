//! The one launcher of `ckcmd` for the workspace's tests and benches.
//!
//! - [`Daemon`]: the daemon in-process through [`ckcm_server::serve`] on 127.0.0.1:0,
//!   for tests of API behaviour;
//! - [`Ckcmd`]: the real binary, for tests about the process (exit codes, signals, the
//!   readiness line, configuration errors at start);
//! - [`Setup`]: what either is started with (extra TOML, environment, how readiness is
//!   checked), in a [`ScratchDir`] removed when the daemon is dropped;
//! - [`Connector`]: how a client reaches it (plaintext or TLS, client certificates);
//! - [`relay`]: a seeded UDP impairment relay for rig links (delay, jitter, loss,
//!   duplication, reordering; both directions);
//! - [`delay_proxy`]: a seeded TCP proxy that delays each chunk of client → daemon bytes
//!   (order kept), for streams whose messages arrive late;
//! - [`grpc`]: the requests and reads the tests repeat; [`certs`]: a throw-away PKI;
//! - [`http`] and [`exposition`]: a plain HTTP client and the Prometheus text format, for
//!   `/metrics` (scraped until a condition holds, never slept on).
//!
//! Readiness is the gRPC health service saying SERVING (watched, never slept on).

pub mod certs;
pub mod child_lines;
mod connect;
pub mod delay_proxy;
pub mod exposition;
pub mod figures;
pub mod grpc;
pub mod http;
mod launch;
pub mod netns;
pub mod relay;
mod scratch;

pub use connect::Connector;
pub use launch::{Ckcmd, Daemon, FOXGLOVE_PREFIX, METRICS_PREFIX, READINESS_PREFIX, Setup};
pub use scratch::ScratchDir;

/// The recorder's reader, for tests that read a recording after the process has gone.
pub mod recording_file {
    pub use ckcm_server::recorder::read;
    pub use ckcm_server::run::EndReason;
}
