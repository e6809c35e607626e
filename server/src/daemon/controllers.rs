//! Controllers: create, read, list, update (live, at a tick boundary, when the
//! controller runs) and delete. Each is kept in the data dir
//! (`DATA_DIR/controllers/ctl-N.json`: its id, rig and parameters, rewritten on each
//! update, removed on delete) and read back at start, so a controller outlives a
//! restart; `last-id.json` keeps the highest id ever handed out, so an id is never
//! reused (a recording's controller id names one controller for good). A file that
//! does not read, or names a rig the configuration no longer has, is logged with its
//! path and reason and left in place.
//!
//! A custom law's module is compiled, its parameters checked against what it declares
//! and the law dry-run on the rig's simulation twin (`custom_laws`) on a blocking thread,
//! outside every lock, before anything is created or changed; its module is kept in the
//! daemon's module store (and `DATA_DIR/modules/SHA.wasm`) while a controller names it.

use std::path::{Path, PathBuf};
use std::time::Duration;

use ckcm_control::{Controller, ControllerConfig, LawParams};
use ckcm_custom_law::LawModule;
use serde::{Deserialize, Serialize};

use super::custom_laws::{self, CustomLawView, DryRun, ModuleShelf};
use super::registry::{ControllerEntry, Registry, creation_order};
use super::{ControllerId, ControllerView, Daemon, DaemonError, Id, RunNotice, stored};
use crate::config::DaemonConfig;
use crate::recorder::UpdateEvent;
use crate::run::{RunCommand, UpdateRefused, UpdateReply};

/// A controller as its file holds it.
#[derive(Debug, Serialize, Deserialize)]
struct Stored {
    id: String,
    rig_id: String,
    config: ControllerConfig,
    /// A custom law's dry run (its module is `modules/SHA.wasm`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    dry_run: Option<DryRun>,
}

/// A custom law ready to be named by a controller: its configuration naming the module,
/// the controller built for the loop, the module, its dry run.
struct CheckedCustom {
    config: ControllerConfig,
    built: Controller<2>,
    module: LawModule,
    dry_run: DryRun,
}

/// Compiles `bytes` (or takes `module`), checks `config`'s parameters against what the
/// module declares and dry-runs the law on `rig`'s simulation twin. Slow: on a blocking
/// thread, outside every lock.
fn check_custom(
    rig_id: &str,
    rig: &crate::config::RigConfig,
    config: ControllerConfig,
    module: Result<LawModule, Vec<u8>>,
) -> Result<CheckedCustom, DaemonError> {
    let module = match module {
        Ok(m) => m,
        Err(bytes) => custom_laws::compile(&bytes)?,
    };
    let config = custom_laws::naming(config, &module);
    let built = Controller::<2>::with_laws(&config, &module).map_err(custom_laws::spec_errors)?;
    let dry_run = custom_laws::dry_run(rig_id, rig, &config, &module)?;
    Ok(CheckedCustom {
        config,
        built,
        module,
        dry_run,
    })
}

/// A stored controller's law built and, for a custom law, its module loaded from the
/// store's files, or why not.
fn load_law(c: &Stored, modules: &ModuleShelf) -> Result<Option<CustomLawView>, String> {
    match &c.config.law {
        LawParams::Custom(p) => {
            let module = modules.load(&p.module_sha256)?;
            Controller::<2>::with_laws(&c.config, &module).map_err(|e| e.to_string())?;
            Ok(Some(CustomLawView::new(&module, p, c.dry_run.clone())))
        }
        _ => Controller::<2>::new(&c.config)
            .map(|_| None)
            .map_err(|e| e.to_string()),
    }
}

/// The highest id handed out.
#[derive(Debug, Serialize, Deserialize)]
struct LastId {
    last: u64,
}

fn dir_of(config: &DaemonConfig) -> PathBuf {
    config.server.data_dir.join("controllers")
}

fn file_of(dir: &Path, id: &str) -> PathBuf {
    dir.join(format!("{id}.json"))
}

fn number_of(id: &str) -> Option<u64> {
    id.strip_prefix("ctl-")?.parse().ok()
}

