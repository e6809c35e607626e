//! Access through ckcmctl: tokens and TLS (with and without client certificates), and
//! the safety commands (e-stop, reset, leases, the follow heartbeat).

use ckcm_testkit::{Connector, Daemon, ScratchDir, Setup, certs};

use crate::{argv, assert_serving_through_ctl, ctl, failing, json, json_of, start_with_controller};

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

/// `--ca-cert CA`, then the words of `line` (the path stays one argument, spaces or not).
fn with_ca<'a>(ca: &'a str, line: &'a str) -> Vec<&'a str> {
    let mut args = vec!["--ca-cert", ca];
    args.extend(argv(line));
    args
}

const TLS_OPERATOR: &str = "cli-operator-token-0123456789";
const TLS_VIEWER: &str = "cli-viewer-token-0123456789";

#[test]
fn tokens_and_tls_through_ckcmctl() {
    let pki_dir = ScratchDir::new("cli-pki");
    let pki = certs::generate(pki_dir.path());
    let d = start_tls("tls", &pki, false);
    let url = d.url();
    let ca = pki.ca.to_str().unwrap();
    let other_ca = pki.other_ca.to_str().unwrap();

    // --ca-cert and --token: a viewer reads, an operator commands.
    let rigs = json_of(&ctl(
        &url,
        &with_ca(ca, &format!("--token {TLS_VIEWER} --output json rigs list")),
    ));
    assert_eq!(rigs["rigs"][0]["id"], "sim0");
    let create = format!(
        "--token {TLS_OPERATOR} --tls-domain localhost --output json controllers create --law linear"
    );
    let created = json_of(&ctl(&url, &with_ca(ca, &create)));
    assert!(created["id"].as_str().unwrap().starts_with("ctl-"));

    // Server refusals are exit 1 with the status.
    let err = failing(&url, &with_ca(ca, "rigs list"), 1);
    assert!(
        err.contains("UNAUTHENTICATED: missing bearer token"),
        "{err}"
    );
    let create = format!("--token {TLS_VIEWER} controllers create --law linear");
    let err = failing(&url, &with_ca(ca, &create), 1);
    assert!(
        err.contains("PERMISSION_DENIED: token `dash` has role viewer; /ckcm.v1.ControllerService/CreateController needs operator"),
        "{err}"
    );

    // A certificate the client cannot verify: a clear TLS error, exit 1.
    let list = format!("--token {TLS_VIEWER} rigs list");
    let err = failing(&url, &with_ca(other_ca, &list), 1);
    assert!(
        err.contains("TLS with https://") && err.contains("--ca-cert"),
        "{err}"
    );
    let err = failing(
        &url,
        &with_ca(ca, "--tls-domain elsewhere.invalid health"),
        1,
    );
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
        let err = failing(&url, args, 2);
        assert!(err.contains(flag), "{args:?}: {err}");
    }
    // Plaintext against the TLS port fails, with a hint.
    let plain = url.replace("https://", "http://");
    let err = failing(&plain, &argv(&list), 1);
    assert!(err.contains("use an https:// --server"), "{err}");
    let err = failing("http://127.0.0.1:1", &with_ca(ca, "health"), 2);
    assert!(
        err.contains("--ca-cert: TLS options need an https:// --server"),
        "{err}"
    );
    drop(d);

    // A daemon that requires client certificates: --client-cert and --client-key get in
    // (start_tls waits for health that way); without them the call fails with exit 1.
    let d = start_tls("mtls", &pki, true);
    let err = failing(&d.url(), &with_ca(ca, &list), 1);
    assert!(
        err.contains("CertificateRequired") || err.contains("transport error"),
        "{err}"
    );
    let (cert, key) = (pki.client_cert.to_str(), pki.client_key.to_str());
    let mut args = vec!["--ca-cert", ca, "--client-cert", cert.unwrap()];
    args.extend(["--client-key", key.unwrap()]);
    args.extend(argv(&list));
    let out = ctl(&d.url(), &args);
    assert!(out.status.success(), "{out:?}");
    drop(d);
}

