//! Behaviour of the five laws and their validation, through the public API.

use ckcm_control::{
    Controller, ControllerConfig, JointMeasurement, JointReference, LawKind, LawParams, Switching,
    SyncKind, Vector, VelocitySource,
};

const L: f64 = 9.999e-4;

fn reference(q: [f64; 2], qd: [f64; 2], qdd: [f64; 2]) -> JointReference<2> {
    JointReference {
        q: Vector::<2>::from(q),
        q_dot: Vector::<2>::from(qd),
        q_ddot: Vector::<2>::from(qdd),
    }
}

fn measured(q: [f64; 2], qd: [f64; 2]) -> JointMeasurement<2> {
    JointMeasurement {
        q: Vector::<2>::from(q),
        q_dot: Some(Vector::<2>::from(qd)),
    }
}

#[test]
fn linear_law_is_a1_by_hand() {
    let mut c = Controller::<2>::new(&ControllerConfig::paper(LawKind::Linear, 2)).unwrap();
    let out = c.step(
        &measured([0.5, 0.6], [0.01, -0.02]),
        &reference([0.501, 0.598], [0.0, 0.0], [0.3, -0.1]),
    );
    // τ = M̄ (q̈_d + K_D ė + K_P e)
    let e = [0.001, -0.002];
    let ed = [-0.01, 0.02];
    let qdd = [0.3, -0.1];
    for i in 0..2 {
        let want = 0.1 * (qdd[i] + 200.0 * ed[i] + 7704.0 * e[i]);
        assert!(
            (out.force[i] - want).abs() < 1e-12,
            "joint {i}: {} vs {want}",
            out.force[i]
        );
    }
    assert_eq!(out.h_hat, None);
    assert_eq!(out.s, None);
    assert_eq!(out.e_c, out.e, "no synchronization: e_c = e");
    // e_s = C e with cyclic C = [[2, −2], [−2, 2]].
    assert!((out.e_s[0] - 2.0 * (e[0] - e[1])).abs() < 1e-15);
}

#[test]
fn tde_laws_add_the_delayed_estimate() {
    // Two ticks: at the second, Ĥ = τ(t−L) − M̄ (q_t − 2q_(t−L) + q_(t−2L))/L² with the
    // pre-history q(−L) = q(0).
    let mut c = Controller::<2>::new(&ControllerConfig::paper(LawKind::TdeLinear, 2)).unwrap();
    let r = reference([0.5, 0.6], [0.0, 0.0], [0.0, 0.0]);
    let first = c.step(&measured([0.5, 0.6], [0.0, 0.0]), &r);
    assert_eq!(first.h_hat, Some(Vector::<2>::zeros()));
    assert_eq!(
        first.force,
        Vector::<2>::zeros(),
        "no error, no estimate: no force"
    );
    let q1 = [0.5 + 2e-7, 0.6 - 1e-7];
    let second = c.step(&measured(q1, [4e-4, -2e-4]), &r);
    let h_hat = second.h_hat.unwrap();
    for i in 0..2 {
        let qdd = (q1[i] - 2.0 * [0.5, 0.6][i] + [0.5, 0.6][i]) / (L * L);
        assert!(
            (h_hat[i] - (0.0 - 0.1 * qdd)).abs() < 1e-9,
            "Ĥ[{i}] = {}",
            h_hat[i]
        );
        let e = [0.5, 0.6][i] - q1[i];
        let ed = -[4e-4, -2e-4][i];
        let want = h_hat[i] + 0.1 * (200.0 * ed + 7704.0 * e);
        assert!((second.force[i] - want).abs() < 1e-9);
    }
}

#[test]
fn syn_tde_linear_works_on_the_cross_coupling_error() {
    let mut c = Controller::<2>::new(&ControllerConfig::paper(LawKind::SynTdeLinear, 2)).unwrap();
    let out = c.step(
        &measured([0.5, 0.6], [0.0, 0.0]),
        &reference([0.501, 0.6], [0.0, 0.0], [0.0, 0.0]),
    );
    // α = 0.5, cyclic: I + αC = [[2, −1], [−1, 2]]; e = (0.001, 0) ⇒ e_c = (0.002, −0.001).
    assert!((out.e_c[0] - 0.002).abs() < 1e-15 && (out.e_c[1] + 0.001).abs() < 1e-15);
    assert!((out.force[0] - 0.1 * 7704.0 * 0.002).abs() < 1e-9);
    assert!((out.force[1] + 0.1 * 7704.0 * 0.001).abs() < 1e-9);
}

