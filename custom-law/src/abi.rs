//! The ckcm-law ABI, version 1: the exports a module must have, and the fixed layout of
//! its I/O block and parameter table in linear memory (all little-endian, as wasm is).

use ckcm_control::{MAX_JOINTS, external::MAX_PARAMS};

/// The ABI version this runtime speaks (what `ckcm_abi_version()` must return).
pub const ABI_VERSION: i32 = 1;

/// Every export a module must have, with its signature in words.
pub const REQUIRED_EXPORTS: [(&str, &str); 7] = [
    ("memory", "memory"),
    ("ckcm_abi_version", "() -> i32"),
    ("ckcm_init", "(i32, f64) -> i32"),
    ("ckcm_step", "() -> i32"),
    ("ckcm_io", "() -> i32"),
    ("ckcm_param_count", "() -> i32"),
    ("ckcm_param_table", "() -> i32"),
];

/// Byte offsets of the I/O block's fields from the block's start (`ckcm_io()`). Every
/// array has room for [`MAX_JOINTS`] joints (entries `0..n` count), so the offsets do not
/// depend on the number of joints.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct IoOffsets;

const F64: usize = 8;
const JOINTS: usize = MAX_JOINTS * F64;

impl IoOffsets {
    /// t, s (f64).
    pub const T_S: usize = 0;
    /// The interval since the previous measurement, s (f64).
    pub const INTERVAL_S: usize = 8;
    /// q[16], m.
    pub const Q: usize = 16;
    /// q̇[16], m/s.
    pub const Q_DOT: usize = Self::Q + JOINTS;
    /// q_d[16], m.
    pub const Q_D: usize = Self::Q_DOT + JOINTS;
    /// q̇_d[16], m/s.
    pub const Q_DOT_D: usize = Self::Q_D + JOINTS;
    /// q̈_d[16], m/s².
    pub const Q_DDOT_D: usize = Self::Q_DOT_D + JOINTS;
    /// τ(t−L)[16], N: the force applied at the previous tick.
    pub const TAU_PREV: usize = Self::Q_DDOT_D + JOINTS;
    /// params[32]: the parameter values in the declared order (written before
    /// `ckcm_init`).
    pub const PARAMS: usize = Self::TAU_PREV + JOINTS;
    /// force[16], N: written by the module every tick (the host fills it with NaN first:
    /// a force left unwritten is a non-finite fault).
    pub const FORCE: usize = Self::PARAMS + MAX_PARAMS * F64;
    /// s[16], optional (flag [`FLAG_S`]).
    pub const S: usize = Self::FORCE + JOINTS;
    /// Ĥ[16], N, optional (flag [`FLAG_H_HAT`]).
    pub const H_HAT: usize = Self::S + JOINTS;
    /// flags (u32): which optional outputs the module wrote this tick (the host clears
    /// it before each step); then 4 reserved bytes.
    pub const FLAGS: usize = Self::H_HAT + JOINTS;
}

/// The I/O block's size in bytes (1432); it must lie in memory at an 8-aligned address.
pub const IO_BLOCK_BYTES: usize = IoOffsets::FLAGS + 8;

/// `flags` bit: s was written.
pub const FLAG_S: u32 = 1;
/// `flags` bit: Ĥ was written.
pub const FLAG_H_HAT: u32 = 2;

/// The bytes of a parameter name in the table: UTF-8, NUL-padded, at most 23 used.
pub const PARAM_NAME_BYTES: usize = 24;

/// One entry of the parameter table (`ckcm_param_table()`, `ckcm_param_count()`
/// entries): name[24], then default, min, max as f64 (default NaN: the parameter is
/// required).
pub const PARAM_ENTRY_BYTES: usize = PARAM_NAME_BYTES + 3 * F64;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_io_block_layout_is_the_documented_one() {
        assert_eq!(IoOffsets::Q_DOT, 144);
        assert_eq!(IoOffsets::TAU_PREV, 656);
        assert_eq!(IoOffsets::PARAMS, 784);
        assert_eq!(IoOffsets::FORCE, 1040);
        assert_eq!(IoOffsets::S, 1168);
        assert_eq!(IoOffsets::H_HAT, 1296);
        assert_eq!(IoOffsets::FLAGS, 1424);
        assert_eq!(IO_BLOCK_BYTES, 1432);
        assert_eq!(PARAM_ENTRY_BYTES, 48);
    }
}
