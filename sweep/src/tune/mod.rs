//! Tuning a law's gains on the simulation twin: CMA-ES ([`cmaes`]) over the unit cube
//! of the tuned values ([`space`]), then a Nelder–Mead polish ([`nelder_mead`]) of the
//! best point, against an [`objective::Objective`] averaged over scenarios (seeds,
//! payloads, disturbances). Each generation's candidates × scenarios run at once on the
//! sweep pool, each a plain engine run; a candidate that breaks the law's rules is
//! refused before it runs and costs nothing. The budget counts runs.

mod check;
pub mod cmaes;
pub mod nelder_mead;
pub mod objective;
pub mod space;

use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use ckcm_control::ControllerConfig;
use serde::{Deserialize, Serialize};

use crate::axis::{Axis, Value};
use crate::plan::{PLAN_VERSION, SweepPlan};
use crate::setup::{PointCaps, PointSetup};
use check::{Prepared, prepare};
pub use check::{check, check_capped};
use cmaes::CmaEs;
use nelder_mead::NelderMead;
use objective::{Objective, Score};
use space::Param;

/// Most runs one tuning may spend.
pub const MAX_BUDGET: u64 = 10_000_000;

/// Most values one tuning may tune (CMA-ES keeps an n × n covariance).
pub const MAX_PARAMS: usize = 64;

/// Most candidates CMA-ES draws a generation (`population`).
pub const MAX_POPULATION: usize = 1024;

/// Most scenarios a tuning may average over, and most targets they may set.
pub const MAX_SCENARIOS: usize = 10_000;

/// Most scenario targets.
pub const MAX_SCENARIO_TARGETS: usize = 64;

/// Most runs one generation may hold at once (candidates × scenarios): each run's row
/// is kept until the generation is scored, so this bounds a tuning's memory (about
/// 1 KiB a row: 100 MiB at most).
pub const MAX_GENERATION_RUNS: u64 = 100_000;

/// A tuning: what to tune, on what, against what, for how many runs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TuneSpec {
    /// The base every run starts from (its values of the tuned targets are the start).
    pub base: PointSetup,
    /// The tuned values.
    pub params: Vec<Param>,
    /// The targets the scenarios set (e.g. `seed`, `mass_scale`).
    #[serde(default)]
    pub scenario_targets: Vec<String>,
    /// The scenarios, one value per scenario target each; none: the base alone.
    #[serde(default)]
    pub scenarios: Vec<Vec<Value>>,
    /// The objective's weights.
    #[serde(default)]
    pub objective: Objective,
    /// Runs to spend at most (each candidate costs one run per scenario).
    pub budget: u64,
    /// The share of the budget kept for the Nelder–Mead polish (0 to 0.9).
    #[serde(default = "polish_share", with = "ckcm_engine::json_float::bound")]
    pub polish_share: f64,
    /// CMA-ES's candidates a generation (0: 4 + ⌊3 ln n⌋, at least the workers).
    #[serde(default)]
    pub population: usize,
    /// The optimizers' seed.
    #[serde(default)]
    pub seed: u64,
}

fn polish_share() -> f64 {
    0.2
}

/// One step of a tuning's history.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Step {
    /// `start`, `cma-es` or `nelder-mead`.
    pub phase: String,
    /// Runs spent so far.
    pub runs: u64,
    /// The best value so far.
    #[serde(with = "ckcm_engine::json_float::bound")]
    pub best: f64,
    /// The best value of this step's candidates (∞ when the law refused them all).
    #[serde(with = "ckcm_engine::json_float::bound")]
    pub step_best: f64,
    /// CMA-ES's step size in the unit cube (NaN for Nelder–Mead).
    #[serde(with = "ckcm_engine::json_float::bound")]
    pub sigma: f64,
}

/// Why a tuning stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Stopped {
    /// The budget was spent.
    Budget,
    /// Both searches converged before it was.
    Converged,
    /// Cancelled.
    Cancelled,
}

