//! End-to-end tests of `ckcmctl` against a daemon (in-process through `serve()`, on an
//! ephemeral port), and of `ckcmctl paper` starting the real `ckcmd` for itself.

use std::process::{Command, Output};

use ckcm_testkit::{Daemon, Setup};
use serde_json::Value;

mod access;
mod commands;
mod figures;
mod output;
mod replay;
mod runs;
mod sweep;
mod tune;

fn ctl(url: &str, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ckcmctl"))
        .arg("--server")
        .arg(url)
        .args(args)
        .output()
        .expect("ckcmctl runs")
}

/// `line` split at whitespace: ckcmctl's arguments as they would be typed (none of those
/// written this way holds a space).
fn argv(line: &str) -> Vec<&str> {
    line.split_whitespace().collect()
}

/// Runs ckcmctl, which must exit with `code`; returns what it wrote to stderr.
fn failing(url: &str, args: &[&str], code: i32) -> String {
    let out = ctl(url, args);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(code), "{args:?}: {stderr}");
    stderr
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
/// `ckcmctl --output json ARGS`, its one JSON document.
fn json(url: &str, args: &[&str]) -> Value {
    let mut all = vec!["--output", "json"];
    all.extend_from_slice(args);
    json_of(&ctl(url, &all))
}

/// Checks, through the CLI itself, that the daemon at `url` says SERVING (`health` is
/// ckcmctl's arguments to reach it).
fn assert_serving_through_ctl(url: &str, health: &[&str]) {
    let out = ctl(url, health);
    assert_eq!(
        json_of(&out)["status"],
        "SERVING",
        "ckcmctl health at {url}"
    );
}

/// The daemon with the defaults, ready.
fn start(name: &str) -> Daemon {
    let d = Setup::new(name).start_blocking();
    assert_serving_through_ctl(&d.url(), &["--output", "json", "health"]);
    d
}

/// [`start`], and the id of a controller of `law` created through ckcmctl.
fn start_with_controller(name: &str, law: &str) -> (Daemon, String) {
    let d = start(name);
    let created = json(&d.url(), &["controllers", "create", "--law", law]);
    let id = created["id"].as_str().unwrap().to_owned();
    (d, id)
}
