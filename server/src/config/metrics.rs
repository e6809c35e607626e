//! `[metrics]`: where ckcmd serves its Prometheus `/metrics` endpoint (docs/metrics.md).

use ckcm_control::FieldErrors;
use std::net::SocketAddr;

use serde::{Deserialize, Serialize};

/// `metrics.listen` by default (the port the OpenTelemetry Prometheus exporter uses).
pub const DEFAULT_METRICS_LISTEN: &str = "127.0.0.1:9464";

/// `[metrics]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MetricsConfig {
    /// Serve `/metrics` at all.
    pub enabled: bool,
    /// Address of the HTTP endpoint (port 0 picks a free one).
    #[serde(deserialize_with = "super::server::deserialize_listen")]
    pub listen: SocketAddr,
    /// Serve a non-loopback `listen` (the endpoint has no authentication).
    pub allow_remote: bool,
}

impl Default for MetricsConfig {
    fn default() -> Self {
        MetricsConfig {
            enabled: true,
            listen: DEFAULT_METRICS_LISTEN.parse().expect("a socket address"),
            allow_remote: false,
        }
    }
}

impl MetricsConfig {
    /// Records every rule `[metrics]` breaks.
    pub(super) fn validate(&self, errors: &mut FieldErrors) {
        super::side_listener::validate(
            "metrics",
            self.enabled,
            self.listen,
            self.allow_remote,
            "/metrics",
            errors,
        );
    }
}
