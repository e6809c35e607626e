//! What is about the process: the configuration printed without tokens, token and TLS
//! file errors (exit 64 before binding), and the loopback rule at start.

use std::io::Read as _;
use std::process::{Command, Stdio};

use ckcm_testkit::{Ckcmd, certs};

use crate::{OPERATOR_TOKEN, TOKENS_TOML, VIEWER_TOKEN, setup};

const CKCMD: &str = env!("CARGO_BIN_EXE_ckcmd");

/// Runs `command` to its end, which must be exit 64 before binding (nothing on stdout);
/// returns what it wrote to stderr.
fn refused_before_binding(command: &mut Command) -> String {
    let out = command.output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(64), "{stderr}");
    assert!(out.stdout.is_empty(), "bound anyway: {out:?}");
    stderr
}

#[test]
fn check_config_never_prints_a_token() {
    let out = setup("check", TOKENS_TOML)
        .command(CKCMD)
        .arg("--check-config")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{out:?}");
    assert!(stdout.contains("<redacted>"), "{stdout}");
    assert!(stdout.contains("CKCM_TEST_DASH_TOKEN"), "{stdout}");
    for secret in [OPERATOR_TOKEN, VIEWER_TOKEN] {
        assert!(!stdout.contains(secret), "token printed:\n{stdout}");
    }
}

#[test]
fn token_errors_exit_64_naming_the_key_before_binding() {
    let config = "[[auth.tokens]]\nname = \"dash\"\nrole = \"viewer\"\ntoken_env = \"CKCM_TEST_UNSET_TOKEN\"\n\n[[auth.tokens]]\nname = \"dash\"\nrole = \"admin\"\ntoken = \"short\"\n";
    let stderr = refused_before_binding(
        setup("token-errors", config)
            .command(CKCMD)
            .args(["--listen", "127.0.0.1:0"])
            .env_remove("CKCM_TEST_UNSET_TOKEN"),
    );
    for expected in [
        "auth.tokens[0].token_env: environment variable CKCM_TEST_UNSET_TOKEN is not set",
        "auth.tokens[1].name: duplicate name `dash`",
        "auth.tokens[1].role: unknown role `admin`",
        "auth.tokens[1].token: tokens must be at least 16 characters",
    ] {
        assert!(stderr.contains(expected), "{expected:?} missing:\n{stderr}");
    }
    assert!(!stderr.contains("short\""), "{stderr}");
}

#[test]
fn a_non_loopback_address_without_tokens_is_refused_unless_allowed() {
    let stderr = refused_before_binding(
        setup("remote", "")
            .command(CKCMD)
            .args(["--listen", "0.0.0.0:0"]),
    );
    assert!(
        stderr.contains("server.listen: `0.0.0.0:0` is not a loopback address")
            && stderr.contains("allow_unauthenticated_remote"),
        "{stderr}"
    );

    // Allowed by the flag: it serves, and says at start that anyone may command the rig.
    let allowed = setup("remote-allowed", "");
    let mut command = allowed.command(CKCMD);
    command
        .args(["--listen", "0.0.0.0:0", "--allow-unauthenticated-remote"])
        .stderr(Stdio::piped());
    let mut child = Ckcmd::spawn(command, allowed);
    let addr = child.addr().to_string();
    assert!(addr.starts_with("0.0.0.0:"), "{addr}");
    child.kill();
    let mut stderr = String::new();
    child.stderr().unwrap().read_to_string(&mut stderr).unwrap();
    assert!(
        stderr.contains("WARN")
            && stderr.contains("anyone who can reach the port can command the rig"),
        "{stderr}"
    );

    // Tokens make a non-loopback address acceptable without the flag.
    let with_tokens = setup("remote-tokens", TOKENS_TOML);
    let mut command = with_tokens.command(CKCMD);
    command
        .args(["--listen", "0.0.0.0:0"])
        .stderr(Stdio::null());
    let mut child = Ckcmd::spawn(command, with_tokens);
    let addr = child.addr().to_string();
    assert!(addr.starts_with("0.0.0.0:"), "{addr}");
    child.kill();
}

#[test]
fn broken_tls_files_exit_64_naming_the_key() {
    let broken = setup("tls-broken", "");
    let dir = broken.dir().to_path_buf();
    let pki = certs::generate(&dir.join("pki"));
    let garbage = dir.join("garbage.pem");
    std::fs::write(&garbage, "not a key\n").unwrap();
    let config = format!(
        "[tls]\ncert_path = {:?}\nkey_path = {garbage:?}\nclient_ca_path = {:?}\n",
        dir.join("missing.pem"),
        pki.client_key
    );
    let stderr = refused_before_binding(
        broken
            .toml(&config)
            .command(CKCMD)
            .args(["--listen", "127.0.0.1:0"]),
    );
    for key in [
        "tls.cert_path: cannot read",
        "tls.key_path:",
        "tls.client_ca_path:",
    ] {
        assert!(stderr.contains(key), "{key:?} missing:\n{stderr}");
    }
    // Only one of the pair.
    let config = format!("[tls]\ncert_path = {:?}\n", pki.server_cert);
    let stderr = refused_before_binding(
        setup("tls-half", &config)
            .command(CKCMD)
            .args(["--listen", "127.0.0.1:0"]),
    );
    assert!(
        stderr.contains("tls.key_path: must be set together with tls.cert_path"),
        "{stderr}"
    );
}