/// The controllers stored in `config`'s data dir whose rig `reg` has, and the first id
/// number free: past every stored controller, the highest id ever handed out, and every
/// controller id an earlier run's recording names.
pub(super) fn load(
    config: &DaemonConfig,
    reg: &Registry,
    modules: &ModuleShelf,
) -> (Vec<(ControllerId, ControllerEntry)>, u64) {
    let dir = dir_of(config);
    let mut last = reg
        .catalog
        .runs()
        .values()
        .filter_map(|r| number_of(&r.controller_id))
        .max()
        .unwrap_or(0);
    if let Some(l) =
        stored::read_logged::<LastId>(&dir.join("last-id.json"), "the controllers' last id")
    {
        last = last.max(l.last);
    }
    let mut found = Vec::new();
    let names = match std::fs::read_dir(&dir) {
        Ok(entries) => entries
            .filter_map(Result::ok)
            .filter_map(|e| e.file_name().to_str().map(str::to_owned))
            .filter(|n| n.starts_with("ctl-") && n.ends_with(".json"))
            .collect::<Vec<_>>(),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Vec::new(),
        Err(e) => {
            tracing::error!(dir = %dir.display(), error = %e, "cannot list the stored controllers; none are loaded");
            Vec::new()
        }
    };
    for name in names {
        let path = dir.join(&name);
        let c = match stored::read_json::<Stored>(&path) {
            Ok(c) => c,
            Err(reason) => {
                tracing::warn!(path = %path.display(), %reason, "a stored controller does not read; skipped, left in place");
                continue;
            }
        };
        let Some(n) = number_of(&c.id).filter(|_| name == format!("{}.json", c.id)) else {
            tracing::warn!(path = %path.display(), id = %c.id, "a stored controller's id is not its file's name; skipped, left in place");
            continue;
        };
        last = last.max(n);
        if reg.rig(&c.rig_id).is_err() {
            tracing::warn!(path = %path.display(), rig = %c.rig_id, "a stored controller's rig is not configured; skipped, left in place");
            continue;
        }
        let custom = match load_law(&c, modules) {
            Ok(custom) => custom,
            Err(e) => {
                tracing::warn!(path = %path.display(), reason = %e, "a stored controller no longer validates; skipped, left in place");
                continue;
            }
        };
        // Checked above: `ctl-N`, the name of its file.
        found.push((
            ControllerId::from_checked(c.id),
            ControllerEntry {
                rig_id: c.rig_id,
                config: c.config,
                custom,
            },
        ));
    }
    if !found.is_empty() {
        tracing::info!(controllers = found.len(), dir = %dir.display(), "stored controllers loaded");
    }
    (found, last + 1)
}

impl Daemon {
    /// Stores controller `id` (the highest id first, so that it is never handed out
    /// again). Not held to the free-space floor: the file is under 2 KiB, and a rig's
    /// controllers must still be made and changed on a disk being freed (a full disk
    /// is still RESOURCE_EXHAUSTED).
    fn store_controller(
        &self,
        id: &str,
        rig_id: &str,
        config: &ControllerConfig,
        dry_run: Option<&DryRun>,
    ) -> Result<(), DaemonError> {
        static STORING: std::sync::Mutex<()> = std::sync::Mutex::new(());
        let _one_at_a_time = crate::sync::lock(&STORING);
        let dir = dir_of(&self.config);
        let floor = &crate::config::RecordingConfig {
            min_free_bytes: 0,
            ..self.config.recording.clone()
        };
        if let Some(n) = number_of(id) {
            let last = dir.join("last-id.json");
            let known = stored::read_json::<LastId>(&last).map_or(0, |l| l.last);
            if n > known {
                stored::write_json(
                    &last,
                    &LastId { last: n },
                    floor,
                    "the controllers' last id",
                )?;
            }
        }
        let c = Stored {
            id: id.to_owned(),
            rig_id: rig_id.to_owned(),
            config: config.clone(),
            dry_run: dry_run.cloned(),
        };
        stored::write_json(&file_of(&dir, id), &c, floor, &format!("controller `{id}`"))
    }

    /// The free-space floor of the daemon's small files (none: see `store_controller`).
    fn small_file_floor(&self) -> crate::config::RecordingConfig {
        crate::config::RecordingConfig {
            min_free_bytes: 0,
            ..self.config.recording.clone()
        }
    }

