//! The daemon's configuration: compiled-in defaults, then a TOML file, then
//! `CKCM__SECTION__KEY` environment variables, then command-line flags; typed, and
//! validated as a whole before any port is bound.

use std::collections::{BTreeMap, HashMap};
use std::net::SocketAddr;
use std::path::PathBuf;

use crate::auth::Role;

use ckcm_plant_sim::{LegLimits, ModelParams, SimConfig};
use serde::{Deserialize, Serialize};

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
max_message_bytes = 4194304
allow_unauthenticated_remote = false

[safety]
heartbeat_window_s = 1.0
lease_timeout_s = 5.0

[rigs.sim0]
kind = "simulated"
"#;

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
    pub listen: String,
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
    /// SCHED_FIFO priority (1-99) of REALTIME run threads; 0 keeps normal scheduling.
    pub realtime_priority: u8,
    /// Largest request message any service decodes, bytes (1 KiB-64 MiB).
    pub max_message_bytes: usize,
    /// Serve a non-loopback address without tokens (anyone reaching it may command).
    pub allow_unauthenticated_remote: bool,
}

/// Smallest `server.max_message_bytes`.
pub const MIN_MESSAGE_BYTES: usize = 1024;
/// Largest `server.max_message_bytes`.
pub const MAX_MESSAGE_BYTES: usize = 64 * 1024 * 1024;
/// Shortest token accepted.
pub const MIN_TOKEN_CHARS: usize = 16;

/// A secret string: deserialized as written, but printed (Debug, Serialize) redacted.
#[derive(Clone, PartialEq, Eq, Deserialize)]
#[serde(transparent)]
pub struct Secret(String);

impl Secret {
    /// Wraps a value.
    pub fn new(value: impl Into<String>) -> Self {
        Self(value.into())
    }

    /// The value itself; only for comparing tokens.
    pub fn expose(&self) -> &str {
        &self.0
    }
}

impl std::fmt::Debug for Secret {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("\"<redacted>\"")
    }
}

impl Serialize for Secret {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str("<redacted>")
    }
}

/// `[[auth.tokens]]`: one bearer token, given inline or by environment variable.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TokenConfig {
    /// Who holds it (logged on denials, seen by handlers).
    pub name: String,
    /// `viewer` or `operator` (checked by `validate`).
    pub role: String,
    /// The token itself.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub token: Option<Secret>,
    /// Name of the environment variable holding the token.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub token_env: Option<String>,
    /// The value of `token_env`, read at load.
    #[serde(skip)]
    pub resolved: Option<Secret>,
}

impl TokenConfig {
    /// The token, whichever way it was given.
    pub fn secret(&self) -> Option<&Secret> {
        self.token.as_ref().or(self.resolved.as_ref())
    }
}

/// `[auth]`: no tokens means authentication is off.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AuthConfig {
    /// The bearer tokens.
    #[serde(default)]
    pub tokens: Vec<TokenConfig>,
}

/// `[tls]`: serve TLS when `cert_path` and `key_path` are set.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TlsConfig {
    /// PEM certificate chain of the server.
    #[serde(default)]
    pub cert_path: Option<PathBuf>,
    /// PEM private key of the server.
    #[serde(default)]
    pub key_path: Option<PathBuf>,
    /// PEM bundle of the CAs that sign client certificates; set: they are verified.
    #[serde(default)]
    pub client_ca_path: Option<PathBuf>,
    /// Refuse clients without a certificate (default true once `client_ca_path` is set).
    #[serde(default)]
    pub require_client_cert: Option<bool>,
}

/// `[safety]`: the daemon-wide timers of the safety rules.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SafetyConfig {
    /// Heartbeat window of a run that asks for none, s (10 ms to 60 s).
    pub heartbeat_window_s: f64,
    /// Lease timeout of an acquisition that asks for none, s (10 ms to 600 s).
    pub lease_timeout_s: f64,
}

/// The shortest and longest heartbeat window a run may have, s.
pub const HEARTBEAT_WINDOW_RANGE_S: (f64, f64) = (0.01, 60.0);
/// The shortest and longest lease timeout, s.
pub const LEASE_TIMEOUT_RANGE_S: (f64, f64) = (0.01, 600.0);

