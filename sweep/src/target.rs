//! What an axis varies: a target path into a point's setup (its `RunRecipe`, the one a
//! run's manifest records), and how one value is put there. Paths are the recipe's own
//! field names, with short forms for what sweeps vary most (`gains.kp` =
//! `controller.law.kp`):
//!
//! | short form | full path |
//! |---|---|
//! | `gains.NAME` (`gains.kp[1]`: joint 1 only) | `controller.law.NAME` |
//! | `switching` (`sign`, `sat:PHI`, `tanh:PHI`), `switching.phi` | `controller.law.switching` |
//! | `period_s`, `sync`, `velocity` | `controller.…` |
//! | `mass_scale`, `substeps`, `disturbance.…`, `sensor.…` | `plant.…` |
//! | `seed` | every seed of the plant: `plant.sensor.seed` and the noise disturbance's |
//! | `law` (`linear`, …, `syn-tde-nftsmc`) | `controller.law`: that law's Table 2 gains (the base's switching kept) |
//!
//! A vector field without an index takes the value on every joint. The value's kind
//! must fit the field (an integer field takes only an integral number); the setup is
//! then read back whole, so each law's own rules still apply to the result.

use ckcm_control::{LawKind, LawParams, Switching};
use serde_json::Value as Json;

use crate::axis::Value;

/// Most characters a target may have (the longest real one is under 60).
pub const MAX_TARGET_CHARS: usize = 256;

/// The most characters of one client-given text (a target, a word) a message quotes.
pub const MAX_ECHO_CHARS: usize = 128;

/// `text` as a message quotes it: whole up to [`MAX_ECHO_CHARS`] characters, else its
/// first ones and `…`, so that no message grows with a request.
pub fn echo(text: &str) -> String {
    match text.char_indices().nth(MAX_ECHO_CHARS) {
        None => text.to_owned(),
        Some((cut, _)) => format!("{}…", &text[..cut]),
    }
}

/// The full path of `target`, as segments with an optional index each.
pub fn resolve(target: &str) -> Result<Vec<(String, Option<usize>)>, String> {
    let chars = target.chars().count();
    if chars > MAX_TARGET_CHARS {
        return Err(format!(
            "`{}`: is {chars} characters, more than {MAX_TARGET_CHARS}",
            echo(target)
        ));
    }
    let shown = echo(target);
    let full = match target.split_once('.') {
        _ if target == "seed" => return Ok(vec![("seed".into(), None)]),
        _ if target == "law" => return Ok(vec![("law".into(), None)]),
        _ if target == "switching" => "controller.law.switching".to_owned(),
        Some(("gains", rest)) => format!("controller.law.{rest}"),
        Some(("switching", rest)) => format!("controller.law.switching.{rest}"),
        Some(("disturbance" | "sensor", _)) => format!("plant.{target}"),
        _ => match base_name(target) {
            "period_s" | "sync" | "velocity" | "preload_n" => format!("controller.{target}"),
            "mass_scale" | "substeps" => format!("plant.{target}"),
            _ => target.to_owned(),
        },
    };
    let mut segments = Vec::new();
    for segment in full.split('.') {
        let (name, index) = match segment.split_once('[') {
            None => (segment, None),
            Some((name, rest)) => {
                let digits = rest
                    .strip_suffix(']')
                    .ok_or_else(|| format!("`{shown}`: an index is written `name[i]`"))?;
                let i = digits.parse::<usize>().map_err(|_| {
                    format!("`{shown}`: the index `{}` is not a number", echo(digits))
                })?;
                (name, Some(i))
            }
        };
        if name.is_empty() {
            return Err(format!("`{shown}`: an empty name in the path"));
        }
        segments.push((name.to_owned(), index));
    }
    match segments[0].0.as_str() {
        "controller" | "plant" | "trajectory" | "duration_s" | "force_limit_n" | "safety"
        | "safe_state" => Ok(segments),
        other => Err(format!(
            "`{shown}`: `{}` is not part of a point's setup (controller, plant, trajectory, duration_s, force_limit_n, safety, safe_state; or gains.NAME, switching, mass_scale, disturbance.…, sensor.…, seed)",
            echo(other)
        )),
    }
}

fn base_name(target: &str) -> &str {
    target.split('[').next().unwrap_or(target)
}

