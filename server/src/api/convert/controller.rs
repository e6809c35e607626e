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
mod tests {
    use super::*;

    fn create(req: &pb::CreateControllerRequest) -> Result<ControllerConfig, FieldErrors> {
        CreateController::try_from(req.clone()).map(|c| match c.source {
            ControllerSource::Config(config) => *config,
            ControllerSource::Tuned(name) => panic!("a tuned preset `{name}`"),
            ControllerSource::Custom(..) => panic!("a custom law"),
        })
    }

    #[test]
    fn presets_of_every_law_convert_and_round_trip() {
        for law in [
            pb::Law::Linear,
            pb::Law::TdeLinear,
            pb::Law::SynTdeLinear,
            pb::Law::SynTdeSmc,
            pb::Law::SynTdeNftsmc,
        ] {
            let req = pb::CreateControllerRequest {
                rig_id: "sim0".into(),
                source: Some(pb::create_controller_request::Source::Preset(law.into())),
                preset_switching: None,
            };
            let config = create(&req).unwrap();
            assert_eq!(config.law.kind().to_proto(), law);
            let back = ControllerConfig::from_proto(config.to_proto()).unwrap();
            assert_eq!(back, config);
        }
    }

    #[test]
    fn bad_gains_name_the_request_field() {
        let mut spec = ControllerConfig::paper(LawKind::SynTdeNftsmc, 2).to_proto();
        if let Some(pb::LawGains {
            gains: Some(Gains::SynTdeNftsmc(g)),
        }) = &mut spec.gains
        {
            g.p2 = 10;
            g.mbar_kg[1] = f64::NAN;
        }
        let req = pb::CreateControllerRequest {
            rig_id: "sim0".into(),
            source: Some(pb::create_controller_request::Source::Spec(spec)),
            preset_switching: None,
        };
        let message = create(&req).unwrap_err().to_string();
        assert!(
            message
                .contains("spec.gains.syn_tde_nftsmc.p2: must be a positive odd integer, got 10"),
            "{message}"
        );
        assert!(
            message.contains("spec.gains.syn_tde_nftsmc.mbar_kg[1]: must be finite and > 0"),
            "{message}"
        );
        let none = pb::CreateControllerRequest::default();
        assert!(
            create(&none)
                .unwrap_err()
                .to_string()
                .starts_with("source:")
        );
    }

    fn message(e: FieldErrors) -> String {
        e.to_string()
    }

    fn nftsmc_request(edit: impl Fn(&mut pb::NftsmcGains)) -> pb::CreateControllerRequest {
        let mut spec = ControllerConfig::paper(LawKind::SynTdeNftsmc, 2).to_proto();
        if let Some(pb::LawGains {
            gains: Some(Gains::SynTdeNftsmc(g)),
        }) = &mut spec.gains
        {
            edit(g);
        }
        pb::CreateControllerRequest {
            rig_id: "sim0".into(),
            source: Some(pb::create_controller_request::Source::Spec(spec)),
            preset_switching: None,
        }
    }

    #[test]
    fn exponent_ratio_and_k2_errors_name_request_fields() {
        let m = message(create(&nftsmc_request(|g| (g.p1, g.q1) = (17, 19))).unwrap_err());
        assert!(
            m.starts_with("spec.gains.syn_tde_nftsmc.p1: must satisfy 1 < p1/q1 < 2"),
            "{m}"
        );
        // 2q overflows i64 here (a panic in debug builds), and p/q rounds to 1 in f64.
        let huge = nftsmc_request(|g| (g.p2, g.q2) = (i64::MAX, i64::MAX - 2));
        let m = message(create(&huge).unwrap_err());
        assert!(m.starts_with("spec.gains.syn_tde_nftsmc.p2: "), "{m}");
        // K2 (I + αC) singular in floating point, or with an infinite inverse: was
        // refused as `k2` (no request field) or accepted.
        for k2 in [[5e-324, 5e-324], [1e300, 5e-324]] {
            let m = message(create(&nftsmc_request(|g| g.k2 = k2.to_vec())).unwrap_err());
            assert!(
                m.starts_with("spec.gains.syn_tde_nftsmc.k2: K2 (I + αC) must be invertible"),
                "{k2:?}: {m}"
            );
        }
    }

