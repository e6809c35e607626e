//! The caps a custom law runs under, and the store's resource limiter that enforces the
//! memory and table caps (recording a denial so that a fault says "memory limit").

use wasmtime::ResourceLimiter;

/// The largest module accepted, bytes (1 MiB).
pub const MAX_MODULE_BYTES: usize = 1 << 20;

/// The largest linear memory a module may have or grow to, bytes (1 MiB = 16 pages).
pub const MAX_MEMORY_BYTES: usize = 1 << 20;

/// The most elements a module's table may have or grow to.
pub const MAX_TABLE_ELEMENTS: usize = 1024;

/// Fuel per tick unless the controller's `fuel_per_tick` says otherwise: 200,000 units,
/// over 10× what the example Syn-TDE-NFTSMC module uses on 2 joints (see
/// docs/custom-laws.md for the measurement).
pub const DEFAULT_FUEL_PER_TICK: u64 = 200_000;

/// Fuel for instantiation (the start function, data segments) and for `ckcm_init`, and
/// for reading the ABI version, the I/O block address and the parameter table.
pub const INIT_FUEL: u64 = 50_000_000;

/// The most modules a [`crate::ModuleStore`] holds (so at most 64 MiB of module bytes,
/// plus their compiled code).
pub const MAX_STORED_MODULES: usize = 64;

/// What a store's limiter refused, for the fault it caused.
#[derive(Debug, Default)]
pub(crate) struct Limits {
    /// The memory size a module asked for past the cap, bytes.
    pub(crate) memory_denied: Option<usize>,
    /// The table size a module asked for past the cap, elements.
    pub(crate) table_denied: Option<usize>,
}

impl ResourceLimiter for Limits {
    fn memory_growing(
        &mut self,
        _current: usize,
        desired: usize,
        _maximum: Option<usize>,
    ) -> wasmtime::Result<bool> {
        if desired > MAX_MEMORY_BYTES {
            // An error, not a refusal: `memory.grow` traps instead of returning −1, so a
            // module cannot go on after a denied grab.
            self.memory_denied = Some(desired);
            return Err(wasmtime::Error::msg(format!(
                "memory of {desired} bytes asked, the cap is {MAX_MEMORY_BYTES}"
            )));
        }
        Ok(true)
    }

    fn table_growing(
        &mut self,
        _current: usize,
        desired: usize,
        _maximum: Option<usize>,
    ) -> wasmtime::Result<bool> {
        if desired > MAX_TABLE_ELEMENTS {
            self.table_denied = Some(desired);
            return Err(wasmtime::Error::msg(format!(
                "table of {desired} elements asked, the cap is {MAX_TABLE_ELEMENTS}"
            )));
        }
        Ok(true)
    }

    fn instances(&self) -> usize {
        1
    }

    fn tables(&self) -> usize {
        1
    }

    fn memories(&self) -> usize {
        1
    }
}
