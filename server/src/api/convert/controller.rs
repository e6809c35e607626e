//! Controller specifications and switching functions, the CreateController and
//! UpdateController requests built on them, and the controller view.
//!
//! A specification is checked once, here, by building the controller the daemon would
//! build (so the rules only building checks, K2 (I + αC) invertible, are caught too),
//! and every rule is reported under its request field. The daemon builds it again from
//! the same configuration: that check cannot disagree with this one.

use crate::daemon::{ControllerId, LeaseId, RigId};
use ckcm_control::params::short;
use ckcm_control::{
    Controller, ControllerConfig, CustomLawParams, LawKind, LawParams, LinearParams, NftsmcParams,
    SmcParams, Switching, SynLinearParams, SyncKind, VelocitySource,
};
use ckcm_proto::v1 as pb;
use pb::law_gains::Gains;

use super::enums::known;
use super::{AtField, FieldErrors, FromProto, ToProto, id, optional_id, required};
use crate::daemon::{ControllerView, CustomLawView, DeclaredParam, DryRun};

/// Absent: sign. `phi` must be finite, and > 0 for SAT and TANH.
impl FromProto<Option<pb::Switching>> for Switching {
    fn from_proto(s: Option<pb::Switching>) -> Result<Self, FieldErrors> {
        let Some(pb::Switching { kind, phi }) = s else {
            return Ok(Switching::Sign);
        };
        let switching = match known(kind, "switching kind").at("kind")? {
            pb::switching::Kind::Unspecified | pb::switching::Kind::Sign => Switching::Sign,
            pb::switching::Kind::Sat => Switching::Sat { phi },
            pb::switching::Kind::Tanh => Switching::Tanh { phi },
        };
        let bounded = switching.phi().is_some();
        if !(phi.is_finite() && (!bounded || phi > 0.0)) {
            let rule = if bounded {
                "must be finite and > 0 with KIND_SAT or KIND_TANH"
            } else {
                "must be finite (it is unused with KIND_SIGN)"
            };
            return Err(FieldErrors::new(
                "phi",
                format!("{rule}, got {}", short(phi)),
            ));
        }
        Ok(switching)
    }
}

impl ToProto for Switching {
    type Proto = pb::Switching;

    fn to_proto(&self) -> pb::Switching {
        let (kind, phi) = match *self {
            Switching::Sign => (pb::switching::Kind::Sign, 0.0),
            Switching::Sat { phi } => (pb::switching::Kind::Sat, phi),
            Switching::Tanh { phi } => (pb::switching::Kind::Tanh, phi),
        };
        pb::Switching {
            kind: kind.into(),
            phi,
        }
    }
}

/// The field of the law's gains message (`spec.gains.<this>`).
fn gains_field(kind: LawKind) -> &'static str {
    match kind {
        LawKind::Linear => "linear",
        LawKind::TdeLinear => "tde_linear",
        LawKind::SynTdeLinear => "syn_tde_linear",
        LawKind::SynTdeSmc => "syn_tde_smc",
        LawKind::SynTdeNftsmc => "syn_tde_nftsmc",
        LawKind::Custom => "custom",
    }
}

/// The ControllerSpec field that a field of the domain's validation stands for.
fn spec_field(kind: LawKind, field: &str) -> String {
    if field.starts_with("period_s") || field.starts_with("preload_n") || field == "n" {
        return field.to_owned();
    }
    // The ratio rule `p1/q1` is named by its numerator, a real request field.
    let field = field.split_once('/').map_or(field, |(p, _)| p);
    let field = field
        .strip_prefix("mbar")
        .map_or_else(|| field.to_owned(), |rest| format!("mbar_kg{rest}"));
    format!("gains.{}.{field}", gains_field(kind))
}

/// The ControllerSpec field a custom law's validation field stands for:
/// `law.custom.params.kp` → `gains.custom.params.kp`; `period_s` stays.
pub fn custom_spec_field(field: &str) -> String {
    match field.strip_prefix("law.custom") {
        Some(rest) => format!("gains.custom{rest}"),
        None => field.to_owned(),
    }
}

