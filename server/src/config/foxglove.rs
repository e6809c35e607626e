//! `[foxglove]`: where ckcmd serves the Foxglove WebSocket live view, and at what rate
//! it sends each run's samples (docs/foxglove.md).

use ckcm_control::FieldErrors;
use std::net::SocketAddr;

use ckcm_control::params::short;
use serde::{Deserialize, Serialize};

/// `foxglove.listen` by default (the Foxglove app's default port).
pub const DEFAULT_FOXGLOVE_LISTEN: &str = "127.0.0.1:8765";
/// `foxglove.sample_rate_hz` by default: smooth plots at a small fraction of 1 kHz.
pub const DEFAULT_SAMPLE_RATE_HZ: f64 = 250.0;
/// Highest `foxglove.sample_rate_hz`: no run ticks faster than 100 kHz.
pub const MAX_SAMPLE_RATE_HZ: f64 = 100_000.0;
/// `foxglove.client_queue_messages` by default: the SDK's own default, about 3.6 s of one
/// rig's messages at the default rate (250 samples, 31 scenes a second).
pub const DEFAULT_CLIENT_QUEUE_MESSAGES: usize = 1024;
/// Allowed `foxglove.client_queue_messages`: at least a few scenes' worth, and at most
/// what bounds a stalled client's queue to some tens of megabytes.
pub const CLIENT_QUEUE_MESSAGES_RANGE: std::ops::RangeInclusive<usize> = 16..=65_536;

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
    /// The rig whose channels are also served without the `/rigs/ID` prefix, under the
    /// topics a recording has (`/samples`, `/events`), so that the shipped layout shows
    /// it; absent: the first rig in id order.
    pub rig: Option<String>,
    /// Messages each client's queue holds (the SDK's message backlog): a client that
    /// reads slower loses the oldest. Bounds a client's memory (docs/foxglove.md).
    pub client_queue_messages: usize,
}

impl Default for FoxgloveConfig {
    fn default() -> Self {
        FoxgloveConfig {
            enabled: true,
            listen: DEFAULT_FOXGLOVE_LISTEN.parse().expect("a socket address"),
            allow_remote: false,
            sample_rate_hz: DEFAULT_SAMPLE_RATE_HZ,
            rig: None,
            client_queue_messages: DEFAULT_CLIENT_QUEUE_MESSAGES,
        }
    }
}

impl FoxgloveConfig {
    /// Records every rule `[foxglove]` breaks (`rigs`: the configured rig ids).
    pub(super) fn validate<'a>(
        &self,
        rigs: impl IntoIterator<Item = &'a String>,
        errors: &mut FieldErrors,
    ) {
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
            errors.push(
                "foxglove.sample_rate_hz",
                format!(
                    "must be above 0 and at most {} Hz, got {}",
                    short(MAX_SAMPLE_RATE_HZ),
                    short(hz)
                ),
            );
        }
        let queue = self.client_queue_messages;
        if !CLIENT_QUEUE_MESSAGES_RANGE.contains(&queue) {
            errors.push(
                "foxglove.client_queue_messages",
                format!(
                    "must be {} to {} messages, got {queue}",
                    CLIENT_QUEUE_MESSAGES_RANGE.start(),
                    CLIENT_QUEUE_MESSAGES_RANGE.end()
                ),
            );
        }
        if let Some(rig) = &self.rig {
            let rigs: Vec<&String> = rigs.into_iter().collect();
            if !rigs.contains(&rig) {
                let known: Vec<&str> = rigs.iter().map(|r| r.as_str()).collect();
                errors.push(
                    "foxglove.rig",
                    format!(
                        "must name a configured rig ({}), got `{rig}`",
                        known.join(", ")
                    ),
                );
            }
        }
    }
}