/// What a tuning found.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TuneResult {
    /// The tuned values, in the params' order.
    #[serde(with = "ckcm_engine::json_float::bounds")]
    pub values: Vec<f64>,
    /// Their score (the mean over the scenarios).
    pub best: Score,
    /// The base's own score, evaluated first.
    pub start: Score,
    /// The base controller with the tuned values.
    pub controller: ControllerConfig,
    /// The history, a step per generation.
    pub history: Vec<Step>,
    /// Runs spent.
    pub runs: u64,
    /// Candidates refused by the law's rules (never run; CMA-ES draws each again).
    pub refused: u64,
    /// Why it stopped.
    pub stopped: Stopped,
}

/// A tuning could not start.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct TuneError(pub ckcm_control::FieldErrors);

/// Evaluates candidates: each against every scenario, on the pool.
struct Evaluator<'a> {
    spec: &'a TuneSpec,
    caps: PointCaps,
    targets: Vec<String>,
    scenarios: Vec<Vec<Value>>,
    workers: usize,
    cancel: &'a Arc<AtomicBool>,
    runs: u64,
    refused: u64,
    total_ticks: u64,
}

/// How many times a refused CMA-ES candidate is drawn again before it is kept (and
/// ranked last).
const RESAMPLES: usize = 100;

impl Evaluator<'_> {
    /// Whether the law (and the plant) accept `values`: checked without running.
    fn allowed(&self, values: &[f64]) -> bool {
        let Ok(mut json) = serde_json::to_value(&self.spec.base) else {
            return false;
        };
        for (p, v) in self.spec.params.iter().zip(values) {
            let Ok(path) = crate::target::resolve(&p.target) else {
                return false;
            };
            if crate::target::apply(&mut json, &path, &Value::Number(*v)).is_err() {
                return false;
            }
        }
        let Ok(setup) = serde_json::from_value::<PointSetup>(json) else {
            return false;
        };
        self.caps.check(&setup).is_none()
            && ckcm_control::Controller::<2>::new(&setup.controller).is_ok()
            && ckcm_plant_sim::SimulatedCkcm::new(setup.plant).is_ok()
    }

    fn runs_per_candidate(&self) -> u64 {
        self.scenarios.len() as u64
    }

    /// The scores of `candidates` (values in the params' order): `None` for one the
    /// law refuses, or when cancelled.
    fn evaluate(&mut self, candidates: &[Vec<f64>]) -> Option<Vec<Option<Score>>> {
        let points: Vec<Vec<Value>> = candidates
            .iter()
            .flat_map(|c| {
                self.scenarios.iter().map(move |s| {
                    c.iter()
                        .map(|x| Value::Number(*x))
                        .chain(s.iter().cloned())
                        .collect()
                })
            })
            .collect();
        let plan = SweepPlan {
            version: PLAN_VERSION,
            base: self.spec.base.clone(),
            axes: self
                .targets
                .iter()
                .map(|t| Axis {
                    target: t.clone(),
                    values: None,
                })
                .collect(),
            combine: crate::plan::Combine::Product,
            points: Some(points),
            shards: 1,
        }
        .check()
        .ok()?
        .with_caps(self.caps);
        let mut rows = Vec::with_capacity(plan.len() as usize);
        let done = ckcm_engine::pool::run_ordered(
            0..plan.len(),
            self.workers,
            4 * self.workers.max(1),
            self.cancel,
            |i| {
                let point = plan.point(i);
                let setup = plan.setup(&point);
                crate::point::run_point(i, point.values, setup, self.cancel, |_| {})
            },
            |_, row| rows.push(row),
        );
        if done < plan.len() {
            return None;
        }
        let per = self.scenarios.len();
        let mut scores = Vec::with_capacity(candidates.len());
        for chunk in rows.chunks(per) {
            self.runs += chunk.iter().filter(|r| r.ticks > 0).count() as u64;
            let each: Option<Vec<Score>> = chunk
                .iter()
                .map(|r| self.spec.objective.score(r, self.total_ticks))
                .collect();
            match each {
                Some(each) => scores.push(Some(Objective::combine(&each))),
                None => {
                    self.refused += 1;
                    scores.push(None);
                }
            }
        }
        Some(scores)
    }
}