/// Every rule `config` breaks for a 2-DOF rig, named by ControllerSpec field.
fn check(config: &ControllerConfig) -> Result<(), FieldErrors> {
    if config.law.kind() == LawKind::Custom {
        // The module's digest is the daemon's to fill in; the rest is checked here.
        return match config.validate(2) {
            Ok(()) => Ok(()),
            Err(errors) => FieldErrors::all(
                errors
                    .into_iter()
                    .filter(|e| e.field != "law.custom.module_sha256")
                    .map(|e| (custom_spec_field(&e.field), e.rule)),
            ),
        };
    }
    match Controller::<2>::new(config) {
        Ok(_) => Ok(()),
        Err(errors) => {
            let kind = config.law.kind();
            FieldErrors::all(
                errors
                    .into_iter()
                    .map(|e| (spec_field(kind, &e.field), e.rule)),
            )
        }
    }
}

/// A custom law's parameters (its module named by no digest yet) and its module's bytes
/// (empty: none given).
fn custom_from_proto(law: pb::CustomLaw) -> (CustomLawParams, Vec<u8>) {
    let pb::CustomLaw {
        module,
        params,
        fuel_per_tick,
    } = law;
    let params = CustomLawParams {
        module_sha256: String::new(),
        params: params.into_iter().collect(),
        fuel_per_tick: (fuel_per_tick != 0).then_some(fuel_per_tick),
    };
    (params, module)
}

fn law_from_proto(gains: Gains) -> Result<LawParams, FieldErrors> {
    Ok(match gains {
        Gains::Custom(law) => LawParams::Custom(custom_from_proto(law).0),
        Gains::Linear(pb::LinearGains { mbar_kg, kp, kd }) => LawParams::Linear(LinearParams {
            mbar: mbar_kg,
            kp,
            kd,
        }),
        Gains::TdeLinear(pb::LinearGains { mbar_kg, kp, kd }) => {
            LawParams::TdeLinear(LinearParams {
                mbar: mbar_kg,
                kp,
                kd,
            })
        }
        Gains::SynTdeLinear(pb::SynLinearGains {
            mbar_kg,
            kp,
            kd,
            alpha,
        }) => LawParams::SynTdeLinear(SynLinearParams {
            mbar: mbar_kg,
            kp,
            kd,
            alpha,
        }),
        Gains::SynTdeSmc(pb::SmcGains {
            mbar_kg,
            k1,
            ke,
            ksw,
            alpha,
            switching,
        }) => LawParams::SynTdeSmc(SmcParams {
            mbar: mbar_kg,
            k1,
            ke,
            ksw,
            alpha,
            switching: Switching::from_proto(switching).at("gains.syn_tde_smc.switching")?,
        }),
        Gains::SynTdeNftsmc(pb::NftsmcGains {
            mbar_kg,
            p1,
            q1,
            p2,
            q2,
            k1,
            k2,
            k,
            ksw,
            alpha,
            switching,
        }) => LawParams::SynTdeNftsmc(NftsmcParams {
            mbar: mbar_kg,
            p1,
            q1,
            p2,
            q2,
            k1,
            k2,
            k,
            ksw,
            alpha,
            switching: Switching::from_proto(switching).at("gains.syn_tde_nftsmc.switching")?,
        }),
    })
}

/// A specification as a request gives it: the configuration, validated for a 2-DOF rig
/// as far as it goes without a module, and a custom law's module bytes.
#[derive(Clone, Debug, PartialEq)]
pub struct SpecRequest {
    /// The configuration; a custom law's `module_sha256` is empty until the daemon
    /// compiles the module.
    pub config: ControllerConfig,
    /// A custom law's module (the .wasm bytes), if the request gave one.
    pub module: Option<Vec<u8>>,
}

/// A specification, validated for a 2-DOF rig, with a custom law's module bytes.
impl FromProto<pb::ControllerSpec> for SpecRequest {
    fn from_proto(mut spec: pb::ControllerSpec) -> Result<Self, FieldErrors> {
        let module = match spec.gains.as_mut().and_then(|g| g.gains.as_mut()) {
            Some(Gains::Custom(law)) => Some(std::mem::take(&mut law.module)),
            _ => None,
        };
        let config = ControllerConfig::from_proto(spec)?;
        Ok(SpecRequest {
            config,
            module: module.filter(|m| !m.is_empty()),
        })
    }
}

