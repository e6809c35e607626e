//! What is about the process: SIGTERM mid-run (exit 0, NOT_SERVING first, the recording
//! closed), a bad configuration (exit 64 before binding), and the side listeners'
//! start lines (a taken port exits 1).

use std::path::Path;
use std::process::Command;

use ckcm_control::LawKind;
use ckcm_proto::v1 as pb;
use ckcm_testkit::grpc::follow_until_tick;
use ckcm_testkit::recording_file;
use ckcm_testkit::{ScratchDir, Setup};
use tonic_health::pb::HealthCheckRequest;
use tonic_health::pb::health_check_response::ServingStatus;
use tonic_health::pb::health_client::HealthClient;

use crate::start_preset;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sigterm_mid_run_exits_zero_with_a_complete_recording_ending_in_shutdown() {
    let mut daemon = Setup::new("sigterm")
        .start_binary(env!("CARGO_BIN_EXE_ckcmd"))
        .await;
    let channel = daemon.channel().await;
    let run = start_preset(&channel, LawKind::SynTdeNftsmc, 30.0, pb::Clock::Realtime).await;
    let mut health = HealthClient::new(channel.clone())
        .watch(HealthCheckRequest {
            service: String::new(),
        })
        .await
        .unwrap()
        .into_inner();
    assert_eq!(
        health.message().await.unwrap().unwrap().status,
        ServingStatus::Serving as i32
    );
    let _live = follow_until_tick(&channel, &run.id, 201).await;
    let status = tokio::task::block_in_place(|| daemon.terminate());
    assert_eq!(status.code(), Some(0), "ckcmd exits 0 on SIGTERM");
    let not_serving = health.message().await.ok().flatten().map(|m| m.status);
    assert_eq!(
        not_serving,
        Some(ServingStatus::NotServing as i32),
        "NOT_SERVING is reported before exit"
    );
    let path = daemon
        .data_dir()
        .join("runs")
        .join(format!("{}.mcap", run.id));
    let rec = recording_file::read(&path).unwrap();
    let end = rec.end.expect("the recording is closed with its end line");
    assert_eq!(end.reason, recording_file::EndReason::Shutdown);
    assert!(
        end.ticks > 200 && end.ticks < run.total_ticks,
        "{}",
        end.ticks
    );
    assert_eq!(rec.samples.len() as u64, end.ticks);
    for (k, s) in rec.samples.iter().enumerate() {
        assert_eq!(s.tick, k as u64);
    }
    assert_eq!(rec.manifest.identity.run_id, run.id);
    assert_eq!(rec.manifest.identity.clock, "realtime");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_bad_config_exits_64_listing_every_error_before_binding() {
    let dir = ScratchDir::new("badconfig");
    let path = dir.join("bad.toml");
    std::fs::write(&path, "[server]\nlisten = \"not-an-address\"\nmax_accelerated_runs = 0\n[rigs.sim0]\nkind = \"simulated\"\nsubsteps = 0\n").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_ckcmd"))
        .arg("--config")
        .arg(&path)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(64));
    let stderr = String::from_utf8_lossy(&out.stderr);
    for field in [
        "server.listen",
        "server.max_accelerated_runs",
        "rigs.sim0.substeps",
    ] {
        assert!(stderr.contains(field), "{field} missing:\n{stderr}");
    }
    assert!(stderr.contains("3 errors"), "{stderr}");
    assert!(out.stdout.is_empty(), "nothing was served");
    let out = Command::new(env!("CARGO_BIN_EXE_ckcmd"))
        .env("CKCM__SERVER__MAX_DURATION_S", "-3")
        .arg("--check-config")
        .arg("--data-dir")
        .arg(dir.path())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(64));
    assert!(String::from_utf8_lossy(&out.stderr).contains("server.max_duration_s"));
    let example = Path::new(env!("CARGO_MANIFEST_DIR")).join("../deploy/ckcmd.example.toml");
    let out = Command::new(env!("CARGO_BIN_EXE_ckcmd"))
        .arg("--config")
        .arg(example)
        .args(["--check-config", "--data-dir"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("sim-heavy"));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_side_listeners_are_announced_before_the_readiness_line_and_a_taken_port_exits_1() {
    let daemon = Setup::new("side-listeners")
        .start_binary(env!("CARGO_BIN_EXE_ckcmd"))
        .await;
    let metrics = daemon.metrics_addr().expect("[metrics] is on by default");
    let foxglove = daemon.foxglove_addr().expect("[foxglove] is on by default");
    for addr in [metrics, foxglove] {
        assert!(addr.ip().is_loopback() && addr.port() != 0, "{addr}");
        tokio::net::TcpStream::connect(addr)
            .await
            .unwrap_or_else(|e| panic!("nothing listens on the announced {addr}: {e}"));
    }
    // The metrics port is taken now: a second daemon asked for it must say so and exit 1.
    let setup =
        Setup::new("side-listener-taken").env("CKCM__METRICS__LISTEN", &metrics.to_string());
    let out = setup
        .command(env!("CARGO_BIN_EXE_ckcmd"))
        .args(["--listen", "127.0.0.1:0"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1), "{out:?}");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains(&format!(
            "cannot serve [metrics]: cannot listen on metrics.listen {metrics}"
        )),
        "{stderr}"
    );
    assert!(
        !String::from_utf8_lossy(&out.stdout).contains("listening on"),
        "no readiness line for a daemon that does not serve"
    );
    // Disabled, they are not announced.
    let quiet = Setup::new("side-listeners-off")
        .env("CKCM__METRICS__ENABLED", "false")
        .env("CKCM__FOXGLOVE__ENABLED", "false")
        .start_binary(env!("CARGO_BIN_EXE_ckcmd"))
        .await;
    assert_eq!((quiet.metrics_addr(), quiet.foxglove_addr()), (None, None));
}
