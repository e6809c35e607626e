//! Tunings: a law's gains searched on the simulation twin of its controller's rig by
//! `ckcm_sweep::tune` (CMA-ES, then Nelder–Mead, on the sweep pool), one thread each,
//! counted with the sweeps against `sweep.max_active`; a completed tuning stores a named
//! preset that CreateController can take. The table has its own lock, never held with
//! the registry's; a tuning's history kept in memory is its last [`HISTORY_KEPT`] steps.
//! Its runs are held to the caps of a run, its thread runs at the lowest CPU priority,
//! and a panic in it ends the tuning FAILED with the panic's message (never RUNNING for
//! good). Its progress is stored as it goes, so a killed daemon's tuning shows how far
//! it had got.

mod job;
mod store;
#[cfg(test)]
mod tests;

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

use job::{Job, run};
pub use store::PresetRecord;
use store::{Ended, Progress, Started};

use super::run_setup::point_caps;
use super::sweeps::{id_number, lower_priority};
use super::{Daemon, DaemonError, PresetId, SimulationOverrides, TuningId, stored};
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

    /// What a killed tuning's progress file says.
    fn progress(&mut self, p: &Progress) {
        self.runs = p.runs;
        self.history = p.history.iter().cloned().collect();
        self.best = None;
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
        for id in store::stems(&dir, &[".end.json", ".progress.json"]) {
            next = next.max(id_number(&id) + 1);
            let path = store::tuning_file(&dir, &id);
            let started = match stored::read_json::<Started>(&path) {
                Ok(started) => started,
                Err(reason) => {
                    tracing::warn!(tuning = %id, path = %path.display(), %reason, "skipping a tuning whose file does not read; left in place");
                    continue;
                }
            };
            let mut view = TuningView::new(&started);
            match stored::read_logged::<Ended>(&store::end_file(&dir, &id), "a tuning's end file") {
                Some(end) => view.end(&end),
                None => {
                    view.phase = TuningPhase::Interrupted;
                    let progress = store::progress_file(&dir, &id);
                    if let Some(p) =
                        stored::read_logged::<Progress>(&progress, "a tuning's progress file")
                    {
                        view.progress(&p);
                    }
                }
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
        // Checked by the tuner's own rules, without running; every run within the
        // caps of a run.
        if let Err(e) = ckcm_sweep::tune::check_capped(&spec, point_caps(&self.config)) {
            return Err(DaemonError::InvalidArgument(
                e.0.iter()
                    .map(|(f, r)| format!("{f}: {r}"))
                    .collect::<Vec<_>>()
                    .join("; "),
            ));
        }
        let t = &self.tunings;
        let mut entries = lock(&t.entries);
        let preset_path = store::preset_file(&t.presets_dir, &request.preset_name);
        if preset_path.exists() {
            let damaged = match stored::read_json::<PresetRecord>(&preset_path) {
                Ok(_) => String::new(),
                Err(reason) => format!(
                    " (its file {} is damaged: {reason}; DeletePreset removes it)",
                    preset_path.display()
                ),
            };
            return Err(DaemonError::AlreadyExists(format!(
                "preset_name: a preset `{}` exists{damaged}; choose another name or DeletePreset",
                request.preset_name
            )));
        }
        let being_tuned = entries.values().any(|e| {
            let v = lock(&e.view);
            v.phase == TuningPhase::Running && v.preset_name == request.preset_name
        });
        if being_tuned {
            return Err(DaemonError::AlreadyExists(format!(
                "preset_name: a preset `{}` is being tuned; choose another name",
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
        let floor = self.config.recording.clone();
        let caps = point_caps(&self.config);
        let started = Started {
            id: id.clone(),
            preset_name: request.preset_name,
            controller_id: request.controller_id,
            rig_id,
            created_unix_s: unix_now(),
            workers: workers as u32,
            spec,
        };
        stored::write_json(
            &store::tuning_file(&t.dir, &id),
            &started,
            &floor,
            &format!("tuning `{id}`"),
        )?;
        let view = Arc::new(Mutex::new(TuningView::new(&started)));
        let cancel = Arc::new(AtomicBool::new(false));
        let job = Job {
            started,
            workers,
            cancel: Arc::clone(&cancel),
            view: Arc::clone(&view),
            dir: t.dir.clone(),
            presets_dir: t.presets_dir.clone(),
            floor,
        };
        std::thread::Builder::new()
            .name(id.clone())
            .spawn(move || {
                // The pool's threads inherit this: every run at the lowest priority.
                lower_priority(&job.started.id);
                run(job, |spec, workers, cancel, progress| {
                    ckcm_sweep::tune::tune_capped(spec, caps, workers, cancel, progress)
                })
            })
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
            .ok_or_else(|| DaemonError::not_found::<TuningId>(id))
    }

    /// Every tuning, newest first (by the id's number).
    pub fn list_tunings(&self) -> Vec<TuningView> {
        let mut list: Vec<TuningView> = lock(&self.tunings.entries)
            .values()
            .map(|e| lock(&e.view).clone())
            .collect();
        list.sort_by_key(|v| std::cmp::Reverse((id_number(&v.id), v.id.clone())));
        list
    }

    /// Cancels a going tuning.
    pub fn cancel_tuning(&self, id: &str) -> Result<TuningView, DaemonError> {
        let entries = lock(&self.tunings.entries);
        let e = entries
            .get(id)
            .ok_or_else(|| DaemonError::not_found::<TuningId>(id))?;
        if lock(&e.view).phase == TuningPhase::Running {
            e.cancel.store(true, Ordering::Relaxed);
        }
        Ok(lock(&e.view).clone())
    }

    /// A stored preset; DATA_LOSS, naming the file and what is wrong, when its file is
    /// damaged (DeletePreset still removes it).
    pub fn get_preset(&self, name: &str) -> Result<PresetRecord, DaemonError> {
        check_name(name).map_err(|_| DaemonError::not_found::<PresetId>(name))?;
        let path = store::preset_file(&self.tunings.presets_dir, name);
        if !path.exists() {
            return Err(DaemonError::not_found::<PresetId>(name));
        }
        stored::read_json(&path).map_err(|reason| {
            tracing::warn!(preset = name, path = %path.display(), %reason, "a preset's file does not read");
            DaemonError::DataLoss(format!(
                "preset `{name}`: its file {} is damaged: {reason}; DeletePreset removes it",
                path.display()
            ))
        })
    }

    /// Every stored preset that reads, by name; a damaged one is logged with its path
    /// and reason (GetPreset says DATA_LOSS for it, DeletePreset removes it).
    pub fn list_presets(&self) -> Vec<PresetRecord> {
        let dir = &self.tunings.presets_dir;
        store::stems(dir, &[])
            .iter()
            .filter_map(|n| stored::read_logged(&store::preset_file(dir, n), "a preset's file"))
            .collect()
    }

    /// Deletes a stored preset (controllers made from it keep their gains).
    pub fn delete_preset(&self, name: &str) -> Result<(), DaemonError> {
        check_name(name).map_err(|_| DaemonError::not_found::<PresetId>(name))?;
        let path = store::preset_file(&self.tunings.presets_dir, name);
        match std::fs::remove_file(&path) {
            Ok(()) => Ok(()),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                Err(DaemonError::not_found::<PresetId>(name))
            }
            Err(e) => Err(DaemonError::Internal(format!(
                "cannot delete preset `{name}`: {e}"
            ))),
        }
    }
}