/// The value a search sees for unit point `u` of score `score`: refused candidates
/// rank last, and a point outside the cube pays its squared distance to it (so the
/// search comes back inside, where every value is in range).
fn seen(u: &[f64], score: &Option<Score>) -> f64 {
    let outside: f64 = u.iter().map(|x| (x - x.clamp(0.0, 1.0)).powi(2)).sum();
    match score {
        Some(s) => s.value + outside,
        None => f64::INFINITY,
    }
}

/// Takes the best of `scores` (of the unit points `us`) into `best`, clipped into the
/// cube; returns this step's best value.
fn take_best(us: &[Vec<f64>], scores: &[Option<Score>], best: &mut (Vec<f64>, Score)) -> f64 {
    let mut step_best = f64::INFINITY;
    for (u, s) in us.iter().zip(scores) {
        if let Some(s) = s {
            step_best = step_best.min(s.value);
            if s.value < best.1.value {
                *best = (u.iter().map(|x| x.clamp(0.0, 1.0)).collect(), *s);
            }
        }
    }
    step_best
}

/// Tunes `spec` on `workers` threads, calling `progress` after each step (every run
/// held to the default [`PointCaps`]).
pub fn tune(
    spec: &TuneSpec,
    workers: usize,
    cancel: &Arc<AtomicBool>,
    progress: impl FnMut(&Step),
) -> Result<TuneResult, TuneError> {
    tune_capped(spec, PointCaps::default(), workers, cancel, progress)
}

