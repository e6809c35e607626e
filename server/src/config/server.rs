//! `[server]`: where ckcmd listens, where recordings go, and the daemon-wide caps and
//! message-size limits; the address is a `SocketAddr` from the moment it is read.

use ckcm_control::params::short;
use std::net::SocketAddr;
use std::path::PathBuf;

use serde::{Deserialize, Deserializer, Serialize};

/// Log output format.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LogFormat {
    /// Human-readable lines.
    Text,
    /// One JSON object per line.
    Json,
}

/// `[server]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServerConfig {
    /// Address to serve gRPC on.
    #[serde(deserialize_with = "deserialize_listen")]
    pub listen: SocketAddr,
    /// Where recordings go.
    pub data_dir: PathBuf,
    /// Accelerated runs allowed at once (RESOURCE_EXHAUSTED beyond).
    pub max_accelerated_runs: u32,
    /// Longest run a client may ask for, s.
    pub max_duration_s: f64,
    /// Most ticks a run may have (duration / period), whatever its period.
    pub max_ticks: u64,
    /// Log format.
    pub log_format: LogFormat,
    /// SCHED_FIFO priority of REALTIME run threads (up to [`MAX_REALTIME_PRIORITY`]);
    /// 0 keeps normal scheduling.
    pub realtime_priority: u8,
    /// Largest request message any service decodes, bytes
    /// ([`MIN_MESSAGE_BYTES`] to [`MAX_MESSAGE_BYTES`]).
    pub max_message_bytes: usize,
    /// Serve a non-loopback address without tokens (anyone reaching it may command).
    pub allow_unauthenticated_remote: bool,
    /// Seconds of the most recent samples a live run's hub keeps for late subscribers
    /// (up to [`MAX_LIVE_HISTORY_S`]); older history is read from the recording.
    pub live_history_s: f64,
}

/// Smallest `server.max_message_bytes`.
pub const MIN_MESSAGE_BYTES: usize = 1024;
/// Largest `server.max_message_bytes`.
pub const MAX_MESSAGE_BYTES: usize = 64 * 1024 * 1024;
/// Longest `server.live_history_s`, s: ten minutes at 10 kHz is 6 M samples (1.3 GB).
pub const MAX_LIVE_HISTORY_S: f64 = 600.0;
/// Highest SCHED_FIFO priority (Linux allows 1-99).
pub const MAX_REALTIME_PRIORITY: u8 = 99;

const KIB: usize = 1024;
const MIB: usize = 1024 * KIB;

/// `server.listen` as written, or the rule it breaks.
pub(super) fn parse_listen(text: &str) -> Result<SocketAddr, String> {
    text.parse().map_err(|_| {
        format!("must be an IP address and port such as 127.0.0.1:50051, got `{text}`")
    })
}

fn deserialize_listen<'de, D: Deserializer<'de>>(d: D) -> Result<SocketAddr, D::Error> {
    parse_listen(&String::deserialize(d)?).map_err(serde::de::Error::custom)
}

