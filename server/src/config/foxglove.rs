//! `[foxglove]`: where ckcmd serves the Foxglove WebSocket live view, and at what rate
//! it sends each run's samples (docs/foxglove.md).

use std::net::SocketAddr;

use ckcm_control::params::short;
use serde::{Deserialize, Serialize};

/// `foxglove.listen` by default (the Foxglove app's default port).
pub const DEFAULT_FOXGLOVE_LISTEN: &str = "127.0.0.1:8765";
/// `foxglove.sample_rate_hz` by default: smooth plots at a small fraction of 1 kHz.
pub const DEFAULT_SAMPLE_RATE_HZ: f64 = 250.0;
/// Highest `foxglove.sample_rate_hz`: no run ticks faster than 100 kHz.
pub const MAX_SAMPLE_RATE_HZ: f64 = 100_000.0;

/// `[foxglove]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FoxgloveConfig {
    /// Serve the live view at all.
    pub enabled: bool,
    /// Address of the WebSocket server (port 0 picks a free one).
    #[serde(deserialize_with = "super::server::deserialize_listen")]
    pub listen: SocketAddr,
    /// Serve a non-loopback `listen` (the protocol has no authentication).
    pub allow_remote: bool,
    /// Samples a second sent per run (every run's ticks decimated to at most this).
    pub sample_rate_hz: f64,
}

impl Default for FoxgloveConfig {
    fn default() -> Self {
        FoxgloveConfig {
            enabled: true,
            listen: DEFAULT_FOXGLOVE_LISTEN.parse().expect("a socket address"),
            allow_remote: false,
            sample_rate_hz: DEFAULT_SAMPLE_RATE_HZ,
        }
    }
}

impl FoxgloveConfig {
    /// Records every rule `[foxglove]` breaks.
    pub(super) fn validate(&self, errors: &mut Vec<String>) {
        super::side_listener::validate(
            "foxglove",
            self.enabled,
            self.listen,
            self.allow_remote,
            "the Foxglove WebSocket protocol",
            errors,
        );
        let hz = self.sample_rate_hz;
        if !(hz.is_finite() && hz > 0.0 && hz <= MAX_SAMPLE_RATE_HZ) {
            errors.push(format!(
                "foxglove.sample_rate_hz: must be above 0 and at most {} Hz, got {}",
                short(MAX_SAMPLE_RATE_HZ),
                short(hz)
            ));
        }
    }
}
