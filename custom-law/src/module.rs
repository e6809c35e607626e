//! A checked custom-law module: compiled once, its exports, ABI version, I/O block and
//! parameter table verified, ready to instantiate any number of times.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::sync::Arc;

use ckcm_control::external::{MAX_FUEL_PER_TICK, MAX_PARAMS};
use ckcm_control::{CustomLawParams, ExternalLaw, ExternalLawSource, FieldErrors, MAX_JOINTS};
use sha2::{Digest, Sha256};
use wasmtime::{ExternType, InstancePre, Linker, Module, ValType};

use crate::abi::{
    ABI_VERSION, IO_BLOCK_BYTES, PARAM_ENTRY_BYTES, PARAM_NAME_BYTES, REQUIRED_EXPORTS,
};
use crate::instance::{Live, WasmLaw};
use crate::limits::{DEFAULT_FUEL_PER_TICK, INIT_FUEL, Limits, MAX_MODULE_BYTES};
use crate::runtime::engine;

/// One parameter a module declares: its name, default (`None`: required) and range.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamDecl {
    /// The name (`[a-z0-9_]`, 1 to 23 bytes, unique in the module).
    pub name: String,
    /// The value used when the controller gives none; `None`: the controller must.
    pub default: Option<f64>,
    /// The smallest value allowed (may be −∞).
    pub min: f64,
    /// The largest value allowed (may be +∞).
    pub max: f64,
}

/// Why a module was refused; each message names what is wrong and the rule.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ModuleError {
    /// Larger than [`MAX_MODULE_BYTES`].
    #[error("module: {} MiB, the cap is 1 MiB ({} bytes)", mib(*bytes), MAX_MODULE_BYTES)]
    TooLarge {
        /// The module's size, bytes.
        bytes: usize,
    },
    /// Not a valid WebAssembly binary.
    #[error("module: not a valid WebAssembly binary: {0}")]
    Invalid(String),
    /// It imports something (a ckcm-law module may import nothing).
    #[error("module: imports `{0}`; a ckcm-law module may import nothing")]
    Import(String),
    /// A required export is missing.
    #[error("module: missing export `{name}` ({signature})")]
    MissingExport {
        /// The export.
        name: &'static str,
        /// What it must be.
        signature: &'static str,
    },
    /// A required export has the wrong type.
    #[error("module: export `{name}` must be {signature}, is {found}")]
    ExportType {
        /// The export.
        name: &'static str,
        /// What it must be.
        signature: &'static str,
        /// What it is.
        found: String,
    },
    /// `ckcm_abi_version()` is not [`ABI_VERSION`].
    #[error("module: abi version {0}, this daemon speaks {ABI_VERSION}")]
    AbiVersion(i32),
    /// Instantiating failed: the memory asked past the cap, the start function trapped
    /// or ran out of fuel.
    #[error("module: cannot be instantiated: {0}")]
    Instantiate(String),
    /// The I/O block or the parameter table does not fit the ABI.
    #[error("module: {0}")]
    Layout(String),
    /// A declared parameter breaks a rule.
    #[error("module: parameter {index} (`{name}`): {rule}")]
    Param {
        /// Its index in the table.
        index: usize,
        /// Its name as read.
        name: String,
        /// The rule.
        rule: String,
    },
    /// The runtime itself could not start (a host problem, not the module's).
    #[error("custom-law runtime: {0}")]
    Runtime(String),
    /// The store holds [`crate::MAX_STORED_MODULES`] modules already.
    #[error("module store: full ({0} modules, the cap); delete a controller's module first")]
    StoreFull(usize),
}

fn mib(bytes: usize) -> String {
    let mib = bytes as f64 / f64::from(1u32 << 20);
    let mut text = String::new();
    let _ = write!(text, "{mib:.1}");
    text
}

/// A compiled and checked module; cheap to clone (shared).
#[derive(Clone)]
pub struct LawModule {
    inner: Arc<Inner>,
}

