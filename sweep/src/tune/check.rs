//! A tuning's rules, checked before anything runs: its values and their ranges, its
//! sizes (each with its cap: params, budget, population, scenarios, runs a generation),
//! its scenarios, the base's own values, and the caps of a run on every point it may
//! make.

use super::{
    MAX_BUDGET, MAX_GENERATION_RUNS, MAX_PARAMS, MAX_POPULATION, MAX_SCENARIO_TARGETS,
    MAX_SCENARIOS, TuneError, TuneSpec,
};
use crate::axis::{Axis, Value};
use crate::plan::{PLAN_VERSION, SweepPlan};
use crate::setup::{PointCaps, PointSetup};

/// What a checked spec gives the search: the tuned values' start, every target, the
/// scenarios (the base alone when none), and the base as JSON.
pub(super) struct Prepared {
    pub start: Vec<f64>,
    pub targets: Vec<String>,
    pub scenarios: Vec<Vec<Value>>,
    pub base_json: serde_json::Value,
}

/// Checks every rule of `spec` without running anything (points held to the default
/// [`PointCaps`]).
pub fn check(spec: &TuneSpec) -> Result<(), TuneError> {
    check_capped(spec, PointCaps::default())
}

/// [`check`] with every run held to `caps` (the daemon's StartRun caps).
pub fn check_capped(spec: &TuneSpec, caps: PointCaps) -> Result<(), TuneError> {
    prepare(spec, caps).map(|_| ())
}

pub(super) fn prepare(spec: &TuneSpec, caps: PointCaps) -> Result<Prepared, TuneError> {
    let mut errors = ckcm_control::FieldErrors::none();
    if spec.params.is_empty() {
        errors.push("params", "must name at least one value to tune".to_owned());
    }
    for (i, p) in spec.params.iter().enumerate() {
        if let Some((field, rule)) = p.check() {
            errors.push(format!("params[{i}].{field}"), rule);
        }
    }
    if spec.params.len() > MAX_PARAMS {
        errors.push(
            "params",
            format!(
                "must name at most {MAX_PARAMS} values, got {}",
                spec.params.len()
            ),
        );
    }
    if !(1..=MAX_BUDGET).contains(&spec.budget) {
        errors.push(
            "budget",
            format!("must be 1 to {MAX_BUDGET} runs, got {}", spec.budget),
        );
    }
    if spec.population > MAX_POPULATION {
        errors.push(
            "population",
            format!(
                "must be 0 (the default) to {MAX_POPULATION}, got {}",
                spec.population
            ),
        );
    }
    if spec.scenarios.len() > MAX_SCENARIOS {
        errors.push(
            "scenarios",
            format!(
                "must list at most {MAX_SCENARIOS} scenarios, got {}",
                spec.scenarios.len()
            ),
        );
    }
    if spec.scenario_targets.len() > MAX_SCENARIO_TARGETS {
        errors.push(
            "scenario_targets",
            format!(
                "must name at most {MAX_SCENARIO_TARGETS} targets, got {}",
                spec.scenario_targets.len()
            ),
        );
    }
    // Each candidate costs one run per scenario, the base's own evaluation first: a
    // budget smaller than that would be overspent before the search begins.
    let per = spec.scenarios.len().max(1) as u64;
    if spec.budget < per && spec.scenarios.len() <= MAX_SCENARIOS {
        errors.push(
            "budget",
            format!(
                "must be at least the scenarios' count ({per}): each candidate, the base first, costs one run per scenario; got {}",
                spec.budget
            )
);
    }
    let lambda = spec.population.max(1) as u64;
    if spec.population <= MAX_POPULATION
        && spec.scenarios.len() <= MAX_SCENARIOS
        && lambda * per > MAX_GENERATION_RUNS
    {
        errors.push(
            "population",
            format!(
                "{lambda} candidates × {per} scenarios is {} runs a generation, more than {MAX_GENERATION_RUNS}",
                lambda * per
            )
);
    }
    if !(0.0..=0.9).contains(&spec.polish_share) {
        errors.push(
            "polish_share",
            format!("must be 0 to 0.9, got {}", spec.polish_share),
        );
    }
    for (i, s) in spec.scenarios.iter().enumerate() {
        if s.len() != spec.scenario_targets.len() {
            errors.push(
                format!("scenarios[{i}]"),
                format!(
                    "must have one value per scenario target ({}), got {}",
                    spec.scenario_targets.len(),
                    s.len()
                ),
            );
        }
    }
    let scenarios = if spec.scenarios.is_empty() {
        vec![Vec::new()]
    } else {
        spec.scenarios.clone()
    };
    let targets: Vec<String> = spec
        .params
        .iter()
        .map(|p| p.target.clone())
        .chain(spec.scenario_targets.iter().cloned())
        .collect();
    // The base's own values are the start; reading them checks every target too.
    let base_json = serde_json::to_value(&spec.base)
        .map_err(|e| TuneError(ckcm_control::FieldErrors::new("base", e.to_string())))?;
    let mut start = Vec::new();
    for (i, p) in spec.params.iter().enumerate() {
        match crate::target::read(&base_json, &p.target) {
            Ok(v) => start.push(v),
            Err(e) => errors.push(format!("params[{i}].target"), e),
        }
    }
    let probe = SweepPlan {
        version: PLAN_VERSION,
        base: spec.base.clone(),
        axes: targets
            .iter()
            .map(|t| Axis {
                target: t.clone(),
                values: None,
            })
            .collect(),
        combine: crate::plan::Combine::Product,
        points: Some(
            scenarios
                .iter()
                .map(|s| {
                    start
                        .iter()
                        .map(|x| Value::Number(*x))
                        .chain(s.iter().cloned())
                        .collect()
                })
                .collect(),
        ),
        shards: 1,
    };
    if errors.is_empty() {
        match probe.check() {
            Err(e) => errors.append(e.0),
            Ok(plan) => errors.append(plan.with_caps(caps).cap_errors()),
        }
    }
    if errors.is_empty() {
        // Each tuned value at either end of its range, against the caps of a run.
        for (i, p) in spec.params.iter().enumerate() {
            for (end, v) in [("low", p.value(0.0)), ("high", p.value(1.0))] {
                let mut json = base_json.clone();
                let put = crate::target::resolve(&p.target)
                    .and_then(|path| crate::target::apply(&mut json, &path, &Value::Number(v)));
                if put.is_err() {
                    continue;
                }
                if let Ok(setup) = serde_json::from_value::<PointSetup>(json)
                    && let Some((field, rule)) = caps.check(&setup)
                {
                    errors.push(format!("params[{i}].{end}"), format!("{field}: {rule}"));
                }
            }
        }
    }
    if !errors.is_empty() {
        return Err(TuneError(errors));
    }
    Ok(Prepared {
        start,
        targets,
        scenarios,
        base_json,
    })
}