/// A task-space box, m.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorkspaceBox {
    /// Smallest x, m.
    pub x_min: f64,
    /// Largest x, m.
    pub x_max: f64,
    /// Smallest y, m.
    pub y_min: f64,
    /// Largest y, m.
    pub y_max: f64,
}

/// `[rigs.ID.limits]`: what every tick of a run on the rig is checked against. A breach
/// applies zero force at that tick, ends the run LIMIT_TRIP and latches the rig.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LimitsConfig {
    /// Largest |q̇_i| of a leg, m/s.
    #[serde(default = "default_velocity_max")]
    pub velocity_max_m_s: f64,
    /// The end effector must stay in this box (absent: only the legs' travel bounds it).
    #[serde(default)]
    pub workspace_m: Option<WorkspaceBox>,
    /// Largest condition number of the Jacobian (singularity proximity).
    #[serde(default = "default_condition_number_max")]
    pub condition_number_max: f64,
    /// Largest |e_i|, m (divergence).
    #[serde(default = "default_tracking_error_max")]
    pub tracking_error_max_m: f64,
    /// Largest |s_i| of a sliding-mode law (divergence).
    #[serde(default = "default_surface_max")]
    pub surface_max: f64,
}

fn default_velocity_max() -> f64 {
    1.0
}
fn default_condition_number_max() -> f64 {
    20.0
}
fn default_tracking_error_max() -> f64 {
    0.05
}
fn default_surface_max() -> f64 {
    10.0
}

impl Default for LimitsConfig {
    fn default() -> Self {
        LimitsConfig {
            velocity_max_m_s: default_velocity_max(),
            workspace_m: None,
            condition_number_max: default_condition_number_max(),
            tracking_error_max_m: default_tracking_error_max(),
            surface_max: default_surface_max(),
        }
    }
}

/// What a halted run applies.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SafePolicy {
    /// Zero force at the halt tick; the run ends there.
    ZeroForce,
    /// Hold the position at the halt with a PD law for `hold_s`, then end.
    Hold,
}

/// `[rigs.ID.safe_state]`: the rig's safe state.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SafeStateConfig {
    /// `zero_force` (default) or `hold`.
    pub policy: SafePolicy,
    /// How long a hold lasts after the halt, s (0-60).
    #[serde(default = "default_hold_s")]
    pub hold_s: f64,
    /// Hold stiffness, N/m.
    #[serde(default = "default_hold_kp")]
    pub kp_n_per_m: f64,
    /// Hold damping, N·s/m.
    #[serde(default = "default_hold_kd")]
    pub kd_n_s_per_m: f64,
}

fn default_hold_s() -> f64 {
    1.0
}
fn default_hold_kp() -> f64 {
    2000.0
}
fn default_hold_kd() -> f64 {
    200.0
}

impl Default for SafeStateConfig {
    fn default() -> Self {
        SafeStateConfig {
            policy: SafePolicy::ZeroForce,
            hold_s: default_hold_s(),
            kp_n_per_m: default_hold_kp(),
            kd_n_s_per_m: default_hold_kd(),
        }
    }
}

impl SafeStateConfig {
    /// The engine's safe state at control period `period_s`.
    pub fn engine(&self, period_s: f64) -> ckcm_engine::SafeState {
        match self.policy {
            SafePolicy::ZeroForce => ckcm_engine::SafeState::ZeroForce,
            SafePolicy::Hold => ckcm_engine::SafeState::Hold {
                kp_n_per_m: self.kp_n_per_m,
                kd_n_s_per_m: self.kd_n_s_per_m,
                ticks: (self.hold_s / period_s).round() as u64,
            },
        }
    }
}

/// Kinds of rig.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RigKindConfig {
    /// The in-process simulated 2-DOF CKCM.
    Simulated,
}

