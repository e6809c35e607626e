//! Access through ckcmctl: tokens and TLS (with and without client certificates), and
//! the safety commands (e-stop, reset, leases, the follow heartbeat).

use ckcm_testkit::{Connector, Daemon, ScratchDir, Setup, certs};

use crate::{assert_serving_through_ctl, ctl, json, json_of, start};

/// A daemon with `[tls]` and `[auth]`, reachable as `https://127.0.0.1:PORT`; ready when
/// its health answers through ckcmctl over TLS.
fn start_tls(name: &str, pki: &certs::Pki, mtls: bool) -> Daemon {
    let config = format!(
        "[tls]\ncert_path = {:?}\nkey_path = {:?}\n{}\n[[auth.tokens]]\nname = \"alice\"\nrole = \"operator\"\ntoken = \"{TLS_OPERATOR}\"\n\n[[auth.tokens]]\nname = \"dash\"\nrole = \"viewer\"\ntoken = \"{TLS_VIEWER}\"\n",
        pki.server_cert,
        pki.server_key,
        if mtls {
            format!("client_ca_path = {:?}\n", pki.ca)
        } else {
            String::new()
        }
    );
    let connector = if mtls {
        Connector::tls(pki).with_client_cert(pki)
    } else {
        Connector::tls(pki)
    };
    let d = Setup::new(name)
        .toml(&config)
        .connector(connector)
        .start_blocking();
    let url = d.url();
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
    assert_serving_through_ctl(&url, &health);
    d
}

const TLS_OPERATOR: &str = "cli-operator-token-0123456789";
const TLS_VIEWER: &str = "cli-viewer-token-0123456789";

#[test]
fn tokens_and_tls_through_ckcmctl() {
    let pki_dir = ScratchDir::new("cli-pki");
    let pki = certs::generate(pki_dir.path());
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
        &d.url(),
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
        &d.url(),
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
    let (code, err) = code_and_err(&d.url(), &["--ca-cert", ca, "rigs", "list"]);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("UNAUTHENTICATED: missing bearer token"),
        "{err}"
    );
    let (code, err) = code_and_err(
        &d.url(),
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
        &d.url(),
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
        &d.url(),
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
        let (code, err) = code_and_err(&d.url(), args);
        assert_eq!(code, Some(2), "{args:?}: {err}");
        assert!(err.contains(flag), "{args:?}: {err}");
    }
    // Plaintext against the TLS port fails, with a hint.
    let plain = d.url().replace("https://", "http://");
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
        &d.url(),
        &["--ca-cert", ca, "--token", TLS_VIEWER, "rigs", "list"],
    );
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("CertificateRequired") || err.contains("transport error"),
        "{err}"
    );
    let out = ctl(
        &d.url(),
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
}

#[test]
fn estop_reset_leases_and_the_follow_heartbeat_through_ckcmctl() {
    let d = start("safety");
    let url = d.url();
    let j = |args: &[&str]| json(&url, args);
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
        &d.url(),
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
        &d.url(),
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
    let other = ctl(&d.url(), &["lease", "acquire", "sim0", "--holder", "bob"]);
    assert_eq!(other.status.code(), Some(1));
    let text = String::from_utf8_lossy(&other.stderr);
    assert!(text.contains("leased by `alice`"), "{text}");
    let without = ctl(
        &d.url(),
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
    let stale = ctl(&d.url(), &["lease", "retain", &lease_id]);
    assert_eq!(stale.status.code(), Some(1));
    assert_eq!(
        j(&["lease", "release", taken["lease_id"].as_str().unwrap()])["released"],
        taken["lease_id"]
    );
}
