//! Tunings: a law's gains searched on the simulation twin of its controller's rig by
//! `ckcm_sweep::tune` (CMA-ES, then Nelder–Mead, on the sweep pool), one thread each,
//! counted with the sweeps against `sweep.max_active`; a completed tuning stores a named
//! preset that CreateController can take. The table has its own lock, never held with
//! the registry's; a tuning's history kept in memory is its last [`HISTORY_KEPT`] steps.

mod store;

use std::collections::{BTreeMap, VecDeque};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};

use ckcm_plant_sim::TrajectorySpec;
use ckcm_sweep::Value;
use ckcm_sweep::tune::objective::{Objective, Score};
use ckcm_sweep::tune::space::Param;
use ckcm_sweep::tune::{Step, TuneSpec};
use serde::{Deserialize, Serialize};

pub use store::PresetRecord;
use store::{Ended, Started};

use super::{Daemon, DaemonError, SimulationOverrides};
use crate::wall_clock::unix_now;

/// Steps of a tuning's history a view holds (the preset keeps them all).
pub const HISTORY_KEPT: usize = 1000;

/// A tuning as a client asks for it.
#[derive(Clone, Debug, PartialEq)]
pub struct TuneRequest {
    /// The base controller.
    pub controller_id: String,
    /// The desired path.
    pub trajectory: TrajectorySpec,
    /// Each run's length, s.
    pub duration_s: f64,
    /// The base's simulation options.
    pub simulation: SimulationOverrides,
    /// The tuned values.
    pub params: Vec<Param>,
    /// What the scenarios set.
    pub scenario_targets: Vec<String>,
    /// The scenarios.
    pub scenarios: Vec<Vec<Value>>,
    /// The objective.
    pub objective: Objective,
    /// Runs at most.
    pub budget: u64,
    /// The polish's share.
    pub polish_share: f64,
    /// CMA-ES's population (0: default).
    pub population: usize,
    /// The seed.
    pub seed: u64,
    /// The preset's name.
    pub preset_name: String,
    /// Worker threads (None: sweep.workers).
    pub workers: Option<u32>,
}

/// Where a tuning is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TuningPhase {
    /// Searching.
    Running,
    /// Its preset is stored.
    Completed,
    /// Cancelled or shut down.
    Cancelled,
    /// It could not run or store its preset.
    Failed,
    /// Found at start without an end.
    Interrupted,
}

/// A tuning as handlers see it.
#[derive(Clone, Debug, PartialEq)]
pub struct TuningView {
    /// Its id.
    pub id: String,
    /// Where it is.
    pub phase: TuningPhase,
    /// The preset it stores.
    pub preset_name: String,
    /// The base controller.
    pub controller_id: String,
    /// Its rig.
    pub rig_id: String,
    /// Runs at most.
    pub budget: u64,
    /// Runs spent.
    pub runs: u64,
    /// Candidates refused.
    pub refused: u64,
    /// The tuned targets.
    pub targets: Vec<String>,
    /// The base's score.
    pub start: Option<Score>,
    /// The best so far.
    pub best: Option<Score>,
    /// Its values.
    pub values: Vec<f64>,
    /// The last steps.
    pub history: VecDeque<Step>,
    /// Why it failed or was cancelled.
    pub error: Option<String>,
    /// When it started.
    pub created_unix_s: f64,
    /// When it ended.
    pub ended_unix_s: Option<f64>,
}

impl TuningView {
    fn new(s: &Started) -> TuningView {
        TuningView {
            id: s.id.clone(),
            phase: TuningPhase::Running,
            preset_name: s.preset_name.clone(),
            controller_id: s.controller_id.clone(),
            rig_id: s.rig_id.clone(),
            budget: s.spec.budget,
            runs: 0,
            refused: 0,
            targets: s.spec.params.iter().map(|p| p.target.clone()).collect(),
            start: None,
            best: None,
            values: Vec::new(),
            history: VecDeque::new(),
            error: None,
            created_unix_s: s.created_unix_s,
            ended_unix_s: None,
        }
    }