/// `[rigs.ID]`: one rig. Every field but `kind` defaults (Table 1, 10 substeps).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RigConfig {
    /// What drives it.
    pub kind: RigKindConfig,
    /// Plant model.
    #[serde(default)]
    pub model: ModelParams,
    /// Leg travel.
    #[serde(default)]
    pub legs: LegLimits,
    /// RK4 substeps per control period.
    #[serde(default = "default_substeps")]
    pub substeps: u32,
    /// Actuator force limit per joint, N (absent: no saturation).
    #[serde(default)]
    pub force_limit_n: Option<[f64; 2]>,
    /// Per-tick safety limits.
    #[serde(default)]
    pub limits: LimitsConfig,
    /// Whether ACCELERATED runs also need a heartbeat (REALTIME runs always do).
    #[serde(default)]
    pub deadman_accelerated: bool,
    /// What a halted run applies.
    #[serde(default)]
    pub safe_state: SafeStateConfig,
}

fn default_substeps() -> u32 {
    ckcm_plant_sim::sim::DEFAULT_SUBSTEPS
}

impl RigConfig {
    /// The simulation configuration of this rig (no disturbance, ideal sensors).
    pub fn sim_config(&self) -> SimConfig {
        SimConfig {
            model: self.model,
            legs: self.legs,
            substeps: self.substeps,
            ..SimConfig::default()
        }
    }

    /// The per-tick limits of this rig, for the engine.
    pub fn safety_limits(&self) -> ckcm_engine::SafetyLimits {
        let l = &self.limits;
        let inf = f64::INFINITY;
        ckcm_engine::SafetyLimits {
            leg_min_m: self.legs.min_m,
            leg_max_m: self.legs.max_m,
            velocity_max_m_s: l.velocity_max_m_s,
            workspace_m: l.workspace_m.map_or([-inf, inf, -inf, inf], |b| {
                [b.x_min, b.x_max, b.y_min, b.y_max]
            }),
            condition_number_max: l.condition_number_max,
            tracking_error_max_m: l.tracking_error_max_m,
            surface_max: l.surface_max,
        }
    }
}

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
}

/// Command-line values that override everything else.
#[derive(Clone, Debug, Default)]
pub struct Overrides {
    /// `--listen`.
    pub listen: Option<String>,
    /// `--data-dir`.
    pub data_dir: Option<PathBuf>,
    /// `--log-format`.
    pub log_format: Option<String>,
    /// `--allow-unauthenticated-remote` (only ever turns it on).
    pub allow_unauthenticated_remote: bool,
}

impl DaemonConfig {
    /// Loads the layers in order and validates the result; the error lists every
    /// problem found, one per entry.
    pub fn load(
        file: Option<&std::path::Path>,
        env: impl IntoIterator<Item = (String, String)>,
        overrides: &Overrides,
    ) -> Result<DaemonConfig, Vec<String>> {
        let mut builder = config::Config::builder().add_source(config::File::from_str(
            DEFAULTS_TOML,
            config::FileFormat::Toml,
        ));
        if let Some(path) = file {
            if !path.exists() {
                return Err(vec![format!("--config: no such file: {}", path.display())]);
            }
            builder = builder.add_source(
                config::File::from(path.to_path_buf()).format(config::FileFormat::Toml),
            );
        }
        let env: HashMap<String, String> = env.into_iter().collect();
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
        let set = |b: config::ConfigBuilder<config::builder::DefaultState>,
                   key: &str,
                   v: Option<String>| match v {
            Some(v) => b.set_override(key, v),
            None => Ok(b),
        };
        let built = (|| {
            let b = set(builder, "server.listen", overrides.listen.clone())?;
            let b = set(
                b,
                "server.data_dir",
                overrides.data_dir.as_ref().map(|p| p.display().to_string()),
            )?;
            let b = set(b, "server.log_format", overrides.log_format.clone())?;
            let b = if overrides.allow_unauthenticated_remote {
                b.set_override("server.allow_unauthenticated_remote", true)?
            } else {
                b
            };
            b.build()?.try_deserialize::<DaemonConfig>()
        })();
        let mut config = built.map_err(|e| vec![format!("config: {e}")])?;
        let mut errors = config.resolve_token_env(&env);
        errors.extend(config.validate());
        if errors.is_empty() {
            Ok(config)
        } else {
            Err(errors)
        }
    }