impl ServerConfig {
    /// Records every rule `[server]` breaks that needs no other section.
    pub(super) fn validate(&self, errors: &mut Vec<String>) {
        if !(MIN_MESSAGE_BYTES..=MAX_MESSAGE_BYTES).contains(&self.max_message_bytes) {
            errors.push(format!(
                "server.max_message_bytes: must be {MIN_MESSAGE_BYTES} ({} KiB) to {MAX_MESSAGE_BYTES} ({} MiB), got {}",
                MIN_MESSAGE_BYTES / KIB,
                MAX_MESSAGE_BYTES / MIB,
                self.max_message_bytes
            ));
        }
        if self.data_dir.as_os_str().is_empty() {
            errors.push("server.data_dir: must not be empty".into());
        }
        if self.max_accelerated_runs == 0 {
            errors.push("server.max_accelerated_runs: must be ≥ 1, got 0".into());
        }
        if self.max_ticks == 0 {
            errors.push("server.max_ticks: must be ≥ 1, got 0".into());
        }
        if !(self.max_duration_s.is_finite() && self.max_duration_s > 0.0) {
            errors.push(format!(
                "server.max_duration_s: must be finite and > 0, got {}",
                short(self.max_duration_s)
            ));
        }
        if !(self.live_history_s.is_finite()
            && self.live_history_s > 0.0
            && self.live_history_s <= MAX_LIVE_HISTORY_S)
        {
            errors.push(format!(
                "server.live_history_s: must be finite, > 0 and ≤ {} s, got {}",
                short(MAX_LIVE_HISTORY_S),
                short(self.live_history_s)
            ));
        }
        if self.realtime_priority > MAX_REALTIME_PRIORITY {
            errors.push(format!(
                "server.realtime_priority: must be 0 (off) or a SCHED_FIFO priority 1-{MAX_REALTIME_PRIORITY}, got {}",
                self.realtime_priority
            ));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::tests::{errors_of, listen_flag, load};
    use crate::config::{DaemonConfig, Overrides};

    const OP: &str = "operator-token-0123456789";

    #[test]
    fn a_remote_address_needs_tokens_or_the_explicit_opt_out() {
        let remote = listen_flag("0.0.0.0:50051");
        let errors = load(None, &[], &remote).unwrap_err();
        assert_eq!(errors.len(), 1, "{errors:?}");
        assert!(
            errors[0].starts_with("server.listen: `0.0.0.0:50051` is not a loopback address"),
            "{errors:?}"
        );
        let allowed = Overrides {
            allow_unauthenticated_remote: true,
            ..remote.clone()
        };
        let c = load(None, &[], &allowed).unwrap();
        assert!(c.serves_remote_unauthenticated());
        let c = load(
            Some("[server]\nallow_unauthenticated_remote = true\n"),
            &[],
            &remote,
        )
        .unwrap();
        assert!(c.server.allow_unauthenticated_remote);
        let with_token =
            format!("[[auth.tokens]]\nname = \"alice\"\nrole = \"operator\"\ntoken = \"{OP}\"\n");
        let c = load(Some(&with_token), &[], &remote).unwrap();
        assert!(!c.serves_remote_unauthenticated());
        for loopback in ["127.0.0.1:0", "127.1.2.3:9", "[::1]:50051"] {
            assert!(
                load(None, &[], &listen_flag(loopback)).is_ok(),
                "{loopback}"
            );
        }
    }

    #[test]
    fn max_message_bytes_defaults_to_4_mib_within_1_kib_to_64_mib() {
        let c = load(None, &[], &Overrides::default()).unwrap();
        assert_eq!(c.server.max_message_bytes, 4 * 1024 * 1024);
        for bad in [0usize, 1023, 64 * 1024 * 1024 + 1] {
            let errors = errors_of(&format!("[server]\nmax_message_bytes = {bad}\n"), &[]);
            assert!(
                errors[0].starts_with(
                    "server.max_message_bytes: must be 1024 (1 KiB) to 67108864 (64 MiB)"
                ),
                "{errors:?}"
            );
        }
        for good in [1024usize, 64 * 1024 * 1024] {
            assert!(
                load(
                    Some(&format!("[server]\nmax_message_bytes = {good}\n")),
                    &[],
                    &Overrides::default()
                )
                .is_ok()
            );
        }
    }

    #[test]
    fn live_history_defaults_to_ten_seconds_and_must_be_finite_positive_and_capped() {
        let c = load(None, &[], &Overrides::default()).unwrap();
        assert_eq!(c.server.live_history_s, 10.0);
        for bad in ["0.0", "-1.0", "601.0", "nan", "inf"] {
            let errors = errors_of(&format!("[server]\nlive_history_s = {bad}\n"), &[]);
            assert_eq!(errors.len(), 1, "{errors:?}");
            assert!(
                errors[0]
                    .starts_with("server.live_history_s: must be finite, > 0 and ≤ 600 s, got"),
                "{errors:?}"
            );
        }
        let c = load(
            Some("[server]\nlive_history_s = 0.5\n"),
            &[],
            &Overrides::default(),
        )
        .unwrap();
        assert_eq!(c.server.live_history_s, 0.5);
    }

    #[test]
    fn a_bad_listen_address_is_listed_with_the_other_errors() {
        let errors = errors_of(
            "[server]\nlisten = \"localhost\"\nmax_ticks = 0\nrealtime_priority = 100\n",
            &[],
        );
        assert_eq!(
            errors,
            [
                "server.listen: must be an IP address and port such as 127.0.0.1:50051, got `localhost`",
                "server.max_ticks: must be ≥ 1, got 0",
                "server.realtime_priority: must be 0 (off) or a SCHED_FIFO priority 1-99, got 100",
            ]
        );
        // The same rule for --listen, which reaches the configuration as a string.
        let errors = load(
            Some("[server]\nmax_ticks = 0\n"),
            &[],
            &listen_flag("50051"),
        )
        .unwrap_err();
        assert_eq!(errors.len(), 2, "{errors:?}");
        assert_eq!(
            errors[0],
            "server.listen: must be an IP address and port such as 127.0.0.1:50051, got `50051`"
        );
        let env = [("CKCM__SERVER__LISTEN", "[::1]")];
        let errors = load(None, &env, &Overrides::default()).unwrap_err();
        assert_eq!(errors.len(), 1, "{errors:?}");
        assert!(errors[0].starts_with("server.listen:"), "{errors:?}");
    }

    #[test]
    fn the_listen_address_is_typed_and_prints_as_written() {
        let c = load(
            Some("[server]\nlisten = \"[::1]:6000\"\n"),
            &[],
            &Overrides::default(),
        )
        .unwrap();
        assert_eq!(c.server.listen, "[::1]:6000".parse::<SocketAddr>().unwrap());
        let json = serde_json::to_value(&c).unwrap();
        assert_eq!(json["server"]["listen"], "[::1]:6000");
        let back: DaemonConfig = serde_json::from_value(json).unwrap();
        assert_eq!(back, c);
    }
}