/// A specification, validated for a 2-DOF rig (a custom law's module bytes, if any, are
/// not kept: [`SpecRequest`] keeps them).
impl FromProto<pb::ControllerSpec> for ControllerConfig {
    fn from_proto(spec: pb::ControllerSpec) -> Result<Self, FieldErrors> {
        let pb::ControllerSpec {
            gains,
            period_s,
            sync,
            velocity,
            preload_n,
        } = spec;
        let gains = gains.and_then(|pb::LawGains { gains }| gains).ok_or_else(|| {
            FieldErrors::new(
                "gains",
                "one law's gains are required (linear, tde_linear, syn_tde_linear, syn_tde_smc, syn_tde_nftsmc or custom)",
            )
        })?;
        let config = ControllerConfig {
            law: law_from_proto(gains)?,
            period_s,
            sync: SyncKind::from_proto(sync).at("sync")?,
            velocity: VelocitySource::from_proto(velocity).at("velocity")?,
            preload_n: (!preload_n.is_empty()).then_some(preload_n),
        };
        check(&config)?;
        Ok(config)
    }
}

impl ToProto for ControllerConfig {
    type Proto = pb::ControllerSpec;

    fn to_proto(&self) -> pb::ControllerSpec {
        let ControllerConfig {
            law,
            period_s,
            sync,
            velocity,
            preload_n,
        } = self;
        let linear = |p: &LinearParams| pb::LinearGains {
            mbar_kg: p.mbar.clone(),
            kp: p.kp.clone(),
            kd: p.kd.clone(),
        };
        let gains = match law {
            LawParams::Linear(p) => Gains::Linear(linear(p)),
            LawParams::TdeLinear(p) => Gains::TdeLinear(linear(p)),
            LawParams::SynTdeLinear(p) => Gains::SynTdeLinear(pb::SynLinearGains {
                mbar_kg: p.mbar.clone(),
                kp: p.kp.clone(),
                kd: p.kd.clone(),
                alpha: p.alpha.clone(),
            }),
            LawParams::SynTdeSmc(p) => Gains::SynTdeSmc(pb::SmcGains {
                mbar_kg: p.mbar.clone(),
                k1: p.k1.clone(),
                ke: p.ke.clone(),
                ksw: p.ksw.clone(),
                alpha: p.alpha.clone(),
                switching: Some(p.switching.to_proto()),
            }),
            // The module's bytes are never echoed (the view's `custom` names the module).
            LawParams::Custom(p) => Gains::Custom(pb::CustomLaw {
                module: Vec::new(),
                params: p.params.iter().map(|(k, v)| (k.clone(), *v)).collect(),
                fuel_per_tick: p.fuel_per_tick.unwrap_or(0),
            }),
            LawParams::SynTdeNftsmc(p) => Gains::SynTdeNftsmc(pb::NftsmcGains {
                mbar_kg: p.mbar.clone(),
                p1: p.p1,
                q1: p.q1,
                p2: p.p2,
                q2: p.q2,
                k1: p.k1.clone(),
                k2: p.k2.clone(),
                k: p.k.clone(),
                ksw: p.ksw.clone(),
                alpha: p.alpha.clone(),
                switching: Some(p.switching.to_proto()),
            }),
        };
        pb::ControllerSpec {
            gains: Some(pb::LawGains { gains: Some(gains) }),
            period_s: *period_s,
            sync: sync.to_proto().into(),
            velocity: velocity.to_proto().into(),
            preload_n: preload_n.clone().unwrap_or_default(),
        }
    }
}

/// What a new controller is made of.
#[derive(Clone, Debug, PartialEq)]
pub enum ControllerSource {
    /// A law's Table 2 preset with its switching function, or explicit gains.
    Config(Box<ControllerConfig>),
    /// A custom law: its configuration (no digest yet) and its module's bytes.
    Custom(Box<ControllerConfig>, Vec<u8>),
    /// A preset a tuning stored, by name.
    Tuned(String),
}

/// A CreateController request: the rig and the validated configuration it asks for.
#[derive(Clone, Debug, PartialEq)]
pub struct CreateController {
    /// The rig.
    pub rig_id: RigId,
    /// What it is made of.
    pub source: ControllerSource,
}

impl TryFrom<pb::CreateControllerRequest> for CreateController {
    type Error = FieldErrors;

