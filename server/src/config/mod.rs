//! The daemon's configuration: compiled-in defaults, then a TOML file, then
//! `CKCM__SECTION__KEY` environment variables, then command-line flags; typed on
//! deserialize (addresses, roles, enums), and validated as a whole before any port is
//! bound, every problem listed at once.
//!
//! One section a module: [`server`] (`[server]`), [`rig`] (`[rigs.ID]`), [`auth`]
//! (`[auth]`), [`tls`] (`[tls]`), [`recording`] (`[recording]`), [`metrics`]
//! (`[metrics]`), [`foxglove`] (`[foxglove]`), [`sweep`] (`[sweep]`); this module layers
//! them and holds
//! `[safety]`.

pub mod auth;
pub mod foxglove;
pub mod metrics;
pub mod recording;
pub mod remote;
pub mod rig;
pub mod server;
mod side_listener;
pub mod sweep;
pub mod tls;

use ckcm_control::FieldErrors;
use ckcm_control::params::short;
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use crate::auth::Role;

pub use self::auth::{AuthConfig, MIN_TOKEN_CHARS, Secret, TokenConfig};
pub use self::foxglove::FoxgloveConfig;
pub use self::metrics::MetricsConfig;
pub use self::recording::{DEFAULT_MIN_FREE_BYTES, RecordingConfig};
pub use self::remote::{
    MAX_MISSED_RANGE, PERIOD_RANGE_MS, RemoteConfig, RemoteMode, TIMEOUT_MS_RANGE,
};
pub use self::rig::{
    HOLD_S_RANGE, LimitsConfig, RigConfig, RigKind, RigKindConfig, SafePolicy, SafeStateConfig,
    WorkspaceBox,
};
pub use self::server::{
    LogFormat, MAX_MESSAGE_BYTES, MAX_REALTIME_PRIORITY, MIN_MESSAGE_BYTES, ServerConfig,
};
pub use self::sweep::SweepConfig;
pub use self::tls::{ClientCerts, TlsConfig};

/// The defaults, as a TOML document (also what `deploy/ckcmd.example.toml` spells out).
pub const DEFAULTS_TOML: &str = r#"
[server]
listen = "127.0.0.1:50051"
data_dir = "ckcm-data"
max_accelerated_runs = 4
max_duration_s = 3600.0
max_ticks = 36000000
log_format = "text"
realtime_priority = 80
cpu_affinity = []
lock_memory = false
max_message_bytes = 4194304
allow_unauthenticated_remote = false
live_history_s = 10.0

[safety]
heartbeat_window_s = 1.0
lease_timeout_s = 5.0

[recording]
min_free_bytes = 268435456
flush_interval_ms = 100

[metrics]
enabled = true
listen = "127.0.0.1:9464"
allow_remote = false

[foxglove]
enabled = true
listen = "127.0.0.1:8765"
allow_remote = false
sample_rate_hz = 250.0
client_queue_messages = 1024

[sweep]
workers = 0
max_points = 1000000
max_active = 1

[rigs.sim0]
kind = "simulated"
"#;

/// `[safety]`: the daemon-wide timers of the safety rules.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SafetyConfig {
    /// Heartbeat window of a run that asks for none, s (within
    /// [`HEARTBEAT_WINDOW_RANGE_S`]).
    pub heartbeat_window_s: f64,
    /// Lease timeout of an acquisition that asks for none, s (within
    /// [`LEASE_TIMEOUT_RANGE_S`]).
    pub lease_timeout_s: f64,
}

/// The shortest and longest heartbeat window a run may have, s.
pub const HEARTBEAT_WINDOW_RANGE_S: (f64, f64) = (0.01, 60.0);
/// The shortest and longest lease timeout, s.
pub const LEASE_TIMEOUT_RANGE_S: (f64, f64) = (0.01, 600.0);

/// The whole configuration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DaemonConfig {
    /// `[server]`.
    pub server: ServerConfig,
    /// `[rigs.ID]`, by id.
    pub rigs: BTreeMap<String, RigConfig>,
    /// `[safety]`.
    pub safety: SafetyConfig,
    /// `[auth]`.
    #[serde(default)]
    pub auth: AuthConfig,
    /// `[tls]`.
    #[serde(default)]
    pub tls: TlsConfig,
    /// `[recording]`.
    #[serde(default)]
    pub recording: RecordingConfig,
    /// `[metrics]`.
    #[serde(default)]
    pub metrics: MetricsConfig,
    /// `[foxglove]`.
    #[serde(default)]
    pub foxglove: FoxgloveConfig,
    /// `[sweep]`.
    #[serde(default)]
    pub sweep: SweepConfig,
}