    fn end(&mut self, e: &Ended) {
        self.phase = e.phase;
        self.ended_unix_s = Some(e.ended_unix_s);
        self.error = e.error.clone();
        if let Some(r) = &e.result {
            self.runs = r.runs;
            self.refused = r.refused;
            self.start = Some(r.start);
            self.best = Some(r.best);
            self.values = r.values.clone();
            self.history = r
                .history
                .iter()
                .rev()
                .take(HISTORY_KEPT)
                .rev()
                .cloned()
                .collect();
        }
    }
}

struct TuningEntry {
    view: Arc<Mutex<TuningView>>,
    cancel: Arc<AtomicBool>,
}

/// The daemon's tunings and presets.
pub(super) struct Tunings {
    dir: PathBuf,
    presets_dir: PathBuf,
    entries: Mutex<BTreeMap<String, TuningEntry>>,
    next: AtomicU64,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

impl Tunings {
    /// The tunings found in `data_dir`.
    pub fn scan(data_dir: &std::path::Path) -> Tunings {
        let dir = data_dir.join("tunings");
        let mut entries = BTreeMap::new();
        let mut next = 1;
        for id in store::stems(&dir, ".end.json") {
            let Some(started) = store::read_json::<Started>(&store::tuning_file(&dir, &id)) else {
                tracing::warn!(tuning = %id, "skipping a tuning file that does not read");
                continue;
            };
            if let Some(n) = id.strip_prefix("tune-").and_then(|n| n.parse::<u64>().ok()) {
                next = next.max(n + 1);
            }
            let mut view = TuningView::new(&started);
            match store::read_json::<Ended>(&store::end_file(&dir, &id)) {
                Some(end) => view.end(&end),
                None => view.phase = TuningPhase::Interrupted,
            }
            entries.insert(
                id,
                TuningEntry {
                    view: Arc::new(Mutex::new(view)),
                    cancel: Arc::new(AtomicBool::new(true)),
                },
            );
        }
        Tunings {
            presets_dir: data_dir.join("presets"),
            dir,
            entries: Mutex::new(entries),
            next: AtomicU64::new(next),
        }
    }

    /// Tunings going now.
    pub fn going(&self) -> usize {
        lock(&self.entries)
            .values()
            .filter(|e| lock(&e.view).phase == TuningPhase::Running)
            .count()
    }