#[test]
fn estop_reset_leases_and_the_follow_heartbeat_through_ckcmctl() {
    let (d, id) = start_with_controller("safety", "syn-tde-nftsmc");
    let url = d.url();
    let j = |args: &[&str]| json(&url, args);
    // A REALTIME run of `duration_s` with a 0.3 s heartbeat window (0.1 s was lost under
    // a load of 8 on 2 cores: the follower's beats at a quarter of it came late).
    let realtime = |duration_s: &str| {
        format!(
            "runs start --controller {id} --clock realtime --duration {duration_s} \
             --heartbeat-window 0.3"
        )
    };
    let short_run = ["runs", "start", "--controller", &id, "--duration", "0.1"];
    // `runs start --follow` heartbeats from the reply on: a 1 s REALTIME run with a
    // 0.3 s window completes (a separate `runs follow` may start after the window).
    let followed = j(&argv(&format!("{} --follow", realtime("1"))));
    assert_eq!(followed["run"]["heartbeat_window_s"], 0.3);
    assert_eq!(
        followed["run"]["end_reason"], "END_REASON_COMPLETED",
        "{followed}"
    );
    // Without a follower the same run halts one window in, and latches the rig.
    let run = j(&argv(&realtime("5")));
    let run_id = run["id"].as_str().unwrap().to_owned();
    let ended = j(&["runs", "wait", &run_id]);
    assert_eq!(ended["end_reason"], "END_REASON_HEARTBEAT_LOST", "{ended}");
    assert_eq!(ended["halt"]["rule"], "HALT_RULE_HEARTBEAT_LOST");
    assert!(ended["ticks_done"].as_u64().unwrap() < 1000, "{ended}");
    let stderr = failing(&url, &short_run, 1);
    assert!(
        stderr.starts_with("error: FAILED_PRECONDITION: rig `sim0` is latched"),
        "{stderr}"
    );
    assert_eq!(j(&["reset", "sim0"])["state"], "RIG_STATE_IDLE");
    // E-stop: latched on the rig with who pressed it, until reset.
    let stopped = j(&["estop", "--by", "carol"]);
    assert_eq!(stopped["rigs"][0]["state"], "RIG_STATE_ESTOPPED");
    assert_eq!(stopped["rigs"][0]["estop"]["by"], "carol");
    let refused = ctl(&url, &short_run);
    assert!(String::from_utf8_lossy(&refused.stderr).contains("e-stopped (by `carol`"));
    assert_eq!(j(&["reset", "sim0"])["state"], "RIG_STATE_IDLE");
    // Leases: the holder is named to others; --lease lets the holder command.
    let lease = j(&argv(
        "lease acquire sim0 --holder alice --lease-timeout 30",
    ));
    let lease_id = lease["lease_id"].as_str().unwrap().to_owned();
    let text = failing(&url, &["lease", "acquire", "sim0", "--holder", "bob"], 1);
    assert!(text.contains("leased by `alice`"), "{text}");
    failing(&url, &short_run, 1);
    let mut with_lease = vec!["--lease", &lease_id];
    with_lease.extend(short_run);
    let with = j(&with_lease);
    assert_eq!(with["lease_id"], lease_id.as_str());
    assert_eq!(
        j(&["runs", "wait", with["id"].as_str().unwrap()])["end_reason"],
        "END_REASON_COMPLETED"
    );
    assert_eq!(j(&["lease", "retain", &lease_id])["holder"], "alice");
    let taken = j(&["lease", "acquire", "sim0", "--holder", "bob", "--take-over"]);
    assert_eq!(taken["taken_over_from"], "alice");
    failing(&url, &["lease", "retain", &lease_id], 1);
    assert_eq!(
        j(&["lease", "release", taken["lease_id"].as_str().unwrap()])["released"],
        taken["lease_id"]
    );
}
