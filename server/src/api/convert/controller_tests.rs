//! Tests of the controller conversions: specs to configs and back, custom laws, field names.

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
        message.contains("spec.gains.syn_tde_nftsmc.p2: must be a positive odd integer, got 10"),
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
