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
