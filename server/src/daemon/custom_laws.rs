//! Custom laws in the daemon: the bounded store of compiled WebAssembly modules (by
//! SHA-256, shared by every controller that names one), kept in `DATA_DIR/modules/
//! SHA.wasm` so a custom controller outlives a restart; and the dry run a module passes
//! on the rig's simulation twin before a controller of it is created or updated.
//!
//! Compiling and dry-running are slow (tens of milliseconds): both happen outside every
//! lock, on a blocking thread. The store's own mutex is a leaf taken after the
//! registry's (never the other way) and never by the safety calls; it guards the map and
//! the module files, so a module's file is written and deleted in step with its entry.
//! A module no controller names is dropped from the store (and its file deleted); a run
//! of it holds its own instance (the compiled code is shared, reference-counted), so
//! its memory goes when the last run of it ends.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use ckcm_control::params::short;
use ckcm_control::{ControllerConfig, CustomLawParams, LawParams};
use ckcm_custom_law::{LawModule, ModuleError};
use ckcm_engine::{EngineState, RunRecipe};
use ckcm_plant_sim::TrajectorySpec;

use super::DaemonError;
use crate::config::RigConfig;

/// The most modules the daemon holds at once (ckcm-custom-law's store cap).
pub const MAX_MODULES: usize = ckcm_custom_law::MAX_STORED_MODULES;

/// The most module bytes the daemon holds at once: 16 MiB (16 modules at the 1 MiB
/// cap, many more of the usual tens of KiB). Compiled code comes on top, a few times
/// the bytes.
pub const MAX_TOTAL_BYTES: usize = 16 << 20;

/// The dry run's length on the rig's simulation twin, s.
pub const DRY_RUN_S: f64 = 1.0;

/// A parameter a module declares.
#[derive(Clone, Debug, PartialEq)]
pub struct DeclaredParam {
    /// Its name.
    pub name: String,
    /// Its default (`None`: required).
    pub default: Option<f64>,
    /// The inclusive range.
    pub min: f64,
    /// The inclusive range.
    pub max: f64,
}

/// What the dry run of a custom law showed (it passed: a failed one creates nothing).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DryRun {
    /// Simulated time, s.
    pub duration_s: f64,
    /// Its ticks.
    pub ticks: u64,
    /// The trajectory tracked.
    pub trajectory: String,
    /// AATE per joint, mm.
    pub aate_mm: Vec<f64>,
    /// max |τ_i| applied, N.
    pub max_abs_force_n: f64,
}

/// What a view shows of a custom law: never its bytes.
#[derive(Clone, Debug, PartialEq)]
pub struct CustomLawView {
    /// SHA-256 of the module, 64 lowercase hex digits.
    pub module_sha256: String,
    /// The module's size, bytes.
    pub module_size_bytes: u64,
    /// What it declares.
    pub declared_params: Vec<DeclaredParam>,
    /// Every parameter's value in effect (given or defaulted).
    pub params: BTreeMap<String, f64>,
    /// The fuel per tick in effect.
    pub fuel_per_tick: u64,
    /// The dry run it passed (absent for a controller stored by a daemon that did not
    /// keep it).
    pub dry_run: Option<DryRun>,
}

impl CustomLawView {
    /// The view of `params` running `module`, with its `dry_run`.
    pub(super) fn new(
        module: &LawModule,
        params: &CustomLawParams,
        dry_run: Option<DryRun>,
    ) -> CustomLawView {
        let effective = module
            .declared_params()
            .iter()
            .filter_map(|d| {
                let value = params.params.get(&d.name).copied().or(d.default)?;
                Some((d.name.clone(), value))
            })
            .collect();
        CustomLawView {
            module_sha256: module.sha256().to_owned(),
            module_size_bytes: module.bytes().len() as u64,
            declared_params: module
                .declared_params()
                .iter()
                .map(|d| DeclaredParam {
                    name: d.name.clone(),
                    default: d.default,
                    min: d.min,
                    max: d.max,
                })
                .collect(),
            params: effective,
            fuel_per_tick: params
                .fuel_per_tick
                .unwrap_or(ckcm_custom_law::DEFAULT_FUEL_PER_TICK),
            dry_run,
        }
    }
}

