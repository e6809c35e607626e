//! A plain PD law as a ckcm custom law: τ = kp (q_d − q) + kd (q̇_d − q̇), per joint.
//! The defaults are Table 2's LINEAR gains times its M̄ = 0.1 kg (no feedforward).

const ckcm = @import("ckcm_law");

pub const params = [_]ckcm.ParamDecl{
    ckcm.param("kp", 770.4, 0.0, 1e9),
    ckcm.param("kd", 20.0, 0.0, 1e9),
};

var n_joints: usize = 0;
var kp: f64 = 0;
var kd: f64 = 0;

pub fn init(n: usize, period_s: f64) i32 {
    _ = period_s;
    n_joints = n;
    kp = ckcm.io.params[0];
    kd = ckcm.io.params[1];
    return 0;
}

pub fn step() i32 {
    const io = &ckcm.io;
    for (0..n_joints) |i| {
        io.force[i] = kp * (io.q_d[i] - io.q[i]) + kd * (io.q_dot_d[i] - io.q_dot[i]);
    }
    return 0;
}

comptime {
    ckcm.exportLaw(@This());
}
