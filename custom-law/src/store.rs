//! The bounded set of checked modules a daemon (or a replay) holds, by SHA-256, and the
//! source of custom laws that controllers are built from.

use std::collections::BTreeMap;

use ckcm_control::{CustomLawParams, ExternalLaw, ExternalLawSource, FieldErrors};

use crate::limits::MAX_STORED_MODULES;
use crate::module::{LawModule, ModuleError};

/// Modules by SHA-256, at most [`MAX_STORED_MODULES`].
#[derive(Clone, Debug, Default)]
pub struct ModuleStore {
    modules: BTreeMap<String, LawModule>,
}

impl ModuleStore {
    /// An empty store.
    pub fn new() -> Self {
        Self::default()
    }

    /// Compiles and keeps `bytes` (or returns the module already kept with the same
    /// digest). Refused when the module is bad or the store is full.
    pub fn insert_bytes(&mut self, bytes: &[u8]) -> Result<LawModule, ModuleError> {
        let sha256 = crate::module::sha256_hex(bytes);
        if let Some(module) = self.modules.get(&sha256) {
            return Ok(module.clone());
        }
        self.check_room()?;
        let module = LawModule::compile(bytes)?;
        self.modules.insert(sha256, module.clone());
        Ok(module)
    }

    /// Keeps an already compiled module (refused when the store is full).
    pub fn insert(&mut self, module: LawModule) -> Result<(), ModuleError> {
        if !self.modules.contains_key(module.sha256()) {
            self.check_room()?;
            self.modules.insert(module.sha256().to_owned(), module);
        }
        Ok(())
    }

    fn check_room(&self) -> Result<(), ModuleError> {
        if self.modules.len() >= MAX_STORED_MODULES {
            return Err(ModuleError::StoreFull(MAX_STORED_MODULES));
        }
        Ok(())
    }

    /// The module with this digest.
    pub fn get(&self, sha256: &str) -> Option<&LawModule> {
        self.modules.get(sha256)
    }

    /// Drops the module with this digest (running instances keep their own reference).
    pub fn remove(&mut self, sha256: &str) -> Option<LawModule> {
        self.modules.remove(sha256)
    }

    /// How many modules are kept.
    pub fn len(&self) -> usize {
        self.modules.len()
    }

    /// Whether none is.
    pub fn is_empty(&self) -> bool {
        self.modules.is_empty()
    }

    /// Every module, by digest.
    pub fn iter(&self) -> impl Iterator<Item = &LawModule> {
        self.modules.values()
    }
}

impl ExternalLawSource for ModuleStore {
    fn instantiate(
        &self,
        params: &CustomLawParams,
        n_joints: usize,
        period_s: f64,
    ) -> Result<Box<dyn ExternalLaw>, FieldErrors> {
        let module = self.get(&params.module_sha256).ok_or_else(|| {
            FieldErrors::new(
                "module_sha256",
                format!(
                    "no module {} in the store (upload it first)",
                    params.module_sha256
                ),
            )
        })?;
        ExternalLawSource::instantiate(module, params, n_joints, period_s)
    }
}
