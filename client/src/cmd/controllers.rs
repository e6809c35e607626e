//! `ckcmctl controllers create|get|list|set|delete`, and the `--set NAME=VALUE[,VALUE…]`
//! assignments `set` applies to a controller's specification before sending it whole.

use crate::stdout::{out, outln};
use ckcm_proto::v1 as pb;
use pb::controller_service_client::ControllerServiceClient;
use serde_json::json;

use super::session::Session;
use crate::cli::{ControllersCommand, values};
use crate::failure::Failure;
use crate::output::{self, print_json, print_list};
use crate::units;

/// One controller, as a line for people or its JSON.
fn show(c: &pb::Controller, json: bool) {
    if json {
        print_json(&output::controller_json(c));
        return;
    }
    let spec = c.spec.clone().unwrap_or_default();
    outln!(
        "{} on {}: {}, period {}{}",
        c.id,
        c.rig_id,
        output::law_label(c.law),
        units::quantity(spec.period_s, "s"),
        output::clause(", running ", &c.active_run_id),
    );
    out!("{}", output::spec_lines(&spec));
    if let Some(custom) = &c.custom {
        out!("{}", output::custom_lines(custom));
    }
}

/// The table of controllers.
fn controller_rows(list: &[pb::Controller]) -> String {
    let rows: Vec<Vec<String>> = list
        .iter()
        .map(|c| {
            vec![
                c.id.clone(),
                c.rig_id.clone(),
                output::law_label(c.law),
                c.active_run_id.clone(),
            ]
        })
        .collect();
    output::table(&["CONTROLLER", "RIG", "LAW", "ACTIVE RUN"], &rows)
}

/// `ckcmctl controllers …`.
pub async fn controllers(s: &Session, command: &ControllersCommand) -> Result<(), Failure> {
    let mut client = ControllerServiceClient::new(s.channel.clone());
    let get = |controller: &String| pb::GetControllerRequest {
        controller_id: controller.clone(),
    };
    match command {
        ControllersCommand::Create {
            rig,
            law,
            preset,
            switching,
            custom,
        } => {
            use pb::create_controller_request::Source;
            let custom_given = custom.module.is_some() || !custom.params.is_empty();
            if custom_given && *law != Some(values::Law::Custom) {
                return Err(Failure::Usage(
                    "--module and --param: only with --law custom".into(),
                ));
            }
            let (source, preset_switching) = match (law, preset) {
                (_, Some(name)) => (Source::TunedPreset(name.clone()), None),
                (Some(values::Law::Custom), None) => (Source::Spec(custom_spec(custom)?), None),
                (Some(law), None) => (Source::Preset(pb::Law::from(*law).into()), Some(*switching)),
                (None, None) => return Err(Failure::Usage("--law or --preset: give one".into())),
            };
            let request = pb::CreateControllerRequest {
                rig_id: rig.clone(),
                source: Some(source),
                preset_switching,
            };
            show(&s.call(client.create_controller(request)).await?, s.json);
        }
        ControllersCommand::Get { controller } => {
            show(
                &s.call(client.get_controller(get(controller))).await?,
                s.json,
            );
        }
        ControllersCommand::List { rig } => {
            let request = pb::ListControllersRequest {
                rig_id: rig.clone().unwrap_or_default(),
            };
            let list = s.call(client.list_controllers(request)).await?.controllers;
            print_list(
                s.json,
                "controllers",
                &list,
                output::controller_json,
                controller_rows,
            );
        }
        ControllersCommand::Set {
            controller,
            assignments,
            module,
        } => {
            let current = s.call(client.get_controller(get(controller))).await?;
            let mut spec = current.spec.unwrap_or_default();
            if let Some(path) = module {
                let Some(pb::law_gains::Gains::Custom(law)) =
                    spec.gains.as_mut().and_then(|g| g.gains.as_mut())
                else {
                    return Err(Failure::Usage(format!(
                        "--module: controller `{controller}` is not a custom law"
                    )));
                };
                law.module = read_module(path)?;
            }
            for a in assignments {
                apply_assignment(&mut spec, a)?;
            }
            let request = pb::UpdateControllerRequest {
                controller_id: controller.clone(),
                spec: Some(spec),
                lease_id: s.lease_id(),
            };
            let reply = s.call(client.update_controller(request)).await?;
            let updated = reply.controller.unwrap_or_default();
            if s.json {
                print_json(
                    &json!({"controller": output::controller_json(&updated), "applied_to_run": reply.applied_to_run, "effective_tick": reply.effective_tick}),
                );
            } else if reply.applied_to_run {
                outln!(
                    "{}: updated; the running loop uses the new gains from tick {}",
                    updated.id,
                    reply.effective_tick
                );
            } else {
                outln!("{}: updated (not running)", updated.id);
            }
        }
        ControllersCommand::Delete { controller } => {
            let request = pb::DeleteControllerRequest {
                controller_id: controller.clone(),
            };
            s.call(client.delete_controller(request)).await?;
            if s.json {
                print_json(&json!({"deleted": controller}));
            } else {
                outln!("{controller}: deleted");
            }
        }
    }
    Ok(())
}

