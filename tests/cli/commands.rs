//! The commands' output and exit codes: `paper` against the daemon's runs, server and
//! usage errors, one JSON document per command, and `paper` without a server.

use std::path::PathBuf;
use std::process::Command;

use serde_json::Value;

use crate::{argv, ctl, failing, json, json_of, start};

fn ckcmd_path() -> PathBuf {
    let path = PathBuf::from(env!("CARGO_BIN_EXE_ckcmctl")).with_file_name("ckcmd");
    assert!(
        path.exists(),
        "{} is missing: run `cargo build -p ckcm-server --bin ckcmd` (cargo test --workspace builds it)",
        path.display()
    );
    path
}

#[test]
fn paper_json_has_five_laws_whose_numbers_are_the_daemons() {
    let d = start("paper");
    let report = json_of(&ctl(&d.url(), &["paper", "--json", "--duration", "0.5"]));
    assert_eq!(report["duration_s"], 0.5);
    assert_eq!(report["period_s"], 0.0009999);
    let schemes = report["schemes"].as_array().unwrap();
    let names: Vec<&str> = schemes
        .iter()
        .map(|s| s["scheme"].as_str().unwrap())
        .collect();
    assert_eq!(
        names,
        [
            "linear",
            "tde-linear",
            "syn-tde-linear",
            "syn-tde-smc",
            "syn-tde-nftsmc"
        ]
    );
    assert!(schemes[0]["aaee_n"].is_null());
    // On a simulated rig the five laws were one sweep on the daemon's pool (no runs);
    // its rows are the figures (and a row is the run StartRun makes: tests/sweeps).
    let runs = json_of(&ctl(&d.url(), &["--output", "json", "runs", "list"]));
    assert_eq!(runs["runs"].as_array().unwrap().len(), 0);
    let sweeps = json_of(&ctl(&d.url(), &["--output", "json", "sweep", "list"]));
    let sweep = &sweeps["sweeps"][0];
    assert_eq!(
        (sweep["done"].as_u64(), sweep["axes"].clone()),
        (Some(5), serde_json::json!(["law"]))
    );
    let watched = ctl(
        &d.url(),
        &[
            "--output",
            "json",
            "sweep",
            "watch",
            sweep["sweep_id"].as_str().unwrap(),
        ],
    );
    let rows: Vec<Value> = String::from_utf8_lossy(&watched.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(rows.len(), 5);
    for (scheme, row) in schemes.iter().zip(&rows) {
        assert_eq!(row["outcome"], "SWEEP_OUTCOME_COMPLETED");
        assert_eq!(row["values"]["law"], scheme["scheme"]);
        let run = serde_json::json!({"metrics": row["metrics"].clone()});
        for key in [
            "aate_mm",
            "aase_mm",
            "aace_mm",
            "rms_e_mm",
            "max_abs_e_mm",
            "chattering_n",
            "max_abs_force_n",
            "aaee_n",
        ] {
            assert_eq!(
                scheme[key], run["metrics"][key],
                "{} {key}",
                scheme["scheme"]
            );
        }
    }
    // --substeps reaches the plant: 1 substep changes the figures, 10 (the rig's) does not.
    let ten = json_of(&ctl(
        &d.url(),
        &["paper", "--json", "--duration", "0.5", "--substeps", "10"],
    ));
    assert_eq!(ten["schemes"], report["schemes"]);
    let one = json_of(&ctl(
        &d.url(),
        &["paper", "--json", "--duration", "0.5", "--substeps", "1"],
    ));
    assert_ne!(
        one["schemes"][1]["aate_mm"],
        report["schemes"][1]["aate_mm"]
    );
    assert_eq!(
        ctl(&d.url(), &["paper", "--substeps", "0"]).status.code(),
        Some(2)
    );
    let tables = ctl(&d.url(), &["paper", "--duration", "0.2"]);
    assert!(tables.status.success());
    let text = String::from_utf8_lossy(&tables.stdout);
    for label in [
        "LINEAR",
        "TDE-LINEAR",
        "Syn-TDE-LINEAR",
        "Syn-TDE-SMC",
        "Syn-TDE-NFTSMC",
        "3.200e-1",
        "Table 5",
    ] {
        assert!(text.contains(label), "{label} missing:\n{text}");
    }
}

#[test]
fn server_errors_exit_1_with_the_status_and_usage_errors_exit_2() {
    let d = start("errors");
    let url = d.url();
    let stderr = failing(&url, &["runs", "get", "run-404"], 1);
    assert!(
        stderr.contains("NOT_FOUND") && stderr.contains("run-404"),
        "{stderr}"
    );
    let create = argv("controllers create --law syn-tde-nftsmc --rig nope");
    assert!(failing(&url, &create, 1).contains("NOT_FOUND"));
    for args in [
        &["runs"][..],
        &["controllers", "create", "--law", "bogus"],
        &["runs", "start"],
        &["paper", "--switching", "sat:-1"],
    ] {
        failing(&url, args, 2);
    }
    let created = json(&url, &["controllers", "create", "--law", "syn-tde-nftsmc"]);
    let id = created["id"].as_str().unwrap();
    let stderr = failing(&url, &["controllers", "set", id, "--set", "p2=10"], 1);
    assert!(
        stderr.contains("INVALID_ARGUMENT") && stderr.contains("spec.gains.syn_tde_nftsmc.p2"),
        "{stderr}"
    );
    let unreachable = failing("http://127.0.0.1:1", &["--timeout", "2", "rigs", "list"], 1);
    assert!(unreachable.contains("cannot reach"));
}

#[test]
fn every_command_prints_one_json_document() {
    let d = start("json");
    let url = d.url();
    let j = |args: &[&str]| json(&url, args);
    assert_eq!(j(&["health"])["status"], "SERVING");
    assert_eq!(j(&["rigs", "list"])["rigs"][0]["id"], "sim0");
    assert_eq!(j(&["rigs", "describe", "sim0"])["model"]["m1_kg"], 0.59);
    let c = j(&[
        "controllers",
        "create",
        "--law",
        "syn-tde-smc",
        "--switching",
        "tanh:0.01",
    ]);
    let id = c["id"].as_str().unwrap().to_owned();
    assert_eq!(c["gains"]["switching"]["kind"], "KIND_TANH");
    assert_eq!(j(&["controllers", "get", &id])["law"], "LAW_SYN_TDE_SMC");
    assert_eq!(
        j(&["controllers", "list"])["controllers"]
            .as_array()
            .unwrap()
            .len(),
        1
    );
    let set = j(&[
        "controllers",
        "set",
        &id,
        "--set",
        "ksw=6,6",
        "--set",
        "k1=0.2,0.2",
    ]);
    assert_eq!(
        set["controller"]["gains"]["ksw"],
        serde_json::json!([6.0, 6.0])
    );
    assert_eq!(set["applied_to_run"], false);
    let run = j(&["runs", "start", "--controller", &id, "--duration", "0.3"]);
    let run_id = run["id"].as_str().unwrap().to_owned();
    let ended = j(&["runs", "wait", &run_id]);
    assert_eq!(ended["state"], "RUN_STATE_ENDED");
    assert_eq!(ended["ticks_done"], 300);
    assert_eq!(j(&["runs", "get", &run_id])["metrics"]["ticks"], 300);
    assert_eq!(j(&["runs", "list"])["runs"].as_array().unwrap().len(), 1);
    let followed = j(&[
        "runs",
        "follow",
        &run_id,
        "--from-start",
        "--decimation",
        "10",
    ]);
    assert_eq!(followed["delivered"], 30);
    assert_eq!(followed["lost_total"], 0);
    let csv_path = d.dir().join("run.csv");
    let export = j(&[
        "recordings",
        "export",
        &run_id,
        "--out",
        csv_path.to_str().unwrap(),
    ]);
    assert!(export["bytes"].as_u64().unwrap() > 1000);
    let csv = std::fs::read_to_string(&csv_path).unwrap();
    assert_eq!(csv.lines().count(), 301, "header and one line per tick");
    assert!(csv.starts_with("tick,t_s,"));
    let stop = j(&["runs", "stop", &run_id]);
    assert_eq!(
        stop["end_reason"], "END_REASON_COMPLETED",
        "stopping an ended run changes nothing"
    );
    assert_eq!(j(&["controllers", "delete", &id])["deleted"], id.as_str());
    let completions = Command::new(env!("CARGO_BIN_EXE_ckcmctl"))
        .args(["completions", "bash"])
        .output()
        .unwrap();
    assert!(
        completions.status.success()
            && String::from_utf8_lossy(&completions.stdout).contains("ckcmctl")
    );
}

#[test]
fn paper_starts_a_private_daemon_only_when_no_server_is_named() {
    // No --server and no CKCM_SERVER: the default address is tried, then a private ckcmd.
    ckcmd_path();
    let out = Command::new(env!("CARGO_BIN_EXE_ckcmctl"))
        .env_remove("CKCM_SERVER")
        .args(["paper", "--json", "--duration", "0.2"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let report: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(report["schemes"].as_array().unwrap().len(), 5);
    assert_eq!(report["duration_s"], 0.2);
    if let Some(url) = stderr
        .lines()
        .find_map(|l| l.split("started a private ckcmd at ").nth(1))
    {
        let url = url.split_whitespace().next().unwrap();
        // Gone once the command has returned: nothing answers there any more.
        let after = ctl(url, &["--timeout", "2", "health"]);
        assert_eq!(
            after.status.code(),
            Some(1),
            "the private ckcmd outlived paper"
        );
        assert!(String::from_utf8_lossy(&after.stderr).contains("cannot reach"));
    } else {
        // Something already serves the default address on this machine; then it was used.
        assert!(stderr.is_empty(), "{stderr}");
    }
    // A named server that does not answer is an error, not a reason to start one.
    let named = argv("--timeout 2 paper --duration 0.2");
    let stderr = failing("http://127.0.0.1:1", &named, 1);
    assert!(
        stderr.contains("cannot reach") && !stderr.contains("private"),
        "{stderr}"
    );
}

#[test]
fn tables_read_as_a_lab_tool_and_json_keeps_the_exact_values() {
    let d = start("tables");
    let url = d.url();
    let text = |args: &[&str]| {
        let out = ctl(&url, args);
        assert!(
            out.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8_lossy(&out.stdout).into_owned()
    };
    let rigs = text(&["rigs", "list"]);
    assert!(rigs.contains("sim0  simulated  2    idle"), "{rigs}");
    let described = text(&["rigs", "describe", "sim0"]);
    for line in [
        "sim0\n",
        "  kind           simulated\n",
        "  model          m 4.91 kg, m1 0.59 kg, d 740.0 mm, ls 260.0 mm, viscous 5, 5 N·s/m, coulomb 5.000 N, 5.000 N, g 9.81 m/s²\n",
        "  legs           260.0 mm to 1.000 m\n",
        "  safety limits  |s| ≤ 10, tracking error ≤ 50.00 mm, velocity ≤ 1.000 m/s, condition number ≤ 20\n",
    ] {
        assert!(described.contains(line), "no {line:?} in\n{described}");
    }
    assert!(!described.contains("e-stop"), "{described}");
    let created = text(&[
        "controllers",
        "create",
        "--law",
        "syn-tde-smc",
        "--switching",
        "tanh:0.01",
    ]);
    let id = created.split_whitespace().next().unwrap().to_owned();
    let shown = text(&["controllers", "get", &id]);
    assert!(
        shown.starts_with(&format!("{id} on sim0: Syn-TDE-SMC, period 999.9 µs\n")),
        "{shown}"
    );
    for line in [
        "  mbar_kg    0.1, 0.1\n",
        "  ksw        5, 5\n",
        "  switching  tanh, φ = 0.01\n",
        "  sync       cyclic\n",
    ] {
        assert!(shown.contains(line), "no {line:?} in\n{shown}");
    }
    let run = json(
        &url,
        &["runs", "start", "--controller", &id, "--duration", "0.5"],
    );
    let run_id = run["id"].as_str().unwrap().to_owned();
    let ended = json(&url, &["runs", "wait", &run_id]);
    let aate_mm: Vec<f64> = ended["metrics"]["aate_mm"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let listed = text(&["runs", "list"]);
    let row = listed
        .lines()
        .find(|l| l.starts_with(&run_id))
        .expect("the run's row");
    assert!(
        row.contains("Syn-TDE-SMC  accelerated  ended  completed  500/500"),
        "{row}"
    );
    assert!(
        !row.contains("e-") && !row.contains("e0") && !listed.contains("RUN_STATE_"),
        "{listed}"
    );
    // The cell is each AATE in its unit; JSON has the exact value.
    for v in aate_mm {
        let (value, unit) = if v >= 1.0 {
            (v, "mm")
        } else {
            (v * 1e3, "µm")
        };
        let digits = 3 - (value.log10().floor() as usize).min(3);
        let cell = format!("{value:.digits$} {unit}");
        assert!(row.contains(&cell), "no {cell} in {row}");
    }
}
