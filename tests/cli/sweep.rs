//! `ckcmctl sweep`: a spec file started and followed, its CSV export, its plan cut in 3
//! shards run by `ckcm-sweep`'s engine and reduced by `ckcmctl sweep reduce` into the
//! very file the daemon stored for the same spec, and the spec's errors.

use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use ckcm_testkit::{Daemon, ScratchDir};

use crate::{ctl, failing, json};

const SPEC: &str = r#"
law = "syn-tde-nftsmc"
duration_s = 0.5

[simulation]
mass_scale = 1.1

[[axes]]
target = "gains.ksw"
log = { first = 2.0, last = 20.0, count = 3 }

[[axes]]
target = "switching"
list = ["sign", "sat:0.05"]
"#;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_spec_runs_as_a_sweep_and_its_shards_reduce_to_the_daemons_file() {
    let daemon = Daemon::in_process("cli-sweep").await;
    let url = daemon.url();
    let dir = ScratchDir::new("cli-sweep-files");
    let spec = dir.write("spec.toml", SPEC);
    let spec = spec.to_str().unwrap();
    let out = ctl(&url, &["sweep", "start", spec, "--follow"]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("sweep-000001  completed  6/6   6"),
        "{stdout}"
    );
    let got = json(&url, &["sweep", "get", "sweep-000001"]);
    assert_eq!(got["axes"], serde_json::json!(["gains.ksw", "switching"]));
    assert_eq!(
        (got["done"].as_u64(), got["ticks"].as_u64()),
        (Some(6), Some(3000))
    );
    // The preset made for the spec was deleted once the sweep had copied it.
    assert_eq!(
        json(&url, &["controllers", "list"])["controllers"]
            .as_array()
            .unwrap()
            .len(),
        0
    );

    let csv = ctl(&url, &["sweep", "export", "sweep-000001"]);
    let csv = String::from_utf8_lossy(&csv.stdout);
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 7);
    assert!(
        lines[0].starts_with("index,gains.ksw,switching,outcome,ticks,"),
        "{}",
        lines[0]
    );
    assert!(
        lines[2].starts_with("1,2,sat:0.05,completed,500,"),
        "{}",
        lines[2]
    );

    let plan = dir.join("plan.json");
    let planned = json(
        &url,
        &[
            "sweep",
            "plan",
            spec,
            "--shards",
            "3",
            "--out",
            plan.to_str().unwrap(),
        ],
    );
    assert_eq!(
        (planned["points"].as_u64(), planned["shards"].as_u64()),
        (Some(6), Some(3))
    );
    assert_eq!(planned["digest"], got["digest"]);
    // Each shard as a pod runs it (ckcm-sweep's engine, here in the test).
    let checked: ckcm_sweep::SweepPlan =
        serde_json::from_str(&std::fs::read_to_string(&plan).unwrap()).unwrap();
    let checked = checked.check().unwrap();
    let shards = dir.join("shards");
    std::fs::create_dir_all(&shards).unwrap();
    for shard in 0..3 {
        let range = checked.shard_range(shard).unwrap();
        ckcm_sweep::results::run_to_file(
            &checked,
            range,
            1,
            &Arc::new(AtomicBool::new(false)),
            &ckcm_sweep::results::shard_file(&shards, shard),
            |_| {},
        )
        .unwrap()
        .unwrap();
    }
    let reduced = dir.join("reduced.jsonl");
    let r = json(
        &url,
        &[
            "sweep",
            "reduce",
            shards.to_str().unwrap(),
            "--plan",
            plan.to_str().unwrap(),
            "--out",
            reduced.to_str().unwrap(),
        ],
    );
    assert_eq!(r["points"].as_u64(), Some(6));
    let stored = dir.join("stored.jsonl");
    let out = ctl(
        &url,
        &[
            "sweep",
            "export",
            "sweep-000001",
            "--format",
            "jsonl",
            "--out",
            stored.to_str().unwrap(),
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        std::fs::read(&reduced).unwrap(),
        std::fs::read(&stored).unwrap(),
        "shards reduced = the daemon's file"
    );
    // The stored rows drawn: AATE against the switching gain, one line for the file.
    let figure = dir.join("ksw");
    let drawn = json(
        &url,
        &[
            "sweep",
            "plot",
            stored.to_str().unwrap(),
            "--x",
            "gains.ksw",
            "--out",
            figure.to_str().unwrap(),
        ],
    );
    // Two axes: a line per value of the second (switching), three points each, and x in
    // log for the log axis.
    let lines = drawn["lines"].as_array().unwrap();
    let labels: Vec<&str> = lines.iter().map(|l| l["label"].as_str().unwrap()).collect();
    assert_eq!(
        labels,
        ["stored: switching = sign", "stored: switching = sat:0.05"]
    );
    assert!(
        lines.iter().all(|l| l["points"].as_u64() == Some(3)),
        "{drawn}"
    );
    assert_eq!(drawn["log_x"], true);
    let svg = std::fs::read_to_string(dir.join("ksw.svg")).unwrap();
    assert!(
        svg.starts_with("<svg") && svg.contains("mean AATE"),
        "{}",
        &svg[..200.min(svg.len())]
    );
    let doc = roxmltree::Document::parse(&svg).unwrap();
    let texts: Vec<&str> = doc
        .descendants()
        .filter_map(|n| n.text())
        .map(str::trim)
        .collect();
    for label in labels.iter().chain(&["gains.ksw (log)"]) {
        assert!(texts.contains(label), "no `{label}` in {texts:?}");
    }
    // Log ticks: the decades' labels between the values 2 and 20, 1e1 among them.
    assert!(texts.contains(&"1.000e1"), "{texts:?}");
    // Each line is drawn in its own colour, as many polylines as lines.
    let strokes: Vec<&str> = doc
        .descendants()
        .filter(|n| n.has_tag_name("polyline") && n.attribute("stroke-width") == Some("2"))
        .filter_map(|n| n.attribute("stroke"))
        .collect();
    assert_eq!(strokes.len(), 2, "{strokes:?}");
    assert_ne!(strokes[0], strokes[1]);
    assert!(dir.join("ksw.png").exists());
    let e = failing(
        &url,
        &[
            "sweep",
            "plot",
            stored.to_str().unwrap(),
            "--x",
            "gains.kz",
            "--out",
            figure.to_str().unwrap(),
        ],
        1,
    );
    assert!(
        e.contains("no axis `gains.kz` (it has gains.ksw, switching)"),
        "{e}"
    );
    // reduce refuses to overwrite.
    let e = failing(
        &url,
        &[
            "sweep",
            "reduce",
            shards.to_str().unwrap(),
            "--plan",
            plan.to_str().unwrap(),
            "--out",
            reduced.to_str().unwrap(),
        ],
        1,
    );
    assert!(e.contains("exists"), "{e}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_bad_spec_file_names_the_key_and_the_daemon_names_the_field() {
    let daemon = Daemon::in_process("cli-sweep-bad").await;
    let url = daemon.url();
    let dir = ScratchDir::new("cli-sweep-bad-files");
    let typo = dir.write("typo.toml", "law = \"linear\"\nduration_s = 1.0\n[[axes]]\ntarget = \"gains.kp\"\nlinaer = { first = 1.0, last = 2.0, count = 2 }\n");
    let e = failing(&url, &["sweep", "start", typo.to_str().unwrap()], 2);
    assert!(e.contains("unknown field `linaer`"), "{e}");
    let both = dir.write(
        "both.toml",
        "duration_s = 1.0\n[[axes]]\ntarget = \"gains.kp\"\nlist = [1.0]\n",
    );
    let e = failing(&url, &["sweep", "start", both.to_str().unwrap()], 2);
    assert!(
        e.contains("give `controller` (an id) or `law` (a preset)"),
        "{e}"
    );
    let bad = dir.write("bad.toml", "law = \"linear\"\nduration_s = 1.0\n[[axes]]\ntarget = \"gains.kp\"\nlinear = { first = 1.0, last = 2.0, count = 0 }\n");
    let e = failing(&url, &["sweep", "start", bad.to_str().unwrap()], 1);
    assert!(
        e.contains("spec.axes[0].values.count: must be between 1 and 1000000, got 0"),
        "{e}"
    );
    assert!(
        e.contains("InvalidArgument")
            || e.contains("invalid argument")
            || e.contains("INVALID_ARGUMENT"),
        "{e}"
    );
}
