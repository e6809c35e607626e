//! The `ckcm-sweep` binary on a plan cut in 3 shards: each shard run as a Kubernetes
//! pod would (one by `--shard`, one by `JOB_COMPLETION_INDEX`), reduced, gives the file
//! of the whole plan run on one machine, byte for byte; `reduce` refuses a missing or
//! foreign shard; bad usage exits 64 naming the flag.

use std::path::{Path, PathBuf};
use std::process::Command;

use ckcm_control::LawKind;
use ckcm_sweep::results;
use ckcm_sweep::{Axis, AxisValues, PointSetup, SweepPlan, Value};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ckcm-shards-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn plan(shards: u64) -> SweepPlan {
    let mut plan = SweepPlan::product(
        PointSetup::paper(LawKind::SynTdeNftsmc, 0.3),
        vec![
            Axis {
                target: "gains.ksw".into(),
                values: Some(AxisValues::Log {
                    from: 1.0,
                    to: 30.0,
                    count: 4,
                }),
            },
            Axis {
                target: "switching".into(),
                values: Some(AxisValues::List {
                    values: vec![Value::Text("sign".into()), Value::Text("sat:0.05".into())],
                }),
            },
        ],
    );
    plan.shards = shards;
    plan
}

fn sweep(args: &[&str], env: Option<(&str, &str)>) -> std::process::Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_ckcm-sweep"));
    cmd.args(args).env_remove("JOB_COMPLETION_INDEX");
    if let Some((k, v)) = env {
        cmd.env(k, v);
    }
    cmd.output().unwrap()
}

fn write_plan(dir: &Path, plan: &SweepPlan) -> String {
    let path = dir.join("plan.json");
    std::fs::write(&path, serde_json::to_string_pretty(plan).unwrap()).unwrap();
    path.to_str().unwrap().to_owned()
}

#[test]
fn three_shards_reduced_are_the_single_machine_file_byte_for_byte() {
    let dir = scratch("three");
    let plan_path = write_plan(&dir, &plan(3));
    let shards = dir.join("shards");
    let out = shards.to_str().unwrap();
    for (shard, env) in [
        ("0", None),
        ("2", None),
        ("1", Some(("JOB_COMPLETION_INDEX", "1"))),
    ] {
        let args: Vec<&str> = match env {
            None => vec![
                "--plan",
                &plan_path,
                "--shard",
                shard,
                "--out",
                out,
                "--workers",
                "2",
            ],
            Some(_) => vec!["--plan", &plan_path, "--out", out, "--workers", "1"],
        };
        let o = sweep(&args, env);
        let stdout = String::from_utf8_lossy(&o.stdout);
        assert!(
            o.status.success(),
            "shard {shard}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(
            stdout.contains(&format!("shard {shard}: points ")),
            "{stdout}"
        );
        assert!(shards.join(format!("shard-{shard}.jsonl")).exists());
    }
    // A shard run again (a retried pod) finds its file complete and leaves it.
    let again = sweep(&["--plan", &plan_path, "--shard", "1", "--out", out], None);
    assert!(String::from_utf8_lossy(&again.stdout).contains("shard 1 already complete"));
    let whole = dir.join("whole");
    let o = sweep(
        &[
            "--plan",
            &plan_path,
            "--all",
            "--out",
            whole.to_str().unwrap(),
        ],
        None,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("all: points 0..8"));
    let checked = plan(3).check().unwrap();
    let reduced = results::reduce(&checked, &shards, &dir.join("reduced.jsonl")).unwrap();
    let a = std::fs::read(reduced).unwrap();
    let b = std::fs::read(whole.join("results.jsonl")).unwrap();
    assert_eq!(
        a.iter().filter(|c| **c == b'\n').count(),
        9,
        "a header and 8 rows"
    );
    assert!(
        a == b,
        "the reduced file differs from the single-machine one"
    );
    // The shards' sizes: 8 points in 3 shards.
    let lines = |s: u64| {
        std::fs::read_to_string(results::shard_file(&shards, s))
            .unwrap()
            .lines()
            .count()
            - 1
    };
    assert_eq!((lines(0), lines(1), lines(2)), (2, 3, 3));
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn reduce_refuses_a_missing_or_foreign_shard_and_leaves_no_file() {
    let dir = scratch("refuse");
    let plan_path = write_plan(&dir, &plan(2));
    let shards = dir.join("shards");
    let o = sweep(
        &[
            "--plan",
            &plan_path,
            "--shard",
            "0",
            "--out",
            shards.to_str().unwrap(),
        ],
        None,
    );
    assert!(o.status.success());
    let checked = plan(2).check().unwrap();
    let out = dir.join("reduced.jsonl");
    let e = results::reduce(&checked, &shards, &out)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("shard-1.jsonl") && e.contains("No such file"),
        "{e}"
    );
    assert!(!out.exists() && !results::partial_path(&out).exists());
    // Shard 1 of another plan (other ksw values) in its place.
    let mut other = plan(2);
    other.axes[0].values = Some(AxisValues::Log {
        from: 2.0,
        to: 30.0,
        count: 4,
    });
    let other_dir = scratch("refuse-other");
    let other_path = write_plan(&other_dir, &other);
    let o = sweep(
        &[
            "--plan",
            &other_path,
            "--shard",
            "1",
            "--out",
            shards.to_str().unwrap(),
        ],
        None,
    );
    assert!(o.status.success());
    let e = results::reduce(&checked, &shards, &out)
        .unwrap_err()
        .to_string();
    assert!(e.contains("its header is not shard 1 of this plan"), "{e}");
    assert!(!out.exists());
    let _ = std::fs::remove_dir_all(dir);
    let _ = std::fs::remove_dir_all(other_dir);
}

#[test]
fn bad_usage_exits_64_naming_the_flag() {
    let dir = scratch("usage");
    let plan_path = write_plan(&dir, &plan(3));
    let cases: [(&[&str], &str); 4] = [
        (
            &["--plan", &plan_path],
            "--shard: the plan has 3 shards; name one",
        ),
        (
            &["--plan", &plan_path, "--shard", "3"],
            "--shard: must be below the plan's 3 shards, got 3",
        ),
        (
            &["--plan", &plan_path, "--shard", "0", "--workers", "0"],
            "--workers: must be ≥ 1, got 0",
        ),
        (
            &["--plan", "/nonexistent/plan.json", "--all"],
            "--plan /nonexistent/plan.json: ",
        ),
    ];
    for (args, message) in cases {
        let o = sweep(args, None);
        assert_eq!(o.status.code(), Some(64), "{args:?}");
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert!(stderr.contains(message), "{args:?}: {stderr}");
    }
    let mut bad = plan(3);
    bad.axes[1].target = "switchin".into();
    let bad_path = write_plan(&dir, &bad);
    let o = sweep(&["--plan", &bad_path, "--all"], None);
    assert_eq!(o.status.code(), Some(64));
    assert!(
        String::from_utf8_lossy(&o.stderr)
            .contains("axes[1].target: `switchin`: `switchin` is not part of a point's setup")
    );
    let _ = std::fs::remove_dir_all(dir);
}