    /// Reads each `auth.tokens[i].token_env` from `env`; a missing or empty variable
    /// is an error.
    fn resolve_token_env(&mut self, env: &HashMap<String, String>) -> Vec<String> {
        let mut errors = Vec::new();
        for (i, t) in self.auth.tokens.iter_mut().enumerate() {
            let (Some(var), None) = (&t.token_env, &t.token) else {
                continue;
            };
            match env.get(var) {
                Some(v) if !v.is_empty() => t.resolved = Some(Secret::new(v.clone())),
                Some(_) => errors.push(format!(
                    "auth.tokens[{i}].token_env: environment variable {var} is empty"
                )),
                None => errors.push(format!(
                    "auth.tokens[{i}].token_env: environment variable {var} is not set"
                )),
            }
        }
        errors
    }

    /// The configured tokens as `(name, role, token)`, for the authenticator (validated).
    pub fn tokens(&self) -> Vec<(String, Role, String)> {
        self.auth
            .tokens
            .iter()
            .filter_map(|t| {
                Some((
                    t.name.clone(),
                    t.role.parse().ok()?,
                    t.secret()?.expose().to_owned(),
                ))
            })
            .collect()
    }

    /// Whether the listen address is not loopback and no token is configured, and
    /// `server.allow_unauthenticated_remote` lets that be.
    pub fn serves_remote_unauthenticated(&self) -> bool {
        self.auth.tokens.is_empty()
            && self
                .server
                .listen
                .parse::<SocketAddr>()
                .is_ok_and(|a| !a.ip().is_loopback())
    }

    fn validate_auth(&self, errors: &mut Vec<String>) {
        let mut names = HashMap::new();
        let mut tokens: Vec<(usize, &Secret)> = Vec::new();
        for (i, t) in self.auth.tokens.iter().enumerate() {
            let key = format!("auth.tokens[{i}]");
            if t.name.is_empty() {
                errors.push(format!("{key}.name: must not be empty"));
            } else if let Some(first) = names.insert(t.name.as_str(), i) {
                errors.push(format!(
                    "{key}.name: duplicate name `{}` (also auth.tokens[{first}])",
                    t.name
                ));
                names.insert(t.name.as_str(), first);
            }
            if let Err(e) = t.role.parse::<Role>() {
                errors.push(format!("{key}.role: {e}"));
            }
            match (&t.token, &t.token_env) {
                (Some(_), Some(_)) => errors.push(format!(
                    "{key}: give exactly one of token and token_env, not both"
                )),
                (None, None) => errors.push(format!(
                    "{key}: give exactly one of token (the value) and token_env (a variable holding it)"
                )),
                (None, Some(var)) if var.is_empty() => {
                    errors.push(format!("{key}.token_env: must name an environment variable"))
                }
                _ => {}
            }
            let field = if t.token.is_some() {
                "token"
            } else {
                "token_env"
            };
            if t.token.is_some() && t.token_env.is_some() {
                continue;
            }
            let Some(secret) = t.secret() else { continue };
            let chars = secret.expose().chars().count();
            if chars < MIN_TOKEN_CHARS {
                errors.push(format!(
                    "{key}.{field}: tokens must be at least {MIN_TOKEN_CHARS} characters, got {chars} (make one with `openssl rand -hex 32`)"
                ));
            } else if secret.expose().chars().any(|c| !c.is_ascii_graphic()) {
                errors.push(format!(
                    "{key}.{field}: tokens are printable ASCII without spaces"
                ));
            }
            if let Some((first, _)) = tokens.iter().find(|(_, s)| *s == secret) {
                errors.push(format!(
                    "{key}.{field}: same token as auth.tokens[{first}]; every holder needs their own"
                ));
            } else {
                tokens.push((i, secret));
            }
        }
    }