    /// Drops the modules no controller names from the store (with their files, deleted
    /// outside the registry's lock).
    pub(super) fn release_unused_modules(&self) {
        let gone = {
            let reg = self.registry();
            self.modules.release_unused(&reg.modules_named())
        };
        self.modules.delete_files(&gone);
    }

    /// [`check_custom`] on a blocking thread, at most two at a time (compiling takes a
    /// core).
    async fn check_custom_off_loop(
        &self,
        rig_id: &str,
        config: ControllerConfig,
        module: Result<LawModule, Vec<u8>>,
    ) -> Result<CheckedCustom, DaemonError> {
        let rig = self.registry().rig(rig_id)?.config.clone();
        let _slot = self
            .modules
            .compiling
            .acquire()
            .await
            .map_err(|_| DaemonError::Unavailable("the daemon is shutting down".into()))?;
        let rig_id = rig_id.to_owned();
        tokio::task::spawn_blocking(move || check_custom(&rig_id, &rig, config, module))
            .await
            .map_err(|e| DaemonError::Internal(format!("the custom law's check failed: {e}")))?
    }

    /// Creates a controller of a custom law on `rig_id`: `module` compiled, `config`'s
    /// parameters checked against what it declares, the law dry-run on the rig's
    /// simulation twin ([`custom_laws::DRY_RUN_S`]), all outside every lock; then the
    /// module held and stored, and the controller stored and registered. Any refusal
    /// creates nothing.
    pub async fn create_custom_controller(
        &self,
        rig_id: &str,
        config: ControllerConfig,
        module: Vec<u8>,
    ) -> Result<ControllerView, DaemonError> {
        let checked = self
            .check_custom_off_loop(rig_id, config, Err(module))
            .await?;
        let pin = self
            .modules
            .admit(&checked.module, &self.small_file_floor())?;
        let id: ControllerId = self.new_id("ctl");
        self.store_controller(&id, rig_id, &checked.config, Some(&checked.dry_run))?;
        let LawParams::Custom(params) = &checked.config.law else {
            unreachable!("a custom law was checked")
        };
        let custom = CustomLawView::new(&checked.module, params, Some(checked.dry_run.clone()));
        let mut reg = self.registry();
        reg.controllers.insert(
            id.clone(),
            ControllerEntry {
                rig_id: rig_id.to_owned(),
                config: checked.config.clone(),
                custom: Some(custom.clone()),
            },
        );
        drop(pin);
        Ok(ControllerView {
            id,
            rig_id: rig_id.to_owned(),
            config: checked.config,
            active_run: None,
            custom: Some(custom),
        })
    }

    /// Creates a controller on `rig_id` after validating `config` for the rig's joints,
    /// and stores it (a controller that cannot be stored is not created).
    pub fn create_controller(
        &self,
        rig_id: &str,
        config: ControllerConfig,
    ) -> Result<ControllerView, DaemonError> {
        Controller::<2>::new(&config)?;
        self.registry().rig(rig_id)?;
        // Stored outside the registry's lock (a synced write); the rigs never change.
        let id: ControllerId = self.new_id("ctl");
        self.store_controller(&id, rig_id, &config, None)?;
        let mut reg = self.registry();
        reg.controllers.insert(
            id.clone(),
            ControllerEntry {
                rig_id: rig_id.to_owned(),
                config: config.clone(),
                custom: None,
            },
        );
        Ok(ControllerView {
            id,
            rig_id: rig_id.to_owned(),
            config,
            active_run: None,
            custom: None,
        })
    }

    /// One controller.
    pub fn get_controller(&self, id: &str) -> Result<ControllerView, DaemonError> {
        self.registry().controller_view(id)
    }

    /// Controllers, optionally of one rig.
    pub fn list_controllers(&self, rig_id: Option<&str>) -> Vec<ControllerView> {
        let reg = self.registry();
        let mut list = reg
            .controllers
            .iter()
            .filter(|(_, c)| rig_id.is_none_or(|r| c.rig_id == r))
            .filter_map(|(id, _)| reg.controller_view(id).ok())
            .collect::<Vec<_>>();
        list.sort_by_key(|c| creation_order(&c.id));
        list
    }