#[test]
fn syn_tde_smc_is_a4_with_table_2_k_as_ke() {
    let mut c = Controller::<2>::new(&ControllerConfig::paper(LawKind::SynTdeSmc, 2)).unwrap();
    let out = c.step(
        &measured([0.5, 0.6], [0.0, 0.0]),
        &reference([0.501, 0.6], [0.0, 0.0], [0.0, 0.0]),
    );
    // s = ė_c + K_e e_c = 10 × (0.002, −0.001); u = K_e ė_c + K_sw sign(s) + K_1 s.
    let s = out.s.unwrap();
    assert!((s[0] - 0.02).abs() < 1e-15 && (s[1] + 0.01).abs() < 1e-15);
    let want = [0.1 * (5.0 + 0.1 * 0.02), 0.1 * (-5.0 + 0.1 * -0.01)];
    for i in 0..2 {
        assert!(
            (out.force[i] - want[i]).abs() < 1e-12,
            "{} vs {}",
            out.force[i],
            want[i]
        );
    }
}

#[test]
fn nftsmc_matches_equation_20_by_hand() {
    let mut c = Controller::<2>::new(&ControllerConfig::paper(LawKind::SynTdeNftsmc, 2)).unwrap();
    let (ec, ecd) = ([0.002, -0.001], [0.03, 0.01]);
    // Choose e, ė so that (I + αC) e = ec: (I + αC)⁻¹ = [[2, 1], [1, 2]] / 3.
    let inv = |v: [f64; 2]| [(2.0 * v[0] + v[1]) / 3.0, (v[0] + 2.0 * v[1]) / 3.0];
    let (e, ed) = (inv(ec), inv(ecd));
    let out = c.step(
        &measured([0.5 - e[0], 0.6 - e[1]], [-ed[0], -ed[1]]),
        &reference([0.5, 0.6], [0.0, 0.0], [0.0, 0.0]),
    );
    let (g1, g2) = (19.0 / 17.0, 11.0 / 9.0);
    let spow = |x: f64, p: f64| x.abs().powf(p) * x.signum();
    let mut shaped = [0.0; 2];
    let mut s = [0.0; 2];
    for i in 0..2 {
        s[i] = ec[i] + 25.0 * spow(ec[i], g1) + 5.0 * spow(ecd[i], g2);
        shaped[i] =
            (1.0 + g1 * 25.0 * ec[i].abs().powf(g1 - 1.0)) * ecd[i] / ecd[i].abs().powf(g2 - 1.0);
    }
    // (q2/p2) [K2 (I+αC)]⁻¹ = (9/11) (1/5) [[2, 1], [1, 2]] / 3.
    let gain = 9.0 / 11.0 / 5.0 / 3.0;
    let term = [
        gain * (2.0 * shaped[0] + shaped[1]),
        gain * (shaped[0] + 2.0 * shaped[1]),
    ];
    let got_s = out.s.unwrap();
    for i in 0..2 {
        assert!((got_s[i] - s[i]).abs() < 1e-12, "s[{i}]");
        let u = term[i] + 0.1 * s[i] + 15.0 * s[i].signum();
        assert!(
            (out.force[i] - 0.1 * u).abs() < 1e-10,
            "τ[{i}] {} vs {}",
            out.force[i],
            0.1 * u
        );
    }
}

#[test]
fn nftsmc_is_finite_at_and_near_zero_error() {
    for switching in [
        Switching::Sign,
        Switching::Sat { phi: 1e-3 },
        Switching::Tanh { phi: 1e-3 },
    ] {
        let mut config = ControllerConfig::paper(LawKind::SynTdeNftsmc, 2);
        config.law.set_switching(switching);
        for &tiny in &[0.0, 1e-300, -1e-300, 5e-324, 1e-160, 1e-12, -1e-9] {
            let mut c = Controller::<2>::new(&config).unwrap();
            let out = c.step(
                &measured([0.5 - tiny, 0.6 + tiny], [tiny, -tiny]),
                &reference([0.5, 0.6], [0.0, 0.0], [0.0, 0.0]),
            );
            assert!(
                out.force.iter().all(|f| f.is_finite()),
                "{switching:?} at {tiny:e}: {:?}",
                out.force
            );
            assert!(out.s.unwrap().iter().all(|s| s.is_finite()));
            if tiny == 0.0 {
                assert_eq!(
                    out.force,
                    Vector::<2>::zeros(),
                    "zero error and pre-history: zero force"
                );
            } else {
                assert!(out.force.amax() < 2.0, "bounded near zero: {:?}", out.force);
            }
        }
    }
}