/// The bytes of the module file at `path`, or a usage error naming it.
fn read_module(path: &std::path::Path) -> Result<Vec<u8>, Failure> {
    std::fs::read(path)
        .map_err(|e| Failure::Usage(format!("--module {}: cannot read it: {e}", path.display())))
}

/// `NAME=VALUE` of `--param`: the name and its number.
fn param_assignment(assignment: &str) -> Result<(String, f64), Failure> {
    let usage = |m: &str| Failure::Usage(format!("--param {assignment}: {m}"));
    let (name, value) = assignment
        .split_once('=')
        .ok_or_else(|| usage("expected NAME=VALUE"))?;
    let name = name.trim();
    if name.is_empty() {
        return Err(usage("the name is empty"));
    }
    let value = value
        .trim()
        .parse::<f64>()
        .map_err(|_| usage("the value must be a number"))?;
    Ok((name.to_owned(), value))
}

/// The specification of `controllers create --law custom`: the module's bytes, its
/// parameters, the fuel and the period; sync and velocity at their defaults.
fn custom_spec(args: &crate::cli::CustomLawArgs) -> Result<pb::ControllerSpec, Failure> {
    let path = args
        .module
        .as_ref()
        .ok_or_else(|| Failure::Usage("--law custom: give --module FILE.wasm".into()))?;
    let mut params = std::collections::HashMap::new();
    for a in &args.params {
        let (name, value) = param_assignment(a)?;
        if params.insert(name.clone(), value).is_some() {
            return Err(Failure::Usage(format!("--param {name}: given twice")));
        }
    }
    Ok(pb::ControllerSpec {
        gains: Some(pb::LawGains {
            gains: Some(pb::law_gains::Gains::Custom(pb::CustomLaw {
                module: read_module(path)?,
                params,
                fuel_per_tick: args.fuel_per_tick,
            })),
        }),
        period_s: args.period,
        ..Default::default()
    })
}

