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

use std::collections::VecDeque;
use std::path::PathBuf;
use std::sync::Arc;

use ckcm_sweep::Value;
use ckcm_sweep::tune::objective::{Objective, Score};
use ckcm_sweep::tune::space::Param;
use ckcm_sweep::tune::{Step, TuneSpec};
use tokio::sync::watch;

use job::{Job, run};
pub use store::PresetRecord;
use store::{Ended, Progress, Started};

use super::jobs::{self, JobBase, JobHandle, JobPhase, JobStatus, JobView, Jobs, lower_priority};
use super::run_setup::point_caps;
use super::{Daemon, DaemonError, PresetId, TuningId, stored};
use crate::wall_clock::unix_now;

/// Steps of a tuning's history a view holds (the preset keeps them all).
pub const HISTORY_KEPT: usize = 1000;

/// A tuning as a client asks for it.
#[derive(Clone, Debug, PartialEq)]
pub struct TuneRequest {
    /// The base: controller, path, each run's length, simulation options.
    pub base: JobBase,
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

/// A tuning as handlers see it.
#[derive(Clone, Debug, PartialEq)]
pub struct TuningView {
    /// Its id, phase, base controller and rig, times and error.
    pub status: JobStatus,
    /// The preset it stores.
    pub preset_name: String,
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
}

impl TuningView {
    fn new(s: &Started) -> TuningView {
        TuningView {
            status: JobStatus::running(&s.id, &s.controller_id, &s.rig_id, s.created_unix_s),
            preset_name: s.preset_name.clone(),
            budget: s.spec.budget,
            runs: 0,
            refused: 0,
            targets: s.spec.params.iter().map(|p| p.target.clone()).collect(),
            start: None,
            best: None,
            values: Vec::new(),
            history: VecDeque::new(),
        }
    }

    /// What a killed tuning's progress file says.
    fn progress(&mut self, p: &Progress) {
        self.runs = p.runs;
        self.history = p.history.iter().cloned().collect();
        self.best = None;
    }

    fn end(&mut self, e: &Ended) {
        self.status.end(e.phase, e.ended_unix_s, e.error.clone());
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

impl JobView for TuningView {
    type Id = TuningId;

    fn status(&self) -> &JobStatus {
        &self.status
    }
}

/// The daemon's tunings and presets.
pub(super) struct Tunings {
    table: Jobs<TuningView>,
    presets_dir: PathBuf,
}

impl Tunings {
    /// The tunings found in `data_dir`.
    pub fn scan(data_dir: &std::path::Path) -> Tunings {
        let dir = data_dir.join("tunings");
        let mut found = Vec::new();
        for id in store::stems(&dir, &[".end.json", ".progress.json"]) {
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
                    view.status.phase = JobPhase::Interrupted;
                    let progress = store::progress_file(&dir, &id);
                    if let Some(p) =
                        stored::read_logged::<Progress>(&progress, "a tuning's progress file")
                    {
                        view.progress(&p);
                    }
                }
            }
            found.push(view);
        }
        Tunings {
            presets_dir: data_dir.join("presets"),
            table: Jobs::new("tune", dir, found),
        }
    }

    /// Tunings going now.
    pub fn going(&self) -> usize {
        self.table.going()
    }

    /// Cancels every going tuning with `reason` (at shutdown); the receivers see each
    /// one end.
    pub fn cancel_all(&self, reason: &str) -> Vec<watch::Receiver<TuningView>> {
        self.table.cancel_all(reason)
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
        let workers = jobs::workers(request.workers, self.config.sweep.workers())?;
        let max = self.config.sweep.max_points;
        if request.budget > max {
            return Err(DaemonError::ResourceExhausted(format!(
                "budget: {} runs, more than sweep.max_points ({max})",
                request.budget
            )));
        }
        let (base, rig_id) = self.resolve_job_base(&request.base)?;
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
            return Err(e.0.into());
        }
        let t = &self.tunings;
        let _one_start = crate::sync::lock(&self.job_starts);
        let mut table = t.table.lock();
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
        let being_tuned = table.any_going(|v| v.preset_name == request.preset_name);
        if being_tuned {
            return Err(DaemonError::AlreadyExists(format!(
                "preset_name: a preset `{}` is being tuned; choose another name",
                request.preset_name
            )));
        }
        jobs::check_cap(
            table.going() + self.sweeps.going(),
            self.config.sweep.max_active as usize,
        )?;
        let dir = t.table.dir();
        let id = table.mint(|id| store::tuning_file(dir, id).exists());
        let floor = self.config.recording.clone();
        let caps = point_caps(&self.config);
        let started = Started {
            id: id.clone(),
            preset_name: request.preset_name,
            controller_id: request.base.controller_id.into_string(),
            rig_id,
            created_unix_s: unix_now(),
            workers: workers as u32,
            spec,
        };
        stored::write_json(
            &store::tuning_file(dir, &id),
            &started,
            &floor,
            &format!("tuning `{id}`"),
        )?;
        let first = TuningView::new(&started);
        let handle = JobHandle::new(first.clone());
        let job = Job {
            started,
            workers,
            cancel: Arc::clone(&handle.cancel),
            view: Arc::clone(&handle.view),
            dir: dir.to_owned(),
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
        table.insert(id, handle);
        Ok(first)
    }

    /// One tuning.
    pub fn get_tuning(&self, id: &str) -> Result<TuningView, DaemonError> {
        self.tunings.table.get(id)
    }

    /// Every tuning, newest first (by the id's number).
    pub fn list_tunings(&self) -> Vec<TuningView> {
        self.tunings.table.list()
    }

    /// Cancels a going tuning (an ended one is returned as it is).
    pub fn cancel_tuning(&self, id: &str) -> Result<TuningView, DaemonError> {
        self.tunings.table.cancel(id, "cancelled by CancelTuning")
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
