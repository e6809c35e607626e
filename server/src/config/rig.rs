//! `[rigs.ID]`: one rig's plant, its per-tick safety limits and its safe state, and
//! their conversions into what the engine runs (`SimConfig`, `SafetyLimits`,
//! `SafeState`).

use ckcm_control::FieldErrors;
use ckcm_control::params::short;
use ckcm_plant_sim::{LegLimits, ModelParams, SimConfig};
use serde::{Deserialize, Serialize};

use super::remote::RemoteConfig;

/// Kinds of rig: the recording's [`ckcm_recording::RigKind`], one enum from the
/// configuration (`kind = "simulated"` or `"remote"`: a rig behind the UDP rig protocol,
/// `[rigs.ID.remote]`, whose `model` and `legs` still describe its kinematics, for the
/// reference and the limits) to the manifest's `rig_kind`.
pub use ckcm_recording::RigKind;

/// The configuration's name of [`RigKind`].
pub type RigKindConfig = RigKind;

/// `[rigs.ID]`: one rig. Every field but `kind` defaults: the plant as `SimConfig`'s
/// defaults (Table 1, its substeps), the limits and safe state as theirs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RigConfig {
    /// What drives it.
    pub kind: RigKindConfig,
    /// Plant model.
    #[serde(default = "sim_default_model")]
    pub model: ModelParams,
    /// Leg travel.
    #[serde(default = "sim_default_legs")]
    pub legs: LegLimits,
    /// RK4 substeps per control period.
    #[serde(default = "sim_default_substeps")]
    pub substeps: u32,
    /// Actuator force limit per joint, N: always finite (a rig that names none gets
    /// [`DEFAULT_FORCE_LIMIT_N`]; `None` is refused by validation). Forces beyond it are
    /// clipped and the tick counted saturated.
    #[serde(default = "default_force_limit_n")]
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
    /// Where a remote rig is and how its link behaves (only with `kind = "remote"`).
    #[serde(default)]
    pub remote: Option<RemoteConfig>,
}

/// The force limit of a rig that names none, N per joint: far above the 26 N peak of the
/// paper's runs on the Table 1 rig (Tables 3-5 do not change), and finite, so that a
/// law with an absurd gain commands at most this much at its first tick.
pub const DEFAULT_FORCE_LIMIT_N: [f64; 2] = [100.0, 100.0];

fn default_force_limit_n() -> Option<[f64; 2]> {
    Some(DEFAULT_FORCE_LIMIT_N)
}

// A rig's plant is a `SimConfig` without disturbance or sensor model: its defaults are
// that struct's, read from it so the two cannot drift apart.
fn sim_default_model() -> ModelParams {
    SimConfig::default().model
}
fn sim_default_legs() -> LegLimits {
    SimConfig::default().legs
}
fn sim_default_substeps() -> u32 {
    SimConfig::default().substeps
}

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
/// applies zero force at that tick, ends the run LIMIT_TRIP and latches the rig. A key
/// left out takes its value from [`LimitsConfig::default`]. Each bound may be `inf` (the
/// check off), so the resolved config (`--check-config`) writes it as `"inf"`: JSON has
/// no infinity and would print `null`, which does not read back.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LimitsConfig {
    /// Largest |q̇_i| of a leg, m/s.
    #[serde(with = "ckcm_engine::json_float::bound")]
    pub velocity_max_m_s: f64,
    /// The end effector must stay in this box (absent: only the legs' travel bounds it).
    pub workspace_m: Option<WorkspaceBox>,
    /// Largest condition number of the Jacobian (singularity proximity).
    #[serde(with = "ckcm_engine::json_float::bound")]
    pub condition_number_max: f64,
    /// Largest |e_i|, m (divergence).
    #[serde(with = "ckcm_engine::json_float::bound")]
    pub tracking_error_max_m: f64,
    /// Largest |s_i| of a sliding-mode law (divergence).
    #[serde(with = "ckcm_engine::json_float::bound")]
    pub surface_max: f64,
    /// Largest |q̈_i| of a leg a streamed setpoint may ask for, m/s² (inf, the
    /// default: no bound; docs/setpoints.md). Checked by the setpoint gate only.
    #[serde(with = "ckcm_engine::json_float::bound")]
    pub acceleration_max_m_s2: f64,
}

impl Default for LimitsConfig {
    fn default() -> Self {
        LimitsConfig {
            velocity_max_m_s: 1.0,
            workspace_m: None,
            condition_number_max: 20.0,
            tracking_error_max_m: 0.05,
            surface_max: 10.0,
            acceleration_max_m_s2: f64::INFINITY,
        }
    }
}

