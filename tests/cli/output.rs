//! How ckcmctl writes: a stdout closed early (`ckcmctl … | head`) ends it quietly by
//! SIGPIPE, as Unix tools do; the daemon's free text is printed with its control
//! characters escaped.

use std::io::Read;
use std::os::unix::process::ExitStatusExt;
use std::process::{Command, Stdio};

use crate::{ctl, json, start, start_with_controller};

/// Runs ckcmctl with its stdout a pipe whose reading end is closed before ckcmctl
/// writes (what `| head` does once it has read enough); returns the exit status and
/// what ckcmctl said on stderr.
fn with_closed_stdout(url: &str, args: &[&str]) -> (std::process::ExitStatus, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_ckcmctl"))
        .arg("--server")
        .arg(url)
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("ckcmctl runs");
    drop(child.stdout.take());
    let mut stderr = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut stderr)
        .unwrap();
    (child.wait().unwrap(), stderr)
}

#[test]
fn a_reader_that_goes_away_ends_ckcmctl_by_sigpipe_without_a_word() {
    let (d, id) = start_with_controller("broken-pipe", "linear");
    let url = d.url();
    let run = json(
        &url,
        &["runs", "start", "--controller", &id, "--duration", "0.5"],
    );
    let run_id = run["id"].as_str().unwrap();
    json(&url, &["runs", "wait", run_id]);
    for args in [
        &["runs", "list"][..],
        &["rigs", "describe", "sim0"],
        &["--output", "json", "runs", "get", run_id],
        &["recordings", "export", run_id],
        &["runs", "follow", run_id, "--from-start"],
        &["completions", "bash"],
    ] {
        let (status, stderr) = with_closed_stdout(&url, args);
        assert_eq!(status.signal(), Some(13), "{args:?}: {status:?}, {stderr}");
        assert_eq!(stderr, "", "{args:?}");
    }
    // With a reader, the same commands write what they always did.
    let out = ctl(&url, &["runs", "list"]);
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).contains(run_id));
}

#[test]
fn the_daemons_free_text_is_printed_with_control_characters_escaped() {
    let d = start("escapes");
    let url = d.url();
    // A status message that echoes what the client sent: a sweep target.
    let dir = ckcm_testkit::ScratchDir::new("escapes-spec");
    let spec = dir.write(
        "spec.toml",
        "law = \"linear\"\nduration_s = 0.1\n[[axes]]\ntarget = \"gains.k\\u001b[2J\\u001b]0;owned\\u0007\"\nlist = [1.0]\n",
    );
    let out = ctl(&url, &["sweep", "start", spec.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        !stderr.contains('\u{1b}') && !stderr.contains('\u{7}'),
        "{stderr:?}"
    );
    assert!(
        stderr.contains("gains.k\\x1b[2J\\x1b]0;owned\\x07"),
        "{stderr}"
    );
    let hostile = "sim\u{1b}[2J\u{1b}]0;owned\u{7}";
    // An e-stop's `by`: refused by the daemon, or recorded and shown escaped.
    let out = ctl(&url, &["estop", "sim0", "--by", hostile]);
    let said = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(!said.contains('\u{1b}'), "{said:?}");
    if out.status.success() {
        let shown = ctl(&url, &["rigs", "describe", "sim0"]);
        let text = String::from_utf8_lossy(&shown.stdout);
        assert!(!text.contains('\u{1b}'), "{text:?}");
        assert!(text.contains("by sim\\x1b[2J"), "{text}");
    } else {
        assert_eq!(out.status.code(), Some(1), "{said}");
    }
}