struct Inner {
    sha256: String,
    bytes: Arc<[u8]>,
    pre: InstancePre<Limits>,
    params: Vec<ParamDecl>,
    io: usize,
}

impl std::fmt::Debug for LawModule {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LawModule")
            .field("sha256", &self.inner.sha256)
            .field("bytes", &self.inner.bytes.len())
            .field("params", &self.inner.params)
            .finish()
    }
}

/// The lowercase hex SHA-256 of `bytes`.
pub fn sha256_hex(bytes: &[u8]) -> String {
    let digest = Sha256::digest(bytes);
    let mut hex = String::with_capacity(64);
    for byte in digest {
        let _ = write!(hex, "{byte:02x}");
    }
    hex
}

impl LawModule {
    /// Checks and compiles `bytes`: size, validity, no imports, the required exports and
    /// their types, the ABI version, the I/O block's place, the parameter table.
    pub fn compile(bytes: &[u8]) -> Result<LawModule, ModuleError> {
        if bytes.len() > MAX_MODULE_BYTES {
            return Err(ModuleError::TooLarge { bytes: bytes.len() });
        }
        if !bytes.starts_with(b"\0asm") {
            return Err(ModuleError::Invalid(
                "no `\\0asm` header (a text module must be assembled first)".into(),
            ));
        }
        let engine = engine().map_err(ModuleError::Runtime)?;
        let module = Module::from_binary(engine, bytes)
            .map_err(|e| ModuleError::Invalid(format!("{e:#}")))?;
        if let Some(import) = module.imports().next() {
            return Err(ModuleError::Import(format!(
                "{}.{}",
                import.module(),
                import.name()
            )));
        }
        check_exports(&module)?;
        let pre = Linker::new(engine)
            .instantiate_pre(&module)
            .map_err(|e| ModuleError::Instantiate(format!("{e:#}")))?;
        let mut inner = Inner {
            sha256: sha256_hex(bytes),
            bytes: Arc::from(bytes),
            pre,
            params: Vec::new(),
            io: 0,
        };
        let mut live = Live::instantiate(&inner.pre, INIT_FUEL)
            .map_err(|fault| ModuleError::Instantiate(fault.detail))?;
        let version = live
            .call_i32("ckcm_abi_version")
            .map_err(ModuleError::Instantiate)?;
        if version != ABI_VERSION {
            return Err(ModuleError::AbiVersion(version));
        }
        inner.io = read_io_address(&mut live)?;
        inner.params = read_params(&mut live)?;
        Ok(LawModule {
            inner: Arc::new(inner),
        })
    }

    /// The SHA-256 of the module's bytes, 64 lowercase hex digits.
    pub fn sha256(&self) -> &str {
        &self.inner.sha256
    }

    /// The module's bytes, as given.
    pub fn bytes(&self) -> &[u8] {
        &self.inner.bytes
    }

    /// The parameters it declares, in table order (the order of `params[]`).
    pub fn declared_params(&self) -> &[ParamDecl] {
        &self.inner.params
    }

    pub(crate) fn pre(&self) -> &InstancePre<Limits> {
        &self.inner.pre
    }

    pub(crate) fn io(&self) -> usize {
        self.inner.io
    }

    /// The parameter values in declared order for `given`, every rule checked: unknown
    /// names, out of range, missing without default (fields `params.NAME`).
    pub fn resolve_params(
        &self,
        given: &BTreeMap<String, f64>,
    ) -> Result<[f64; MAX_PARAMS], FieldErrors> {
        let mut errors = FieldErrors::none();
        let declared = self.declared_params();
        for name in given.keys() {
            if !declared.iter().any(|d| &d.name == name) {
                let names: Vec<&str> = declared.iter().map(|d| d.name.as_str()).collect();
                errors.push(
                    format!("params.{name}"),
                    format!(
                        "not declared by the module (it declares: {})",
                        if names.is_empty() {
                            "none".to_owned()
                        } else {
                            names.join(", ")
                        }
                    ),
                );
            }
        }
        let mut values = [0.0; MAX_PARAMS];
        for (i, decl) in declared.iter().enumerate() {
            match given.get(&decl.name).copied().or(decl.default) {
                None => errors.push(
                    format!("params.{}", decl.name),
                    "required: the module declares no default",
                ),
                Some(v) if !(v >= decl.min && v <= decl.max) => errors.push(
                    format!("params.{}", decl.name),
                    format!("must be in [{}, {}], got {v}", decl.min, decl.max),
                ),
                Some(v) => values[i] = v,
            }
        }
        errors.into_result().map(|()| values)
    }