    /// Replaces a controller's parameters. While it runs, the new ones reach the loop at
    /// a tick boundary, and the run's recording gets an `update` event naming `caller`;
    /// the result names that tick. A rejected update changes nothing. A custom law's
    /// new module (`module`; absent: the controller's own) or parameters are checked and
    /// dry-run first, outside every lock; the new instance is built there too and moved
    /// into the loop whole.
    pub async fn update_controller(
        &self,
        id: &str,
        config: ControllerConfig,
        module: Option<Vec<u8>>,
        lease_id: Option<&str>,
        caller: &str,
    ) -> Result<(ControllerView, Option<u64>), DaemonError> {
        let (config, built, custom, _pin) = match &config.law {
            LawParams::Custom(_) => {
                let (rig_id, current) = {
                    let reg = self.registry();
                    let entry = reg.controller(id)?;
                    let current = match &entry.config.law {
                        LawParams::Custom(p) => self.modules.get(&p.module_sha256),
                        _ => None,
                    };
                    (entry.rig_id.clone(), current)
                };
                let module = match (module, current) {
                    (Some(bytes), _) => Err(bytes),
                    (None, Some(m)) => Ok(m),
                    (None, None) => {
                        return Err(DaemonError::InvalidArgument(format!(
                            "spec.gains.custom.module: required: controller `{id}` has no module to keep (it runs a built-in law)"
                        )));
                    }
                };
                let checked = self.check_custom_off_loop(&rig_id, config, module).await?;
                let pin = self
                    .modules
                    .admit(&checked.module, &self.small_file_floor())?;
                let LawParams::Custom(params) = &checked.config.law else {
                    unreachable!("a custom law was checked")
                };
                let view =
                    CustomLawView::new(&checked.module, params, Some(checked.dry_run.clone()));
                (
                    checked.config,
                    checked.built,
                    Some((view, checked.module)),
                    Some(pin),
                )
            }
            _ => {
                if module.is_some() {
                    return Err(DaemonError::InvalidArgument(
                        "spec.gains.custom.module: given for a built-in law".into(),
                    ));
                }
                let built = Controller::<2>::new(&config).map_err(|e| e.at("spec"))?;
                (config, built, None, None)
            }
        };
        let pending = {
            let reg = self.registry();
            let entry = reg.controller(id)?;
            reg.check_lease(&entry.rig_id, lease_id)?;
            if let Some(rig) = reg.starting_with_controller(id) {
                return Err(DaemonError::FailedPrecondition(format!(
                    "controller `{id}`: a run of it is starting on rig `{rig}`; update it once StartRun has returned"
                )));
            }
            match reg.active_run_of_controller(id) {
                Some(run_id) => {
                    if config.period_s != entry.config.period_s {
                        return Err(DaemonError::InvalidArgument(format!(
                            "spec.period_s: cannot change while the controller runs (is {}, asked {})",
                            entry.config.period_s, config.period_s
                        )));
                    }
                    // A new module goes to the recording before its update reaches the
                    // loop (the drain attaches it before any update it pops later).
                    let handle = &reg.runs[run_id].handle;
                    let current_sha = match &entry.config.law {
                        LawParams::Custom(p) => Some(p.module_sha256.as_str()),
                        _ => None,
                    };
                    if let Some((_, module)) = &custom
                        && current_sha != Some(module.sha256())
                        && handle.modules.push(module.clone()).is_err()
                    {
                        return Err(DaemonError::FailedPrecondition(format!(
                            "run `{run_id}` has {} modules waiting to be recorded; nothing changed, try again",
                            crate::run::MODULE_QUEUE_CAPACITY
                        )));
                    }
                    let (reply, answer) = tokio::sync::oneshot::channel();
                    // Built here, off the loop; the loop fills in the tick and sequence.
                    let event = Box::new(UpdateEvent {
                        tick: 0,
                        caller: caller.to_owned(),
                        controller: config.clone(),
                        sequence: 0,
                    });
                    reg.runs[run_id]
                        .handle
                        .commands
                        .try_send(RunCommand::Update {
                            controller: Box::new(built),
                            event,
                            reply,
                        })
                        .map_err(|_| {
                            DaemonError::FailedPrecondition(format!(
                                "run `{run_id}` is not taking commands; try again"
                            ))
                        })?;
                    Some((run_id.to_owned(), answer))
                }
                None => None,
            }
        };
        let mut run_id = None;
        let effective = match pending {
            None => None,
            // The boxes the loop hands back (old parameters, a refused event) are freed
            // here, off the loop.
            Some((run, answer)) => match tokio::time::timeout(Duration::from_secs(5), answer).await
            {
                Ok(Ok(UpdateReply {
                    effective: Ok(tick),
                    ..
                })) => {
                    run_id = Some(run);
                    Some(tick)
                }
                Ok(Ok(UpdateReply {
                    effective: Err(UpdateRefused::PeriodDiffers),
                    ..
                })) => {
                    return Err(DaemonError::InvalidArgument(
                        "spec.period_s: cannot change while the controller runs".into(),
                    ));
                }
                Ok(Ok(UpdateReply {
                    effective: Err(UpdateRefused::EventQueueFull),
                    ..
                })) => {
                    return Err(DaemonError::FailedPrecondition(format!(
                        "run `{run}` has {} updates waiting to be recorded; nothing changed, try again",
                        crate::run::EVENT_QUEUE_CAPACITY
                    )));
                }
                // The run ended before its next tick: the update applies to the stored
                // configuration only.
                Ok(Err(_)) => None,
                Err(_) => {
                    return Err(DaemonError::Internal(
                        "the run did not take the update within 5 s".into(),
                    ));
                }
            },
        };
        let rig_id = self.registry().controller(id)?.rig_id.clone();
        let dry_run = custom.as_ref().and_then(|(v, _)| v.dry_run.clone());
        if let Err(e) = self.store_controller(id, &rig_id, &config, dry_run.as_ref()) {
            // The loop has the new parameters already (when it runs); the stored ones
            // are the old until the next update.
            tracing::error!(controller = id, error = %e, "cannot store the controller's update; a restart would bring back its previous parameters");
        }
        let mut reg = self.registry();
        if let (Some(run_id), Some(tick)) = (&run_id, effective) {
            let sequence = reg.note_update(run_id, config.clone());
            self.notices.send(RunNotice::Updated {
                run_id: run_id.clone(),
                rig_id: reg.controller(id)?.rig_id.clone(),
                update: std::sync::Arc::new(UpdateEvent {
                    tick,
                    caller: caller.to_owned(),
                    controller: config.clone(),
                    sequence,
                }),
            });
        }
        let entry = reg.controller_mut(id)?;
        entry.config = config;
        entry.custom = custom.map(|(view, _)| view);
        let view = reg.controller_view(id).expect("present");
        drop(reg);
        // The module it ran before may be named by no controller now.
        self.release_unused_modules();
        Ok((view, effective))
    }