/// What a halted run applies.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SafePolicy {
    /// Zero force at the halt tick; the run ends there.
    #[default]
    ZeroForce,
    /// Hold the position at the halt with a PD law for `hold_s`, then end.
    Hold,
}

/// The shortest and longest hold after a halt, s.
pub const HOLD_S_RANGE: (f64, f64) = (0.0, 60.0);

/// `[rigs.ID.safe_state]`: the rig's safe state. A key left out takes its value from
/// [`SafeStateConfig::default`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SafeStateConfig {
    /// `zero_force` (default) or `hold`.
    pub policy: SafePolicy,
    /// How long a hold lasts after the halt, s (within [`HOLD_S_RANGE`]).
    pub hold_s: f64,
    /// Hold stiffness, N/m.
    pub kp_n_per_m: f64,
    /// Hold damping, N·s/m.
    pub kd_n_s_per_m: f64,
}

impl Default for SafeStateConfig {
    fn default() -> Self {
        SafeStateConfig {
            policy: SafePolicy::ZeroForce,
            hold_s: 1.0,
            kp_n_per_m: 2000.0,
            kd_n_s_per_m: 200.0,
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
            acceleration_max_m_s2: l.acceleration_max_m_s2,
        }
    }

    /// Records every rule `[rigs.{id}]` breaks.
    pub(super) fn validate(&self, id: &str, errors: &mut FieldErrors) {
        if id.is_empty()
            || !id
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
        {
            errors.push(
                format!("rigs.{id}"),
                "rig ids use letters, digits, `-` and `_` only",
            );
        }
        errors.append(self.sim_config().validate().at(&format!("rigs.{id}")));
        match self.force_limit_n {
            Some(limits) => {
                for (i, v) in limits.iter().enumerate() {
                    if !(v.is_finite() && *v > 0.0) {
                        errors.push(
                            format!("rigs.{id}.force_limit_n[{i}]"),
                            format!(
                                "must be finite and > 0 (every rig has a force limit), got {}",
                                short(*v)
                            ),
                        );
                    }
                }
            }
            None => errors.push(
                format!("rigs.{id}.force_limit_n"),
                "is required (a finite force limit per joint, N)",
            ),
        }
        self.limits.validate(id, errors);
        self.safe_state.validate(id, errors);
        match (self.kind, &self.remote) {
            (RigKindConfig::Remote, Some(remote)) => remote.validate(id, errors),
            (RigKindConfig::Remote, None) => errors.push(
                format!("rigs.{id}.remote"),
                "is required for kind = \"remote\" (address, mode)",
            ),
            (RigKindConfig::Simulated, Some(_)) => errors.push(
                format!("rigs.{id}.remote"),
                "only a rig of kind = \"remote\" has a [remote] section",
            ),
            (RigKindConfig::Simulated, None) => {}
        }
    }
}

impl LimitsConfig {
    fn validate(&self, id: &str, errors: &mut FieldErrors) {
        for (key, v) in [
            ("velocity_max_m_s", self.velocity_max_m_s),
            ("condition_number_max", self.condition_number_max),
            ("tracking_error_max_m", self.tracking_error_max_m),
            ("surface_max", self.surface_max),
            ("acceleration_max_m_s2", self.acceleration_max_m_s2),
        ] {
            // ∞ turns a check off; NaN or a bound ≤ 0 would trip every tick.
            if !(v > 0.0) {
                errors.push(
                    format!("rigs.{id}.limits.{key}"),
                    format!("must be > 0 (inf: off), got {}", short(v)),
                );
            }
        }
        if self.condition_number_max > 0.0 && self.condition_number_max < 1.0 {
            errors.push(
                format!("rigs.{id}.limits.condition_number_max"),
                format!(
                    "a condition number is ≥ 1, got {}",
                    short(self.condition_number_max)
                ),
            );
        }
        if let Some(b) = self.workspace_m {
            for (key, v) in [
                ("x_min", b.x_min),
                ("x_max", b.x_max),
                ("y_min", b.y_min),
                ("y_max", b.y_max),
            ] {
                if !v.is_finite() {
                    errors.push(
                        format!("rigs.{id}.limits.workspace_m.{key}"),
                        format!("must be finite, got {}", short(v)),
                    );
                }
            }
            if !(b.x_min < b.x_max && b.y_min < b.y_max) {
                errors.push(
                    format!("rigs.{id}.limits.workspace_m"),
                    format!(
                        "needs x_min < x_max and y_min < y_max, got x {}..{}, y {}..{}",
                        short(b.x_min),
                        short(b.x_max),
                        short(b.y_min),
                        short(b.y_max)
                    ),
                );
            }
        }
    }
}

