//! The paper's Syn-TDE-NFTSMC as a ckcm custom law, computed as the built-in law
//! (control/src/laws.rs, controller.rs, tde.rs) computes it, operation for operation:
//!   e = q_d − q, ė = q̇_d − q̇ (9);  e_c = (I + αC) e (14), C cyclic (12) or tridiagonal;
//!   s = e_c + K1 e_c^[γ1] + K2 ė_c^[γ2] (15);
//!   u = q̈_d + (q2/p2)[K2(I+αC)]⁻¹ (1 + γ1 K1 |e_c|^(γ1−1)) |ė_c|^(2−γ2) sign(ė_c)
//!       + K s + K_sw sw(s) (20);
//!   Ĥ = τ(t−L) − M̄ q̈(t−L), q̈ by the second difference (16)-(18);  τ = Ĥ + M̄ u (21).
//! Table 2's gains are the parameter defaults (each diagonal the same on every joint).
//! Two joints (the paper's rig): the inverse is nalgebra's 2 × 2 closed form, so the
//! only difference from the built-in law is Zig's `std.math.pow` against the host libm's.

const std = @import("std");
const ckcm = @import("ckcm_law");

pub const params = [_]ckcm.ParamDecl{
    ckcm.param("mbar", 0.1, 1e-9, 1e9), // M̄, kg
    ckcm.param("p1", 19.0, 1.0, 999.0),
    ckcm.param("q1", 17.0, 1.0, 999.0),
    ckcm.param("p2", 11.0, 1.0, 999.0),
    ckcm.param("q2", 9.0, 1.0, 999.0),
    ckcm.param("k1", 25.0, 1e-12, 1e12),
    ckcm.param("k2", 5.0, 1e-12, 1e12),
    ckcm.param("k", 0.1, 1e-12, 1e12),
    ckcm.param("ksw", 15.0, 1e-12, 1e12),
    ckcm.param("alpha", 0.5, 1e-12, 1e6),
    ckcm.param("sync", 0.0, 0.0, 1.0), // 0: cyclic C, 1: tridiagonal C
    ckcm.param("switching", 0.0, 0.0, 2.0), // 0: sign, 1: sat(s/φ), 2: tanh(s/φ)
    ckcm.param("phi", 0.01, 1e-12, 1e12), // φ of sat and tanh
};

const N = 2;

/// Return codes of `ckcm_init`.
const init_wrong_joints: i32 = 1;
const init_bad_exponent: i32 = 2;
const init_singular: i32 = 3;
const init_bad_option: i32 = 4;

var period: f64 = 0;
var inv_period_sq: f64 = 0;
var mbar: f64 = 0;
var gamma1: f64 = 0;
var gamma2: f64 = 0;
var k1: f64 = 0;
var k2: f64 = 0;
var k: f64 = 0;
var ksw: f64 = 0;
var switching: u32 = 0;
var phi: f64 = 0;
var coupling: [N][N]f64 = undefined;
var velocity_gain: [N][N]f64 = undefined;

// The TDE history: q(t−L), q(t−2L), the interval that ended at q(t−L).
var primed = false;
var q_prev: [N]f64 = undefined;
var q_prev2: [N]f64 = undefined;
var interval_prev: f64 = 0;

fn oddInteger(x: f64) bool {
    return x == @floor(x) and x >= 1.0 and @mod(x, 2.0) == 1.0;
}

/// Entry (i, j) of C, read off (12) as control/src/sync.rs does.
fn syncEntry(tridiagonal: bool, i: usize, j: usize) f64 {
    var value: f64 = if (i == j) 2.0 else 0.0;
    if (tridiagonal) {
        if (j == i + 1 or i == j + 1) value -= 1.0;
    } else {
        if (j == (i + 1) % N) value -= 1.0;
        if (j == (i + N - 1) % N) value -= 1.0;
    }
    return value;
}