    /// A running instance for `params` on `n_joints` joints at `period_s`, `ckcm_init`
    /// called. Errors name fields relative to the custom law (`module_sha256`,
    /// `params.NAME`, `fuel_per_tick`, `module`).
    pub fn instantiate(
        &self,
        params: &CustomLawParams,
        n_joints: usize,
        period_s: f64,
    ) -> Result<WasmLaw, FieldErrors> {
        if params.module_sha256 != self.sha256() {
            return Err(FieldErrors::new(
                "module_sha256",
                format!(
                    "is {}, this module is {}",
                    params.module_sha256,
                    self.sha256()
                ),
            ));
        }
        let mut errors = FieldErrors::none();
        if !(2..=MAX_JOINTS).contains(&n_joints) {
            errors.push(
                "n",
                format!("a custom law runs on 2 to {MAX_JOINTS} joints, got {n_joints}"),
            );
        }
        let fuel = params.fuel_per_tick.unwrap_or(DEFAULT_FUEL_PER_TICK);
        if !(1..=MAX_FUEL_PER_TICK).contains(&fuel) {
            errors.push(
                "fuel_per_tick",
                format!("must be in [1, {MAX_FUEL_PER_TICK}], got {fuel}"),
            );
        }
        let values = match self.resolve_params(&params.params) {
            Ok(values) => Some(values),
            Err(e) => {
                errors.append(e);
                None
            }
        };
        errors.into_result()?;
        let values = values.unwrap_or([0.0; MAX_PARAMS]);
        let mbar = self
            .declared_params()
            .iter()
            .position(|d| d.name == "mbar")
            .map(|i| values[i]);
        WasmLaw::new(self.clone(), values, n_joints, period_s, fuel, mbar)
            .map_err(|fault| FieldErrors::new("module", format!("ckcm_init failed: {fault}")))
    }
}

/// A module is its own source of laws (for its own digest).
impl ExternalLawSource for LawModule {
    fn instantiate(
        &self,
        params: &CustomLawParams,
        n_joints: usize,
        period_s: f64,
    ) -> Result<Box<dyn ExternalLaw>, FieldErrors> {
        LawModule::instantiate(self, params, n_joints, period_s)
            .map(|law| Box::new(law) as Box<dyn ExternalLaw>)
    }
}

fn check_exports(module: &Module) -> Result<(), ModuleError> {
    for (name, signature) in REQUIRED_EXPORTS {
        let Some(export) = module.get_export(name) else {
            return Err(ModuleError::MissingExport { name, signature });
        };
        let found = describe(&export);
        let ok = match (&export, name) {
            (ExternType::Memory(_), "memory") => true,
            (ExternType::Func(f), "ckcm_init") => {
                params_are(f.params(), &[ValType::I32, ValType::F64])
                    && params_are(f.results(), &[ValType::I32])
            }
            (ExternType::Func(f), _) => {
                f.params().len() == 0 && params_are(f.results(), &[ValType::I32])
            }
            _ => false,
        };
        if !ok {
            return Err(ModuleError::ExportType {
                name,
                signature,
                found,
            });
        }
    }
    Ok(())
}

fn params_are(types: impl ExactSizeIterator<Item = ValType>, want: &[ValType]) -> bool {
    types.len() == want.len()
        && types.zip(want).all(|(t, w)| {
            matches!(
                (t, w),
                (ValType::I32, ValType::I32) | (ValType::F64, ValType::F64)
            )
        })
}

