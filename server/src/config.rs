//! The daemon's configuration: compiled-in defaults, then a TOML file, then
//! `CKCM__SECTION__KEY` environment variables, then command-line flags; typed, and
//! validated as a whole before any port is bound.

use std::collections::BTreeMap;
use std::net::SocketAddr;
use std::path::PathBuf;

use ckcm_plant_sim::{LegLimits, ModelParams, SimConfig};
use serde::{Deserialize, Serialize};

/// The defaults, as a TOML document (also what `deploy/ckcmd.example.toml` spells out).
pub const DEFAULTS_TOML: &str = r#"
[server]
listen = "127.0.0.1:50051"
data_dir = "ckcm-data"
max_accelerated_runs = 4
max_duration_s = 3600.0
log_format = "text"
realtime_priority = 80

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
    /// Log format.
    pub log_format: LogFormat,
    /// SCHED_FIFO priority (1-99) of REALTIME run threads; 0 keeps normal scheduling.
    pub realtime_priority: u8,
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
    pub fn safety_limits(&self) -> crate::engine::SafetyLimits {
        let l = &self.limits;
        let inf = f64::INFINITY;
        crate::engine::SafetyLimits {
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
        let env: config::Map<String, String> = env
            .into_iter()
            .filter(|(k, _)| k.starts_with("CKCM__"))
            .collect();
        builder = builder.add_source(
            config::Environment::with_prefix("CKCM")
                .prefix_separator("__")
                .separator("__")
                .try_parsing(true)
                .source(Some(env)),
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
            b.build()?.try_deserialize::<DaemonConfig>()
        })();
        let config = built.map_err(|e| vec![format!("config: {e}")])?;
        let errors = config.validate();
        if errors.is_empty() {
            Ok(config)
        } else {
            Err(errors)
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
        if self.server.data_dir.as_os_str().is_empty() {
            errors.push("server.data_dir: must not be empty".into());
        }
        if self.server.max_accelerated_runs == 0 {
            errors.push("server.max_accelerated_runs: must be ≥ 1, got 0".into());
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
            let p = dir.join(format!("{:x}.toml", text.len() * 31 + env.len()));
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
}
