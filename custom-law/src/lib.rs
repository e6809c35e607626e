//! Custom control laws as sandboxed WebAssembly modules, "ckcm-law ABI 1"
//! (docs/custom-laws.md): [`LawModule::compile`] checks a module once (size, validity,
//! no imports, the exports and their types, the ABI version, the I/O block, the
//! declared parameter table); [`ModuleStore`] keeps a bounded set of them by SHA-256
//! and, as a [`ckcm_control::ExternalLawSource`], instantiates one for a controller
//! ([`WasmLaw`], stepped every tick under a fuel budget, its memory capped).
//!
//! The runtime is wasmtime with Cranelift: no WASI, no imports, no threads, NaN
//! canonicalisation on, fuel (not wall-clock epochs) for the per-tick budget, so that
//! a module, its inputs and its fuel give the same result, and the same overrun tick,
//! on every machine.

mod abi;
mod instance;
mod limits;
mod module;
mod runtime;
mod store;

pub use abi::{
    ABI_VERSION, FLAG_H_HAT, FLAG_S, IO_BLOCK_BYTES, IoOffsets, PARAM_ENTRY_BYTES,
    PARAM_NAME_BYTES, REQUIRED_EXPORTS,
};
pub use instance::WasmLaw;
pub use limits::{
    DEFAULT_FUEL_PER_TICK, INIT_FUEL, MAX_MEMORY_BYTES, MAX_MODULE_BYTES, MAX_STORED_MODULES,
    MAX_TABLE_ELEMENTS,
};
pub use module::{LawModule, ModuleError, ParamDecl, sha256_hex};
pub use store::ModuleStore;
