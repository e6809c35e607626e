//! A foxglove WebSocket client written in Python (tests/python/foxglove_client.py)
//! against the ckcmd binary: it checks the protocol side (channels, schemas, decoding,
//! order, counted losses, scenes, events) and prints what it received; this side drives
//! the runs over gRPC and compares that with the daemon: every sample it decoded is the
//! recording's sample of that tick, byte for byte, and the events name the update's tick
//! and the stop.
//!
//! The interpreter is `target/python-venv/bin/python` of the workspace (`scripts/test`
//! makes it from tests/python/requirements.txt), or `CKCM_PYTHON`.

use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};

use ckcm_control::LawKind;
use ckcm_proto::v1 as pb;
use ckcm_testkit::child_lines::lines_of;
use ckcm_testkit::exposition::scrape_until;
use ckcm_testkit::{Setup, grpc};
use prost::Message as _;
use serde_json::Value;

/// The Python interpreter the test runs: `CKCM_PYTHON`, else the workspace's venv; a
/// panic naming the command that makes it when there is none or it lacks the packages.
fn python() -> PathBuf {
    if let Some(p) = std::env::var_os("CKCM_PYTHON") {
        return PathBuf::from(p);
    }
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let venv = root.join("target/python-venv/bin/python");
    if let Err(why) = venv_ready(&venv) {
        panic!("{}", no_python_said(&venv, &why));
    }
    venv
}

/// Whether `python` runs and imports what tests/python/requirements.txt brings (the
/// reason when not).
fn venv_ready(python: &std::path::Path) -> Result<(), String> {
    let imports = "import google.protobuf, websockets";
    match Command::new(python).args(["-c", imports]).output() {
        Err(e) => Err(format!("it cannot run ({e})")),
        Ok(out) if !out.status.success() => Err(format!(
            "`{imports}` fails: {}",
            String::from_utf8_lossy(&out.stderr).trim()
        )),
        Ok(_) => Ok(()),
    }
}

/// What the test says when the venv is missing or incomplete.
fn no_python_said(venv: &std::path::Path, why: &str) -> String {
    format!(
        "no Python for the Foxglove client test at {}: {why}; run `scripts/test --setup-only` \
         in the workspace (it makes target/python-venv with tests/python/requirements.txt), \
         or point CKCM_PYTHON at an interpreter with those packages",
        venv.display()
    )
}

#[test]
fn a_missing_venv_is_said_with_the_command_that_makes_it() {
    let dir = ckcm_testkit::ScratchDir::new("foxglove-no-venv");
    let absent = dir.path().join("bin/python");
    let why = venv_ready(&absent).expect_err("no interpreter there");
    let said = no_python_said(&absent, &why);
    assert!(said.contains("it cannot run ("), "{said}");
    assert!(
        said.contains("run `scripts/test --setup-only` in the workspace"),
        "{said}"
    );
    // An interpreter without the packages is refused too, naming the import.
    let bare = std::fs::canonicalize("/bin/sh").unwrap();
    let why = venv_ready(&bare).expect_err("sh does not import websockets");
    assert!(why.contains("import google.protobuf, websockets"), "{why}");
}

fn script() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../tests/python/foxglove_client.py")
}

/// The client process; killed if the test fails before it exits.
struct Client {
    child: Child,
    lines: Receiver<String>,
}

