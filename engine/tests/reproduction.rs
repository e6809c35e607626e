//! Regression test of the offline reproduction: each law's 20 s metrics stay within a
//! stated tolerance of the values published in docs/reproduction.md.
//!
//! Tolerances: 1 % for the laws without a discontinuity in the controller (LINEAR,
//! TDE-LINEAR, Syn-TDE-LINEAR) and for the boundary-layer runs; 10 % for the two
//! sliding-mode laws with sign(s), whose switching pattern tick by tick is sensitive to
//! rounding (re-associating one sum in the dynamics moved their AATE by 2 %).

use ckcm_control::{LawKind, Switching};
use ckcm_engine::reproduction::{PaperOptions, render_tables, run_paper};

/// docs/reproduction.md, Tables A and B: per law AATE, AASE, AACE (mm), AAEE (N),
/// chattering (N) per joint, and max |τ| (N).
struct Expected {
    kind: LawKind,
    aate: [f64; 2],
    aase: [f64; 2],
    aace: [f64; 2],
    aaee: Option<[f64; 2]>,
    chattering: [f64; 2],
    max_force: f64,
}

const SIGN: [Expected; 5] = [
    Expected {
        kind: LawKind::Linear,
        aate: [13.73, 13.78],
        aase: [24.28, 24.28],
        aace: [13.73, 13.78],
        aaee: None,
        chattering: [0.01279, 0.01249],
        max_force: 18.27,
    },
    Expected {
        kind: LawKind::TdeLinear,
        aate: [0.01612, 0.01490],
        aase: [0.06172, 0.06172],
        aace: [0.01612, 0.01490],
        aaee: Some([0.02115, 0.01985]),
        chattering: [0.01727, 0.01623],
        max_force: 23.32,
    },
    Expected {
        kind: LawKind::SynTdeLinear,
        aate: [0.01082, 0.01039],
        aase: [0.02031, 0.02031],
        aace: [0.01655, 0.01564],
        aaee: Some([0.02101, 0.02116]),
        chattering: [0.01983, 0.02028],
        max_force: 25.93,
    },
    Expected {
        kind: LawKind::SynTdeSmc,
        aate: [0.03998, 0.02213],
        aase: [0.06820, 0.06820],
        aace: [0.06934, 0.04359],
        aaee: Some([0.4471, 0.4469]),
        chattering: [0.5534, 0.5532],
        max_force: 20.30,
    },
    Expected {
        kind: LawKind::SynTdeNftsmc,
        aate: [0.05850, 0.05213],
        aase: [0.09481, 0.09481],
        aace: [0.09225, 0.08830],
        aaee: Some([1.328, 1.327]),
        chattering: [1.657, 1.657],
        max_force: 23.15,
    },
];

const BOUNDARY_LAYER: [Expected; 2] = [
    Expected {
        kind: LawKind::SynTdeSmc,
        aate: [0.03066, 0.01527],
        aase: [0.06776, 0.06776],
        aace: [0.06227, 0.03973],
        aaee: Some([0.01767, 0.01728]),
        chattering: [0.01926, 0.01917],
        max_force: 20.35,
    },
    Expected {
        kind: LawKind::SynTdeNftsmc,
        aate: [0.01425, 0.004881],
        aase: [0.02728, 0.02728],
        aace: [0.02725, 0.01401],
        aaee: Some([0.03230, 0.03069]),
        chattering: [0.04012, 0.03871],
        max_force: 22.30,
    },
];

fn within(what: &str, got: f64, want: f64, tolerance: f64) -> Result<(), String> {
    // The table keeps four significant digits: allow that rounding on top.
    let allowed = tolerance * want.abs() + 5e-4 * want.abs();
    if (got - want).abs() <= allowed {
        Ok(())
    } else {
        Err(format!(
            "{what}: got {got:.5e}, docs say {want:.4e} (±{:.0} %)",
            tolerance * 100.0
        ))
    }
}