/// Puts `value` at `path` (from [`resolve`]) in the setup `setup`.
pub fn apply(
    setup: &mut Json,
    path: &[(String, Option<usize>)],
    value: &Value,
) -> Result<(), String> {
    if path.len() == 1 && path[0].0 == "law" {
        return put_law(setup, value);
    }
    if path.len() == 1 && path[0].0 == "seed" {
        let seed = integral(value)?;
        let plant = &mut setup["plant"];
        plant["sensor"]["seed"] = Json::from(seed_of(seed)?);
        if plant["disturbance"]["noise"].is_object() {
            plant["disturbance"]["noise"]["seed"] = Json::from(seed_of(seed)?);
        }
        return Ok(());
    }
    let mut at = setup;
    let mut walked = String::new();
    for (depth, (name, index)) in path.iter().enumerate() {
        let object = at
            .as_object_mut()
            .ok_or_else(|| format!("`{walked}` has no fields"))?;
        let known = || object_keys(object);
        if !object.contains_key(name) {
            return Err(format!(
                "`{walked}{}{name}` is not in the base setup ({} has: {})",
                if walked.is_empty() { "" } else { "." },
                if walked.is_empty() {
                    "the setup"
                } else {
                    &walked
                },
                known()
            ));
        }
        if !walked.is_empty() {
            walked.push('.');
        }
        walked.push_str(name);
        let field = object.get_mut(name).expect("checked above");
        let last = depth + 1 == path.len();
        match (index, last) {
            (Some(i), _) => {
                let items = field
                    .as_array_mut()
                    .ok_or_else(|| format!("`{walked}` is not a list, so it takes no index"))?;
                let len = items.len();
                let item = items
                    .get_mut(*i)
                    .ok_or_else(|| format!("`{walked}[{i}]`: the list has {len} entries"))?;
                walked.push_str(&format!("[{i}]"));
                if last {
                    return put(item, value, &walked);
                }
                at = item;
            }
            (None, true) => return put(field, value, &walked),
            (None, false) => at = field,
        }
    }
    Ok(())
}

/// The number at `target` in the setup `setup` (a vector field without an index: its
/// first entry), for a tuning's start.
pub fn read(setup: &Json, target: &str) -> Result<f64, String> {
    let path = resolve(target)?;
    if path.len() == 1 && path[0].0 == "seed" {
        return setup["plant"]["sensor"]["seed"]
            .as_f64()
            .ok_or_else(|| "`seed` is not a number".into());
    }
    let mut at = setup;
    let mut walked = String::new();
    for (name, index) in &path {
        if !walked.is_empty() {
            walked.push('.');
        }
        walked.push_str(name);
        at = at
            .get(name)
            .ok_or_else(|| format!("`{walked}` is not in the base setup"))?;
        if let Some(i) = index {
            at = at
                .get(i)
                .ok_or_else(|| format!("`{walked}[{i}]` is not in the base setup"))?;
        }
    }
    let at = match at {
        Json::Array(items) => items
            .first()
            .ok_or_else(|| format!("`{walked}` is empty"))?,
        other => other,
    };
    at.as_f64()
        .ok_or_else(|| format!("`{walked}` is not a number, so it cannot be tuned"))
}

