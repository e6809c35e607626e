//! `runs start` with every trajectory kind and simulation option, and `runs follow` on
//! a terminal and without one.

use std::process::Command;

use serde_json::Value;

use crate::{argv, ctl, failing, json, start_with_controller};

#[test]
fn runs_start_takes_every_trajectory_kind_and_simulation_option() {
    let (d, id) = start_with_controller("trajectories", "syn-tde-linear");
    let url = d.url();
    let j = |args: &[&str]| json(&url, args);
    let line = "--from 0.3683,-0.4683 --to 0.40,-0.45 --move-duration 0.2";
    let kinds = [
        "--trajectory paper".to_owned(),
        "--trajectory circle --radius 0.03".to_owned(),
        format!("--trajectory line {line}"),
        format!("--trajectory minimum-jerk {line}"),
        "--trajectory waypoints --waypoint 0:0.3683,-0.4683 --waypoint 0.2:0.38,-0.46".to_owned(),
    ];
    let mut aate = Vec::new();
    for kind in &kinds {
        let run = j(&argv(&format!(
            "runs start --controller {id} --duration 0.3 {kind}"
        )));
        let ended = j(&["runs", "wait", run["id"].as_str().unwrap()]);
        assert_eq!(ended["end_reason"], "END_REASON_COMPLETED", "{kind:?}");
        assert_eq!(ended["ticks_done"], 300, "{kind:?}");
        aate.push(ended["metrics"]["aate_mm"].clone());
    }
    for i in 1..aate.len() {
        assert_ne!(aate[i], aate[i - 1], "kinds {} and {} ran alike", i - 1, i);
    }
    // A step disturbance changes the run; the same seed and options reproduce it.
    let disturbed = |seed: &str| {
        let run = j(&argv(&format!(
            "runs start --controller {id} --duration 0.3 --step-force 5,-5 --step-start 0.1 \
             --noise-std 0.2,0.2 --seed {seed} --mass-scale 1.1"
        )));
        j(&["runs", "wait", run["id"].as_str().unwrap()])["metrics"]["aate_mm"].clone()
    };
    let a = disturbed("3");
    assert_ne!(a, aate[0]);
    assert_eq!(a, disturbed("3"));
    assert_ne!(a, disturbed("4"));
    // The daemon names the field of a path that leaves the workspace.
    let leaving = format!(
        "runs start --controller {id} --duration 0.3 --trajectory line --from 0.3683,-0.4683 \
         --to 0.3683,0.2 --move-duration 0.1"
    );
    let stderr = failing(&url, &argv(&leaving), 1);
    assert!(
        stderr.contains("INVALID_ARGUMENT") && stderr.contains("trajectory"),
        "{stderr}"
    );
    // What the CLI cannot even form is a usage error.
    let usage = format!("runs start --controller {id} --trajectory line");
    let stderr = failing(&url, &argv(&usage), 2);
    assert!(stderr.contains("--from: required"));
}