fn check(options: &PaperOptions, expected: &[Expected], tolerance_of: impl Fn(LawKind) -> f64) {
    let report = run_paper(options).expect("the paper setup runs");
    assert_eq!(report.duration_s, 20.0);
    assert_eq!(report.period_s, 9.999e-4);
    let mut failures = Vec::new();
    for want in expected {
        let got = report
            .schemes
            .iter()
            .find(|s| s.scheme == want.kind.name())
            .map(|s| &s.metrics)
            .expect("every law is reported");
        let tol = tolerance_of(want.kind);
        let name = want.kind.name();
        for j in 0..2 {
            failures.extend(
                within(
                    &format!("{name} AATE[{j}]"),
                    got.aate_mm[j],
                    want.aate[j],
                    tol,
                )
                .err(),
            );
            failures.extend(
                within(
                    &format!("{name} AASE[{j}]"),
                    got.aase_mm[j],
                    want.aase[j],
                    tol,
                )
                .err(),
            );
            failures.extend(
                within(
                    &format!("{name} AACE[{j}]"),
                    got.aace_mm[j],
                    want.aace[j],
                    tol,
                )
                .err(),
            );
            failures.extend(
                within(
                    &format!("{name} chattering[{j}]"),
                    got.chattering_n[j],
                    want.chattering[j],
                    tol,
                )
                .err(),
            );
            match (&got.aaee_n, want.aaee) {
                (Some(g), Some(w)) => {
                    failures.extend(within(&format!("{name} AAEE[{j}]"), g[j], w[j], tol).err())
                }
                (None, None) => {}
                (g, w) => failures.push(format!("{name} AAEE: got {g:?}, docs say {w:?}")),
            }
        }
        failures.extend(
            within(
                &format!("{name} max |τ|"),
                got.max_abs_force_n,
                want.max_force,
                tol,
            )
            .err(),
        );
    }
    assert!(
        failures.is_empty(),
        "reproduction drifted from docs/reproduction.md:\n{}",
        failures.join("\n")
    );
}

#[test]
fn paper_setup_matches_docs() {
    check(&PaperOptions::default(), &SIGN, |kind| match kind {
        LawKind::SynTdeSmc | LawKind::SynTdeNftsmc => 0.10,
        _ => 0.01,
    });
}

#[test]
fn boundary_layer_setup_matches_docs() {
    let options = PaperOptions {
        switching: Switching::Sat { phi: 0.01 },
        ..PaperOptions::default()
    };
    check(&options, &BOUNDARY_LAYER, |_| 0.01);
}

#[test]
fn tables_show_every_law_with_the_papers_values() {
    let report = run_paper(&PaperOptions {
        duration_s: 0.2,
        ..PaperOptions::default()
    })
    .unwrap();
    let text = render_tables(&report);
    for kind in LawKind::ALL {
        assert!(text.contains(kind.paper_label()), "{text}");
    }
    // The paper's printed values stand beside ours.
    for printed in ["3.200e-1", "4.070e-3", "2.060e-2", "9.070e-3", "1.770e-2"] {
        assert!(
            text.contains(printed),
            "missing the paper's {printed}:\n{text}"
        );
    }
    assert!(text.contains("Table 3") && text.contains("Table 4") && text.contains("Table 5"));
}

#[test]
fn json_has_exactly_the_documented_keys() {
    let report = run_paper(&PaperOptions {
        duration_s: 0.1,
        ..PaperOptions::default()
    })
    .unwrap();
    let value = serde_json::to_value(&report).unwrap();
    let top: Vec<_> = value.as_object().unwrap().keys().cloned().collect();
    assert_eq!(top, ["duration_s", "period_s", "schemes"]);
    let text = serde_json::to_string(&report).unwrap();
    assert!(
        text.starts_with(
            r#"{"duration_s":0.1,"period_s":0.0009999,"schemes":[{"scheme":"linear","aate_mm":["#
        ),
        "{text}"
    );
    for scheme in value["schemes"].as_array().unwrap() {
        let mut keys: Vec<_> = scheme.as_object().unwrap().keys().cloned().collect();
        keys.sort();
        assert_eq!(
            keys,
            [
                "aace_mm",
                "aaee_n",
                "aase_mm",
                "aate_mm",
                "chattering_n",
                "max_abs_e_mm",
                "max_abs_force_n",
                "rms_e_mm",
                "scheme"
            ]
        );
    }
    assert!(value["schemes"][0]["aaee_n"].is_null());
    assert_eq!(value["schemes"][4]["scheme"], "syn-tde-nftsmc");
    assert_eq!(value["schemes"][4]["aaee_n"].as_array().unwrap().len(), 2);
}

#[test]
fn the_five_laws_on_the_pool_report_what_they_report_one_after_another() {
    let options = PaperOptions {
        duration_s: 2.0,
        ..PaperOptions::default()
    };
    let alone = ckcm_engine::reproduction::run_paper_on(&options, 1).unwrap();
    let pooled = ckcm_engine::reproduction::run_paper_on(&options, 3).unwrap();
    assert_eq!(
        alone
            .schemes
            .iter()
            .map(|s| s.scheme.as_str())
            .collect::<Vec<_>>(),
        [
            "linear",
            "tde-linear",
            "syn-tde-linear",
            "syn-tde-smc",
            "syn-tde-nftsmc"
        ]
    );
    assert_eq!(alone, pooled);
}