/// Command-line values that override everything else.
#[derive(Clone, Debug, Default)]
pub struct Overrides {
    /// `--listen` (checked as `server.listen` is).
    pub listen: Option<String>,
    /// `--data-dir`.
    pub data_dir: Option<PathBuf>,
    /// `--log-format` (checked as `server.log_format` is).
    pub log_format: Option<String>,
    /// `--allow-unauthenticated-remote` (only ever turns it on).
    pub allow_unauthenticated_remote: bool,
    /// `--metrics-listen` (checked as `metrics.listen` is).
    pub metrics_listen: Option<String>,
    /// `--foxglove-listen` (checked as `foxglove.listen` is).
    pub foxglove_listen: Option<String>,
}

/// A key that TOML, the environment and the flags give as a string but the
/// configuration holds typed. serde would stop at the first bad one, so each is checked
/// first, reported as `key: rule`, and replaced by a valid stand-in so that every other
/// error is still found.
struct TypedString {
    key: String,
    check: fn(&str) -> Result<(), String>,
    stand_in: &'static str,
}

/// The rule `T`'s own deserializer applies to a string (an enum's variant names).
fn serde_rule<T: DeserializeOwned>(text: &str) -> Result<(), String> {
    let text = serde::de::value::StrDeserializer::<serde::de::value::Error>::new(text);
    T::deserialize(text).map(drop).map_err(|e| e.to_string())
}

/// The typed strings `layered` holds.
fn typed_strings(layered: &config::Config) -> Vec<TypedString> {
    let typed = |key: String, check, stand_in| TypedString {
        key,
        check,
        stand_in,
    };
    let mut keys = vec![
        typed(
            "server.listen".into(),
            |s| server::parse_listen(s).map(drop),
            "127.0.0.1:0",
        ),
        typed("server.log_format".into(), serde_rule::<LogFormat>, "text"),
    ];
    for side in ["metrics.listen", "foxglove.listen"] {
        keys.push(typed(
            side.into(),
            |s| server::parse_listen(s).map(drop),
            "127.0.0.1:0",
        ));
    }
    let tokens = layered.get_array("auth.tokens").map_or(0, |t| t.len());
    keys.extend((0..tokens).map(|i| {
        typed(
            format!("auth.tokens[{i}].role"),
            |s| s.parse::<Role>().map(drop).map_err(|e| e.to_string()),
            Role::Viewer.as_str(),
        )
    }));
    for id in layered.get_table("rigs").unwrap_or_default().keys() {
        keys.push(typed(
            format!("rigs.{id}.kind"),
            serde_rule::<RigKindConfig>,
            "simulated",
        ));
        keys.push(typed(
            format!("rigs.{id}.remote.mode"),
            serde_rule::<RemoteMode>,
            "lockstep",
        ));
        keys.push(typed(
            format!("rigs.{id}.safe_state.policy"),
            serde_rule::<SafePolicy>,
            "zero_force",
        ));
    }
    keys
}

/// The layers in order: defaults, file, `CKCM__…` variables, flags.
fn layers(
    file: Option<&Path>,
    env: &HashMap<String, String>,
    overrides: &Overrides,
) -> Result<config::Config, FieldErrors> {
    let mut builder = config::Config::builder().add_source(config::File::from_str(
        DEFAULTS_TOML,
        config::FileFormat::Toml,
    ));
    if let Some(path) = file {
        if !path.exists() {
            return Err(FieldErrors::new(
                "--config",
                format!("no such file: {}", path.display()),
            ));
        }
        builder = builder
            .add_source(config::File::from(path.to_path_buf()).format(config::FileFormat::Toml));
    }
    let layered: config::Map<String, String> = env
        .iter()
        .filter(|(k, _)| k.starts_with("CKCM__"))
        .map(|(k, v)| (k.clone(), v.clone()))
        .collect();
    builder = builder.add_source(
        config::Environment::with_prefix("CKCM")
            .prefix_separator("__")
            .separator("__")
            .try_parsing(true)
            .source(Some(layered)),
    );
    let built = builder
        .set_override_option("server.listen", overrides.listen.clone())
        .and_then(|b| {
            b.set_override_option(
                "server.data_dir",
                overrides.data_dir.as_ref().map(|p| p.display().to_string()),
            )
        })
        .and_then(|b| b.set_override_option("server.log_format", overrides.log_format.clone()))
        .and_then(|b| {
            b.set_override_option(
                "server.allow_unauthenticated_remote",
                overrides.allow_unauthenticated_remote.then_some(true),
            )
        })
        .and_then(|b| b.set_override_option("metrics.listen", overrides.metrics_listen.clone()))
        .and_then(|b| b.set_override_option("foxglove.listen", overrides.foxglove_listen.clone()))
        .and_then(|b| b.build());
    built.map_err(|e| FieldErrors::new("config", e.to_string()))
}