#[test]
fn difference_velocity_uses_backward_difference() {
    let mut config = ControllerConfig::paper(LawKind::Linear, 2);
    config.velocity = VelocitySource::Difference;
    let mut c = Controller::<2>::new(&config).unwrap();
    let r = reference([0.5, 0.6], [0.0, 0.0], [0.0, 0.0]);
    let first = c.step(&measured([0.5, 0.6], [9.0, 9.0]), &r);
    assert_eq!(
        first.e_dot,
        Vector::<2>::zeros(),
        "measured velocity ignored; pre-history at rest"
    );
    let second = c.step(&measured([0.5 + 1e-6, 0.6], [9.0, 9.0]), &r);
    assert!((second.e_dot[0] + 1e-6 / L).abs() < 1e-9);
    // A plant without velocity falls back to the difference too.
    let mut m = Controller::<2>::new(&ControllerConfig::paper(LawKind::Linear, 2)).unwrap();
    m.step(
        &JointMeasurement {
            q: Vector::<2>::new(0.5, 0.6),
            q_dot: None,
        },
        &r,
    );
    let out = m.step(
        &JointMeasurement {
            q: Vector::<2>::new(0.5 + 1e-6, 0.6),
            q_dot: None,
        },
        &r,
    );
    assert!((out.e_dot[0] + 1e-6 / L).abs() < 1e-9);
}

#[test]
fn applied_force_feeds_the_next_estimate() {
    let mut c = Controller::<2>::new(&ControllerConfig::paper(LawKind::TdeLinear, 2)).unwrap();
    let r = reference([0.5, 0.6], [0.0, 0.0], [0.0, 0.0]);
    c.step(&measured([0.49, 0.6], [0.0, 0.0]), &r);
    c.record_applied(&Vector::<2>::new(1.25, -0.5));
    let out = c.step(&measured([0.49, 0.6], [0.0, 0.0]), &r);
    assert_eq!(out.h_hat, Some(Vector::<2>::new(1.25, -0.5)));
}

#[test]
fn preload_is_the_force_before_t0() {
    let mut config = ControllerConfig::paper(LawKind::SynTdeNftsmc, 2);
    config.preload_n = Some(vec![-11.0, -10.5]);
    let mut c = Controller::<2>::new(&config).unwrap();
    let out = c.step(
        &measured([0.5, 0.6], [0.0, 0.0]),
        &reference([0.5, 0.6], [0.0, 0.0], [0.0, 0.0]),
    );
    assert_eq!(out.h_hat, Some(Vector::<2>::new(-11.0, -10.5)));
}

fn rejects(config: &ControllerConfig, field: &str, rule_part: &str) {
    let err = Controller::<2>::new(config).unwrap_err();
    let hit = err.iter().find(|e| e.field == field);
    assert!(
        hit.is_some_and(|e| e.rule.contains(rule_part)),
        "expected {field} ({rule_part}), got: {err}"
    );
}