    /// Cancels every going tuning (at shutdown).
    pub fn cancel_all(&self) {
        for e in lock(&self.entries).values() {
            e.cancel.store(true, Ordering::Relaxed);
        }
    }
}

fn not_found(kind: &'static str, id: &str) -> DaemonError {
    DaemonError::NotFound {
        kind,
        id: id.to_owned(),
    }
}

fn check_name(name: &str) -> Result<(), DaemonError> {
    let ok = (1..=64).contains(&name.len())
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-'))
        && !name.starts_with('.');
    if ok {
        Ok(())
    } else {
        Err(DaemonError::InvalidArgument(format!(
            "preset_name: must be 1-64 of A-Z a-z 0-9 . _ - (not starting with .), got `{}`",
            super::error::echo(name)
        )))
    }
}

impl Daemon {
    /// Checks and starts a tuning.
    pub fn start_tuning(&self, request: TuneRequest) -> Result<TuningView, DaemonError> {
        if self.shutting_down() {
            return Err(DaemonError::Unavailable(
                "the daemon is shutting down".into(),
            ));
        }
        check_name(&request.preset_name)?;
        let most = self.config.sweep.workers();
        let workers = match request.workers {
            None => most,
            Some(w) if (w as usize) <= most => w as usize,
            Some(w) => {
                return Err(DaemonError::InvalidArgument(format!(
                    "workers: must be 0 (sweep.workers) to {most}, got {w}"
                )));
            }
        };
        let max = self.config.sweep.max_points;
        if request.budget > max {
            return Err(DaemonError::ResourceExhausted(format!(
                "budget: {} runs, more than sweep.max_points ({max})",
                request.budget
            )));
        }
        let (base, rig_id) = self.resolve_base(
            &request.controller_id,
            &request.trajectory,
            request.duration_s,
            &request.simulation,
        )?;
        let spec = TuneSpec {
            base,
            params: request.params,
            scenario_targets: request.scenario_targets,
            scenarios: request.scenarios,
            objective: request.objective,
            budget: request.budget,
            polish_share: request.polish_share,
            population: request.population,
            seed: request.seed,
        };
        // Checked by the tuner's own rules, without running.
        if let Err(e) = ckcm_sweep::tune::check(&spec) {
            return Err(DaemonError::InvalidArgument(
                e.0.iter()
                    .map(|(f, r)| format!("{f}: {r}"))
                    .collect::<Vec<_>>()
                    .join("; "),
            ));
        }
        let t = &self.tunings;
        let mut entries = lock(&t.entries);
        let name_taken = store::preset_file(&t.presets_dir, &request.preset_name).exists()
            || entries.values().any(|e| {
                let v = lock(&e.view);
                v.phase == TuningPhase::Running && v.preset_name == request.preset_name
            });
        if name_taken {
            return Err(DaemonError::AlreadyExists(format!(
                "preset_name: a preset `{}` exists (or is being tuned); choose another name or DeletePreset",
                request.preset_name
            )));
        }
        let going = entries
            .values()
            .filter(|e| lock(&e.view).phase == TuningPhase::Running)
            .count()
            + self.sweeps.going();
        let cap = self.config.sweep.max_active as usize;
        if going >= cap {
            return Err(DaemonError::ResourceExhausted(format!(
                "{going} sweeps and tunings are going, the configured cap (sweep.max_active) is {cap}"
            )));
        }
        let id = loop {
            let id = format!("tune-{:06}", t.next.fetch_add(1, Ordering::Relaxed));
            if !store::tuning_file(&t.dir, &id).exists() {
                break id;
            }
        };
        let started = Started {
            id: id.clone(),
            preset_name: request.preset_name,
            controller_id: request.controller_id,
            rig_id,
            created_unix_s: unix_now(),
            workers: workers as u32,
            spec,
        };
        store::write_json(&store::tuning_file(&t.dir, &id), &started)
            .map_err(|e| DaemonError::Internal(format!("cannot store tuning `{id}`: {e}")))?;
        let view = Arc::new(Mutex::new(TuningView::new(&started)));
        let cancel = Arc::new(AtomicBool::new(false));
        let (v, c) = (Arc::clone(&view), Arc::clone(&cancel));
        let (dir, presets_dir) = (t.dir.clone(), t.presets_dir.clone());
        std::thread::Builder::new()
            .name(id.clone())
            .spawn(move || run(started, workers, &c, &v, &dir, &presets_dir))
            .map_err(|e| DaemonError::Internal(format!("cannot start tuning `{id}`: {e}")))?;
        let first = lock(&view).clone();
        entries.insert(id, TuningEntry { view, cancel });
        Ok(first)
    }

    /// One tuning.
    pub fn get_tuning(&self, id: &str) -> Result<TuningView, DaemonError> {
        let entries = lock(&self.tunings.entries);
        entries
            .get(id)
            .map(|e| lock(&e.view).clone())
            .ok_or_else(|| not_found("tuning", id))
    }

    /// Every tuning, newest first.
    pub fn list_tunings(&self) -> Vec<TuningView> {
        lock(&self.tunings.entries)
            .values()
            .rev()
            .map(|e| lock(&e.view).clone())
            .collect()
    }