/// Runs ckcmctl on a pseudo-terminal (util-linux `script`), returning what it drew.
fn on_terminal(url: &str, args: &[&str]) -> String {
    let command = std::iter::once(env!("CARGO_BIN_EXE_ckcmctl").to_owned())
        .chain(["--server", url].iter().chain(args).map(|a| a.to_string()))
        .collect::<Vec<_>>()
        .join(" ");
    let out = Command::new("script")
        .args(["-qec", &command, "/dev/null"])
        .output()
        .expect("util-linux `script` is installed");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
fn follow_draws_a_bar_for_accelerated_runs_and_live_errors_for_realtime_ones() {
    let (d, id) = start_with_controller("follow", "syn-tde-linear");
    let url = d.url();
    let j = |args: &[&str]| json(&url, args);
    // `runs follow RUN --from-start` and `more`.
    let follow = |run: &Value, more: &str| {
        let run_id = run["id"].as_str().unwrap();
        format!("runs follow {run_id} --from-start {more}")
    };
    let run = j(&["runs", "start", "--controller", &id, "--duration", "2"]);
    let drawn = on_terminal(&url, &argv(&follow(&run, "")));
    assert!(drawn.contains("/2000 ticks"), "no progress bar:\n{drawn}");
    assert!(
        drawn.contains("ended: 20 samples received, 0 lost"),
        "{drawn}"
    );
    assert!(drawn.contains("completed"), "{drawn}");
    assert!(drawn.contains("following run-"), "{drawn}");
    let realtime = format!("runs start --controller {id} --duration 0.5 --clock realtime");
    let run = j(&argv(&realtime));
    let drawn = on_terminal(&url, &argv(&follow(&run, "--decimation 10")));
    assert!(
        drawn.contains("rms (") && drawn.contains("max |e| ("),
        "no live errors:\n{drawn}"
    );
    assert!(drawn.contains("ended: 50 samples received"), "{drawn}");
    // Without a terminal: one plain line per batch.
    let run = j(&["runs", "start", "--controller", &id, "--duration", "0.2"]);
    let plain = ctl(&url, &argv(&follow(&run, "--decimation 10")));
    let text = String::from_utf8_lossy(&plain.stdout);
    assert!(
        text.lines().filter(|l| l.starts_with("t = ")).count() >= 1,
        "{text}"
    );
    assert!(
        !text.contains('\u{1b}'),
        "escape codes without a terminal:\n{text}"
    );
}

/// `runs start --follow`: one command heartbeats a REALTIME run with the default 1 s
/// window from its start to its end; a run that ends in a fault exits 3, whether
/// started with --follow or followed later; a stopped run is no fault.
#[test]
fn runs_start_follow_keeps_a_realtime_run_alive_and_a_fault_exits_3() {
    let (d, id) = start_with_controller("start-follow", "syn-tde-nftsmc");
    let url = d.url();
    let start = format!(
        "runs start --controller {id} --clock realtime --duration 1.5 --decimation 50 --follow"
    );
    let out = ctl(&url, &argv(&start));
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stdout}\n{stderr}");
    assert!(
        stdout.contains("ended: 30 samples received, 0 lost"),
        "{stdout}"
    );
    assert!(!stderr.contains("needs a heartbeat"), "{stderr}");
    let ended = json(&url, &["runs", "get", "latest"]);
    assert_eq!(ended["end_reason"], "END_REASON_COMPLETED", "{ended}");
    assert_eq!(
        (
            ended["ticks_done"].as_u64(),
            ended["heartbeat_window_s"].as_f64()
        ),
        (Some(1500), Some(1.0))
    );

    // A sensor that fails mid-run: the run halts, and so does the command, with 3.
    let faulty = format!(
        "--output json runs start --controller {id} --duration 0.3 --sensor-failure-at 0.1 --follow"
    );
    let out = ctl(&url, &argv(&faulty));
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(3), "{stderr}");
    // The JSON document is still printed, the reason on stderr.
    let doc: Value = serde_json::from_slice(&out.stdout).expect("one JSON document");
    let reason = doc["run"]["end_reason"].as_str().unwrap().to_owned();
    assert_ne!(reason, "END_REASON_COMPLETED");
    let run_id = doc["run"]["id"].as_str().unwrap().to_owned();
    assert!(
        stderr.starts_with(&format!("error: {run_id} ended {reason}")),
        "{stderr}"
    );
    // Followed again after its end: the same exit status.
    let e = failing(&url, &["runs", "follow", &run_id, "--from-start"], 3);
    assert!(e.contains(&format!("{run_id} ended {reason}")), "{e}");
    assert_eq!(json(&url, &["reset", "sim0"])["state"], "RIG_STATE_IDLE");

    // Stopped on request: followed to its end, exit 0.
    let run = json(
        &url,
        &argv(&format!(
            "runs start --controller {id} --clock realtime --duration 30 --heartbeat-window 60"
        )),
    );
    let run_id = run["id"].as_str().unwrap();
    assert_eq!(json(&url, &["runs", "stop", run_id])["id"], run_id);
    let stopped = json(&url, &["runs", "wait", run_id]);
    assert_eq!(stopped["end_reason"], "END_REASON_STOPPED");
    let out = ctl(&url, &["runs", "follow", run_id, "--from-start"]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // --decimation belongs to --follow.
    let e = failing(
        &url,
        &argv(&format!("runs start --controller {id} --decimation 5")),
        2,
    );
    assert!(e.contains("--follow"), "{e}");
}

/// `runs get` for people: the error figures, the loop's timing and the overruns.
#[test]
fn runs_get_shows_the_error_figures_timing_and_overruns() {
    let (d, id) = start_with_controller("runs-get", "syn-tde-linear");
    let url = d.url();
    let run = json(
        &url,
        &argv(&format!(
            "runs start --controller {id} --clock realtime --duration 0.3 --heartbeat-window 60"
        )),
    );
    let run_id = run["id"].as_str().unwrap();
    let ended = json(&url, &["runs", "wait", run_id]);
    let out = ctl(&url, &["runs", "get", run_id]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    let line = |name: &str| {
        text.lines()
            .find(|l| l.trim_start().starts_with(name))
            .unwrap_or_else(|| panic!("no `{name}` line in\n{text}"))
            .to_owned()
    };
    let m = &ended["metrics"];
    // The figures are the run's (joint 1), in the unit that suits them, four digits.
    for (name, key) in [("RMS e", "rms_e_mm"), ("max |e|", "max_abs_e_mm")] {
        let shown = line(name);
        let words: Vec<&str> = shown.split_whitespace().collect();
        let at = words
            .iter()
            .position(|w| w.parse::<f64>().is_ok())
            .unwrap_or_else(|| panic!("{shown}"));
        let value: f64 = words[at].parse().unwrap();
        let to_mm = match words[at + 1].trim_end_matches(',') {
            "mm" => 1.0,
            "µm" => 1e-3,
            "nm" => 1e-6,
            other => panic!("unit {other} in {shown}"),
        };
        let want = m[key][0].as_f64().unwrap();
        assert!(
            (value * to_mm - want).abs() <= 5e-4 * want.abs(),
            "{shown}: {value} vs {want} mm"
        );
    }
    let t = &ended["timing"];
    assert!(t["samples"].as_u64().unwrap() > 0, "{ended}");
    let timing = line("loop timing");
    assert!(
        timing.contains("period error p50 ")
            && timing.contains(&format!("over {} ticks", t["samples"])),
        "{timing}"
    );
    assert_eq!(
        line("overruns").split_whitespace().nth(1),
        Some(t["overruns"].to_string().as_str())
    );
    assert!(line("AATE").contains("m"), "{text}");
}