impl DaemonConfig {
    /// Loads the layers in order and validates the result; the error lists every
    /// problem found, one per entry.
    pub fn load(
        file: Option<&Path>,
        env: impl IntoIterator<Item = (String, String)>,
        overrides: &Overrides,
    ) -> Result<DaemonConfig, FieldErrors> {
        let env: HashMap<String, String> = env.into_iter().collect();
        let layered = layers(file, &env, overrides)?;
        let mut errors = FieldErrors::none();
        let mut stand_ins = Vec::new();
        for typed in typed_strings(&layered) {
            // Not there, or not a string: deserializing reports it.
            let Ok(value) = layered.get_string(&typed.key) else {
                continue;
            };
            if let Err(rule) = (typed.check)(&value) {
                errors.push(typed.key.clone(), rule);
                stand_ins.push((typed.key, typed.stand_in));
            }
        }
        let checked = if stand_ins.is_empty() {
            Ok(layered)
        } else {
            stand_ins
                .into_iter()
                .try_fold(
                    config::Config::builder().add_source(layered),
                    |b, (key, stand_in)| b.set_override(key, stand_in),
                )
                .and_then(|b| b.build())
        };
        let mut config = match checked.and_then(|c| c.try_deserialize::<DaemonConfig>()) {
            Ok(config) => config,
            Err(e) => {
                errors.push("config", format!("{e}"));
                return Err(errors);
            }
        };
        errors.append(config.auth.resolve_token_env(&env));
        errors.append(config.validate());
        errors.into_result()?;
        Ok(config)
    }

    /// The configured tokens as `(name, role, token)`, for the authenticator (validated).
    pub fn tokens(&self) -> Vec<(String, Role, String)> {
        self.auth.credentials()
    }

    /// Whether the listen address is not loopback and no token is configured, and
    /// `server.allow_unauthenticated_remote` lets that be.
    pub fn serves_remote_unauthenticated(&self) -> bool {
        self.auth.tokens.is_empty() && !self.server.listen.ip().is_loopback()
    }

    /// Every rule the configuration breaks, by field (empty: none).
    pub fn validate(&self) -> FieldErrors {
        let mut errors = FieldErrors::none();
        if self.serves_remote_unauthenticated() && !self.server.allow_unauthenticated_remote {
            errors.push(
                "server.listen",
                format!(
                    "`{}` is not a loopback address and no auth.tokens are configured; \
                 anyone who can reach it could command the rig: configure [auth] tokens, or set \
                 server.allow_unauthenticated_remote = true (--allow-unauthenticated-remote)",
                    self.server.listen
                ),
            );
        }
        self.server.validate(&mut errors);
        self.auth.validate(&mut errors);
        self.recording.validate(&mut errors);
        self.metrics.validate(&mut errors);
        self.foxglove.validate(self.rigs.keys(), &mut errors);
        self.sweep.validate(&mut errors);
        errors.append(self.tls.validate());
        for (key, v, (lo, hi)) in [
            (
                "heartbeat_window_s",
                self.safety.heartbeat_window_s,
                HEARTBEAT_WINDOW_RANGE_S,
            ),
            (
                "lease_timeout_s",
                self.safety.lease_timeout_s,
                LEASE_TIMEOUT_RANGE_S,
            ),
        ] {
            if !(v.is_finite() && v >= lo && v <= hi) {
                errors.push(
                    format!("safety.{key}"),
                    format!("must be between {lo} and {hi} s, got {}", short(v)),
                );
            }
        }
        if self.rigs.is_empty() {
            errors.push("rigs", "at least one rig must be configured");
        }
        for (id, rig) in &self.rigs {
            rig.validate(id, &mut errors);
        }
        errors
    }
}

#[cfg(test)]
pub(crate) mod tests;
