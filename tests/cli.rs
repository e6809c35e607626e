//! End-to-end tests of `ckcmctl` against the real `ckcmd` (found next to `ckcmctl` in
//! the target directory; `cargo test --workspace` builds both), on an ephemeral port.

#[path = "support/certs.rs"]
mod certs;

use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Child, Command, Output, Stdio};

use serde_json::Value;

struct Daemon {
    child: Child,
    url: String,
    dir: PathBuf,
}

impl Drop for Daemon {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

fn ckcmd_path() -> PathBuf {
    let path = PathBuf::from(env!("CARGO_BIN_EXE_ckcmctl")).with_file_name("ckcmd");
    assert!(
        path.exists(),
        "{} is missing: run `cargo build -p ckcm-server --bin ckcmd` (cargo test --workspace builds it)",
        path.display()
    );
    path
}

fn ctl(url: &str, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ckcmctl"))
        .arg("--server")
        .arg(url)
        .args(args)
        .output()
        .expect("ckcmctl runs")
}

fn json_of(out: &Output) -> Value {
    assert!(
        out.status.success(),
        "exit {:?}: {}",
        out.status.code(),
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("not JSON ({e}): {}", String::from_utf8_lossy(&out.stdout)))
}

/// Starts ckcmd on 127.0.0.1:0 with `args` and returns it with its bound address (from
/// the readiness line it prints once it listens).
fn launch(args: &[&std::ffi::OsStr]) -> (Child, String) {
    let mut child = Command::new(ckcmd_path())
        .args(["--listen", "127.0.0.1:0"])
        .args(args)
        .env("RUST_LOG", "warn")
        .stdout(Stdio::piped())
        .spawn()
        .expect("ckcmd starts");
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let addr = line
        .trim()
        .strip_prefix("ckcmd listening on ")
        .expect("readiness line")
        .to_owned();
    (child, addr)
}

/// Waits until `health` (ckcmctl's arguments) reports SERVING at `url`.
fn wait_serving(url: &str, health: &[&str]) {
    for attempt in 0.. {
        let out = ctl(url, health);
        if out.status.success() && json_of(&out)["status"] == "SERVING" {
            return;
        }
        assert!(attempt < 200, "ckcmd at {url} never reported SERVING");
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
}

fn start(name: &str) -> Daemon {
    let dir = std::env::temp_dir().join(format!("ckcm-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let (child, addr) = launch(&["--data-dir".as_ref(), dir.as_os_str()]);
    let url = format!("http://{addr}");
    // Ready when the daemon's health service says so, through the CLI itself.
    wait_serving(&url, &["--output", "json", "health"]);
    Daemon { child, url, dir }
}

#[test]
fn paper_json_has_five_laws_whose_numbers_are_the_daemons() {
    let d = start("paper");
    let report = json_of(&ctl(&d.url, &["paper", "--json", "--duration", "0.5"]));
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
    let runs = json_of(&ctl(&d.url, &["--output", "json", "runs", "list"]));
    let runs = runs["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 5);
    for (scheme, run) in schemes.iter().zip(runs) {
        assert_eq!(run["end_reason"], "END_REASON_COMPLETED");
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
        &d.url,
        &["paper", "--json", "--duration", "0.5", "--substeps", "10"],
    ));
    assert_eq!(ten["schemes"], report["schemes"]);
    let one = json_of(&ctl(
        &d.url,
        &["paper", "--json", "--duration", "0.5", "--substeps", "1"],
    ));
    assert_ne!(
        one["schemes"][1]["aate_mm"],
        report["schemes"][1]["aate_mm"]
    );
    assert_eq!(
        ctl(&d.url, &["paper", "--substeps", "0"]).status.code(),
        Some(2)
    );
    let tables = ctl(&d.url, &["paper", "--duration", "0.2"]);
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
    let out = ctl(&d.url, &["runs", "get", "run-404"]);
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("NOT_FOUND") && stderr.contains("run-404"),
        "{stderr}"
    );
    let out = ctl(
        &d.url,
        &[
            "controllers",
            "create",
            "--law",
            "syn-tde-nftsmc",
            "--rig",
            "nope",
        ],
    );
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("NOT_FOUND"));
    for args in [
        &["runs"][..],
        &["controllers", "create", "--law", "bogus"],
        &["runs", "start"],
        &["paper", "--switching", "sat:-1"],
    ] {
        let out = ctl(&d.url, args);
        assert_eq!(
            out.status.code(),
            Some(2),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let created = json_of(&ctl(
        &d.url,
        &[
            "--output",
            "json",
            "controllers",
            "create",
            "--law",
            "syn-tde-nftsmc",
        ],
    ));
    let id = created["id"].as_str().unwrap();
    let out = ctl(&d.url, &["controllers", "set", id, "--set", "p2=10"]);
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("INVALID_ARGUMENT") && stderr.contains("spec.gains.syn_tde_nftsmc.p2"),
        "{stderr}"
    );
    let out = ctl("http://127.0.0.1:1", &["--timeout", "2", "rigs", "list"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot reach"));
}

#[test]
fn every_command_prints_one_json_document() {
    let d = start("json");
    let j = |args: &[&str]| {
        let mut all = vec!["--output", "json"];
        all.extend_from_slice(args);
        json_of(&ctl(&d.url, &all))
    };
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
    let csv_path = d.dir.join("run.csv");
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

/// The files a command says it wrote: `wrote PATH (W × H px)` lines.
fn stated_files(text: &str) -> Vec<(PathBuf, u32, u32)> {
    text.lines()
        .filter_map(|l| {
            let rest = l.strip_prefix("wrote ")?;
            let (path, size) = rest.rsplit_once(" (")?;
            let (w, h) = size.strip_suffix(" px)")?.split_once(" × ")?;
            Some((PathBuf::from(path), w.parse().ok()?, h.parse().ok()?))
        })
        .collect()
}

/// The paper's law colours as the figures draw them (legend swatches are solid).
const LAW_COLOURS: [[u8; 3]; 5] = [
    [214, 39, 40],
    [255, 127, 14],
    [44, 160, 44],
    [31, 119, 180],
    [148, 103, 189],
];

/// Ten files, five SVG that parse as XML with the stated size and the laws' names, five
/// PNG with a valid header, the stated size, and the laws' colours in their pixels.
fn check_figures(files: &[(PathBuf, u32, u32)], labels: &[&str]) {
    assert_eq!(files.len(), 10, "{files:?}");
    let stems: Vec<String> = files
        .iter()
        .map(|(p, _, _)| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    for figure in 5..=9 {
        for ext in ["svg", "png"] {
            assert_eq!(
                stems
                    .iter()
                    .filter(|s| s.starts_with(&format!("fig{figure}_")) && s.ends_with(ext))
                    .count(),
                1,
                "fig{figure} .{ext} in {stems:?}"
            );
        }
    }
    for (path, w, h) in files {
        let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert!(
            bytes.len() > 10_000,
            "{} is {} bytes",
            path.display(),
            bytes.len()
        );
        if path.extension().unwrap() == "svg" {
            let text = String::from_utf8(bytes).expect("SVG is UTF-8");
            let doc = roxmltree::Document::parse(&text)
                .unwrap_or_else(|e| panic!("{} is not XML: {e}", path.display()));
            let root = doc.root_element();
            assert_eq!(root.tag_name().name(), "svg");
            assert_eq!(root.attribute("width"), Some(w.to_string().as_str()));
            assert_eq!(root.attribute("height"), Some(h.to_string().as_str()));
            let texts: String = doc
                .descendants()
                .filter_map(|n| n.text())
                .collect::<Vec<_>>()
                .join("|");
            for label in labels {
                assert!(texts.contains(label), "{}: no `{label}`", path.display());
            }
            assert!(texts.contains("(mm)") || texts.contains("(N)"), "no unit");
        } else {
            assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{}", path.display());
            assert_eq!(&bytes[12..16], b"IHDR");
            let width = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
            let height = u32::from_be_bytes(bytes[20..24].try_into().unwrap());
            assert_eq!((width, height), (*w, *h), "{}", path.display());
            let img = image::load_from_memory(&bytes).unwrap().to_rgb8();
            assert_eq!(img.dimensions(), (*w, *h));
            let fig8 = path.to_string_lossy().contains("fig8");
            for (i, c) in LAW_COLOURS.iter().enumerate().take(labels.len()) {
                // LINEAR has no estimator, so Figure 8 has no line of it.
                if fig8 && labels[i] == "LINEAR" {
                    continue;
                }
                let n = img.pixels().filter(|p| p.0 == *c).count();
                assert!(
                    n > 100,
                    "{}: colour {c:?} of {} on {n} pixels",
                    path.display(),
                    labels[i]
                );
            }
        }
    }
}

const LABELS: [&str; 5] = [
    "LINEAR",
    "TDE-LINEAR",
    "Syn-TDE-LINEAR",
    "Syn-TDE-SMC",
    "Syn-TDE-NFTSMC",
];

#[test]
fn paper_out_and_plot_write_the_five_figures_as_svg_and_png() {
    let d = start("figures");
    let out_dir = d.dir.join("figures");
    let out = ctl(
        &d.url,
        &[
            "paper",
            "--duration",
            "1",
            "--out",
            out_dir.to_str().unwrap(),
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("Table 3"));
    let files = stated_files(&String::from_utf8_lossy(&out.stderr));
    check_figures(&files, &LABELS);
    assert!(files.iter().all(|(p, _, _)| p.starts_with(&out_dir)));

    // The same figures from the recordings, through `plot`, as JSON.
    let runs = json_of(&ctl(&d.url, &["--output", "json", "runs", "list"]));
    let ids: Vec<&str> = runs["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["id"].as_str().unwrap())
        .collect();
    let plot_dir = d.dir.join("plot");
    let mut args = vec!["--output", "json", "plot"];
    args.extend(&ids);
    args.extend(["--out", plot_dir.to_str().unwrap()]);
    let listed = json_of(&ctl(&d.url, &args));
    let files: Vec<(PathBuf, u32, u32)> = listed["files"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| {
            (
                PathBuf::from(f["path"].as_str().unwrap()),
                f["width"].as_u64().unwrap() as u32,
                f["height"].as_u64().unwrap() as u32,
            )
        })
        .collect();
    check_figures(&files, &LABELS);

    // One run: its law is the only line.
    let single = ctl(
        &d.url,
        &["plot", ids[4], "--out", d.dir.join("one").to_str().unwrap()],
    );
    assert!(
        single.status.success(),
        "{}",
        String::from_utf8_lossy(&single.stderr)
    );
    check_figures(
        &stated_files(&String::from_utf8_lossy(&single.stdout)),
        &["Syn-TDE-NFTSMC"],
    );
    let missing = ctl(
        &d.url,
        &["plot", "run-404", "--out", plot_dir.to_str().unwrap()],
    );
    assert_eq!(missing.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&missing.stderr).contains("NOT_FOUND"));
    let usage = ctl(&d.url, &["plot", ids[0]]);
    assert_eq!(usage.status.code(), Some(2), "--out is required");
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
    let named = ctl(
        "http://127.0.0.1:1",
        &["--timeout", "2", "paper", "--duration", "0.2"],
    );
    assert_eq!(named.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&named.stderr);
    assert!(
        stderr.contains("cannot reach") && !stderr.contains("private"),
        "{stderr}"
    );
}

#[test]
fn runs_start_takes_every_trajectory_kind_and_simulation_option() {
    let d = start("trajectories");
    let j = |args: &[&str]| {
        let mut all = vec!["--output", "json"];
        all.extend_from_slice(args);
        json_of(&ctl(&d.url, &all))
    };
    let c = j(&["controllers", "create", "--law", "syn-tde-linear"]);
    let id = c["id"].as_str().unwrap().to_owned();
    let kinds: [&[&str]; 5] = [
        &["--trajectory", "paper"],
        &["--trajectory", "circle", "--radius", "0.03"],
        &[
            "--trajectory",
            "line",
            "--from",
            "0.3683,-0.4683",
            "--to",
            "0.40,-0.45",
            "--move-duration",
            "0.2",
        ],
        &[
            "--trajectory",
            "minimum-jerk",
            "--from",
            "0.3683,-0.4683",
            "--to",
            "0.40,-0.45",
            "--move-duration",
            "0.2",
        ],
        &[
            "--trajectory",
            "waypoints",
            "--waypoint",
            "0:0.3683,-0.4683",
            "--waypoint",
            "0.2:0.38,-0.46",
        ],
    ];
    let mut aate = Vec::new();
    for kind in kinds {
        let mut args = vec!["runs", "start", "--controller", &id, "--duration", "0.3"];
        args.extend_from_slice(kind);
        let run = j(&args);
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
        let run = j(&[
            "runs",
            "start",
            "--controller",
            &id,
            "--duration",
            "0.3",
            "--step-force",
            "5,-5",
            "--step-start",
            "0.1",
            "--noise-std",
            "0.2,0.2",
            "--seed",
            seed,
            "--mass-scale",
            "1.1",
        ]);
        j(&["runs", "wait", run["id"].as_str().unwrap()])["metrics"]["aate_mm"].clone()
    };
    let a = disturbed("3");
    assert_ne!(a, aate[0]);
    assert_eq!(a, disturbed("3"));
    assert_ne!(a, disturbed("4"));
    // The daemon names the field of a path that leaves the workspace.
    let out = ctl(
        &d.url,
        &[
            "runs",
            "start",
            "--controller",
            &id,
            "--duration",
            "0.3",
            "--trajectory",
            "line",
            "--from",
            "0.3683,-0.4683",
            "--to",
            "0.3683,0.2",
            "--move-duration",
            "0.1",
        ],
    );
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("INVALID_ARGUMENT") && stderr.contains("trajectory"),
        "{stderr}"
    );
    // What the CLI cannot even form is a usage error.
    let out = ctl(
        &d.url,
        &["runs", "start", "--controller", &id, "--trajectory", "line"],
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--from: required"));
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
    let d = start("follow");
    let j = |args: &[&str]| {
        let mut all = vec!["--output", "json"];
        all.extend_from_slice(args);
        json_of(&ctl(&d.url, &all))
    };
    let c = j(&["controllers", "create", "--law", "syn-tde-linear"]);
    let id = c["id"].as_str().unwrap().to_owned();
    let run = j(&["runs", "start", "--controller", &id, "--duration", "2"]);
    let drawn = on_terminal(
        &d.url,
        &[
            "runs",
            "follow",
            run["id"].as_str().unwrap(),
            "--from-start",
        ],
    );
    assert!(drawn.contains("/2000 ticks"), "no progress bar:\n{drawn}");
    assert!(
        drawn.contains("ended: 20 samples received, 0 lost"),
        "{drawn}"
    );
    assert!(drawn.contains("COMPLETED"), "{drawn}");
    let run = j(&[
        "runs",
        "start",
        "--controller",
        &id,
        "--duration",
        "0.5",
        "--clock",
        "realtime",
    ]);
    let drawn = on_terminal(
        &d.url,
        &[
            "runs",
            "follow",
            run["id"].as_str().unwrap(),
            "--from-start",
            "--decimation",
            "10",
        ],
    );
    assert!(
        drawn.contains("rms (") && drawn.contains("max |e| ("),
        "no live errors:\n{drawn}"
    );
    assert!(drawn.contains("ended: 50 samples received"), "{drawn}");
    // Without a terminal: one plain line per batch.
    let run = j(&["runs", "start", "--controller", &id, "--duration", "0.2"]);
    let plain = ctl(
        &d.url,
        &[
            "runs",
            "follow",
            run["id"].as_str().unwrap(),
            "--from-start",
            "--decimation",
            "10",
        ],
    );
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

/// A daemon with `[tls]` and `[auth]`, reachable as `https://127.0.0.1:PORT`; ready when
/// its health answers through ckcmctl over TLS.
fn start_tls(name: &str, pki: &certs::Pki, mtls: bool) -> Daemon {
    let dir = std::env::temp_dir().join(format!("ckcm-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let config = dir.join("ckcmd.toml");
    std::fs::write(
        &config,
        format!(
            "[tls]\ncert_path = {:?}\nkey_path = {:?}\n{}\n[[auth.tokens]]\nname = \"alice\"\nrole = \"operator\"\ntoken = \"{TLS_OPERATOR}\"\n\n[[auth.tokens]]\nname = \"dash\"\nrole = \"viewer\"\ntoken = \"{TLS_VIEWER}\"\n",
            pki.server_cert,
            pki.server_key,
            if mtls {
                format!("client_ca_path = {:?}\n", pki.ca)
            } else {
                String::new()
            }
        ),
    )
    .unwrap();
    let data = dir.join("data");
    let (child, addr) = launch(&[
        "--config".as_ref(),
        config.as_os_str(),
        "--data-dir".as_ref(),
        data.as_os_str(),
    ]);
    let url = format!("https://{addr}");
    let ca = pki.ca.to_str().unwrap();
    let mut health = vec!["--ca-cert", ca, "--output", "json", "health"];
    if mtls {
        health.extend([
            "--client-cert",
            pki.client_cert.to_str().unwrap(),
            "--client-key",
            pki.client_key.to_str().unwrap(),
        ]);
    }
    wait_serving(&url, &health);
    Daemon { child, url, dir }
}

const TLS_OPERATOR: &str = "cli-operator-token-0123456789";
const TLS_VIEWER: &str = "cli-viewer-token-0123456789";

#[test]
fn tokens_and_tls_through_ckcmctl() {
    let pki_dir = std::env::temp_dir().join(format!("ckcm-cli-{}-pki", std::process::id()));
    let pki = certs::generate(&pki_dir);
    let d = start_tls("tls", &pki, false);
    let ca = pki.ca.to_str().unwrap();
    let code_and_err = |url: &str, args: &[&str]| {
        let out = ctl(url, args);
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };

    // --ca-cert and --token: a viewer reads, an operator commands.
    let rigs = json_of(&ctl(
        &d.url,
        &[
            "--ca-cert",
            ca,
            "--token",
            TLS_VIEWER,
            "--output",
            "json",
            "rigs",
            "list",
        ],
    ));
    assert_eq!(rigs["rigs"][0]["id"], "sim0");
    let created = json_of(&ctl(
        &d.url,
        &[
            "--ca-cert",
            ca,
            "--token",
            TLS_OPERATOR,
            "--tls-domain",
            "localhost",
            "--output",
            "json",
            "controllers",
            "create",
            "--law",
            "linear",
        ],
    ));
    assert!(created["id"].as_str().unwrap().starts_with("ctl-"));

    // Server refusals are exit 1 with the status.
    let (code, err) = code_and_err(&d.url, &["--ca-cert", ca, "rigs", "list"]);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("UNAUTHENTICATED: missing bearer token"),
        "{err}"
    );
    let (code, err) = code_and_err(
        &d.url,
        &[
            "--ca-cert",
            ca,
            "--token",
            TLS_VIEWER,
            "controllers",
            "create",
            "--law",
            "linear",
        ],
    );
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("PERMISSION_DENIED: token `dash` has role viewer; /ckcm.v1.ControllerService/CreateController needs operator"),
        "{err}"
    );

    // A certificate the client cannot verify: a clear TLS error, exit 1.
    let (code, err) = code_and_err(
        &d.url,
        &[
            "--ca-cert",
            pki.other_ca.to_str().unwrap(),
            "--token",
            TLS_VIEWER,
            "rigs",
            "list",
        ],
    );
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("TLS with https://") && err.contains("--ca-cert"),
        "{err}"
    );
    let (code, err) = code_and_err(
        &d.url,
        &[
            "--ca-cert",
            ca,
            "--tls-domain",
            "elsewhere.invalid",
            "health",
        ],
    );
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("TLS with https://"), "{err}");

    // Files that cannot be read, a lone half of a pair, TLS flags on http://: exit 2.
    for (args, flag) in [
        (
            &["--ca-cert", "/nonexistent/ca.pem", "health"][..],
            "--ca-cert /nonexistent/ca.pem: cannot read",
        ),
        (
            &[
                "--ca-cert",
                ca,
                "--client-cert",
                "/nonexistent/c.pem",
                "--client-key",
                ca,
                "health",
            ],
            "--client-cert /nonexistent/c.pem: cannot read",
        ),
        (
            &["--ca-cert", ca, "--client-cert", ca, "health"],
            "--client-cert: needs --client-key",
        ),
        (
            &["--ca-cert", pki.client_key.to_str().unwrap(), "health"],
            "holds no PEM certificate",
        ),
    ] {
        let (code, err) = code_and_err(&d.url, args);
        assert_eq!(code, Some(2), "{args:?}: {err}");
        assert!(err.contains(flag), "{args:?}: {err}");
    }
    // Plaintext against the TLS port fails, with a hint.
    let plain = d.url.replace("https://", "http://");
    let (code, err) = code_and_err(&plain, &["--token", TLS_VIEWER, "rigs", "list"]);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("use an https:// --server"), "{err}");
    let out = ctl("http://127.0.0.1:1", &["--ca-cert", ca, "health"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&out.stderr)
            .contains("--ca-cert: TLS options need an https:// --server"),
        "{out:?}"
    );
    drop(d);

    // A daemon that requires client certificates: --client-cert and --client-key get in
    // (start_tls waits for health that way); without them the call fails with exit 1.
    let d = start_tls("mtls", &pki, true);
    let (code, err) = code_and_err(
        &d.url,
        &["--ca-cert", ca, "--token", TLS_VIEWER, "rigs", "list"],
    );
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("CertificateRequired") || err.contains("transport error"),
        "{err}"
    );
    let out = ctl(
        &d.url,
        &[
            "--ca-cert",
            ca,
            "--client-cert",
            pki.client_cert.to_str().unwrap(),
            "--client-key",
            pki.client_key.to_str().unwrap(),
            "--token",
            TLS_VIEWER,
            "rigs",
            "list",
        ],
    );
    assert!(out.status.success(), "{out:?}");
    drop(d);
    let _ = std::fs::remove_dir_all(&pki_dir);
}

#[test]
fn estop_reset_leases_and_the_follow_heartbeat_through_ckcmctl() {
    let d = start("safety");
    let j = |args: &[&str]| {
        let mut all = vec!["--output", "json"];
        all.extend_from_slice(args);
        json_of(&ctl(&d.url, &all))
    };
    let id = j(&["controllers", "create", "--law", "syn-tde-nftsmc"])["id"]
        .as_str()
        .unwrap()
        .to_owned();
    // `runs follow` heartbeats: a 1 s REALTIME run with a 0.1 s window completes.
    let run = j(&[
        "runs",
        "start",
        "--controller",
        &id,
        "--clock",
        "realtime",
        "--duration",
        "1",
        "--heartbeat-window",
        "0.1",
    ]);
    assert_eq!(run["heartbeat_window_s"], 0.1);
    let run_id = run["id"].as_str().unwrap().to_owned();
    let followed = j(&["runs", "follow", &run_id]);
    assert_eq!(
        followed["run"]["end_reason"], "END_REASON_COMPLETED",
        "{followed}"
    );
    // Without a follower the same run halts one window in, and latches the rig.
    let run = j(&[
        "runs",
        "start",
        "--controller",
        &id,
        "--clock",
        "realtime",
        "--duration",
        "5",
        "--heartbeat-window",
        "0.1",
    ]);
    let run_id = run["id"].as_str().unwrap().to_owned();
    let ended = j(&["runs", "wait", &run_id]);
    assert_eq!(ended["end_reason"], "END_REASON_HEARTBEAT_LOST", "{ended}");
    assert_eq!(ended["halt"]["rule"], "HALT_RULE_HEARTBEAT_LOST");
    assert!(ended["ticks_done"].as_u64().unwrap() < 1000, "{ended}");
    let refused = ctl(
        &d.url,
        &["runs", "start", "--controller", &id, "--duration", "0.1"],
    );
    assert_eq!(refused.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(
        stderr.starts_with("error: FAILED_PRECONDITION: rig `sim0` is latched"),
        "{stderr}"
    );
    assert_eq!(j(&["reset", "sim0"])["state"], "RIG_STATE_IDLE");
    // E-stop: latched on the rig with who pressed it, until reset.
    let stopped = j(&["estop", "--by", "carol"]);
    assert_eq!(stopped["rigs"][0]["state"], "RIG_STATE_ESTOPPED");
    assert_eq!(stopped["rigs"][0]["estop"]["by"], "carol");
    let refused = ctl(
        &d.url,
        &["runs", "start", "--controller", &id, "--duration", "0.1"],
    );
    assert!(String::from_utf8_lossy(&refused.stderr).contains("e-stopped (by `carol`"));
    assert_eq!(j(&["reset", "sim0"])["state"], "RIG_STATE_IDLE");
    // Leases: the holder is named to others; --lease lets the holder command.
    let lease = j(&[
        "lease",
        "acquire",
        "sim0",
        "--holder",
        "alice",
        "--lease-timeout",
        "30",
    ]);
    let lease_id = lease["lease_id"].as_str().unwrap().to_owned();
    let other = ctl(&d.url, &["lease", "acquire", "sim0", "--holder", "bob"]);
    assert_eq!(other.status.code(), Some(1));
    let text = String::from_utf8_lossy(&other.stderr);
    assert!(text.contains("leased by `alice`"), "{text}");
    let without = ctl(
        &d.url,
        &["runs", "start", "--controller", &id, "--duration", "0.1"],
    );
    assert_eq!(without.status.code(), Some(1));
    let with = j(&[
        "--lease",
        &lease_id,
        "runs",
        "start",
        "--controller",
        &id,
        "--duration",
        "0.1",
    ]);
    assert_eq!(with["lease_id"], lease_id.as_str());
    assert_eq!(
        j(&["runs", "wait", with["id"].as_str().unwrap()])["end_reason"],
        "END_REASON_COMPLETED"
    );
    assert_eq!(j(&["lease", "retain", &lease_id])["holder"], "alice");
    let taken = j(&["lease", "acquire", "sim0", "--holder", "bob", "--take-over"]);
    assert_eq!(taken["taken_over_from"], "alice");
    let stale = ctl(&d.url, &["lease", "retain", &lease_id]);
    assert_eq!(stale.status.code(), Some(1));
    assert_eq!(
        j(&["lease", "release", taken["lease_id"].as_str().unwrap()])["released"],
        taken["lease_id"]
    );
}