impl Client {
    fn spawn(url: &str, runs: usize) -> Client {
        let mut child = Command::new(python())
            .arg(script())
            .args([
                "--url",
                url,
                "--runs",
                &runs.to_string(),
                "--timeout",
                "240",
            ])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("cannot run {}: {e}", python().display()));
        let lines = lines_of(child.stdout.take().expect("piped"));
        Client { child, lines }
    }

    /// The rest of the first line starting with `prefix`, within `within`; on the
    /// client's exit or the deadline, its stderr in the panic.
    fn line(&mut self, prefix: &str, within: Duration) -> String {
        let deadline = Instant::now() + within;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.lines.recv_timeout(left) {
                Ok(line) => {
                    if let Some(rest) = line.strip_prefix(prefix) {
                        return rest.to_owned();
                    }
                }
                Err(RecvTimeoutError::Timeout) => {
                    self.fail(&format!("no `{prefix}` line within {within:?}"))
                }
                Err(RecvTimeoutError::Disconnected) => {
                    self.fail(&format!("the client exited before its `{prefix}` line"))
                }
            }
        }
    }

    fn fail(&mut self, why: &str) -> ! {
        let _ = self.child.kill();
        let out = std::mem::replace(&mut self.child, Command::new("true").spawn().unwrap())
            .wait_with_output()
            .expect("the client's output");
        panic!(
            "{why}; the Foxglove client ({}): {}",
            out.status,
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

impl Drop for Client {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn hex(text: &str) -> Vec<u8> {
    (0..text.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&text[i..i + 2], 16).expect("hex"))
        .collect()
}

/// What the client reported of one run.
fn kinds(run: &Value) -> Vec<&str> {
    run["events"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["kind"].as_str().unwrap())
        .collect()
}

/// Checks the client's samples of `run_id` against its recording: each decoded sample
/// is the recorded one of its tick, and the ticks are the run's multiples of the
/// decimation but for the ones the server counted lost.
async fn same_as_recording(channel: &tonic::transport::Channel, run: &Value, ended: &pb::Run) {
    let recorded = grpc::recording(channel, &ended.id).await;
    assert_eq!(recorded.len() as u64, ended.ticks_done);
    let decimation = run["decimation"].as_u64().unwrap();
    let ticks: Vec<u64> = run["ticks"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t.as_u64().unwrap())
        .collect();
    let payloads = run["payloads"].as_array().unwrap();
    assert_eq!(ticks.len(), payloads.len());
    for (tick, payload) in ticks.iter().zip(payloads) {
        let live = pb::Sample::decode(hex(payload.as_str().unwrap()).as_slice()).expect("a Sample");
        assert_eq!(live.tick, *tick);
        assert_eq!(
            live, recorded[*tick as usize],
            "tick {tick}: the live sample is not the recorded one"
        );
    }
    let owed = ended.ticks_done.div_ceil(decimation);
    let lost = run["delivery"]["samples_lost"].as_u64().unwrap();
    assert_eq!(
        ticks.len() as u64 + lost,
        owed,
        "received + counted lost = owed"
    );
    assert_eq!(run["delivery"]["tick"].as_u64(), Some(ended.ticks_done));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_python_foxglove_client_decodes_every_sample_in_order_with_scenes_and_events() {
    // A queue that holds both runs whole: any sample missing at the client is then one
    // the server counted lost (the SDK drops a slow client's oldest messages silently).
    let daemon = Setup::new("foxglove-protocol")
        .env("CKCM__FOXGLOVE__CLIENT_QUEUE_MESSAGES", "65536")
        .start_binary(env!("CARGO_BIN_EXE_ckcmd"))
        .await;
    let addr = daemon.foxglove_addr().expect("[foxglove] is on by default");
    let mut client = Client::spawn(&format!("ws://{addr}"), 2);
    let ready: Value =
        serde_json::from_str(&client.line("ready ", Duration::from_secs(60))).unwrap();
    let advertised: Vec<&str> = ready["topics"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t.as_str().unwrap())
        .collect();
    for leaf in ["samples", "events", "scene"] {
        assert!(
            advertised.contains(&format!("/rigs/sim0/{leaf}").as_str()),
            "{advertised:?}"
        );
        assert!(
            advertised.contains(&format!("/{leaf}").as_str()),
            "{advertised:?}"
        );
    }
    assert!(
        !advertised.iter().any(|t| t.ends_with("/link")),
        "a simulated rig has no link channel"
    );
    // The shipped layout reads only topics the live view advertises (and a recording has).
    for topic in super::layout::topics() {
        assert!(
            advertised.contains(&topic.as_str()),
            "the layout's {topic} is not advertised: {advertised:?}"
        );
    }

    // The live view's clients reach the Prometheus series (viewer="foxglove").
    let metrics = daemon.metrics_addr().expect("[metrics] is on by default");
    let viewer = [("viewer", "foxglove")];
    scrape_until(
        metrics,
        "one Foxglove client in the metrics",
        Duration::from_secs(20),
        |e| e.value("ckcm_viewer_clients", &viewer) == Some(1.0),
    )
    .await;

    let channel = daemon.channel().await;
    let controller = grpc::create_preset(&channel, "sim0", grpc::law(LawKind::SynTdeNftsmc)).await;
    // Run A: 2 s of the paper's run, ACCELERATED, to its end.
    let a = grpc::start_run(
        &channel,
        grpc::paper_run(&controller.id, 2.0, pb::Clock::Accelerated, 60.0),
    )
    .await
    .unwrap();
    let a = grpc::wait_run(&channel, &a.id).await;
    assert_eq!(a.end_reason(), pb::EndReason::Completed);
    // Run B: slowed (2000 substeps a tick) so that an update and a stop land mid-run.
    let mut start = grpc::paper_run(&controller.id, 30.0, pb::Clock::Accelerated, 60.0);
    start.simulation = Some(pb::SimulationOptions {
        substeps: 2000,
        ..Default::default()
    });
    let b = grpc::start_run(&channel, start).await.unwrap();
    let spec = grpc::preset_spec(&channel, "sim0", pb::Law::SynTdeSmc).await;
    let update = grpc::update_controller(&channel, None, &controller.id, spec)
        .await
        .unwrap();
    assert!(update.applied_to_run, "the update reached the running loop");
    grpc::stop_run(&channel, &b.id, "").await.unwrap();
    let b = grpc::wait_run(&channel, &b.id).await;
    assert_eq!(b.end_reason(), pb::EndReason::Stopped);

    let summary: Value =
        serde_json::from_str(&client.line("summary ", Duration::from_secs(240))).unwrap();
    let status = client.child.wait().expect("the client exits");
    assert!(status.success(), "{status}");
    // It left; what the server counted lost of the two runs is the metrics' drop count.
    let lost: f64 = summary["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["delivery"]["samples_lost"].as_f64().unwrap())
        .sum();
    let after = scrape_until(
        metrics,
        "no Foxglove client in the metrics",
        Duration::from_secs(20),
        |e| e.value("ckcm_viewer_clients", &viewer) == Some(0.0),
    )
    .await;
    assert_eq!(
        after.get("ckcm_viewer_dropped_samples_total", &viewer),
        lost
    );
    assert!(summary["server"].as_str().unwrap().starts_with("ckcmd "));
    let runs = summary["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 2);
    let (run_a, run_b) = (&runs[0], &runs[1]);
    assert_eq!(
        (run_a["run_id"].as_str(), run_b["run_id"].as_str()),
        (Some(a.id.as_str()), Some(b.id.as_str()))
    );

    // The default 250 Hz of the paper's 1 kHz loop (period 0.9999 ms): every 4th tick.
    assert_eq!(run_a["decimation"], 4);
    assert_eq!(run_a["scene_every"], 32);
    same_as_recording(&channel, run_a, &a).await;
    same_as_recording(&channel, run_b, &b).await;
    // A's 2000 ticks: scenes at the multiples of 32 (63 of them) and its last pose.
    let scenes = run_a["scenes"].as_u64().unwrap();
    let received = run_a["ticks"].as_array().unwrap().len() as u64;
    if received == 500 {
        assert_eq!(
            scenes, 64,
            "scene ticks 0, 32, …, 1984 and the last sample's"
        );
    } else {
        assert!(scenes >= 1, "{scenes}");
    }

    assert_eq!(kinds(run_a), ["manifest", "end", "delivery"]);
    let end_a = &run_a["events"][1];
    assert_eq!(end_a["end"]["reason"], "completed");
    assert_eq!(end_a["tick"].as_u64(), Some(a.ticks_done));
    assert_eq!(run_a["events"][0]["manifest"]["run_id"], a.id.as_str());

    assert_eq!(
        kinds(run_b),
        ["manifest", "update", "halt", "end", "delivery"]
    );
    let events_b = run_b["events"].as_array().unwrap();
    assert_eq!(
        events_b[1]["tick"].as_u64(),
        Some(update.effective_tick),
        "the update's tick"
    );
    assert_eq!(events_b[1]["sequence"], 1);
    assert_eq!(
        events_b[1]["controller"]["law"]["kind"], "syn-tde-smc",
        "{}",
        events_b[1]
    );
    assert_eq!(events_b[2]["halt"]["rule"], "stopped");
    assert_eq!(events_b[3]["end"]["reason"], "stopped");
    assert_eq!(events_b[3]["end"]["updates"], 1);
    // Each event at its tick's time on the run's timeline, as the recording logs it.
    let start_ns = events_b[0]["manifest"]["started_unix_s"].as_f64().unwrap() * 1e9;
    let period = b.period_s;
    let log_times = run_b["event_log_times"].as_array().unwrap();
    let update_at = log_times[1].as_f64().unwrap();
    let expected = start_ns + update.effective_tick as f64 * period * 1e9;
    assert!(
        (update_at - expected).abs() < 2e3,
        "update logged at {update_at}, its tick at {expected}"
    );
}
