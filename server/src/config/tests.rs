//! Tests of the layering and of the whole configuration, and the loader every section's
//! tests share.

use super::*;
use ckcm_plant_sim::ModelParams;

/// Loads `toml` (as a file, when given) over the defaults, with `env` and `overrides`.
pub(crate) fn load(
    toml: Option<&str>,
    env: &[(&str, &str)],
    overrides: &Overrides,
) -> Result<DaemonConfig, Vec<String>> {
    // Each error as the daemon prints it (`key: rule`), so the tests read as the user does.
    let dir = std::env::temp_dir().join(format!("ckcm-config-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = toml.map(|text| {
        // One file per call: tests run in parallel and texts may share a length.
        static NEXT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let n = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let p = dir.join(format!("{n}.toml"));
        std::fs::write(&p, text).unwrap();
        p
    });
    DaemonConfig::load(
        path.as_deref(),
        env.iter().map(|(k, v)| (k.to_string(), v.to_string())),
        overrides,
    )
    .map_err(|errors| errors.iter().map(ToString::to_string).collect())
}

/// The flags of `ckcmd --listen ADDR`.
pub(crate) fn listen_flag(addr: &str) -> Overrides {
    Overrides {
        listen: Some(addr.into()),
        ..Overrides::default()
    }
}

/// The errors of `toml` with `env` and no flags (it must not load).
pub(crate) fn errors_of(toml: &str, env: &[(&str, &str)]) -> Vec<String> {
    load(Some(toml), env, &Overrides::default()).unwrap_err()
}

#[test]
fn defaults_serve_one_simulated_rig_on_loopback() {
    let c = load(None, &[], &Overrides::default()).unwrap();
    assert_eq!(c.server.listen.to_string(), "127.0.0.1:50051");
    assert_eq!(c.rigs.len(), 1);
    let rig = &c.rigs["sim0"];
    assert_eq!(rig.kind, RigKindConfig::Simulated);
    assert_eq!(rig.model, ModelParams::default());
    assert_eq!(rig.substeps, 10);
    assert_eq!(c.server.max_accelerated_runs, 4);
}

#[test]
fn layers_apply_in_order_file_then_env_then_flags() {
    let toml = "[server]\nlisten = \"127.0.0.1:6000\"\nmax_accelerated_runs = 2\n[rigs.sim0]\nkind = \"simulated\"\nsubsteps = 4\n";
    let c = load(
        Some(toml),
        &[("CKCM__SERVER__MAX_ACCELERATED_RUNS", "7"), ("OTHER", "x")],
        &Overrides::default(),
    )
    .unwrap();
    assert_eq!(c.server.listen.to_string(), "127.0.0.1:6000");
    assert_eq!(c.server.max_accelerated_runs, 7, "env beats file");
    assert_eq!(c.rigs["sim0"].substeps, 4);
    let c = load(
        Some(toml),
        &[("CKCM__SERVER__LISTEN", "127.0.0.1:7000")],
        &listen_flag("127.0.0.1:0"),
    )
    .unwrap();
    assert_eq!(c.server.listen.to_string(), "127.0.0.1:0", "flags beat env");
}

#[test]
fn the_shipped_example_config_loads() {
    let text = include_str!("../../../deploy/ckcmd.example.toml");
    let c = load(Some(text), &[], &Overrides::default()).unwrap();
    assert!(c.rigs.len() >= 2, "{:?}", c.rigs.keys());
}

#[test]
fn every_error_is_listed_at_once() {
    let toml = "[server]\nlisten = \"nowhere\"\nmax_accelerated_runs = 0\nmax_duration_s = -1\n[rigs.sim0]\nkind = \"simulated\"\nsubsteps = 0\nforce_limit_n = [10.0, -1.0]\n[rigs.sim0.model]\nm1_kg = -0.5\n";
    let errors = load(Some(toml), &[], &Overrides::default()).unwrap_err();
    let text = errors.join("\n");
    for field in [
        "server.listen",
        "server.max_accelerated_runs",
        "server.max_duration_s",
        "rigs.sim0.substeps",
        "rigs.sim0.force_limit_n[1]",
        "rigs.sim0.model.m1_kg",
    ] {
        assert!(text.contains(field), "{field} missing from:\n{text}");
    }
    assert_eq!(errors.len(), 6, "{text}");
}

#[test]
fn bad_names_of_typed_values_are_listed_with_the_other_errors() {
    let toml = "[server]\nlog_format = \"xml\"\nlisten = \"127.0.0.1\"\n[safety]\nlease_timeout_s = 0.0\n[rigs.sim0]\nkind = \"real\"\n[rigs.sim0.safe_state]\npolicy = \"brake\"\nhold_s = -1.0\n";
    assert_eq!(
        errors_of(toml, &[]),
        [
            "server.listen: must be an IP address and port such as 127.0.0.1:50051, got `127.0.0.1`",
            "server.log_format: unknown variant `xml`, expected `text` or `json`",
            "rigs.sim0.kind: unknown variant `real`, expected `simulated` or `remote`",
            "rigs.sim0.safe_state.policy: unknown variant `brake`, expected `zero_force` or `hold`",
            "safety.lease_timeout_s: must be between 0.01 and 600 s, got 0",
            "rigs.sim0.safe_state.hold_s: must be between 0 and 60 s, got -1",
        ]
    );
    let log_format = Overrides {
        log_format: Some("yaml".into()),
        ..Overrides::default()
    };
    assert_eq!(
        load(None, &[], &log_format).unwrap_err(),
        ["server.log_format: unknown variant `yaml`, expected `text` or `json`"]
    );
}

