//! The TDE laws over a rig's measured sample intervals (`Controller::step_over`): the
//! same as `step` bit for bit when the rig keeps L, and an Ĥ hundreds of times closer on a
//! jittery clock than with the nominal L.

use ckcm_control::{
    Controller, ControllerConfig, JointMeasurement, JointReference, LawKind, Vector,
};

const L: f64 = 9.999e-4;
/// The plant of the check: m q̈ = τ − h with constant h per joint, whose TDE estimate is
/// exact when M̄ = m and the second difference is exact (one parabola over its samples).
const M: f64 = 0.1;
const H: [f64; 2] = [0.75, -0.4];

/// Runs Syn-TDE-LINEAR over samples taken at the given intervals, integrating the
/// plant exactly between samples; returns the worst |Ĥ − h| after the first 3 ticks, for
/// a controller fed the measured intervals (`measured`) or only L.
fn worst_estimate_error(intervals: &[f64], measured: bool) -> f64 {
    // The desired motion is a parabola from rest, q_d = q0 + a_d t²/2, and the plant starts
    // on it with the force it needs preloaded: tracked exactly, the force stays constant
    // and so does q̈, which a second difference over the true intervals recovers.
    let a_d = Vector::<2>::new(0.02, -0.03);
    let h = Vector::<2>::from(H);
    // A law without a switching term, so that a tracked motion keeps a smooth force.
    let mut config = ControllerConfig::paper(LawKind::SynTdeLinear, 2);
    config.preload_n = Some(H.to_vec());
    let mut c = Controller::<2>::new(&config).unwrap();
    let q0 = Vector::<2>::new(0.45, 0.5);
    let (mut q, mut v, mut t) = (q0, Vector::<2>::zeros(), 0.0);
    let mut worst: f64 = 0.0;
    let mut previous_interval = L;
    for (k, &dt) in intervals.iter().enumerate() {
        let reference = JointReference {
            q: q0 + a_d * (0.5 * t * t),
            q_dot: a_d * t,
            q_ddot: a_d,
        };
        let meas = JointMeasurement { q, q_dot: None };
        let out = if measured {
            c.step_over(&meas, &reference, previous_interval)
        } else {
            c.step(&meas, &reference)
        };
        if k >= 3 {
            worst = worst.max((out.h_hat.unwrap() - h).amax());
        }
        let a = (out.force - h) / M;
        q += v * dt + a * (0.5 * dt * dt);
        v += a * dt;
        t += dt;
        previous_interval = dt;
    }
    worst
}

#[test]
fn nominal_intervals_give_step_bit_for_bit() {
    let config = ControllerConfig::paper(LawKind::SynTdeNftsmc, 2);
    let (mut a, mut b) = (
        Controller::<2>::new(&config).unwrap(),
        Controller::<2>::new(&config).unwrap(),
    );
    for k in 0..500 {
        let t = k as f64 * L;
        let meas = JointMeasurement {
            q: Vector::<2>::new(0.45 + 0.01 * t.sin(), 0.5 - 0.02 * t),
            q_dot: None,
        };
        let reference = JointReference {
            q: Vector::<2>::new(0.45 + 0.011 * t.sin(), 0.5),
            q_dot: Vector::<2>::new(0.011 * t.cos(), 0.0),
            q_ddot: Vector::<2>::new(-0.011 * t.sin(), 0.0),
        };
        assert_eq!(
            a.step(&meas, &reference),
            b.step_over(&meas, &reference, L),
            "tick {k}"
        );
    }
}

#[test]
fn a_jittery_clock_is_estimated_over_its_measured_intervals() {
    // ±20 % jitter, seeded (a fixed pattern is enough for a deterministic check).
    let intervals: Vec<f64> = (0..400)
        .map(|k| L * (1.0 + 0.2 * (((k * 7919) % 41) as f64 / 20.0 - 1.0)))
        .collect();
    let with_measured = worst_estimate_error(&intervals, true);
    let with_nominal = worst_estimate_error(&intervals, false);
    eprintln!(
        "worst |Ĥ − h|: measured intervals {with_measured:e} N, nominal L {with_nominal:e} N"
    );
    // Measured here: 1.2e-3 N against 0.46 N (the rest of the error is the TDE's own lag
    // while the force settles from the preload).
    assert!(with_measured < 5e-3, "measured intervals: {with_measured}");
    assert!(
        with_nominal > 100.0 * with_measured,
        "nominal L: {with_nominal}"
    );
}