    /// Every rule the configuration breaks, as `field: rule` lines.
    pub fn validate(&self) -> Vec<String> {
        let mut errors = Vec::new();
        if self.server.listen.parse::<SocketAddr>().is_err() {
            errors.push(format!(
                "server.listen: must be an IP address and port such as 127.0.0.1:50051, got `{}`",
                self.server.listen
            ));
        }
        if self.serves_remote_unauthenticated() && !self.server.allow_unauthenticated_remote {
            errors.push(format!(
                "server.listen: `{}` is not a loopback address and no auth.tokens are configured; \
                 anyone who can reach it could command the rig: configure [auth] tokens, or set \
                 server.allow_unauthenticated_remote = true (--allow-unauthenticated-remote)",
                self.server.listen
            ));
        }
        if !(MIN_MESSAGE_BYTES..=MAX_MESSAGE_BYTES).contains(&self.server.max_message_bytes) {
            errors.push(format!(
                "server.max_message_bytes: must be {MIN_MESSAGE_BYTES} (1 KiB) to {MAX_MESSAGE_BYTES} (64 MiB), got {}",
                self.server.max_message_bytes
            ));
        }
        self.validate_auth(&mut errors);
        errors.extend(self.tls.validate());
        if self.server.data_dir.as_os_str().is_empty() {
            errors.push("server.data_dir: must not be empty".into());
        }
        if self.server.max_accelerated_runs == 0 {
            errors.push("server.max_accelerated_runs: must be ≥ 1, got 0".into());
        }
        if self.server.max_ticks == 0 {
            errors.push("server.max_ticks: must be ≥ 1, got 0".into());
        }
        if !(self.server.max_duration_s.is_finite() && self.server.max_duration_s > 0.0) {
            errors.push(format!(
                "server.max_duration_s: must be finite and > 0, got {}",
                self.server.max_duration_s
            ));
        }
        if self.server.realtime_priority > 99 {
            errors.push(format!(
                "server.realtime_priority: must be 0 (off) or a SCHED_FIFO priority 1-99, got {}",
                self.server.realtime_priority
            ));
        }
        let in_range = |v: f64, (lo, hi): (f64, f64)| v.is_finite() && v >= lo && v <= hi;
        if !in_range(self.safety.heartbeat_window_s, HEARTBEAT_WINDOW_RANGE_S) {
            errors.push(format!(
                "safety.heartbeat_window_s: must be between 0.01 and 60 s, got {}",
                self.safety.heartbeat_window_s
            ));
        }
        if !in_range(self.safety.lease_timeout_s, LEASE_TIMEOUT_RANGE_S) {
            errors.push(format!(
                "safety.lease_timeout_s: must be between 0.01 and 600 s, got {}",
                self.safety.lease_timeout_s
            ));
        }
        if self.rigs.is_empty() {
            errors.push("rigs: at least one rig must be configured".into());
        }
        for (id, rig) in &self.rigs {
            if id.is_empty()
                || !id
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
            {
                errors.push(format!(
                    "rigs.{id}: rig ids use letters, digits, `-` and `_` only"
                ));
            }
            for (field, rule) in rig.sim_config().validate() {
                errors.push(format!("rigs.{id}.{field}: {rule}"));
            }
            if let Some(limits) = rig.force_limit_n {
                for (i, v) in limits.iter().enumerate() {
                    if !(*v > 0.0) {
                        errors.push(format!(
                            "rigs.{id}.force_limit_n[{i}]: must be > 0, got {v}"
                        ));
                    }
                }
            }
            let l = &rig.limits;
            for (key, v) in [
                ("velocity_max_m_s", l.velocity_max_m_s),
                ("condition_number_max", l.condition_number_max),
                ("tracking_error_max_m", l.tracking_error_max_m),
                ("surface_max", l.surface_max),
            ] {
                // ∞ turns a check off; NaN or a bound ≤ 0 would trip every tick.
                if !(v > 0.0) {
                    errors.push(format!(
                        "rigs.{id}.limits.{key}: must be > 0 (inf: off), got {v}"
                    ));
                }
            }
            if l.condition_number_max > 0.0 && l.condition_number_max < 1.0 {
                errors.push(format!(
                    "rigs.{id}.limits.condition_number_max: a condition number is ≥ 1, got {}",
                    l.condition_number_max
                ));
            }
            let h = &rig.safe_state;
            if !(h.hold_s.is_finite() && (0.0..=60.0).contains(&h.hold_s)) {
                errors.push(format!(
                    "rigs.{id}.safe_state.hold_s: must be between 0 and 60 s, got {}",
                    h.hold_s
                ));
            }
            for (key, v) in [
                ("kp_n_per_m", h.kp_n_per_m),
                ("kd_n_s_per_m", h.kd_n_s_per_m),
            ] {
                if !(v.is_finite() && v >= 0.0) {
                    errors.push(format!(
                        "rigs.{id}.safe_state.{key}: must be finite and ≥ 0, got {v}"
                    ));
                }
            }
            if let Some(b) = l.workspace_m {
                for (key, v) in [
                    ("x_min", b.x_min),
                    ("x_max", b.x_max),
                    ("y_min", b.y_min),
                    ("y_max", b.y_max),
                ] {
                    if !v.is_finite() {
                        errors.push(format!(
                            "rigs.{id}.limits.workspace_m.{key}: must be finite, got {v}"
                        ));
                    }
                }
                if !(b.x_min < b.x_max && b.y_min < b.y_max) {
                    errors.push(format!(
                        "rigs.{id}.limits.workspace_m: needs x_min < x_max and y_min < y_max, got x {}..{}, y {}..{}",
                        b.x_min, b.x_max, b.y_min, b.y_max
                    ));
                }
            }
        }
        errors
    }