    fn try_from(req: pb::CreateControllerRequest) -> Result<Self, FieldErrors> {
        use pb::create_controller_request::Source;
        let pb::CreateControllerRequest {
            rig_id,
            source,
            preset_switching,
        } = req;
        let rig_id = id::<RigId>("rig_id", rig_id)?;
        // Checked whenever given, so that no bad value is taken silently.
        let preset_switching = Switching::from_proto(preset_switching).at("preset_switching")?;
        let config = match source {
            Some(Source::Preset(law)) => {
                let kind = LawKind::from_proto(law).at("preset")?;
                let mut config = ControllerConfig::paper(kind, 2);
                config.law.set_switching(preset_switching);
                check(&config).at("preset")?;
                config
            }
            Some(Source::Spec(spec)) => {
                let SpecRequest { config, module } = SpecRequest::from_proto(spec).at("spec")?;
                if config.law.kind() == LawKind::Custom {
                    let module = module.ok_or_else(|| {
                        FieldErrors::new(
                            "spec.gains.custom.module",
                            "required: the module's bytes (a .wasm file of at most 1 MiB)",
                        )
                    })?;
                    return Ok(CreateController {
                        rig_id,
                        source: ControllerSource::Custom(Box::new(config), module),
                    });
                }
                config
            }
            Some(Source::TunedPreset(name)) => {
                if name.is_empty() {
                    return Err(FieldErrors::new("tuned_preset", "must name a preset"));
                }
                return Ok(CreateController {
                    rig_id,
                    source: ControllerSource::Tuned(name),
                });
            }
            None => {
                return Err(FieldErrors::new(
                    "source",
                    "give `preset` (a law), `spec` (explicit gains) or `tuned_preset` (a tuning's preset)",
                ));
            }
        };
        Ok(CreateController {
            rig_id,
            source: ControllerSource::Config(Box::new(config)),
        })
    }
}

/// An UpdateController request.
#[derive(Clone, Debug, PartialEq)]
pub struct UpdateController {
    /// The controller.
    pub controller_id: ControllerId,
    /// Its new configuration, validated (a custom law's digest empty: the daemon fills
    /// it in from `module`, or keeps the controller's).
    pub config: ControllerConfig,
    /// A custom law's new module; absent: the controller's stays.
    pub module: Option<Vec<u8>>,
    /// The lease the caller holds on the controller's rig.
    pub lease_id: Option<LeaseId>,
}

impl TryFrom<pb::UpdateControllerRequest> for UpdateController {
    type Error = FieldErrors;

    fn try_from(req: pb::UpdateControllerRequest) -> Result<Self, FieldErrors> {
        let pb::UpdateControllerRequest {
            controller_id,
            spec,
            lease_id,
        } = req;
        let controller_id = id::<ControllerId>("controller_id", controller_id)?;
        let lease_id = optional_id::<LeaseId>("lease_id", lease_id)?;
        let SpecRequest { config, module } = required(spec)
            .and_then(SpecRequest::from_proto)
            .at("spec")?;
        Ok(UpdateController {
            controller_id,
            config,
            module,
            lease_id,
        })
    }
}

impl From<&ControllerView> for pb::Controller {
    fn from(c: &ControllerView) -> Self {
        let ControllerView {
            id,
            rig_id,
            config,
            active_run,
            custom,
        } = c;
        pb::Controller {
            id: id.to_string(),
            rig_id: rig_id.clone(),
            law: config.law.kind().to_proto().into(),
            spec: Some(config.to_proto()),
            active_run_id: active_run.clone().unwrap_or_default(),
            custom: custom.as_ref().map(pb::CustomLawInfo::from),
        }
    }
}

impl From<&CustomLawView> for pb::CustomLawInfo {
    fn from(c: &CustomLawView) -> Self {
        let CustomLawView {
            module_sha256,
            module_size_bytes,
            declared_params,
            params,
            fuel_per_tick,
            dry_run,
        } = c;
        pb::CustomLawInfo {
            module_sha256: module_sha256.clone(),
            module_size_bytes: *module_size_bytes,
            declared_params: declared_params
                .iter()
                .map(|d| {
                    let DeclaredParam {
                        name,
                        default,
                        min,
                        max,
                    } = d;
                    pb::CustomParamDecl {
                        name: name.clone(),
                        default: *default,
                        min: *min,
                        max: *max,
                    }
                })
                .collect(),
            params: params.iter().map(|(k, v)| (k.clone(), *v)).collect(),
            fuel_per_tick: *fuel_per_tick,
            dry_run: dry_run.as_ref().map(|d| {
                let DryRun {
                    duration_s,
                    ticks,
                    trajectory,
                    aate_mm,
                    max_abs_force_n,
                } = d;
                pb::CustomDryRun {
                    duration_s: *duration_s,
                    ticks: *ticks,
                    trajectory: trajectory.clone(),
                    aate_mm: aate_mm.clone(),
                    max_abs_force_n: *max_abs_force_n,
                }
            }),
        }
    }
}

#[cfg(test)]
#[path = "controller_tests.rs"]
mod tests;