    /// Cancels a going tuning.
    pub fn cancel_tuning(&self, id: &str) -> Result<TuningView, DaemonError> {
        let entries = lock(&self.tunings.entries);
        let e = entries.get(id).ok_or_else(|| not_found("tuning", id))?;
        if lock(&e.view).phase == TuningPhase::Running {
            e.cancel.store(true, Ordering::Relaxed);
        }
        Ok(lock(&e.view).clone())
    }

    /// A stored preset.
    pub fn get_preset(&self, name: &str) -> Result<PresetRecord, DaemonError> {
        check_name(name).map_err(|_| not_found("preset", name))?;
        store::read_json(&store::preset_file(&self.tunings.presets_dir, name))
            .ok_or_else(|| not_found("preset", name))
    }

    /// Every stored preset, by name.
    pub fn list_presets(&self) -> Vec<PresetRecord> {
        let dir = &self.tunings.presets_dir;
        store::stems(dir, ".tmp")
            .iter()
            .filter_map(|n| store::read_json(&store::preset_file(dir, n)))
            .collect()
    }

    /// Deletes a stored preset (controllers made from it keep their gains).
    pub fn delete_preset(&self, name: &str) -> Result<(), DaemonError> {
        check_name(name).map_err(|_| not_found("preset", name))?;
        let path = store::preset_file(&self.tunings.presets_dir, name);
        match std::fs::remove_file(&path) {
            Ok(()) => Ok(()),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Err(not_found("preset", name)),
            Err(e) => Err(DaemonError::Internal(format!(
                "cannot delete preset `{name}`: {e}"
            ))),
        }
    }
}

/// A tuning's thread: tunes, stores the preset, writes the end.
fn run(
    started: Started,
    workers: usize,
    cancel: &AtomicBool,
    view: &Mutex<TuningView>,
    dir: &std::path::Path,
    presets_dir: &std::path::Path,
) {
    let outcome = ckcm_sweep::tune::tune(&started.spec, workers, cancel, |step| {
        let mut v = lock(view);
        v.runs = step.runs;
        v.history.push_back(step.clone());
        if v.history.len() > HISTORY_KEPT {
            v.history.pop_front();
        }
    });
    let (phase, error, result) = match outcome {
        Ok(r) if r.stopped == ckcm_sweep::tune::Stopped::Cancelled => (
            TuningPhase::Cancelled,
            Some("cancelled; no preset stored".to_owned()),
            Some(r),
        ),
        Ok(r) => {
            let preset = PresetRecord {
                name: started.preset_name.clone(),
                controller: r.controller.clone(),
                tuning_id: started.id.clone(),
                rig_id: started.rig_id.clone(),
                targets: started
                    .spec
                    .params
                    .iter()
                    .map(|p| p.target.clone())
                    .collect(),
                values: r.values.clone(),
                start: r.start,
                best: r.best,
                history: r.history.clone(),
                created_unix_s: unix_now(),
            };
            match store::write_json(
                &store::preset_file(presets_dir, &started.preset_name),
                &preset,
            ) {
                Ok(()) => (TuningPhase::Completed, None, Some(r)),
                Err(e) => (
                    TuningPhase::Failed,
                    Some(format!(
                        "cannot store preset `{}`: {e}",
                        started.preset_name
                    )),
                    Some(r),
                ),
            }
        }
        Err(e) if cancel.load(Ordering::Relaxed) => {
            (TuningPhase::Cancelled, Some(e.to_string()), None)
        }
        Err(e) => (TuningPhase::Failed, Some(e.to_string()), None),
    };
    let end = Ended {
        phase,
        ended_unix_s: unix_now(),
        error,
        result,
    };
    if let Err(e) = store::write_json(&store::end_file(dir, &started.id), &end) {
        tracing::error!(tuning = %started.id, error = %e, "cannot write the tuning's end file");
    }
    tracing::info!(tuning = %started.id, phase = ?end.phase, "tuning ended");
    lock(view).end(&end);
}
