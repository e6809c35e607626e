//! ckcm-law ABI 1 in Zig: the I/O block at a fixed layout, the parameter table, and the
//! exports a ckcm custom law must have (docs/custom-laws.md is the reference).
//!
//! A law is a Zig file with
//!     const ckcm = @import("ckcm_law.zig");
//!     pub const params = [_]ckcm.ParamDecl{ ckcm.param("kp", 100.0, 0.0, 1e6), ... };
//!     pub fn init(n: usize, period_s: f64) i32 { ... }   // reads ckcm.io.params
//!     pub fn step() i32 { ... }                          // reads ckcm.io, writes force
//!     comptime { ckcm.exportLaw(@This()); }
//! built with
//!     zig build-exe -target wasm32-freestanding -fno-entry -O ReleaseSmall -rdynamic \
//!         --stack 32768 law.zig
//! It needs no libc: `std.math` has pow, exp, tanh.

const std = @import("std");

/// The ABI version this file speaks.
pub const ABI_VERSION: i32 = 1;
/// Room for this many joints in every array of the I/O block.
pub const MAX_JOINTS = 16;
/// Room for this many parameters.
pub const MAX_PARAMS = 32;
/// `Io.flags` bit: `s` was written this tick.
pub const FLAG_S: u32 = 1;
/// `Io.flags` bit: `h_hat` was written this tick.
pub const FLAG_H_HAT: u32 = 2;

/// The I/O block: the host writes the inputs before each `ckcm_step` (and `params` once,
/// before `ckcm_init`), and reads `force` (always), `s` and `h_hat` (as `flags` says).
pub const Io = extern struct {
    /// t on the run's clock, s.
    t_s: f64,
    /// Time since the previous measurement, s (the period L, or a rig's measured one).
    interval_s: f64,
    /// Measured q, m.
    q: [MAX_JOINTS]f64,
    /// q̇, m/s (measured, or the backward difference, as the controller is set).
    q_dot: [MAX_JOINTS]f64,
    /// q_d, m.
    q_d: [MAX_JOINTS]f64,
    /// q̇_d, m/s.
    q_dot_d: [MAX_JOINTS]f64,
    /// q̈_d, m/s².
    q_ddot_d: [MAX_JOINTS]f64,
    /// The force applied at the previous tick, N.
    tau_prev: [MAX_JOINTS]f64,
    /// Parameter values, in the order of the law's `params` table.
    params: [MAX_PARAMS]f64,
    /// Out: the force, N (prefilled with NaN: a force left unwritten is a fault).
    force: [MAX_JOINTS]f64,
    /// Out, optional: the sliding variable.
    s: [MAX_JOINTS]f64,
    /// Out, optional: the time-delay estimate Ĥ, N.
    h_hat: [MAX_JOINTS]f64,
    /// Out: FLAG_S | FLAG_H_HAT for what was written (cleared by the host each tick).
    flags: u32,
    reserved: u32,
};

comptime {
    if (@sizeOf(Io) != 1432 or @offsetOf(Io, "force") != 1040 or @offsetOf(Io, "flags") != 1424)
        @compileError("the I/O block does not have the ABI 1 layout");
}

/// One entry of the parameter table: name (NUL-padded, [a-z0-9_], at most 23 bytes),
/// default (NaN: required), min, max.
pub const ParamDecl = extern struct {
    name: [24]u8,
    default: f64,
    min: f64,
    max: f64,
};

/// The default of a parameter the controller must give.
pub const required: f64 = std.math.nan(f64);

/// A parameter table entry.
pub fn param(comptime name: []const u8, default: f64, min: f64, max: f64) ParamDecl {
    if (name.len == 0 or name.len > 23) @compileError("a parameter name has 1 to 23 bytes");
    var decl = ParamDecl{ .name = @splat(0), .default = default, .min = min, .max = max };
    @memcpy(decl.name[0..name.len], name);
    return decl;
}

/// The I/O block itself.
pub var io: Io = std.mem.zeroes(Io);

/// Exports the ABI for `Law` (a file with `params`, `init` and `step`, as above).
pub fn exportLaw(comptime Law: type) void {
    const Exports = struct {
        fn abiVersion() callconv(.c) i32 {
            return ABI_VERSION;
        }
        fn ioAddress() callconv(.c) i32 {
            return @intCast(@intFromPtr(&io));
        }
        fn paramCount() callconv(.c) i32 {
            return Law.params.len;
        }
        fn paramTable() callconv(.c) i32 {
            return @intCast(@intFromPtr(&Law.params));
        }
        fn init(n: i32, period_s: f64) callconv(.c) i32 {
            if (n < 1 or n > MAX_JOINTS) return -1;
            return Law.init(@intCast(n), period_s);
        }
        fn step() callconv(.c) i32 {
            return Law.step();
        }
    };
    @export(&Exports.abiVersion, .{ .name = "ckcm_abi_version" });
    @export(&Exports.ioAddress, .{ .name = "ckcm_io" });
    @export(&Exports.paramCount, .{ .name = "ckcm_param_count" });
    @export(&Exports.paramTable, .{ .name = "ckcm_param_table" });
    @export(&Exports.init, .{ .name = "ckcm_init" });
    @export(&Exports.step, .{ .name = "ckcm_step" });
}

/// sign(x) with sign(0) = 0 (NaN stays NaN), as the paper defines it.
pub fn sign(x: f64) f64 {
    if (x > 0.0) return 1.0;
    if (x < 0.0) return -1.0;
    return x * 0.0;
}

/// |x|^c sign(x).
pub fn signedPow(x: f64, c: f64) f64 {
    return std.math.pow(f64, @abs(x), c) * sign(x);
}
