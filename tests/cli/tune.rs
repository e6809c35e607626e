//! `ckcmctl tune` and `ckcmctl presets`: a spec file tuned to its end, its preset listed
//! with its history, and a controller made from it carrying the tuned gain.

use ckcm_testkit::{Daemon, ScratchDir};

use crate::{ctl, failing, json};

const SPEC: &str = r#"
law = "tde-linear"
duration_s = 0.3
budget = 16
preset = "tde-kp"
seed = 4

[objective]
aate_weight = 1.0
chattering_weight = 0.1

[[params]]
target = "gains.kp"
low = 1000.0
high = 100000.0
log = true
"#;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_tuning_spec_becomes_a_preset_a_controller_is_made_from() {
    let daemon = Daemon::in_process("cli-tune").await;
    let url = daemon.url();
    let dir = ScratchDir::new("cli-tune-files");
    let spec = dir.write("tune.toml", SPEC);
    let out = ctl(&url, &["tune", "start", spec.to_str().unwrap(), "--follow"]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("tune-000001  completed  tde-kp"),
        "{stdout}"
    );
    assert!(stdout.contains("gains.kp = "), "{stdout}");
    let presets = json(&url, &["presets", "list"]);
    let preset = &presets["presets"][0];
    assert_eq!(preset["name"], "tde-kp");
    assert!(preset["best"]["value"].as_f64().unwrap() < preset["start"]["value"].as_f64().unwrap());
    assert_eq!(preset["history"][0]["phase"], "start");
    let kp = preset["values"][0].as_f64().unwrap();
    let created = json(&url, &["controllers", "create", "--preset", "tde-kp"]);
    let text = ctl(
        &url,
        &["controllers", "get", created["id"].as_str().unwrap()],
    );
    let text = String::from_utf8_lossy(&text.stdout);
    assert!(text.contains("TDE-LINEAR"), "{text}");
    assert_eq!(
        created["gains"]["kp"],
        serde_json::json!([kp, kp]),
        "{created}"
    );
    let history = ctl(&url, &["presets", "get", "tde-kp"]);
    let history = String::from_utf8_lossy(&history.stdout);
    assert!(
        history.contains("PHASE") && history.contains("cma-es"),
        "{history}"
    );
    // The preset is no longer free, and a missing one is named.
    let e = failing(&url, &["tune", "start", spec.to_str().unwrap()], 1);
    assert!(e.contains("preset `tde-kp` exists"), "{e}");
    let e = failing(&url, &["controllers", "create", "--preset", "nope"], 1);
    assert!(e.contains("preset `nope` not found"), "{e}");
    let e = failing(&url, &["controllers", "create"], 2);
    assert!(e.contains("--law"), "{e}");
}