#[test]
fn every_validation_rule_names_its_field() {
    let nft = |f: &dyn Fn(&mut ckcm_control::NftsmcParams)| {
        let mut c = ControllerConfig::paper(LawKind::SynTdeNftsmc, 2);
        if let LawParams::SynTdeNftsmc(p) = &mut c.law {
            f(p);
        }
        c
    };
    rejects(&nft(&|p| p.p1 = 18), "p1", "positive odd integer");
    rejects(&nft(&|p| p.q2 = -9), "q2", "positive odd integer");
    rejects(&nft(&|p| p.q1 = 0), "q1", "positive odd integer");
    rejects(&nft(&|p| (p.p1, p.q1) = (17, 19)), "p1/q1", "1 < p1/q1 < 2");
    rejects(&nft(&|p| (p.p2, p.q2) = (19, 9)), "p2/q2", "1 < p2/q2 < 2");
    rejects(&nft(&|p| (p.p2, p.q2) = (9, 9)), "p2/q2", "1 < p2/q2 < 2");
    // 2·q1 overflows i64 (this panicked in debug builds), and p1/q1 rounds to 1 in f64.
    rejects(
        &nft(&|p| (p.p1, p.q1) = (i64::MAX, i64::MAX - 2)),
        "p1/q1",
        "1 < p1/q1 < 2",
    );
    // Valid-looking K2 whose [K2 (I + αC)]⁻¹ is singular or infinite in floating point.
    rejects(&nft(&|p| p.k2 = vec![5e-324, 5e-324]), "k2", "invertible");
    rejects(
        &nft(&|p| p.k2 = vec![1e300, 5e-324]),
        "k2",
        "finite inverse",
    );
    rejects(&nft(&|p| p.k1[1] = f64::NAN), "k1[1]", "finite and > 0");
    rejects(&nft(&|p| p.k2[0] = 0.0), "k2[0]", "finite and > 0");
    rejects(&nft(&|p| p.k[0] = f64::INFINITY), "k[0]", "finite and > 0");
    rejects(&nft(&|p| p.ksw[1] = -15.0), "ksw[1]", "finite and > 0");
    rejects(&nft(&|p| p.mbar = vec![0.1]), "mbar", "must have 2 entries");
    rejects(&nft(&|p| p.mbar[0] = -0.1), "mbar[0]", "finite and > 0");
    rejects(
        &nft(&|p| p.alpha = vec![0.0, 3.0]),
        "alpha[0]",
        "finite and > 0",
    );
    rejects(
        &nft(&|p| p.alpha = vec![0.01, 3.0]),
        "alpha",
        "positive definite",
    );
    rejects(
        &nft(&|p| p.switching = Switching::Sat { phi: 0.0 }),
        "switching.phi",
        "> 0",
    );
    rejects(
        &nft(&|p| p.switching = Switching::Tanh { phi: f64::NAN }),
        "switching.phi",
        "> 0",
    );
    let mut c = ControllerConfig::paper(LawKind::Linear, 2);
    c.period_s = 0.0;
    rejects(&c, "period_s", "finite and > 0");
    c.period_s = f64::NAN;
    rejects(&c, "period_s", "finite and > 0");
    let mut c = ControllerConfig::paper(LawKind::SynTdeSmc, 2);
    if let LawParams::SynTdeSmc(p) = &mut c.law {
        p.ke = vec![10.0, 10.0, 10.0];
        p.k1[0] = f64::NAN;
    }
    rejects(&c, "ke", "must have 2 entries");
    rejects(&c, "k1[0]", "finite and > 0");
    let mut c = ControllerConfig::paper(LawKind::TdeLinear, 2);
    c.preload_n = Some(vec![1.0, f64::NEG_INFINITY]);
    rejects(&c, "preload_n[1]", "finite");
    // Several errors are all listed at once.
    let mut c = ControllerConfig::paper(LawKind::SynTdeLinear, 2);
    c.period_s = -1.0;
    if let LawParams::SynTdeLinear(p) = &mut c.law {
        p.kp[0] = 0.0;
        p.kd[1] = f64::NAN;
    }
    let err = c.validate(2).unwrap_err();
    assert_eq!(err.len(), 3, "{err}");
    assert!(
        err.to_string()
            .contains("period_s: must be finite and > 0, got -1"),
        "{err}"
    );
    // A one-joint controller is refused.
    assert!(
        ControllerConfig::paper(LawKind::Linear, 1)
            .validate(1)
            .unwrap_err()
            .names("n")
    );
}

#[test]
fn presets_of_every_law_validate_for_n_2_to_6() {
    for kind in LawKind::ALL {
        for sync in [SyncKind::Cyclic, SyncKind::Tridiagonal] {
            for n in 2..=6 {
                let mut config = ControllerConfig::paper(kind, n);
                config.sync = sync;
                assert_eq!(config.validate(n), Ok(()), "{kind} n = {n} {sync:?}");
            }
        }
        let c3 = Controller::<3>::new(&ControllerConfig::paper(kind, 3)).unwrap();
        assert_eq!(c3.kind(), kind);
        // A configuration for 2 joints does not fit a 3-joint controller.
        assert!(Controller::<3>::new(&ControllerConfig::paper(kind, 2)).is_err());
    }
}

#[test]
fn six_joint_nftsmc_runs() {
    let mut c = Controller::<6>::new(&ControllerConfig::paper(LawKind::SynTdeNftsmc, 6)).unwrap();
    let out = c.step(
        &JointMeasurement {
            q: Vector::<6>::repeat(0.5),
            q_dot: Some(Vector::<6>::zeros()),
        },
        &JointReference {
            q: Vector::<6>::from_fn(|i, _| 0.5 + 1e-4 * i as f64),
            q_dot: Vector::<6>::zeros(),
            q_ddot: Vector::<6>::zeros(),
        },
    );
    assert!(out.force.iter().all(|f| f.is_finite()));
    // (I + αC) with cyclic C for n = 6: e_c = e + 0.5 (2e_i − e_(i+1) − e_(i−1)).
    let e = |i: usize| 1e-4 * (i % 6) as f64;
    let want0 = e(0) + 0.5 * (2.0 * e(0) - e(1) - e(5));
    assert!((out.e_c[0] - want0).abs() < 1e-15);
}

