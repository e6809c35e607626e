//! The one wasmtime engine every custom law compiles and runs on, configured for a
//! sandboxed, deterministic control loop.

use std::sync::OnceLock;

use wasmtime::{Config, Engine, OptLevel};

use crate::limits::MAX_MEMORY_BYTES;

/// The shared engine, or why it could not be built (once per process).
pub(crate) fn engine() -> Result<&'static Engine, String> {
    static ENGINE: OnceLock<Result<Engine, String>> = OnceLock::new();
    ENGINE
        .get_or_init(|| Engine::new(&config()).map_err(|e| format!("{e:#}")))
        .as_ref()
        .map_err(Clone::clone)
}

fn config() -> Config {
    let mut config = Config::new();
    config
        // The per-tick budget: deterministic, so a replay overruns at the same tick.
        .consume_fuel(true)
        // The same NaN bits on every machine.
        .cranelift_nan_canonicalization(true)
        .cranelift_opt_level(OptLevel::Speed)
        // No shared memory (the `threads` feature is not even compiled in), no
        // nondeterministic SIMD, one memory of 32-bit addresses.
        .wasm_relaxed_simd(false)
        .wasm_multi_memory(false)
        .wasm_memory64(false)
        // A small reservation: the memory is capped at 1 MiB anyway, and 64 stores do
        // not reserve 4 GiB of address space each.
        .memory_reservation(2 * MAX_MEMORY_BYTES as u64)
        .memory_guard_size(64 << 10)
        .memory_reservation_for_growth(0)
        .max_wasm_stack(256 << 10)
        .wasm_backtrace_max_frames(None);
    config
}
