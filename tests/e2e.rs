//! End-to-end tests of `ckcmd`: each starts the real binary on an ephemeral port, waits
//! for its gRPC health service to report SERVING, and talks to it over gRPC.

use std::path::Path;
use std::process::Command;
use std::time::Duration;

use ckcm_control::{ControllerConfig, LawKind, LawParams};
use ckcm_engine::reproduction::{PaperOptions, paper_engine, run_scheme};
use ckcm_proto::v1 as pb;
use ckcm_server::api::convert::ToProto;
use ckcm_server::recorder;
use pb::controller_service_client::ControllerServiceClient;
use pb::recording_service_client::RecordingServiceClient;
use pb::rig_service_client::RigServiceClient;
use pb::run_service_client::RunServiceClient;
use pb::telemetry_service_client::TelemetryServiceClient;
use tonic::Code;
use tonic::transport::Channel;

#[path = "support/ckcmd.rs"]
mod ckcmd;
use ckcmd::{Ckcmd, scratch_dir};
use tonic_health::pb::HealthCheckRequest;
use tonic_health::pb::health_check_response::ServingStatus;
use tonic_health::pb::health_client::HealthClient;

fn law(kind: LawKind) -> pb::Law {
    kind.to_proto()
}

async fn create_preset(channel: &Channel, kind: LawKind) -> pb::Controller {
    ControllerServiceClient::new(channel.clone())
        .create_controller(pb::CreateControllerRequest {
            rig_id: "sim0".into(),
            source: Some(pb::create_controller_request::Source::Preset(
                law(kind).into(),
            )),
            preset_switching: None,
        })
        .await
        .expect("preset controller")
        .into_inner()
}

fn paper() -> Option<pb::Trajectory> {
    Some(pb::Trajectory {
        kind: Some(pb::trajectory::Kind::Paper(pb::trajectory::Paper {})),
    })
}

async fn start(
    channel: &Channel,
    controller_id: &str,
    duration_s: f64,
    clock: pb::Clock,
) -> Result<pb::Run, tonic::Status> {
    RunServiceClient::new(channel.clone())
        .start_run(pb::StartRunRequest {
            controller_id: controller_id.into(),
            trajectory: paper(),
            duration_s,
            clock: clock.into(),
            simulation: None,
            // These tests send no heartbeats: the longest window keeps REALTIME runs alive.
            heartbeat_window_s: 60.0,
            lease_id: String::new(),
        })
        .await
        .map(|r| r.into_inner())
}

/// Everything a subscription delivered.
struct Received {
    samples: Vec<pb::Sample>,
    batches: Vec<(u64, usize, u64, u64)>,
    end: pb::RunEnd,
}

async fn follow(
    channel: &Channel,
    run_id: &str,
    from_start: bool,
    pause: Option<Duration>,
) -> Received {
    let mut stream = TelemetryServiceClient::new(channel.clone())
        .subscribe(pb::SubscribeRequest {
            run_id: run_id.into(),
            decimation: 1,
            fields: vec![],
            from_start,
        })
        .await
        .unwrap()
        .into_inner();
    let mut samples = Vec::new();
    let mut batches = Vec::new();
    while let Some(message) = stream.message().await.unwrap() {
        match message.message.unwrap() {
            pb::telemetry_message::Message::Batch(b) => {
                batches.push((
                    b.first_sequence,
                    b.samples.len(),
                    b.lost_before,
                    b.lost_total,
                ));
                samples.extend(b.samples);
                if let Some(p) = pause {
                    // A deliberately slow reader.
                    tokio::time::sleep(p).await;
                }
            }
            pb::telemetry_message::Message::End(end) => {
                return Received {
                    samples,
                    batches,
                    end,
                };
            }
        }
    }
    panic!("stream ended without RunEnd");
}

/// A live subscription, read until the run is past `tick` (the run is under way).
async fn live_past_tick(
    channel: &Channel,
    run_id: &str,
    tick: u64,
) -> tonic::Streaming<pb::TelemetryMessage> {
    let mut stream = TelemetryServiceClient::new(channel.clone())
        .subscribe(pb::SubscribeRequest {
            run_id: run_id.into(),
            decimation: 1,
            fields: vec![],
            from_start: false,
        })
        .await
        .unwrap()
        .into_inner();
    loop {
        if let Some(pb::telemetry_message::Message::Batch(b)) =
            stream.message().await.unwrap().unwrap().message
            && b.samples.last().is_some_and(|s| s.tick > tick)
        {
            return stream;
        }
    }
}