/// Applies `NAME=VALUE[,VALUE…]` to a controller specification. Ranges are the
/// daemon's to check; this rejects only what names nothing or is not a number.
pub fn apply_assignment(spec: &mut pb::ControllerSpec, assignment: &str) -> Result<(), Failure> {
    use pb::law_gains::Gains;
    let usage = |m: String| Failure::Usage(format!("--set {assignment}: {m}"));
    let (name, value) = assignment
        .split_once('=')
        .ok_or_else(|| usage("expected NAME=VALUE".into()))?;
    if name == "period_s" {
        spec.period_s = value
            .parse()
            .map_err(|_| usage("period_s takes one number".into()))?;
        return Ok(());
    }
    let gains = spec
        .gains
        .as_mut()
        .and_then(|g| g.gains.as_mut())
        .ok_or_else(|| usage("the controller has no gains".into()))?;
    if let Gains::Custom(law) = gains {
        // The module is sent only when it changes (`--module`): empty keeps it.
        if name == "fuel_per_tick" {
            law.fuel_per_tick = value
                .parse()
                .map_err(|_| usage("fuel_per_tick takes one whole number".into()))?;
        } else {
            let (name, value) = param_assignment(assignment)
                .map_err(|_| usage("a module parameter takes one number".into()))?;
            law.params.insert(name, value);
        }
        return Ok(());
    }
    if name == "switching" {
        let switching = values::switching(value)
            .map_err(|e| Failure::Usage(format!("--set switching: {e}")))?;
        let slot = match gains {
            Gains::SynTdeSmc(g) => &mut g.switching,
            Gains::SynTdeNftsmc(g) => &mut g.switching,
            _ => {
                return Err(usage(
                    "only the sliding-mode laws have a switching function".into(),
                ));
            }
        };
        *slot = Some(switching);
        return Ok(());
    }
    if matches!(name, "p1" | "q1" | "p2" | "q2") {
        let Gains::SynTdeNftsmc(g) = gains else {
            return Err(usage(format!("{name} exists only for syn-tde-nftsmc")));
        };
        let v: i64 = value
            .parse()
            .map_err(|_| usage(format!("{name} takes one integer")))?;
        match name {
            "p1" => g.p1 = v,
            "q1" => g.q1 = v,
            "p2" => g.p2 = v,
            _ => g.q2 = v,
        }
        return Ok(());
    }
    let values: Vec<f64> = value
        .split(',')
        .map(|v| v.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| usage("values must be numbers separated by commas".into()))?;
    let slot: Option<&mut Vec<f64>> = match (gains, name) {
        (Gains::Linear(g) | Gains::TdeLinear(g), "mbar_kg") => Some(&mut g.mbar_kg),
        (Gains::Linear(g) | Gains::TdeLinear(g), "kp") => Some(&mut g.kp),
        (Gains::Linear(g) | Gains::TdeLinear(g), "kd") => Some(&mut g.kd),
        (Gains::SynTdeLinear(g), "mbar_kg") => Some(&mut g.mbar_kg),
        (Gains::SynTdeLinear(g), "kp") => Some(&mut g.kp),
        (Gains::SynTdeLinear(g), "kd") => Some(&mut g.kd),
        (Gains::SynTdeLinear(g), "alpha") => Some(&mut g.alpha),
        (Gains::SynTdeSmc(g), "mbar_kg") => Some(&mut g.mbar_kg),
        (Gains::SynTdeSmc(g), "k1") => Some(&mut g.k1),
        (Gains::SynTdeSmc(g), "ke") => Some(&mut g.ke),
        (Gains::SynTdeSmc(g), "ksw") => Some(&mut g.ksw),
        (Gains::SynTdeSmc(g), "alpha") => Some(&mut g.alpha),
        (Gains::SynTdeNftsmc(g), "mbar_kg") => Some(&mut g.mbar_kg),
        (Gains::SynTdeNftsmc(g), "k1") => Some(&mut g.k1),
        (Gains::SynTdeNftsmc(g), "k2") => Some(&mut g.k2),
        (Gains::SynTdeNftsmc(g), "k") => Some(&mut g.k),
        (Gains::SynTdeNftsmc(g), "ksw") => Some(&mut g.ksw),
        (Gains::SynTdeNftsmc(g), "alpha") => Some(&mut g.alpha),
        _ => None,
    };
    let slot = slot.ok_or_else(|| usage(format!("this controller's law has no gain `{name}`")))?;
    *slot = values;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use pb::law_gains::Gains;

    fn spec(gains: Gains) -> pb::ControllerSpec {
        pb::ControllerSpec {
            period_s: 1e-3,
            gains: Some(pb::LawGains { gains: Some(gains) }),
            ..Default::default()
        }
    }

    fn usage(r: Result<(), Failure>) -> String {
        match r {
            Err(Failure::Usage(m)) => m,
            other => panic!("expected a usage error, got {other:?}"),
        }
    }

    #[test]
    fn assignments_set_gains_exponents_period_and_switching() {
        let mut s = spec(Gains::SynTdeNftsmc(Default::default()));
        for a in ["k1=3, 4", "p2=7", "period_s=0.002", "switching=tanh:0.5"] {
            apply_assignment(&mut s, a).unwrap();
        }
        assert_eq!(s.period_s, 0.002);
        let Some(Gains::SynTdeNftsmc(g)) = s.gains.and_then(|g| g.gains) else {
            panic!("the law changed")
        };
        assert_eq!((g.k1, g.p2), (vec![3.0, 4.0], 7));
        let sw = g.switching.unwrap();
        assert_eq!((sw.kind, sw.phi), (pb::switching::Kind::Tanh as i32, 0.5));
    }

    #[test]
    fn custom_law_assignments_set_parameters_and_fuel_and_keep_the_module_out() {
        let mut s = spec(Gains::Custom(pb::CustomLaw::default()));
        for a in ["kp=250", "kd = 30.5", "fuel_per_tick=20000"] {
            apply_assignment(&mut s, a).unwrap();
        }
        let Some(Gains::Custom(law)) = s.gains.and_then(|g| g.gains) else {
            panic!("the law changed")
        };
        assert_eq!(law.params.len(), 2);
        assert_eq!((law.params["kp"], law.params["kd"]), (250.0, 30.5));
        assert_eq!(law.fuel_per_tick, 20_000);
        assert!(law.module.is_empty());
        let mut s = spec(Gains::Custom(pb::CustomLaw::default()));
        let m = usage(apply_assignment(&mut s, "kp=fast"));
        assert!(
            m.starts_with("--set kp=fast: ") && m.contains("one number"),
            "{m}"
        );
        let m = usage(apply_assignment(&mut s, "fuel_per_tick=-1"));
        assert!(m.contains("whole number"), "{m}");
    }

    #[test]
    fn param_flags_name_the_flag_and_the_rule() {
        assert_eq!(param_assignment(" kp = 2.5").unwrap(), ("kp".into(), 2.5));
        let m = usage(param_assignment("kp").map(|_| ()));
        assert!(m == "--param kp: expected NAME=VALUE", "{m}");
        let m = usage(param_assignment("=1").map(|_| ()));
        assert!(m.contains("the name is empty"), "{m}");
        let m = usage(param_assignment("kp=x").map(|_| ()));
        assert!(m.contains("must be a number"), "{m}");
        let args = crate::cli::CustomLawArgs {
            module: None,
            ..Default::default()
        };
        assert!(usage(custom_spec(&args).map(|_| ())).contains("give --module"));
        let args = crate::cli::CustomLawArgs {
            module: Some("/nonexistent/law.wasm".into()),
            ..Default::default()
        };
        let m = usage(custom_spec(&args).map(|_| ()));
        assert!(
            m.starts_with("--module /nonexistent/law.wasm: cannot read"),
            "{m}"
        );
    }

    #[test]
    fn wrong_assignments_are_usage_errors_naming_the_assignment() {
        let mut s = spec(Gains::Linear(Default::default()));
        assert!(usage(apply_assignment(&mut s, "kp")).contains("expected NAME=VALUE"));
        let m = usage(apply_assignment(&mut s, "ksw=1"));
        assert!(
            m.starts_with("--set ksw=1: ") && m.contains("no gain `ksw`"),
            "{m}"
        );
        assert!(usage(apply_assignment(&mut s, "p1=3")).contains("only for syn-tde-nftsmc"));
        assert!(usage(apply_assignment(&mut s, "kp=a,1")).contains("numbers"));
        let m = usage(apply_assignment(&mut s, "switching=sign"));
        assert!(m.contains("only the sliding-mode laws"), "{m}");
        let mut smc = spec(Gains::SynTdeSmc(Default::default()));
        let m = usage(apply_assignment(&mut smc, "switching=sat:0"));
        assert!(m.starts_with("--set switching: expected"), "{m}");
        let mut bare = pb::ControllerSpec::default();
        assert!(usage(apply_assignment(&mut bare, "kp=1")).contains("has no gains"));
    }
}