impl SafeStateConfig {
    fn validate(&self, id: &str, errors: &mut FieldErrors) {
        let (lo, hi) = HOLD_S_RANGE;
        if !(self.hold_s.is_finite() && (lo..=hi).contains(&self.hold_s)) {
            errors.push(
                format!("rigs.{id}.safe_state.hold_s"),
                format!(
                    "must be between {lo} and {hi} s, got {}",
                    short(self.hold_s)
                ),
            );
        }
        for (key, v) in [
            ("kp_n_per_m", self.kp_n_per_m),
            ("kd_n_s_per_m", self.kd_n_s_per_m),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                errors.push(
                    format!("rigs.{id}.safe_state.{key}"),
                    format!("must be finite and ≥ 0, got {}", short(v)),
                );
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Overrides;
    use crate::config::tests::{errors_of, load};

    #[test]
    fn a_rig_takes_the_simulation_defaults_and_its_own_limits() {
        let c = load(None, &[], &Overrides::default()).unwrap();
        let rig = &c.rigs["sim0"];
        let sim = SimConfig::default();
        assert_eq!(
            (rig.model, rig.legs, rig.substeps),
            (sim.model, sim.legs, sim.substeps)
        );
        assert_eq!(rig.limits, LimitsConfig::default());
        assert_eq!(rig.safe_state, SafeStateConfig::default());
        let c = load(
            Some("[rigs.sim0]\nkind = \"simulated\"\n[rigs.sim0.limits]\nsurface_max = 3.0\n[rigs.sim0.safe_state]\nhold_s = 2.0\n"),
            &[],
            &Overrides::default(),
        )
        .unwrap();
        let rig = &c.rigs["sim0"];
        assert_eq!(rig.limits.surface_max, 3.0);
        assert_eq!(rig.limits.velocity_max_m_s, 1.0);
        assert_eq!(rig.safe_state.policy, SafePolicy::ZeroForce);
        assert_eq!(rig.safe_state.hold_s, 2.0);
    }

    #[test]
    fn limit_and_safe_state_rules_name_their_keys() {
        let errors = errors_of(
            "[rigs.sim0]\nkind = \"simulated\"\n[rigs.sim0.limits]\nsurface_max = 0.0\ncondition_number_max = 0.5\nworkspace_m = { x_min = 1.0, x_max = 0.0, y_min = -1.0, y_max = 0.0 }\n[rigs.sim0.safe_state]\npolicy = \"hold\"\nhold_s = 61.0\nkd_n_s_per_m = -1.0\n",
            &[],
        );
        assert_eq!(
            errors.iter().map(ToString::to_string).collect::<Vec<_>>(),
            [
                "rigs.sim0.limits.surface_max: must be > 0 (inf: off), got 0",
                "rigs.sim0.limits.condition_number_max: a condition number is ≥ 1, got 0.5",
                "rigs.sim0.limits.workspace_m: needs x_min < x_max and y_min < y_max, got x 1..0, y -1..0",
                "rigs.sim0.safe_state.hold_s: must be between 0 and 60 s, got 61",
                "rigs.sim0.safe_state.kd_n_s_per_m: must be finite and ≥ 0, got -1",
            ]
        );
    }

    #[test]
    fn every_rig_has_a_finite_force_limit() {
        let c = load(None, &[], &Overrides::default()).unwrap();
        assert_eq!(c.rigs["sim0"].force_limit_n, Some(DEFAULT_FORCE_LIMIT_N));
        assert_eq!(DEFAULT_FORCE_LIMIT_N, [100.0, 100.0]);
        let errors = errors_of(
            "[rigs.sim0]\nkind = \"simulated\"\nforce_limit_n = [inf, -1e308]\n",
            &[],
        );
        assert_eq!(
            errors.iter().map(ToString::to_string).collect::<Vec<_>>(),
            [
                "rigs.sim0.force_limit_n[0]: must be finite and > 0 (every rig has a force limit), got inf",
                "rigs.sim0.force_limit_n[1]: must be finite and > 0 (every rig has a force limit), got -1e308",
            ]
        );
        let mut rig = c.rigs["sim0"].clone();
        rig.force_limit_n = None;
        let mut errors = FieldErrors::none();
        rig.validate("sim0", &mut errors);
        assert_eq!(
            errors.iter().map(ToString::to_string).collect::<Vec<_>>(),
            ["rigs.sim0.force_limit_n: is required (a finite force limit per joint, N)"]
        );
    }
}