    /// Deletes a controller that is not running (or being started): its entry goes under
    /// the registry lock, its file outside it (the entry is put back if that fails).
    pub fn delete_controller(&self, id: &str) -> Result<(), DaemonError> {
        let (key, entry) = {
            let mut reg = self.registry();
            reg.controller(id)?;
            if let Some(run) = reg.active_run_of_controller(id) {
                return Err(DaemonError::FailedPrecondition(format!(
                    "controller `{id}` is running in run `{run}`; stop the run first"
                )));
            }
            if let Some(rig) = reg.starting_with_controller(id) {
                return Err(DaemonError::FailedPrecondition(format!(
                    "controller `{id}`: a run of it is starting on rig `{rig}`; stop the run first"
                )));
            }
            reg.controllers.remove_entry(id).expect("looked up above")
        };
        let path = file_of(&dir_of(&self.config), id);
        match std::fs::remove_file(&path) {
            Ok(()) => {
                self.release_unused_modules();
                Ok(())
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                self.release_unused_modules();
                Ok(())
            }
            Err(e) => {
                self.registry().controllers.insert(key, entry);
                Err(DaemonError::Internal(format!(
                    "cannot delete controller `{id}`'s file {}: {e}; it is kept",
                    path.display()
                )))
            }
        }
    }
}
