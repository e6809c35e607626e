//! The ckcm-plant binary: its readiness line, exit 64 on a bad flag naming it, JSON event
//! lines, SIGTERM → exit 0 with the final counters, the injected crash → exit 3.

mod common;

use std::io::{BufRead, BufReader};
use std::net::SocketAddr;
use std::process::{Child, ChildStdout, Command, Stdio};

use ckcm_rig_protocol::Mode;
use common::{Client, paper_q0};

fn start(args: &[&str]) -> (Child, BufReader<ChildStdout>, SocketAddr) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_ckcm-plant"))
        .args(["--listen", "127.0.0.1:0"])
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut out = BufReader::new(child.stdout.take().unwrap());
    let mut line = String::new();
    out.read_line(&mut line).unwrap();
    let addr = line
        .trim()
        .strip_prefix("ckcm-plant listening on ")
        .unwrap_or_else(|| panic!("readiness line: {line:?}"))
        .parse()
        .unwrap();
    (child, out, addr)
}

fn json_line(out: &mut BufReader<ChildStdout>) -> serde_json::Value {
    let mut line = String::new();
    out.read_line(&mut line).unwrap();
    serde_json::from_str(&line).unwrap_or_else(|e| panic!("{e}: {line:?}"))
}

fn sigterm(child: &Child) {
    let status = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
}

#[test]
fn bad_flags_exit_64_naming_the_flag_and_the_rule() {
    for (args, needle) in [
        (
            &["--loss", "1.5"][..],
            "--loss: must be a probability in 0..=1",
        ),
        (
            &["--mode", "fast"][..],
            "--mode: must be both, rig-clocked or lockstep",
        ),
        (
            &["--force-limit", "-1"][..],
            "--force-limit: must be finite and > 0",
        ),
        (
            &["--delay-ms", "0.1", "--jitter-ms", "0.2"][..],
            "--jitter-ms: must not exceed",
        ),
        (
            &["--stall-after-s", "1"][..],
            "--stall-after-s and --stall-for-s",
        ),
        (
            &["--config", "/nonexistent.toml"][..],
            "--config: cannot read",
        ),
        (&["--max-missed-in-row", "many"][..], "--max-missed-in-row"),
        (
            &["--period-min-us", "500", "--period-max-us", "100"][..],
            "--period-min-us, --period-max-us: must be 10 ≤ min ≤ max ≤ 1000000 µs, got 500 and 100",
        ),
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_ckcm-plant"))
            .args(args)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(64), "{args:?}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(stderr.contains(needle), "{args:?}: {stderr}");
        assert!(out.stdout.is_empty());
    }
    let dir = std::env::temp_dir().join(format!("ckcm-plant-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "substeps = 10\nwheels = 4\n").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_ckcm-plant"))
        .args(["--config", bad.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(64));
    assert!(String::from_utf8_lossy(&out.stderr).contains("wheels"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn it_listens_on_loopback_unless_told_otherwise() {
    let out = Command::new(env!("CARGO_BIN_EXE_ckcm-plant"))
        .arg("--help")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    let help = String::from_utf8_lossy(&out.stdout);
    assert!(help.contains("[default: 127.0.0.1:7700]"), "{help}");
}

#[test]
fn sigterm_exits_0_with_the_final_counters_after_the_event_lines() {
    let dir = std::env::temp_dir().join(format!("ckcm-plant-ok-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let config = dir.join("plant.toml");
    std::fs::write(&config, "substeps = 4\n[model]\nm1_kg = 0.59\n").unwrap();
    let (child, mut out, addr) =
        start(&["--mode", "lockstep", "--config", config.to_str().unwrap()]);
    let client = Client::new(addr, 42);
    client.hello(Mode::Lockstep, 20, 1_000_000);
    client.next_state();
    let session = json_line(&mut out);
    assert_eq!(session["event"], "session");
    assert_eq!(session["session"], 42);
    assert_eq!(session["mode"], "lockstep");
    client.start(&paper_q0());
    client.next_state();
    assert_eq!(json_line(&mut out)["event"], "start");
    for k in 0..10 {
        client.command(k, k, &[5.0, 5.0]);
        client.next_state();
    }
    sigterm(&child);
    let exit = json_line(&mut out);
    assert_eq!(exit["event"], "exit");
    assert_eq!(exit["counters"]["commands_applied"], 10);
    assert_eq!(exit["counters"]["states_sent"], 12);
    assert_eq!(exit["counters"]["state"], "active");
    let mut child = child;
    assert_eq!(child.wait().unwrap().code(), Some(0));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_injected_crash_exits_3_and_the_missed_latch_is_an_event_line() {
    let (mut child, mut out, addr) = start(&["--crash-after-s", "0.3"]);
    let client = Client::new(addr, 43);
    client.hello(Mode::RigClocked, 5, 1_000_000);
    assert_eq!(json_line(&mut out)["event"], "session");
    client.start(&paper_q0());
    assert_eq!(json_line(&mut out)["event"], "start");
    // No commands: latched after 5 periods, then the crash.
    let latched = json_line(&mut out);
    assert_eq!(latched["event"], "latched");
    assert_eq!(latched["reason"], "missed_commands");
    assert_eq!(latched["after_periods"], 5);
    assert_eq!(json_line(&mut out)["event"], "crash");
    assert_eq!(child.wait().unwrap().code(), Some(3));
}