/// The store's map and what pins entries that a create or update is about to name.
#[derive(Default)]
struct Held {
    modules: BTreeMap<String, LawModule>,
    /// Entries a create or update holds until the registry names them (or it fails).
    pins: BTreeMap<String, usize>,
}

impl Held {
    fn total_bytes(&self) -> usize {
        self.modules.values().map(|m| m.bytes().len()).sum()
    }
}

/// The daemon's modules, bounded by [`MAX_MODULES`] and [`MAX_TOTAL_BYTES`].
pub struct ModuleShelf {
    dir: PathBuf,
    held: Mutex<Held>,
    /// Compiles and dry runs going at once (each takes a core for tens of ms).
    pub(super) compiling: tokio::sync::Semaphore,
}

/// The most compiles and dry runs at once.
const CONCURRENT_CHECKS: usize = 2;

/// A module kept in the store while a create or update finishes (dropping it unpins).
pub(super) struct Pin {
    shelf: Arc<ModuleShelf>,
    sha256: String,
}

impl Drop for Pin {
    fn drop(&mut self) {
        let mut held = crate::sync::lock(&self.shelf.held);
        if let Some(n) = held.pins.get_mut(&self.sha256) {
            *n -= 1;
            if *n == 0 {
                held.pins.remove(&self.sha256);
            }
        }
    }
}

impl ModuleShelf {
    /// An empty store keeping its files in `data_dir/modules`.
    pub fn new(data_dir: &Path) -> Arc<ModuleShelf> {
        Arc::new(ModuleShelf {
            dir: data_dir.join("modules"),
            held: Mutex::new(Held::default()),
            compiling: tokio::sync::Semaphore::new(CONCURRENT_CHECKS),
        })
    }

    fn file_of(&self, sha256: &str) -> PathBuf {
        self.dir.join(format!("{sha256}.wasm"))
    }

    /// The module `sha256`, if held.
    pub fn get(&self, sha256: &str) -> Option<LawModule> {
        crate::sync::lock(&self.held).modules.get(sha256).cloned()
    }

    /// How many modules are held, and their bytes.
    pub fn usage(&self) -> (usize, usize) {
        let held = crate::sync::lock(&self.held);
        (held.modules.len(), held.total_bytes())
    }

    /// Holds `module` (its file written if it has none), pinned until the pin drops:
    /// RESOURCE_EXHAUSTED past the caps, a storage error if the file cannot be written.
    pub(super) fn admit(
        self: &Arc<Self>,
        module: &LawModule,
        floor: &crate::config::RecordingConfig,
    ) -> Result<Pin, DaemonError> {
        let sha = module.sha256().to_owned();
        let mut held = crate::sync::lock(&self.held);
        if !held.modules.contains_key(&sha) {
            if held.modules.len() >= MAX_MODULES {
                return Err(DaemonError::ResourceExhausted(format!(
                    "spec.gains.custom.module: the daemon holds {MAX_MODULES} modules, the cap; delete controllers of modules no longer needed"
                )));
            }
            let total = held.total_bytes() + module.bytes().len();
            if total > MAX_TOTAL_BYTES {
                return Err(DaemonError::ResourceExhausted(format!(
                    "spec.gains.custom.module: {} more bytes would make {total}, past the daemon's cap of {MAX_TOTAL_BYTES} bytes of modules (16 MiB); delete controllers of modules no longer needed",
                    module.bytes().len()
                )));
            }
            let path = self.file_of(&sha);
            if !path.exists() {
                write_module(&path, module.bytes(), floor)?;
            }
            held.modules.insert(sha.clone(), module.clone());
        }
        *held.pins.entry(sha.clone()).or_default() += 1;
        Ok(Pin {
            shelf: Arc::clone(self),
            sha256: sha,
        })
    }