async fn recording(channel: &Channel, run_id: &str) -> Vec<pb::Sample> {
    let mut stream = RecordingServiceClient::new(channel.clone())
        .read_recording(pb::ReadRecordingRequest {
            run_id: run_id.into(),
        })
        .await
        .unwrap()
        .into_inner();
    let mut out = Vec::new();
    while let Some(batch) = stream.message().await.unwrap() {
        out.extend(batch.samples);
    }
    out
}

fn assert_contiguous(samples: &[pb::Sample], from: u64, to: u64) {
    assert_eq!(
        samples.len() as u64,
        to - from,
        "ticks must run {from}..{to} once each"
    );
    for (k, s) in samples.iter().enumerate() {
        assert_eq!(
            s.tick,
            from + k as u64,
            "ticks must run {from}..{to} once each"
        );
    }
}

/// Equal sample by sample; on a mismatch, names the first differing tick only.
fn assert_same_samples(a: &[pb::Sample], b: &[pb::Sample], what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: lengths differ");
    if let Some((x, y)) = a.iter().zip(b).find(|(x, y)| x != y) {
        panic!("{what}: first difference at tick {}:\n{x:?}\n{y:?}", x.tick);
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_law_runs_accelerated_and_its_stream_recording_and_metrics_agree() {
    let daemon = Ckcmd::start("laws", &[]).await;
    let channel = daemon.channel().await;
    let rigs = RigServiceClient::new(channel.clone())
        .list_rigs(pb::ListRigsRequest {})
        .await
        .unwrap()
        .into_inner();
    assert_eq!(rigs.rigs.len(), 1);
    assert_eq!(rigs.rigs[0].id, "sim0");
    assert_eq!(rigs.rigs[0].model.as_ref().unwrap().m1_kg, 0.59);
    for kind in LawKind::ALL {
        let controller = create_preset(&channel, kind).await;
        let run = start(&channel, &controller.id, 20.0, pb::Clock::Accelerated)
            .await
            .unwrap();
        assert_eq!(run.total_ticks, 20_002);
        let got = follow(&channel, &run.id, true, None).await;
        assert_contiguous(&got.samples, 0, 20_002);
        assert_eq!(got.end.lost_total, 0);
        assert_eq!(got.end.delivered, 20_002);
        let ended = got.end.run.unwrap();
        assert_eq!(ended.end_reason, pb::EndReason::Completed as i32, "{kind}");
        let recorded = recording(&channel, &run.id).await;
        assert_same_samples(
            &recorded,
            &got.samples,
            &format!("{kind}: the recording equals the stream"),
        );
        // The daemon's metrics are the offline engine's for the same inputs.
        let offline = run_scheme(kind, &PaperOptions::default()).unwrap();
        let m = ended.metrics.unwrap();
        assert_eq!(m.ticks, 20_002);
        assert_eq!(m.aate_mm, offline.aate_mm, "{kind}");
        assert_eq!(m.aase_mm, offline.aase_mm, "{kind}");
        assert_eq!(m.aace_mm, offline.aace_mm, "{kind}");
        assert_eq!(m.aaee_n, offline.aaee_n.unwrap_or_default(), "{kind}");
        assert_eq!(m.chattering_n, offline.chattering_n, "{kind}");
        assert_eq!(m.max_abs_force_n, offline.max_abs_force_n, "{kind}");
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_parameter_update_takes_effect_at_exactly_the_tick_it_reports() {
    let daemon = Ckcmd::start("update", &[]).await;
    let channel = daemon.channel().await;
    let controller = create_preset(&channel, LawKind::SynTdeNftsmc).await;
    let run = start(&channel, &controller.id, 1.5, pb::Clock::Realtime)
        .await
        .unwrap();
    // Wait (on the stream) until the run is under way, then update.
    let stream = live_past_tick(&channel, &run.id, 300).await;
    let mut config = ControllerConfig::paper(LawKind::SynTdeNftsmc, 2);
    if let LawParams::SynTdeNftsmc(p) = &mut config.law {
        p.ksw = vec![40.0, 40.0];
    }
    let reply = ControllerServiceClient::new(channel.clone())
        .update_controller(pb::UpdateControllerRequest {
            controller_id: controller.id.clone(),
            spec: Some(config.to_proto()),
            ..Default::default()
        })
        .await
        .unwrap()
        .into_inner();
    assert!(reply.applied_to_run);
    let at = reply.effective_tick;
    assert!(at > 300 && at < 1500, "{at}");
    drop(stream);
    RunServiceClient::new(channel.clone())
        .wait_run(pb::WaitRunRequest {
            run_id: run.id.clone(),
        })
        .await
        .unwrap();
    let recorded = recording(&channel, &run.id).await;
    // Replay offline: the same run with the same update at tick `at`.
    let options = PaperOptions {
        duration_s: 1.5,
        ..PaperOptions::default()
    };
    let mut offline = paper_engine(LawKind::SynTdeNftsmc, &options).unwrap();
    let mut unchanged = paper_engine(LawKind::SynTdeNftsmc, &options).unwrap();
    for (k, s) in recorded.iter().enumerate() {
        if k as u64 == at {
            offline.update_controller(&config).unwrap();
        }
        let want = offline.step().unwrap();
        let old = unchanged.step().unwrap();
        assert_eq!(s.force_n, vec![want.force[0], want.force[1]], "tick {k}");
        if (k as u64) < at {
            assert_eq!(want.force, old.force);
        }
        if k as u64 == at {
            assert_ne!(want.force, old.force, "the new gains act from tick {at}");
        }
    }
    assert_eq!(recorded.len(), offline.total_ticks() as usize);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_slow_subscriber_loses_samples_and_is_told_while_a_fast_one_gets_all() {
    let daemon = Ckcmd::start("slow", &[]).await;
    let channel = daemon.channel().await;
    let controller = create_preset(&channel, LawKind::TdeLinear).await;
    let run = start(&channel, &controller.id, 3.0, pb::Clock::Realtime)
        .await
        .unwrap();
    // The slow reader's connection has small HTTP/2 windows (16 KiB), as a constrained
    // client would: with the 2 MiB defaults the network alone buffers a 3 s run.
    let small_windows = Channel::from_shared(format!("http://{}", daemon.addr))
        .unwrap()
        .initial_stream_window_size(16 * 1024)
        .initial_connection_window_size(16 * 1024)
        .connect()
        .await
        .unwrap();
    let (fast, slow) = tokio::join!(
        follow(&channel, &run.id, true, None),
        follow(
            &small_windows,
            &run.id,
            true,
            Some(Duration::from_millis(10))
        ),
    );
    let total = run.total_ticks;
    assert_contiguous(&fast.samples, 0, total);
    assert_eq!(fast.end.lost_total, 0);
    assert!(slow.end.lost_total > 0, "the slow reader must lose samples");
    assert_eq!(
        slow.end.delivered + slow.end.lost_total,
        total,
        "every sample is delivered or counted lost"
    );
    assert_eq!(slow.samples.len() as u64, slow.end.delivered);
    // Every gap in the sequence is announced by the batch after it.
    let mut expected = 0;
    for (first, n, lost_before, _) in &slow.batches {
        assert_eq!(
            *first,
            expected + lost_before,
            "sequence {first} after {expected} with {lost_before} lost"
        );
        expected = first + *n as u64;
    }
    let ended = slow.end.run.unwrap();
    assert_eq!(ended.ticks_done, total, "the run's length is unchanged");
    assert_eq!(ended.end_reason, pb::EndReason::Completed as i32);
    assert!(ended.telemetry_dropped >= slow.end.lost_total);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_late_subscriber_from_tick_zero_gets_every_sample_once() {
    let daemon = Ckcmd::start("late", &[]).await;
    let channel = daemon.channel().await;
    let controller = create_preset(&channel, LawKind::SynTdeSmc).await;
    let run = start(&channel, &controller.id, 1.0, pb::Clock::Realtime)
        .await
        .unwrap();
    let _live = live_past_tick(&channel, &run.id, 400).await;
    let late = follow(&channel, &run.id, true, None).await;
    assert_contiguous(&late.samples, 0, run.total_ticks);
    assert_eq!(late.end.lost_total, 0);
    // After the end the daemon has released the run's samples: a subscriber from tick 0
    // is served from the recording, the same samples.
    let after = follow(&channel, &run.id, true, None).await;
    assert_same_samples(&after.samples, &late.samples, "replay after the end");
    assert_eq!(
        (after.end.delivered, after.end.lost_total),
        (run.total_ticks, 0)
    );
    let live_only = follow(&channel, &run.id, false, None).await;
    assert!(live_only.samples.is_empty());
    assert_eq!(
        live_only.end.lost_total, 0,
        "a live-only subscriber to an ended run is owed nothing"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sigterm_mid_run_exits_zero_with_a_complete_recording_ending_in_shutdown() {
    let mut daemon = Ckcmd::start("sigterm", &[]).await;
    let channel = daemon.channel().await;
    let controller = create_preset(&channel, LawKind::SynTdeNftsmc).await;
    let run = start(&channel, &controller.id, 30.0, pb::Clock::Realtime)
        .await
        .unwrap();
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
    let _live = live_past_tick(&channel, &run.id, 200).await;
    let status = tokio::task::block_in_place(|| daemon.terminate());
    assert_eq!(status.code(), Some(0), "ckcmd exits 0 on SIGTERM");
    let not_serving = health.message().await.ok().flatten().map(|m| m.status);
    assert_eq!(
        not_serving,
        Some(ServingStatus::NotServing as i32),
        "NOT_SERVING is reported before exit"
    );
    let path = daemon
        .data_dir
        .join("runs")
        .join(format!("{}.jsonl", run.id));
    let rec = recorder::read(&path).unwrap();
    let end = rec.end.expect("the recording is closed with its end line");
    assert_eq!(end.reason, ckcm_server::run::EndReason::Shutdown);
    assert!(
        end.ticks > 200 && end.ticks < run.total_ticks,
        "{}",
        end.ticks
    );
    assert_eq!(rec.samples.len() as u64, end.ticks);
    for (k, s) in rec.samples.iter().enumerate() {
        assert_eq!(s.tick, k as u64);
    }
    assert_eq!(rec.manifest.run_id, run.id);
    assert_eq!(rec.manifest.clock, "realtime");
}

fn code_and_message(result: Result<impl std::fmt::Debug, tonic::Status>) -> (Code, String) {
    let status = result.expect_err("the request must be refused");
    (status.code(), status.message().to_owned())
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_requests_get_the_right_code_and_name_the_field_and_change_nothing() {
    let daemon = Ckcmd::start("bad", &[]).await;
    let channel = daemon.channel().await;
    let mut controllers = ControllerServiceClient::new(channel.clone());
    let mut runs = RunServiceClient::new(channel.clone());
    let count = |c: pb::ListControllersResponse| c.controllers.len();
    // Unknown ids.
    let (code, message) = code_and_message(
        runs.get_run(pb::GetRunRequest {
            run_id: "run-404".into(),
        })
        .await,
    );
    assert_eq!((code, message.contains("run-404")), (Code::NotFound, true));
    let (code, _) = code_and_message(
        RigServiceClient::new(channel.clone())
            .get_rig(pb::GetRigRequest {
                rig_id: "nope".into(),
            })
            .await,
    );
    assert_eq!(code, Code::NotFound);
    let (code, _) = code_and_message(
        controllers
            .get_controller(pb::GetControllerRequest {
                controller_id: "ctl-9".into(),
            })
            .await,
    );
    assert_eq!(code, Code::NotFound);
    let (code, _) = code_and_message(start(&channel, "ctl-9", 1.0, pb::Clock::Accelerated).await);
    assert_eq!(code, Code::NotFound);
    // NaN gains and an even exponent, in one request: both named.
    let mut spec = ControllerConfig::paper(LawKind::SynTdeNftsmc, 2).to_proto();
    if let Some(pb::LawGains {
        gains: Some(pb::law_gains::Gains::SynTdeNftsmc(g)),
    }) = &mut spec.gains
    {
        g.k1[0] = f64::NAN;
        g.p1 = 18;
    }
    let (code, message) = code_and_message(
        controllers
            .create_controller(pb::CreateControllerRequest {
                rig_id: "sim0".into(),
                source: Some(pb::create_controller_request::Source::Spec(spec)),
                preset_switching: None,
            })
            .await,
    );
    assert_eq!(code, Code::InvalidArgument);
    assert!(
        message.contains("spec.gains.syn_tde_nftsmc.k1[0]: must be finite and > 0"),
        "{message}"
    );
    assert!(
        message.contains("spec.gains.syn_tde_nftsmc.p1: must be a positive odd integer"),
        "{message}"
    );
    assert_eq!(
        count(
            controllers
                .list_controllers(pb::ListControllersRequest::default())
                .await
                .unwrap()
                .into_inner()
        ),
        0
    );
    // A trajectory outside the workspace: refused with where it leaves.
    let controller = create_preset(&channel, LawKind::TdeLinear).await;
    let outside = pb::StartRunRequest {
        controller_id: controller.id.clone(),
        trajectory: Some(pb::Trajectory {
            kind: Some(pb::trajectory::Kind::Line(pb::trajectory::Line {
                start: Some(pb::Point {
                    x_m: 0.37,
                    y_m: -0.4,
                }),
                end: Some(pb::Point {
                    x_m: 0.37,
                    y_m: 0.1,
                }),
                duration_s: 1.0,
            })),
        }),
        duration_s: 2.0,
        clock: pb::Clock::Accelerated.into(),
        simulation: None,
        ..Default::default()
    };
    let (code, message) = code_and_message(runs.start_run(outside).await);
    assert_eq!(code, Code::InvalidArgument);
    assert!(
        message.contains("leaves the workspace at t = 0.8"),
        "{message}"
    );
    let (code, message) =
        code_and_message(start(&channel, &controller.id, f64::NAN, pb::Clock::Accelerated).await);
    assert_eq!(
        (code, message.starts_with("duration_s")),
        (Code::InvalidArgument, true),
        "{message}"
    );
    let (code, message) =
        code_and_message(start(&channel, &controller.id, 1.0, pb::Clock::Unspecified).await);
    assert_eq!(
        (code, message.starts_with("clock")),
        (Code::InvalidArgument, true),
        "{message}"
    );
    assert!(
        runs.list_runs(pb::ListRunsRequest {})
            .await
            .unwrap()
            .into_inner()
            .runs
            .is_empty(),
        "no run was created"
    );
    // A second run on a busy rig, and deleting a running controller.
    let first = start(&channel, &controller.id, 5.0, pb::Clock::Realtime)
        .await
        .unwrap();
    let other = create_preset(&channel, LawKind::Linear).await;
    let (code, message) =
        code_and_message(start(&channel, &other.id, 1.0, pb::Clock::Accelerated).await);
    assert_eq!(code, Code::FailedPrecondition);
    assert!(
        message.contains("sim0") && message.contains(&first.id),
        "{message}"
    );
    let (code, _) = code_and_message(
        controllers
            .delete_controller(pb::DeleteControllerRequest {
                controller_id: controller.id.clone(),
            })
            .await,
    );
    assert_eq!(code, Code::FailedPrecondition);
    let stopped = runs
        .stop_run(pb::StopRunRequest {
            run_id: first.id.clone(),
            ..Default::default()
        })
        .await
        .unwrap()
        .into_inner();
    assert_eq!(stopped.id, first.id);
    let ended = runs
        .wait_run(pb::WaitRunRequest {
            run_id: first.id.clone(),
        })
        .await
        .unwrap()
        .into_inner();
    assert_eq!(ended.end_reason, pb::EndReason::Stopped as i32);
    assert_eq!(
        runs.list_runs(pb::ListRunsRequest {})
            .await
            .unwrap()
            .into_inner()
            .runs
            .len(),
        1
    );
    controllers
        .delete_controller(pb::DeleteControllerRequest {
            controller_id: controller.id.clone(),
        })
        .await
        .unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_bad_config_exits_64_listing_every_error_before_binding() {
    let dir = scratch_dir("badconfig");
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
        .arg(&dir)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(64));
    assert!(String::from_utf8_lossy(&out.stderr).contains("server.max_duration_s"));
    let example = Path::new(env!("CARGO_MANIFEST_DIR")).join("../deploy/ckcmd.example.toml");
    let out = Command::new(env!("CARGO_BIN_EXE_ckcmd"))
        .arg("--config")
        .arg(example)
        .args(["--check-config", "--data-dir"])
        .arg(&dir)
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("sim-heavy"));
    std::fs::remove_dir_all(dir).ok();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn reflection_lists_the_api_and_health() {
    use tonic_reflection::pb::v1::ServerReflectionRequest;
    use tonic_reflection::pb::v1::server_reflection_client::ServerReflectionClient;
    use tonic_reflection::pb::v1::server_reflection_request::MessageRequest;
    use tonic_reflection::pb::v1::server_reflection_response::MessageResponse;
    let daemon = Ckcmd::start("reflection", &[]).await;
    let mut client = ServerReflectionClient::new(daemon.channel().await);
    let request = ServerReflectionRequest {
        host: String::new(),
        message_request: Some(MessageRequest::ListServices(String::new())),
    };
    let mut stream = client
        .server_reflection_info(tokio_stream::iter(vec![request]))
        .await
        .unwrap()
        .into_inner();
    let response = stream.message().await.unwrap().unwrap();
    let Some(MessageResponse::ListServicesResponse(list)) = response.message_response else {
        panic!("unexpected reflection answer");
    };
    let names: Vec<String> = list.service.into_iter().map(|s| s.name).collect();
    for want in [
        "ckcm.v1.RunService",
        "ckcm.v1.TelemetryService",
        "grpc.health.v1.Health",
    ] {
        assert!(
            names.iter().any(|n| n == want),
            "{want} missing from {names:?}"
        );
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn accelerated_runs_beyond_the_cap_are_refused_with_resource_exhausted() {
    let dir = scratch_dir("cap-config");
    let config = dir.join("cap.toml");
    std::fs::write(&config, "[server]\nmax_accelerated_runs = 1\n[rigs.a]\nkind = \"simulated\"\n[rigs.b]\nkind = \"simulated\"\n").unwrap();
    let daemon = Ckcmd::start("cap", &["--config", config.to_str().unwrap()]).await;
    let channel = daemon.channel().await;
    let mut make = ControllerServiceClient::new(channel.clone());
    let preset = |rig: &str| pb::CreateControllerRequest {
        rig_id: rig.into(),
        source: Some(pb::create_controller_request::Source::Preset(
            law(LawKind::SynTdeNftsmc).into(),
        )),
        preset_switching: None,
    };
    let a = make
        .create_controller(preset("a"))
        .await
        .unwrap()
        .into_inner();
    let b = make
        .create_controller(preset("b"))
        .await
        .unwrap()
        .into_inner();
    // An hour of simulated time keeps rig a busy long enough to ask for a second run.
    let long = start(&channel, &a.id, 3600.0, pb::Clock::Accelerated)
        .await
        .unwrap();
    let (code, message) =
        code_and_message(start(&channel, &b.id, 1.0, pb::Clock::Accelerated).await);
    assert_eq!(code, Code::ResourceExhausted, "{message}");
    assert!(message.contains("max_accelerated_runs"), "{message}");
    // REALTIME runs do not count against the cap.
    let realtime = start(&channel, &b.id, 0.2, pb::Clock::Realtime)
        .await
        .unwrap();
    let mut runs = RunServiceClient::new(channel.clone());
    runs.stop_run(pb::StopRunRequest {
        run_id: long.id.clone(),
        ..Default::default()
    })
    .await
    .unwrap();
    let ended = runs
        .wait_run(pb::WaitRunRequest { run_id: long.id })
        .await
        .unwrap()
        .into_inner();
    assert_eq!(ended.end_reason, pb::EndReason::Stopped as i32);
    assert!(ended.ticks_done < ended.total_ticks);
    runs.wait_run(pb::WaitRunRequest {
        run_id: realtime.id,
    })
    .await
    .unwrap();
    std::fs::remove_dir_all(dir).ok();
}