#[test]
fn a_good_config_round_trips_through_the_check_config_json() {
    let toml = "[server]\nlisten = \"127.0.0.1:6001\"\nlog_format = \"json\"\n\
                [[auth.tokens]]\nname = \"dash\"\nrole = \"viewer\"\ntoken_env = \"DASH\"\n\
                [rigs.held]\nkind = \"simulated\"\nforce_limit_n = [100.0, 100.0]\n\
                [rigs.held.limits]\nworkspace_m = { x_min = -0.5, x_max = 0.5, y_min = -1.0, y_max = -0.1 }\n\
                [rigs.held.safe_state]\npolicy = \"hold\"\nhold_s = 0.5\n";
    let c = load(
        Some(toml),
        &[("DASH", "viewer-token-0123456789")],
        &Overrides::default(),
    )
    .unwrap();
    // What `ckcmd --check-config` prints.
    let json = serde_json::to_string_pretty(&c).unwrap();
    let value: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(value["server"]["listen"], "127.0.0.1:6001");
    assert_eq!(value["server"]["log_format"], "json");
    assert_eq!(value["auth"]["tokens"][0]["role"], "viewer");
    assert_eq!(value["rigs"]["held"]["safe_state"]["policy"], "hold");
    assert_eq!(value["rigs"]["held"]["kind"], "simulated");
    let back: DaemonConfig = serde_json::from_str(&json).unwrap();
    // The resolved token is never printed, so it is the one thing that does not return.
    let mut expected = c.clone();
    expected.auth.tokens[0].resolved = None;
    assert_eq!(back, expected);
}

#[test]
fn typos_are_errors_not_silent_defaults() {
    for (toml, typo) in [
        ("[server]\nlisten_addr = \"127.0.0.1:1\"\n", "listen_addr"),
        (
            "[rigs.sim0]\nkind = \"simulated\"\nsubstep = 3\n",
            "substep",
        ),
    ] {
        let errors = errors_of(toml, &[]);
        assert!(errors[0].contains(typo), "{errors:?}");
    }
    let errors = load(None, &[], &Overrides::default()).map(|_| ());
    assert!(errors.is_ok());
    let missing = DaemonConfig::load(
        Some(std::path::Path::new("/nonexistent/ckcmd.toml")),
        Vec::new(),
        &Overrides::default(),
    )
    .unwrap_err();
    assert!(
        missing[0].to_string().starts_with("--config"),
        "{missing:?}"
    );
}

#[test]
fn the_container_config_needs_its_tokens_and_then_serves_every_interface() {
    let text = include_str!("../../../deploy/ckcmd.docker.toml");
    let errors = load(Some(text), &[], &Overrides::default()).unwrap_err();
    assert_eq!(errors.len(), 2, "{errors:?}");
    assert!(
        errors[0].contains("CKCM_OPERATOR_TOKEN is not set"),
        "{errors:?}"
    );
    let c = load(
        Some(text),
        &[
            ("CKCM_OPERATOR_TOKEN", "operator-token-0123456789abcdef"),
            ("CKCM_VIEWER_TOKEN", "viewer-token-0123456789abcdef"),
        ],
        &Overrides::default(),
    )
    .unwrap();
    assert_eq!(c.server.listen.to_string(), "0.0.0.0:50051");
    assert_eq!(c.tokens().len(), 2);
    // The live view on the container's every interface (its loopback is its own),
    // which needs allow_remote; the host publishes it on its loopback.
    assert_eq!(c.foxglove.listen.to_string(), "0.0.0.0:8765");
    assert!(c.foxglove.enabled && c.foxglove.allow_remote);
    // /metrics for a Prometheus outside the container: every interface, allowed.
    assert_eq!(c.metrics.listen.to_string(), "0.0.0.0:9464");
    assert!(c.metrics.enabled && c.metrics.allow_remote);
}

#[test]
fn the_compose_config_serves_metrics_to_the_compose_network() {
    // The rig's compose name resolves on the compose network only; here, loopback.
    let text =
        include_str!("../../../deploy/ckcmd.compose.toml").replace("plant:7700", "127.0.0.1:7700");
    let c = load(
        Some(&text),
        &[
            ("CKCM_OPERATOR_TOKEN", "operator-token-0123456789abcdef"),
            ("CKCM_VIEWER_TOKEN", "viewer-token-0123456789abcdef"),
        ],
        &Overrides::default(),
    )
    .unwrap();
    assert_eq!(c.metrics.listen.to_string(), "0.0.0.0:9464");
    assert!(c.metrics.allow_remote);
    // Without allow_remote the same address is refused, naming the field and the rule.
    let refused = text.replace("allow_remote = true", "");
    let errors = load(
        Some(&refused),
        &[
            ("CKCM_OPERATOR_TOKEN", "operator-token-0123456789abcdef"),
            ("CKCM_VIEWER_TOKEN", "viewer-token-0123456789abcdef"),
        ],
        &Overrides::default(),
    )
    .unwrap_err();
    assert!(
        errors[0].starts_with("metrics.listen: `0.0.0.0:9464` is not a loopback address"),
        "{errors:?}"
    );
}