    /// Holds `module` read back at start (its file is there).
    fn hold_loaded(&self, module: LawModule) {
        let mut held = crate::sync::lock(&self.held);
        held.modules.insert(module.sha256().to_owned(), module);
    }

    /// Drops every module that `used` does not name and nothing pins; returns their
    /// digests (their files are deleted by [`ModuleShelf::delete_files`], outside the
    /// registry's lock). Called with the registry locked, so `used` is current.
    pub(super) fn release_unused(&self, used: &BTreeSet<String>) -> Vec<String> {
        let mut held = crate::sync::lock(&self.held);
        let Held { modules, pins } = &mut *held;
        let gone: Vec<String> = modules
            .keys()
            .filter(|sha| !used.contains(*sha) && !pins.contains_key(*sha))
            .cloned()
            .collect();
        for sha in &gone {
            modules.remove(sha);
        }
        gone
    }

    /// Deletes the files of `gone` modules not held again since.
    pub(super) fn delete_files(&self, gone: &[String]) {
        let held = crate::sync::lock(&self.held);
        for sha in gone.iter().filter(|sha| !held.modules.contains_key(*sha)) {
            let path = self.file_of(sha);
            match std::fs::remove_file(&path) {
                Ok(()) => {}
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                Err(e) => {
                    tracing::warn!(path = %path.display(), error = %e, "cannot delete an unused module's file")
                }
            }
        }
    }

    /// Deletes the files in the store's directory of modules it does not hold (left by
    /// a controller whose file was removed while the daemon was down, or by a crash
    /// between a delete and the file's removal). At start, before serving.
    pub(super) fn delete_strays(&self) {
        let Ok(entries) = std::fs::read_dir(&self.dir) else {
            return;
        };
        let held = crate::sync::lock(&self.held);
        for entry in entries.filter_map(Result::ok) {
            let name = entry.file_name();
            let Some(sha) = name.to_str().and_then(|n| n.strip_suffix(".wasm")) else {
                continue;
            };
            if !held.modules.contains_key(sha) {
                let path = entry.path();
                match std::fs::remove_file(&path) {
                    Ok(()) => {
                        tracing::info!(path = %path.display(), "a module no controller names was deleted")
                    }
                    Err(e) => {
                        tracing::warn!(path = %path.display(), error = %e, "cannot delete an unused module's file")
                    }
                }
            }
        }
    }

    /// The module `sha256` from its file, compiled and held (a controller read back at
    /// start), or why not.
    pub(super) fn load(&self, sha256: &str) -> Result<LawModule, String> {
        if let Some(m) = self.get(sha256) {
            return Ok(m);
        }
        let path = self.file_of(sha256);
        let bytes = std::fs::read(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        let module = LawModule::compile(&bytes).map_err(|e| e.to_string())?;
        if module.sha256() != sha256 {
            return Err(format!(
                "{}: its SHA-256 is {}, not its name",
                path.display(),
                module.sha256()
            ));
        }
        self.hold_loaded(module.clone());
        Ok(module)
    }
}

/// Writes a module's file through a temporary name, synced, after the free-space floor.
fn write_module(
    path: &Path,
    bytes: &[u8],
    floor: &crate::config::RecordingConfig,
) -> Result<(), DaemonError> {
    let dir = path.parent().unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir)
        .map_err(|e| DaemonError::storage(&format!("the module {}", path.display()), &e))?;
    super::free_space::check_free_space(dir, floor)?;
    let write = || -> std::io::Result<()> {
        let tmp = path.with_extension("tmp");
        std::fs::write(&tmp, bytes)?;
        std::fs::File::open(&tmp)?.sync_all()?;
        std::fs::rename(&tmp, path)
    };
    write().map_err(|e| DaemonError::storage(&format!("the module {}", path.display()), &e))
}

/// The module's bytes compiled and checked, or INVALID_ARGUMENT naming
/// `spec.gains.custom.module` and the rule (too large, not WebAssembly, an import, a
/// missing export, the ABI version, …).
pub(super) fn compile(bytes: &[u8]) -> Result<LawModule, DaemonError> {
    LawModule::compile(bytes).map_err(|e| match e {
        ModuleError::Runtime(m) => DaemonError::Internal(format!("custom-law runtime: {m}")),
        e => DaemonError::InvalidArgument(format!("spec.gains.custom.{e}")),
    })
}