/// The `law` target: the named law's Table 2 gains replace the base's, which keeps its
/// period, synchronization and velocity source; a sliding-mode law keeps the base's
/// switching function when the base has one (the five laws of the comparison, on one
/// base).
fn put_law(setup: &mut Json, value: &Value) -> Result<(), String> {
    let names = || {
        LawKind::ALL
            .iter()
            .map(|k| k.name())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let Value::Text(name) = value else {
        return Err(format!(
            "`law` takes a law's name ({}), got {value}",
            names()
        ));
    };
    let kind = LawKind::ALL
        .into_iter()
        .find(|k| k.name() == name)
        .ok_or_else(|| format!("`law`: expected one of {}, got `{}`", names(), echo(name)))?;
    let law = &mut setup["controller"]["law"];
    let switching: Option<Switching> = serde_json::from_value(law["switching"].clone()).ok();
    let joints = law["mbar"].as_array().map_or(2, Vec::len);
    let mut preset = LawParams::paper_preset(kind, joints);
    if let Some(switching) = switching {
        preset.set_switching(switching);
    }
    *law = serde_json::to_value(preset).map_err(|e| e.to_string())?;
    Ok(())
}

fn object_keys(object: &serde_json::Map<String, Json>) -> String {
    object.keys().cloned().collect::<Vec<_>>().join(", ")
}

/// Replaces the leaf `field` with `value`, keeping the leaf's kind.
fn put(field: &mut Json, value: &Value, walked: &str) -> Result<(), String> {
    let at = |e: String| format!("`{walked}`: {e}");
    match field {
        Json::Array(items) => {
            for item in items.iter_mut() {
                put(item, value, walked)?;
            }
            Ok(())
        }
        Json::Number(n) if n.is_i64() || n.is_u64() => {
            *field = Json::from(integral(value).map_err(at)?);
            Ok(())
        }
        Json::Object(_) if walked.ends_with("switching") => {
            let Value::Text(text) = value else {
                return Err(at("takes `sign`, `sat:PHI` or `tanh:PHI`".into()));
            };
            let switching: Switching = text
                .parse()
                .map_err(|e: ckcm_control::power::ParseSwitchingError| at(e.to_string()))?;
            *field = serde_json::to_value(switching).map_err(|e| at(e.to_string()))?;
            Ok(())
        }
        Json::Object(_) => Err(at("is a group of fields; name one of them".into())),
        Json::Number(_) if matches!(value, Value::Text(_)) => Err(at(format!(
            "takes a number, got `{}`",
            echo(&value.to_string())
        ))),
        Json::String(_) if matches!(value, Value::Number(_)) => {
            Err(at(format!("takes a word, got {value}")))
        }
        _ => {
            *field = match value {
                Value::Number(x) => serde_json::Number::from_f64(*x)
                    .map(Json::Number)
                    .ok_or_else(|| at(format!("must be finite, got {x}")))?,
                Value::Text(t) => Json::String(t.clone()),
            };
            Ok(())
        }
    }
}

fn integral(value: &Value) -> Result<i64, String> {
    match value {
        Value::Number(x) if x.fract() == 0.0 && x.abs() < 9.0e15 => Ok(*x as i64),
        other => Err(format!(
            "takes an integer, got {}",
            echo(&other.to_string())
        )),
    }
}

fn seed_of(seed: i64) -> Result<u64, String> {
    u64::try_from(seed).map_err(|_| format!("`seed`: must be ≥ 0, got {seed}"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::setup::PointSetup;
    use ckcm_control::{LawKind, LawParams};

    fn set(setup: &PointSetup, target: &str, value: Value) -> Result<PointSetup, String> {
        let mut json = serde_json::to_value(setup).unwrap();
        apply(&mut json, &resolve(target)?, &value)?;
        serde_json::from_value(json).map_err(|e| e.to_string())
    }

    #[test]
    fn short_forms_reach_the_fields_they_name() {
        let base = PointSetup::paper(LawKind::SynTdeNftsmc, 1.0);
        let s = set(&base, "gains.ksw", Value::Number(7.5)).unwrap();
        let LawParams::SynTdeNftsmc(p) = &s.controller.law else {
            panic!()
        };
        assert_eq!(p.ksw, vec![7.5, 7.5]);
        let s = set(&base, "gains.k1[1]", Value::Number(30.0)).unwrap();
        let LawParams::SynTdeNftsmc(p) = &s.controller.law else {
            panic!()
        };
        assert_eq!(p.k1, vec![25.0, 30.0]);
        let s = set(&base, "gains.p1", Value::Number(21.0)).unwrap();
        let LawParams::SynTdeNftsmc(p) = &s.controller.law else {
            panic!()
        };
        assert_eq!(p.p1, 21);
        let s = set(&base, "switching", Value::Text("sat:0.02".into())).unwrap();
        let LawParams::SynTdeNftsmc(p) = &s.controller.law else {
            panic!()
        };
        assert_eq!(p.switching, Switching::Sat { phi: 0.02 });
        let s = set(&base, "mass_scale", Value::Number(1.25)).unwrap();
        assert_eq!(s.plant.mass_scale, 1.25);
        let s = set(&base, "sensor.position_noise_std_m", Value::Number(1e-6)).unwrap();
        assert_eq!(s.plant.sensor.position_noise_std_m, 1e-6);
        let s = set(&base, "seed", Value::Number(42.0)).unwrap();
        assert_eq!(s.plant.sensor.seed, 42);
        let mut sat = base.clone();
        sat.controller
            .law
            .set_switching(Switching::Sat { phi: 0.01 });
        sat.controller.period_s = 5e-4;
        let s = set(&sat, "law", Value::Text("syn-tde-smc".into())).unwrap();
        let mut expected = LawParams::paper_preset(LawKind::SynTdeSmc, 2);
        expected.set_switching(Switching::Sat { phi: 0.01 });
        assert_eq!((s.controller.law, s.controller.period_s), (expected, 5e-4));
        let s = set(&sat, "law", Value::Text("linear".into())).unwrap();
        assert_eq!(
            s.controller.law,
            LawParams::paper_preset(LawKind::Linear, 2)
        );
        let e = set(&base, "law", Value::Text("pid".into())).unwrap_err();
        assert!(
            e.starts_with("`law`: expected one of linear, tde-linear"),
            "{e}"
        );
    }

    #[test]
    fn a_value_that_does_not_fit_names_the_path_and_the_rule() {
        let base = PointSetup::paper(LawKind::SynTdeNftsmc, 1.0);
        let cases = [
            (
                "gains.p1",
                Value::Number(18.5),
                "`controller.law.p1`: takes an integer, got 18.5",
            ),
            (
                "gains.kq",
                Value::Number(1.0),
                "`controller.law.kq` is not in the base setup (controller.law has: ",
            ),
            (
                "gains.k1[2]",
                Value::Number(1.0),
                "`controller.law.k1[2]`: the list has 2 entries",
            ),
            (
                "switching",
                Value::Text("sat:-1".into()),
                "`controller.law.switching`: switching: expected",
            ),
            (
                "payload",
                Value::Number(1.0),
                "`payload`: `payload` is not part of a point's setup",
            ),
            (
                "gains.kp[x]",
                Value::Number(1.0),
                "`gains.kp[x]`: the index `x` is not a number",
            ),
        ];
        for (target, value, message) in cases {
            let e = set(&base, target, value).unwrap_err();
            assert!(e.starts_with(message), "{target}: {e}");
        }
    }
}