    #[test]
    fn switching_phi_is_checked_wherever_it_is_given() {
        let sw = |kind: pb::switching::Kind, phi: f64| pb::Switching {
            kind: kind.into(),
            phi,
        };
        let preset = |law: pb::Law, s: pb::Switching| pb::CreateControllerRequest {
            rig_id: "sim0".into(),
            source: Some(pb::create_controller_request::Source::Preset(law.into())),
            preset_switching: Some(s),
        };
        use pb::switching::Kind;
        for req in [
            // Was refused as `preset.gains.syn_tde_smc.switching.phi`.
            preset(pb::Law::SynTdeSmc, sw(Kind::Tanh, 0.0)),
            // Were accepted: a NaN taken silently.
            preset(pb::Law::Linear, sw(Kind::Sat, f64::NAN)),
            preset(pb::Law::SynTdeNftsmc, sw(Kind::Sign, f64::NAN)),
            pb::CreateControllerRequest {
                preset_switching: Some(sw(Kind::Sat, f64::INFINITY)),
                ..nftsmc_request(|_| {})
            },
        ] {
            let m = message(create(&req).unwrap_err());
            assert!(m.starts_with("preset_switching.phi: must be finite"), "{m}");
        }
        // What `ckcmctl paper --switching sat:PHI` sends for every law stays accepted.
        assert!(create(&preset(pb::Law::Linear, sw(Kind::Sat, 0.01))).is_ok());
        let bad_gains = nftsmc_request(|g| g.switching = Some(sw(Kind::Sat, -1.0)));
        let m = message(create(&bad_gains).unwrap_err());
        assert!(
            m.starts_with("spec.gains.syn_tde_nftsmc.switching.phi: must be finite and > 0"),
            "{m}"
        );
    }

    #[test]
    fn an_update_needs_a_spec_and_names_its_fields() {
        let update = |spec| {
            UpdateController::try_from(pb::UpdateControllerRequest {
                controller_id: "ctl-1".into(),
                spec,
                lease_id: String::new(),
            })
        };
        assert_eq!(update(None).unwrap_err().to_string(), "spec: is required");
        let mut spec = ControllerConfig::paper(LawKind::Linear, 2).to_proto();
        spec.period_s = 0.0;
        spec.sync = 7;
        assert_eq!(
            update(Some(spec.clone())).unwrap_err().to_string(),
            "spec.sync: unknown sync matrix 7"
        );
        spec.sync = 0;
        let m = update(Some(spec)).unwrap_err().to_string();
        assert!(
            m.starts_with("spec.period_s: must be finite and > 0"),
            "{m}"
        );
        let ok = update(Some(ControllerConfig::paper(LawKind::Linear, 2).to_proto())).unwrap();
        assert_eq!(ok.lease_id, None);
    }

    fn custom_request(law: pb::CustomLaw, period_s: f64) -> pb::CreateControllerRequest {
        pb::CreateControllerRequest {
            rig_id: "sim0".into(),
            source: Some(pb::create_controller_request::Source::Spec(
                pb::ControllerSpec {
                    gains: Some(pb::LawGains {
                        gains: Some(Gains::Custom(law)),
                    }),
                    period_s,
                    ..Default::default()
                },
            )),
            preset_switching: None,
        }
    }

    #[test]
    fn a_custom_law_keeps_its_module_beside_its_config_and_names_its_fields() {
        let law = pb::CustomLaw {
            module: b"\0asm".to_vec(),
            params: [("kp".to_owned(), 2.5)].into(),
            fuel_per_tick: 0,
        };
        let created = CreateController::try_from(custom_request(law.clone(), 1e-3)).unwrap();
        let ControllerSource::Custom(config, module) = created.source else {
            panic!("a custom source")
        };
        assert_eq!(module, b"\0asm");
        let LawParams::Custom(p) = &config.law else {
            panic!("a custom law")
        };
        assert_eq!((p.module_sha256.as_str(), p.fuel_per_tick), ("", None));
        assert_eq!(p.params["kp"], 2.5);
        // The view names the module by its digest only: the bytes are not echoed.
        let Some(Gains::Custom(echo)) = config.to_proto().gains.and_then(|g| g.gains) else {
            panic!("a custom spec")
        };
        assert!(echo.module.is_empty());
        assert_eq!(echo.params, law.params);

        let no_module = pb::CustomLaw {
            module: Vec::new(),
            ..law.clone()
        };
        assert_eq!(
            CreateController::try_from(custom_request(no_module, 1e-3))
                .unwrap_err()
                .to_string(),
            "spec.gains.custom.module: required: the module's bytes (a .wasm file of at most 1 MiB)"
        );
        let bad = pb::CustomLaw {
            params: [("kp".to_owned(), f64::NAN)].into(),
            fuel_per_tick: 2_000_000_000,
            ..law
        };
        let m = CreateController::try_from(custom_request(bad, 0.0))
            .unwrap_err()
            .to_string();
        for field in [
            "spec.period_s: ",
            "spec.gains.custom.params.kp: must be finite",
            "spec.gains.custom.fuel_per_tick: must be in [1, 1000000000]",
        ] {
            assert!(m.contains(field), "`{field}` not in `{m}`");
        }
        assert!(!m.contains("module_sha256"), "{m}");
        let preset = pb::CreateControllerRequest {
            rig_id: "sim0".into(),
            source: Some(pb::create_controller_request::Source::Preset(
                pb::Law::Custom.into(),
            )),
            preset_switching: None,
        };
        let m = CreateController::try_from(preset).unwrap_err().to_string();
        assert!(m.starts_with("preset: LAW_CUSTOM has no preset"), "{m}");
    }
}