/// `config` with its custom law naming `module`.
pub(super) fn naming(mut config: ControllerConfig, module: &LawModule) -> ControllerConfig {
    if let LawParams::Custom(p) = &mut config.law {
        p.module_sha256 = module.sha256().to_owned();
    }
    config
}

/// The rules a custom law's domain check reports, named by request field
/// (`law.custom.params.kp` → `spec.gains.custom.params.kp`).
pub(super) fn spec_errors(e: ckcm_control::FieldErrors) -> DaemonError {
    let renamed = e.into_iter().map(|f| {
        let field = match f.field.strip_prefix("law.custom") {
            Some(rest) => format!("gains.custom{rest}"),
            None => f.field.clone(),
        };
        (field, f.rule)
    });
    match ckcm_control::FieldErrors::all(renamed) {
        Ok(()) => DaemonError::Internal("a custom law's check failed without a reason".into()),
        Err(e) => e.at("spec").into(),
    }
}

/// Runs `config` (a custom law naming `module`) for [`DRY_RUN_S`] on `rig`'s simulation
/// twin, on the paper's path with the rig's force limit, safety limits and safe state.
/// A halt of any kind (the module trapping, overrunning its fuel, a non-finite force, a
/// limit tripped) is FAILED_PRECONDITION naming the tick, its time and the fault.
pub(super) fn dry_run(
    rig_id: &str,
    rig: &RigConfig,
    config: &ControllerConfig,
    module: &LawModule,
) -> Result<DryRun, DaemonError> {
    let period_s = config.period_s;
    let recipe = RunRecipe {
        controller: config.clone(),
        plant: rig.sim_config(),
        trajectory: TrajectorySpec::Paper,
        duration_s: DRY_RUN_S,
        force_limit_n: rig.force_limit_n,
        safety: rig.safety_limits(),
        safe_state: rig.safe_state.engine(period_s),
    };
    let plant = recipe
        .simulated_plant()
        .map_err(|e| super::run_setup::setup_error(rig_id, "", e))?;
    let mut engine = recipe.engine_on_with(plant, module).map_err(|e| match e {
        ckcm_engine::SetupError::Controller(errors) => spec_errors(errors),
        e => DaemonError::FailedPrecondition(format!(
            "dry run on rig `{rig_id}`'s simulation twin: cannot start: {e}"
        )),
    })?;
    let state = engine.run_to_end(|_| {});
    let at = |tick: u64| format!("tick {tick} (t = {} s)", short(tick as f64 * period_s));
    match state {
        EngineState::Finished => {}
        EngineState::Halted(halt) | EngineState::Holding(halt) => {
            let why = match engine.controller().last_fault() {
                Some(fault) => fault.to_string(),
                None => halt.to_string(),
            };
            return Err(DaemonError::FailedPrecondition(format!(
                "spec.gains.custom: the dry run on rig `{rig_id}`'s simulation twin ({} s of the paper's path) halted at {}: {why}; nothing was created or changed",
                short(DRY_RUN_S),
                at(halt.tick)
            )));
        }
        EngineState::Faulted(e) => {
            return Err(DaemonError::FailedPrecondition(format!(
                "spec.gains.custom: the dry run on rig `{rig_id}`'s simulation twin failed at {}: {e}; nothing was created or changed",
                at(engine.tick())
            )));
        }
        EngineState::Running => {
            return Err(DaemonError::Internal(
                "the dry run stopped before its end".into(),
            ));
        }
    }
    let summary = engine.metrics().summary();
    Ok(DryRun {
        duration_s: DRY_RUN_S,
        ticks: engine.tick(),
        trajectory: "paper".into(),
        aate_mm: summary.aate_mm,
        max_abs_force_n: summary.max_abs_force_n,
    })
}