#[test]
fn rejected_update_changes_nothing_and_accepted_one_keeps_history() {
    let mut c = Controller::<2>::new(&ControllerConfig::paper(LawKind::SynTdeNftsmc, 2)).unwrap();
    let r = reference([0.5, 0.6], [0.0, 0.0], [0.0, 0.0]);
    c.step(&measured([0.499, 0.6], [0.0, 0.0]), &r);
    let before = c.clone();
    let mut bad = ControllerConfig::paper(LawKind::SynTdeNftsmc, 2);
    if let LawParams::SynTdeNftsmc(p) = &mut bad.law {
        p.p2 = 10;
    }
    assert!(c.reconfigure(&bad).unwrap_err().names("p2"));
    assert_eq!(c, before);
    let mut other_period = ControllerConfig::paper(LawKind::SynTdeSmc, 2);
    other_period.period_s = 2e-3;
    assert!(c.reconfigure(&other_period).unwrap_err().names("period_s"));
    assert_eq!(c, before);
    // Switch law mid-run: the TDE history (τ(t−L), q(t−L)) carries over.
    let mut twin = c.clone();
    c.reconfigure(&ControllerConfig::paper(LawKind::SynTdeSmc, 2))
        .unwrap();
    assert_eq!(c.kind(), LawKind::SynTdeSmc);
    let next = c.step(&measured([0.499, 0.6], [0.0, 0.0]), &r);
    let same_history = twin.step(&measured([0.499, 0.6], [0.0, 0.0]), &r);
    assert_eq!(next.h_hat, same_history.h_hat);
}

#[test]
fn configuration_reads_from_json_and_refuses_unknown_fields() {
    let text = r#"{
        "law": {"kind": "syn-tde-nftsmc", "mbar": [0.1, 0.1], "p1": 19, "q1": 17, "p2": 11, "q2": 9,
                "k1": [25, 25], "k2": [5, 5], "k": [0.1, 0.1], "ksw": [15, 15], "alpha": [0.5, 0.5],
                "switching": {"kind": "sat", "phi": 0.01}},
        "period_s": 0.0009999
    }"#;
    let config: ControllerConfig = serde_json::from_str(text).unwrap();
    let mut want = ControllerConfig::paper(LawKind::SynTdeNftsmc, 2);
    want.law.set_switching(Switching::Sat { phi: 0.01 });
    assert_eq!(config, want);
    let typo = text.replace("\"ksw\"", "\"kws\"");
    let err = serde_json::from_str::<ControllerConfig>(&typo)
        .unwrap_err()
        .to_string();
    assert!(err.contains("kws"), "{err}");
    let round = serde_json::to_string(&want).unwrap();
    assert_eq!(
        serde_json::from_str::<ControllerConfig>(&round).unwrap(),
        want
    );
}

#[test]
fn swapping_parameters_keeps_the_history_and_refuses_another_period() {
    let r = reference([0.5, 0.6], [0.0, 0.0], [0.0, 0.0]);
    let mut running =
        Controller::<2>::new(&ControllerConfig::paper(LawKind::SynTdeNftsmc, 2)).unwrap();
    running.step(&measured([0.499, 0.6], [0.0, 0.0]), &r);
    let mut reference_run = running.clone();
    let mut incoming =
        Controller::<2>::new(&ControllerConfig::paper(LawKind::SynTdeSmc, 2)).unwrap();
    assert!(running.swap_parameters(&mut incoming));
    assert_eq!(running.kind(), LawKind::SynTdeSmc);
    assert_eq!(
        incoming.kind(),
        LawKind::SynTdeNftsmc,
        "the old parameters come back"
    );
    reference_run
        .reconfigure(&ControllerConfig::paper(LawKind::SynTdeSmc, 2))
        .unwrap();
    let a = running.step(&measured([0.499, 0.6], [0.0, 0.0]), &r);
    let b = reference_run.step(&measured([0.499, 0.6], [0.0, 0.0]), &r);
    assert_eq!(a, b, "swap is the same as reconfigure");
    let mut other_period_config = ControllerConfig::paper(LawKind::Linear, 2);
    other_period_config.period_s = 1e-3;
    let mut other_period = Controller::<2>::new(&other_period_config).unwrap();
    let before = running.clone();
    assert!(!running.swap_parameters(&mut other_period));
    assert_eq!(running, before);
}