/// [`tune`] with every run held to `caps` (a candidate past one is refused, never run).
pub fn tune_capped(
    spec: &TuneSpec,
    caps: PointCaps,
    workers: usize,
    cancel: &Arc<AtomicBool>,
    mut progress: impl FnMut(&Step),
) -> Result<TuneResult, TuneError> {
    let Prepared {
        start,
        targets,
        scenarios,
        base_json,
    } = prepare(spec, caps)?;
    let total_ticks = (spec.base.duration_s / spec.base.controller.period_s).round() as u64;
    let mut ev = Evaluator {
        spec,
        caps,
        targets,
        scenarios,
        workers,
        cancel,
        runs: 0,
        refused: 0,
        total_ticks,
    };
    let values_of = |u: &[f64]| -> Vec<f64> {
        spec.params
            .iter()
            .zip(u)
            .map(|(p, x)| p.value(*x))
            .collect()
    };
    let u0: Vec<f64> = spec
        .params
        .iter()
        .zip(&start)
        .map(|(p, v)| p.unit(*v))
        .collect();
    let mut history = Vec::new();
    let Some(first) = ev.evaluate(&[values_of(&u0)]) else {
        return Err(TuneError(ckcm_control::FieldErrors::new(
            "tuning",
            "cancelled before its first run",
        )));
    };
    let Some(start_score) = first[0] else {
        return Err(TuneError(ckcm_control::FieldErrors::new(
            "base",
            "the base's own values break the law's rules",
        )));
    };
    let mut best = (u0.clone(), start_score);
    let mut record =
        |history: &mut Vec<Step>, phase: &str, runs: u64, best: f64, step_best: f64, sigma: f64| {
            let step = Step {
                phase: phase.into(),
                runs,
                best,
                step_best,
                sigma,
            };
            progress(&step);
            history.push(step);
        };
    record(
        &mut history,
        "start",
        ev.runs,
        start_score.value,
        start_score.value,
        f64::NAN,
    );
    let per = ev.runs_per_candidate();
    // Candidates refused by the law cost no run; this bounds the search's own work when
    // the law refuses most of the space.
    let max_asks = 20 * spec.budget;
    let polish_runs = (spec.budget as f64 * spec.polish_share) as u64;
    let cma_budget = spec.budget.saturating_sub(polish_runs);
    let lambda = if spec.population == 0 {
        let n = spec.params.len() as f64;
        // As many as the workers, but never more runs a generation than the cap.
        let most = (MAX_GENERATION_RUNS / per).max(1) as usize;
        (4 + (3.0 * n.ln()).floor() as usize)
            .max(workers.min(MAX_POPULATION))
            .min(most)
    } else {
        spec.population
    };
    let mut es = CmaEs::new(u0, 0.3, lambda, spec.seed);
    let mut stopped = Stopped::Converged;
    let mut was_cancelled = false;
    let mut asks = 0u64;
    while ev.runs + per * es.lambda() as u64 <= cma_budget && es.sigma() > 1e-4 && asks < max_asks {
        let mut us = es.ask();
        // A candidate the law refuses is drawn again (up to RESAMPLES times) rather than
        // ranked last: with many refused, the ranking would steer the search at random.
        for (i, u) in us.iter_mut().enumerate() {
            let mut tries = 0;
            while tries < RESAMPLES && !ev.allowed(&values_of(u)) {
                ev.refused += 1;
                *u = es.resample(i);
                tries += 1;
            }
        }
        asks += us.len() as u64;
        let candidates: Vec<Vec<f64>> = us.iter().map(|u| values_of(u)).collect();
        let Some(scores) = ev.evaluate(&candidates) else {
            was_cancelled = true;
            break;
        };
        let seen_values: Vec<f64> = us.iter().zip(&scores).map(|(u, s)| seen(u, s)).collect();
        let step_best = take_best(&us, &scores, &mut best);
        es.tell(&seen_values);
        record(
            &mut history,
            "cma-es",
            ev.runs,
            best.1.value,
            step_best,
            es.sigma(),
        );
    }
    if !was_cancelled && ev.runs + per * es.lambda() as u64 > cma_budget {
        stopped = Stopped::Budget;
    }
    if !was_cancelled {
        let steps = vec![0.05; spec.params.len()];
        let mut nm = NelderMead::new(best.0.clone(), &steps);
        loop {
            let us = nm.ask();
            asks += us.len() as u64;
            if asks > max_asks {
                break;
            }
            if ev.runs + per * us.len() as u64 > spec.budget {
                stopped = Stopped::Budget;
                break;
            }
            if nm.spread() < 1e-12 {
                break;
            }
            let candidates: Vec<Vec<f64>> = us.iter().map(|u| values_of(u)).collect();
            let Some(scores) = ev.evaluate(&candidates) else {
                was_cancelled = true;
                break;
            };
            let step_best = take_best(&us, &scores, &mut best);
            nm.tell(
                &us.iter()
                    .zip(&scores)
                    .map(|(u, s)| seen(u, s))
                    .collect::<Vec<_>>(),
            );
            record(
                &mut history,
                "nelder-mead",
                ev.runs,
                best.1.value,
                step_best,
                f64::NAN,
            );
        }
    }
    if was_cancelled {
        stopped = Stopped::Cancelled;
    }
    let values = values_of(&best.0);
    let mut json = base_json;
    for (p, v) in spec.params.iter().zip(&values) {
        let path = crate::target::resolve(&p.target)
            .map_err(|e| TuneError(ckcm_control::FieldErrors::new("params", e)))?;
        crate::target::apply(&mut json, &path, &Value::Number(*v))
            .map_err(|e| TuneError(ckcm_control::FieldErrors::new("params", e)))?;
    }
    let setup: PointSetup = serde_json::from_value(json)
        .map_err(|e| TuneError(ckcm_control::FieldErrors::new("params", e.to_string())))?;
    Ok(TuneResult {
        values,
        best: best.1,
        start: start_score,
        controller: setup.controller,
        history,
        runs: ev.runs,
        refused: ev.refused,
        stopped,
    })
}