    /// The listen address (validated).
    pub fn listen_addr(&self) -> SocketAddr {
        self.server.listen.parse().expect("validated in load")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn load(
        toml: Option<&str>,
        env: &[(&str, &str)],
        overrides: &Overrides,
    ) -> Result<DaemonConfig, Vec<String>> {
        let dir = std::env::temp_dir().join(format!("ckcm-config-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = toml.map(|text| {
            // One file per call: tests run in parallel and texts may share a length.
            static NEXT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
            let n = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            let p = dir.join(format!("{n}.toml"));
            std::fs::write(&p, text).unwrap();
            p
        });
        DaemonConfig::load(
            path.as_deref(),
            env.iter().map(|(k, v)| (k.to_string(), v.to_string())),
            overrides,
        )
    }

    #[test]
    fn defaults_serve_one_simulated_rig_on_loopback() {
        let c = load(None, &[], &Overrides::default()).unwrap();
        assert_eq!(c.server.listen, "127.0.0.1:50051");
        assert_eq!(c.rigs.len(), 1);
        let rig = &c.rigs["sim0"];
        assert_eq!(rig.kind, RigKindConfig::Simulated);
        assert_eq!(rig.model, ModelParams::default());
        assert_eq!(rig.substeps, 10);
        assert_eq!(c.server.max_accelerated_runs, 4);
    }

    #[test]
    fn layers_apply_in_order_file_then_env_then_flags() {
        let toml = "[server]\nlisten = \"127.0.0.1:6000\"\nmax_accelerated_runs = 2\n[rigs.sim0]\nkind = \"simulated\"\nsubsteps = 4\n";
        let c = load(
            Some(toml),
            &[("CKCM__SERVER__MAX_ACCELERATED_RUNS", "7"), ("OTHER", "x")],
            &Overrides::default(),
        )
        .unwrap();
        assert_eq!(c.server.listen, "127.0.0.1:6000");
        assert_eq!(c.server.max_accelerated_runs, 7, "env beats file");
        assert_eq!(c.rigs["sim0"].substeps, 4);
        let flags = Overrides {
            listen: Some("127.0.0.1:0".into()),
            ..Overrides::default()
        };
        let c = load(
            Some(toml),
            &[("CKCM__SERVER__LISTEN", "127.0.0.1:7000")],
            &flags,
        )
        .unwrap();
        assert_eq!(c.server.listen, "127.0.0.1:0", "flags beat env");
    }

    #[test]
    fn the_shipped_example_config_loads() {
        let text = include_str!("../../deploy/ckcmd.example.toml");
        let c = load(Some(text), &[], &Overrides::default()).unwrap();
        assert!(c.rigs.len() >= 2, "{:?}", c.rigs.keys());
    }

    #[test]
    fn every_error_is_listed_at_once() {
        let toml = "[server]\nlisten = \"nowhere\"\nmax_accelerated_runs = 0\nmax_duration_s = -1\n[rigs.sim0]\nkind = \"simulated\"\nsubsteps = 0\nforce_limit_n = [10.0, -1.0]\n[rigs.sim0.model]\nm1_kg = -0.5\n";
        let errors = load(Some(toml), &[], &Overrides::default()).unwrap_err();
        let text = errors.join("\n");
        for field in [
            "server.listen",
            "server.max_accelerated_runs",
            "server.max_duration_s",
            "rigs.sim0.substeps",
            "rigs.sim0.force_limit_n[1]",
            "rigs.sim0.model.m1_kg",
        ] {
            assert!(text.contains(field), "{field} missing from:\n{text}");
        }
        assert_eq!(errors.len(), 6, "{text}");
    }

    #[test]
    fn typos_are_errors_not_silent_defaults() {
        let errors = load(
            Some("[server]\nlisten_addr = \"127.0.0.1:1\"\n"),
            &[],
            &Overrides::default(),
        )
        .unwrap_err();
        assert!(errors[0].contains("listen_addr"), "{errors:?}");
        let errors = load(
            Some("[rigs.sim0]\nkind = \"simulated\"\nsubstep = 3\n"),
            &[],
            &Overrides::default(),
        )
        .unwrap_err();
        assert!(errors[0].contains("substep"), "{errors:?}");
        let errors = load(None, &[], &Overrides::default()).map(|_| ());
        assert!(errors.is_ok());
        let missing = DaemonConfig::load(
            Some(std::path::Path::new("/nonexistent/ckcmd.toml")),
            Vec::new(),
            &Overrides::default(),
        )
        .unwrap_err();
        assert!(missing[0].starts_with("--config"), "{missing:?}");
    }

    fn errors_of(toml: &str, env: &[(&str, &str)]) -> Vec<String> {
        load(Some(toml), env, &Overrides::default()).unwrap_err()
    }

    const OP: &str = "operator-token-0123456789";

    #[test]
    fn the_container_config_needs_its_tokens_and_then_serves_every_interface() {
        let text = include_str!("../../deploy/ckcmd.docker.toml");
        let errors = load(Some(text), &[], &Overrides::default()).unwrap_err();
        assert_eq!(errors.len(), 2, "{errors:?}");
        assert!(
            errors[0].contains("CKCM_OPERATOR_TOKEN is not set"),
            "{errors:?}"
        );
        let c = load(
            Some(text),
            &[
                ("CKCM_OPERATOR_TOKEN", "operator-token-0123456789abcdef"),
                ("CKCM_VIEWER_TOKEN", "viewer-token-0123456789abcdef"),
            ],
            &Overrides::default(),
        )
        .unwrap();
        assert_eq!(c.server.listen, "0.0.0.0:50051");
        assert_eq!(c.tokens().len(), 2);
    }

    #[test]
    fn tokens_load_from_the_file_and_the_environment() {
        let toml = format!(
            "[[auth.tokens]]\nname = \"alice\"\nrole = \"operator\"\ntoken = \"{OP}\"\n[[auth.tokens]]\nname = \"dash\"\nrole = \"viewer\"\ntoken_env = \"DASH_TOKEN\"\n"
        );
        let c = load(
            Some(&toml),
            &[("DASH_TOKEN", "viewer-token-0123456789")],
            &Overrides::default(),
        )
        .unwrap();
        assert_eq!(
            c.tokens(),
            vec![
                ("alice".into(), Role::Operator, OP.into()),
                (
                    "dash".into(),
                    Role::Viewer,
                    "viewer-token-0123456789".into()
                ),
            ]
        );
        // Neither Debug nor the --check-config JSON shows a token.
        let shown = format!("{c:?}\n{}", serde_json::to_string(&c).unwrap());
        assert!(
            !shown.contains(OP) && !shown.contains("viewer-token"),
            "{shown}"
        );
        assert!(shown.contains("<redacted>") && shown.contains("DASH_TOKEN"));
    }

    #[test]
    fn token_env_must_name_a_set_non_empty_variable() {
        let toml = "[[auth.tokens]]\nname = \"dash\"\nrole = \"viewer\"\ntoken_env = \"CKCM_DASH_TOKEN\"\n";
        assert_eq!(
            errors_of(toml, &[]),
            ["auth.tokens[0].token_env: environment variable CKCM_DASH_TOKEN is not set"]
        );
        assert_eq!(
            errors_of(toml, &[("CKCM_DASH_TOKEN", "")]),
            ["auth.tokens[0].token_env: environment variable CKCM_DASH_TOKEN is empty"]
        );
        let short = errors_of(toml, &[("CKCM_DASH_TOKEN", "abc")]);
        assert!(
            short[0].starts_with(
                "auth.tokens[0].token_env: tokens must be at least 16 characters, got 3"
            ),
            "{short:?}"
        );
    }

    #[test]
    fn token_rules_are_listed_together_naming_each_entry() {
        let toml = format!(
            "[[auth.tokens]]\nname = \"alice\"\nrole = \"operator\"\ntoken = \"{OP}\"\n\
             [[auth.tokens]]\nname = \"alice\"\nrole = \"root\"\ntoken = \"{OP}\"\n\
             [[auth.tokens]]\nname = \"bob\"\nrole = \"viewer\"\ntoken = \"too-short\"\n\
             [[auth.tokens]]\nname = \"carol\"\nrole = \"viewer\"\n\
             [[auth.tokens]]\nname = \"dave\"\nrole = \"viewer\"\ntoken = \"{OP}-dave\"\ntoken_env = \"X\"\n"
        );
        let errors = errors_of(&toml, &[("X", "operator-token-from-env-x")]);
        let text = errors.join("\n");
        for expected in [
            "auth.tokens[1].name: duplicate name `alice` (also auth.tokens[0])",
            "auth.tokens[1].role: unknown role `root`: expected viewer or operator",
            "auth.tokens[1].token: same token as auth.tokens[0]",
            "auth.tokens[2].token: tokens must be at least 16 characters, got 9",
            "auth.tokens[3]: give exactly one of token (the value) and token_env",
            "auth.tokens[4]: give exactly one of token and token_env, not both",
        ] {
            assert!(
                text.contains(expected),
                "{expected:?} missing from:\n{text}"
            );
        }
        assert_eq!(errors.len(), 6, "{text}");
        assert!(!text.contains(OP) && !text.contains("too-short"), "{text}");
    }

    #[test]
    fn a_remote_address_needs_tokens_or_the_explicit_opt_out() {
        let remote = Overrides {
            listen: Some("0.0.0.0:50051".into()),
            ..Overrides::default()
        };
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
            let o = Overrides {
                listen: Some(loopback.into()),
                ..Overrides::default()
            };
            assert!(load(None, &[], &o).is_ok(), "{loopback}");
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
    fn tls_paths_come_in_pairs_and_must_exist() {
        let errors = errors_of("[tls]\nkey_path = \"/nonexistent/key.pem\"\n", &[]);
        let text = errors.join("\n");
        assert!(
            text.contains("tls.cert_path: must be set together with tls.key_path"),
            "{text}"
        );
        assert!(
            text.contains("tls.key_path: cannot read /nonexistent/key.pem"),
            "{text}"
        );
        let errors = errors_of("[tls]\nrequire_client_cert = false\n", &[]);
        assert!(
            errors[0].starts_with("tls.require_client_cert: needs tls.client_ca_path"),
            "{errors:?}"
        );
        let errors = errors_of("[tls]\nclient_ca_path = \"/nonexistent/ca.pem\"\n", &[]);
        let text = errors.join("\n");
        assert!(
            text.contains("tls.client_ca_path: client certificates need TLS"),
            "{text}"
        );
        assert!(text.contains("tls.client_ca_path: cannot read"), "{text}");
        let c = load(None, &[], &Overrides::default()).unwrap();
        assert!(!c.tls.enabled());
    }
}