#[test]
fn the_side_listeners_default_to_loopback_and_refuse_a_remote_address_unless_allowed() {
    let c = load(None, &[], &Overrides::default()).unwrap();
    assert!(c.metrics.enabled && c.foxglove.enabled);
    assert_eq!(c.metrics.listen.to_string(), "127.0.0.1:9464");
    assert_eq!(c.foxglove.listen.to_string(), "127.0.0.1:8765");
    assert_eq!(c.foxglove.sample_rate_hz, 250.0);
    let errors = errors_of(
        "[metrics]\nlisten = \"0.0.0.0:9464\"\n[foxglove]\nlisten = \"0.0.0.0:8765\"\n",
        &[],
    );
    assert_eq!(errors.len(), 2, "{errors:?}");
    assert!(
        errors[0].starts_with(
            "metrics.listen: `0.0.0.0:9464` is not a loopback address and /metrics has no authentication"
        ),
        "{errors:?}"
    );
    assert!(
        errors[1].starts_with("foxglove.listen: `0.0.0.0:8765` is not a loopback address")
            && errors[1].contains("set foxglove.allow_remote = true"),
        "{errors:?}"
    );
    let allowed = load(
        Some("[metrics]\nlisten = \"0.0.0.0:9464\"\nallow_remote = true\n[foxglove]\nenabled = false\nlisten = \"0.0.0.0:8765\"\n"),
        &[],
        &Overrides::default(),
    )
    .unwrap();
    assert!(allowed.metrics.allow_remote && !allowed.foxglove.enabled);
}

#[test]
fn the_side_listener_addresses_and_rate_are_checked_with_the_other_errors() {
    let errors = errors_of(
        "[metrics]\nlisten = \"9464\"\n[foxglove]\nlisten = \"localhost:8765\"\nsample_rate_hz = 0.0\n[server]\nmax_ticks = 0\n",
        &[],
    );
    let text = errors.join("\n");
    for expected in [
        "metrics.listen: must be an IP address and port such as 127.0.0.1:50051, got `9464`",
        "foxglove.listen: must be an IP address and port such as 127.0.0.1:50051, got `localhost:8765`",
        "foxglove.sample_rate_hz: must be above 0 and at most 100000 Hz, got 0",
        "server.max_ticks",
    ] {
        assert!(text.contains(expected), "{expected} missing from:\n{text}");
    }
    let flags = Overrides {
        metrics_listen: Some("127.0.0.1:0".into()),
        foxglove_listen: Some("[::1]:0".into()),
        ..Overrides::default()
    };
    let c = load(None, &[("CKCM__METRICS__LISTEN", "127.0.0.1:1")], &flags).unwrap();
    assert_eq!(
        c.metrics.listen.to_string(),
        "127.0.0.1:0",
        "flags beat env"
    );
    assert_eq!(c.foxglove.listen.to_string(), "[::1]:0");
    let env_off = load(
        None,
        &[("CKCM__FOXGLOVE__ENABLED", "false")],
        &Overrides::default(),
    )
    .unwrap();
    assert!(!env_off.foxglove.enabled);
}

#[test]
fn the_foxglove_rig_must_be_configured_and_the_client_queue_bounded() {
    let c = load(None, &[], &Overrides::default()).unwrap();
    assert_eq!(
        (c.foxglove.rig.as_deref(), c.foxglove.client_queue_messages),
        (None, 1024)
    );
    let errors = errors_of(
        "[foxglove]\nrig = \"lab9\"\nclient_queue_messages = 8\n",
        &[],
    );
    assert_eq!(
        errors,
        [
            "foxglove.client_queue_messages: must be 16 to 65536 messages, got 8",
            "foxglove.rig: must name a configured rig (sim0), got `lab9`",
        ],
        "{errors:?}"
    );
    assert!(
        errors_of("[foxglove]\nclient_queue_messages = 65537\n", &[])[0]
            .starts_with("foxglove.client_queue_messages: must be 16 to 65536")
    );
    let c = load(
        Some("[foxglove]\nrig = \"sim-b\"\nclient_queue_messages = 65536\n[rigs.sim-b]\nkind = \"simulated\"\n"),
        &[("CKCM__FOXGLOVE__CLIENT_QUEUE_MESSAGES", "4096")],
        &Overrides::default(),
    )
    .unwrap();
    assert_eq!(
        (c.foxglove.rig.as_deref(), c.foxglove.client_queue_messages),
        (Some("sim-b"), 4096)
    );
}