fn describe(export: &ExternType) -> String {
    match export {
        ExternType::Func(f) => {
            let list = |types: &mut dyn Iterator<Item = ValType>| {
                types.map(|t| t.to_string()).collect::<Vec<_>>().join(", ")
            };
            format!("({}) -> {}", list(&mut f.params()), list(&mut f.results()))
        }
        ExternType::Memory(_) => "a memory".into(),
        ExternType::Table(_) => "a table".into(),
        ExternType::Global(_) => "a global".into(),
        _ => "another kind of export".into(),
    }
}

fn read_io_address(live: &mut Live) -> Result<usize, ModuleError> {
    let io = live.call_i32("ckcm_io").map_err(ModuleError::Instantiate)? as u32 as usize;
    let size = live.memory_size();
    if !io.is_multiple_of(8) || io + IO_BLOCK_BYTES > size {
        return Err(ModuleError::Layout(format!(
            "ckcm_io() = {io}: the I/O block ({IO_BLOCK_BYTES} bytes) must lie in memory \
             ({size} bytes) at an 8-byte aligned address"
        )));
    }
    Ok(io)
}

fn read_params(live: &mut Live) -> Result<Vec<ParamDecl>, ModuleError> {
    let count = live
        .call_i32("ckcm_param_count")
        .map_err(ModuleError::Instantiate)?;
    if !(0..=MAX_PARAMS as i32).contains(&count) {
        return Err(ModuleError::Layout(format!(
            "ckcm_param_count() = {count}, must be in [0, {MAX_PARAMS}]"
        )));
    }
    let count = count as usize;
    let table = live
        .call_i32("ckcm_param_table")
        .map_err(ModuleError::Instantiate)? as u32 as usize;
    let size = live.memory_size();
    if count > 0 && (!table.is_multiple_of(8) || table + count * PARAM_ENTRY_BYTES > size) {
        return Err(ModuleError::Layout(format!(
            "ckcm_param_table() = {table}: the table ({count} × {PARAM_ENTRY_BYTES} bytes) \
             must lie in memory ({size} bytes) at an 8-byte aligned address"
        )));
    }
    let data = live.memory_bytes();
    let mut params: Vec<ParamDecl> = Vec::with_capacity(count);
    for index in 0..count {
        let entry = &data[table + index * PARAM_ENTRY_BYTES..][..PARAM_ENTRY_BYTES];
        let name_bytes = &entry[..PARAM_NAME_BYTES];
        let used = name_bytes
            .iter()
            .position(|b| *b == 0)
            .unwrap_or(PARAM_NAME_BYTES);
        let name = String::from_utf8_lossy(&name_bytes[..used]).into_owned();
        let f = |i: usize| {
            let at = PARAM_NAME_BYTES + 8 * i;
            f64::from_le_bytes(entry[at..at + 8].try_into().unwrap_or([0; 8]))
        };
        let (default, min, max) = (f(0), f(1), f(2));
        let bad = |rule: String| ModuleError::Param {
            index,
            name: name.clone(),
            rule,
        };
        let valid_name = (1..PARAM_NAME_BYTES).contains(&used)
            && name_bytes[..used]
                .iter()
                .all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || *b == b'_')
            && name_bytes[used..].iter().all(|b| *b == 0);
        if !valid_name {
            return Err(bad(format!(
                "the name must be 1 to {} bytes of [a-z0-9_], NUL-padded",
                PARAM_NAME_BYTES - 1
            )));
        }
        if params.iter().any(|p| p.name == name) {
            return Err(bad("declared twice".into()));
        }
        if min.is_nan() || max.is_nan() || min > max {
            return Err(bad(format!("needs min ≤ max, got [{min}, {max}]")));
        }
        let default_ok =
            default.is_nan() || (default.is_finite() && min <= default && default <= max);
        if !default_ok {
            return Err(bad(format!(
                "default {default} must be finite and in [{min}, {max}] (NaN: none)"
            )));
        }
        params.push(ParamDecl {
            name,
            default: (!default.is_nan()).then_some(default),
            min,
            max,
        });
    }
    Ok(params)
}