pub fn init(n: usize, period_s: f64) i32 {
    if (n != N) return init_wrong_joints;
    const p = ckcm.io.params;
    mbar = p[0];
    for ([_]f64{ p[1], p[2], p[3], p[4] }) |e| {
        if (!oddInteger(e)) return init_bad_exponent;
    }
    gamma1 = p[1] / p[2];
    gamma2 = p[3] / p[4];
    if (!(gamma1 > 1.0 and gamma1 < 2.0 and gamma2 > 1.0 and gamma2 < 2.0)) return init_bad_exponent;
    k1 = p[5];
    k2 = p[6];
    k = p[7];
    ksw = p[8];
    const alpha = p[9];
    if (p[10] != 0.0 and p[10] != 1.0) return init_bad_option;
    const tridiagonal = p[10] == 1.0;
    if (p[11] != 0.0 and p[11] != 1.0 and p[11] != 2.0) return init_bad_option;
    switching = @intFromFloat(p[11]);
    phi = p[12];
    period = period_s;
    inv_period_sq = 1.0 / (period_s * period_s);
    for (0..N) |i| {
        for (0..N) |j| {
            const identity: f64 = if (i == j) 1.0 else 0.0;
            coupling[i][j] = identity + alpha * syncEntry(tridiagonal, i, j);
        }
    }
    // (q2/p2) [K2 (I + αC)]⁻¹, the 2 × 2 inverse as nalgebra writes it.
    const m11 = k2 * coupling[0][0];
    const m12 = k2 * coupling[0][1];
    const m21 = k2 * coupling[1][0];
    const m22 = k2 * coupling[1][1];
    const det = m11 * m22 - m21 * m12;
    if (det == 0.0) return init_singular;
    const scale = p[4] / p[3];
    velocity_gain = .{
        .{ (m22 / det) * scale, (-m12 / det) * scale },
        .{ (-m21 / det) * scale, (m11 / det) * scale },
    };
    for (velocity_gain) |row| {
        for (row) |v| {
            if (!std.math.isFinite(v)) return init_singular;
        }
    }
    primed = false;
    return 0;
}

fn switchingFn(s: f64) f64 {
    return switch (switching) {
        1 => std.math.clamp(s / phi, -1.0, 1.0),
        2 => std.math.tanh(s / phi),
        else => ckcm.sign(s),
    };
}

pub fn step() i32 {
    const io = &ckcm.io;
    if (!primed) {
        for (0..N) |i| {
            q_prev[i] = io.q[i];
            q_prev2[i] = io.q[i];
        }
        interval_prev = period;
        primed = true;
    }
    var e: [N]f64 = undefined;
    var e_dot: [N]f64 = undefined;
    for (0..N) |i| {
        e[i] = io.q_d[i] - io.q[i];
        e_dot[i] = io.q_dot_d[i] - io.q_dot[i];
    }
    var ec: [N]f64 = undefined;
    var ecd: [N]f64 = undefined;
    for (0..N) |i| {
        ec[i] = coupling[i][0] * e[0] + coupling[i][1] * e[1];
        ecd[i] = coupling[i][0] * e_dot[0] + coupling[i][1] * e_dot[1];
    }
    var s: [N]f64 = undefined;
    var shaped: [N]f64 = undefined;
    for (0..N) |i| {
        const abs_ec = @abs(ec[i]);
        const pow_ec = std.math.pow(f64, abs_ec, gamma1);
        const pow_ec_minus_one = if (abs_ec > 1e-150) pow_ec / abs_ec else std.math.pow(f64, abs_ec, gamma1 - 1.0);
        s[i] = ec[i] + k1 * pow_ec * ckcm.sign(ec[i]) + k2 * ckcm.signedPow(ecd[i], gamma2);
        shaped[i] = (1.0 + gamma1 * k1 * pow_ec_minus_one) * ckcm.signedPow(ecd[i], 2.0 - gamma2);
    }
    // Ĥ over the nominal period, or over the measured intervals (tde.rs).
    const h1 = io.interval_s;
    const h2 = interval_prev;
    for (0..N) |i| {
        const qdd = if (h1 == period and h2 == period)
            (io.q[i] - 2.0 * q_prev[i] + q_prev2[i]) * inv_period_sq
        else
            ((io.q[i] - q_prev[i]) / h1 - (q_prev[i] - q_prev2[i]) / h2) * (2.0 / (h1 + h2));
        const h_hat = io.tau_prev[i] - mbar * qdd;
        const vg = velocity_gain[i][0] * shaped[0] + velocity_gain[i][1] * shaped[1];
        const u = io.q_ddot_d[i] + vg + k * s[i] + ksw * switchingFn(s[i]);
        io.force[i] = h_hat + mbar * u;
        io.s[i] = s[i];
        io.h_hat[i] = h_hat;
    }
    for (0..N) |i| {
        q_prev2[i] = q_prev[i];
        q_prev[i] = io.q[i];
    }
    interval_prev = h1;
    io.flags = ckcm.FLAG_S | ckcm.FLAG_H_HAT;
    return 0;
}

comptime {
    ckcm.exportLaw(@This());
}
