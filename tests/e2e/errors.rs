//! Bounded, honest errors: ids checked and never echoed whole, numbers in short form,
//! a body that is not protobuf refused as INVALID_ARGUMENT, reflection in v1 and
//! v1alpha, `realtime_elevated` known at StartRun, a finite force limit on every rig, and
//! of the process: no colour codes into a pipe, a `--check-config` that creates nothing.

use std::io::Read as _;
use std::process::{Command, Stdio};

use ckcm_control::LawKind;
use ckcm_proto::v1 as pb;
use ckcm_testkit::grpc;
use ckcm_testkit::{Ckcmd, Daemon, ScratchDir, Setup};
use pb::controller_service_client::ControllerServiceClient;
use pb::safety_service_client::SafetyServiceClient;
use prost::bytes::{Buf as _, BufMut as _};
use tonic::codec::{Codec, DecodeBuf, Decoder, EncodeBuf, Encoder};
use tonic::transport::Channel;
use tonic::{Code, Status};

use crate::{code_and_message, create_preset, start, start_preset};

/// The longest message a refusal may carry here: the rule plus at most 128 characters of
/// what the client sent.
const SHORT: usize = 300;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn ids_are_checked_and_no_message_echoes_a_long_value() {
    let daemon = Daemon::in_process("ids").await;
    let channel = daemon.channel().await;
    let huge = "r".repeat(10_240);
    let (code, message) = code_and_message(grpc::get_run(&channel, &huge).await);
    assert_eq!(
        (code, message.as_str()),
        (
            Code::InvalidArgument,
            "run_id: an id is at most 128 bytes, got 10240 bytes"
        )
    );
    // The longest valid id that names nothing: NOT_FOUND, and short.
    let longest = "x".repeat(128);
    let (code, message) = code_and_message(grpc::get_rig(&channel, &longest).await);
    assert_eq!(code, Code::NotFound);
    assert_eq!(message, format!("rig `{longest}` not found"));
    let (code, message) = code_and_message(grpc::get_rig(&channel, "sim\n0").await);
    assert_eq!(
        (code, message.as_str()),
        (
            Code::InvalidArgument,
            "rig_id: an id is printable ASCII without space (`!` to `~`), got byte 0x0A at offset 3"
        )
    );
    // Every request that names an id checks it, under its own field name.
    let big = "c".repeat(1 << 20);
    let (code, message) =
        code_and_message(start(&channel, &big, 1.0, pb::Clock::Accelerated).await);
    assert_eq!(code, Code::InvalidArgument);
    assert!(message.starts_with("controller_id: "), "{message}");
    assert!(message.len() < SHORT, "{} bytes", message.len());
    let mut safety = SafetyServiceClient::new(channel.clone());
    let (code, message) = code_and_message(
        safety
            .release_lease(pb::ReleaseLeaseRequest {
                lease_id: big.clone(),
            })
            .await,
    );
    assert_eq!(code, Code::InvalidArgument);
    assert!(message.starts_with("lease_id: "), "{message}");
    // A name (not an id) is taken, kept to 128 characters.
    let lease = safety
        .acquire_lease(pb::AcquireLeaseRequest {
            rig_id: "sim0".into(),
            holder: big.clone(),
            timeout_s: 0.0,
            take_over: false,
        })
        .await
        .unwrap()
        .into_inner();
    assert_eq!(lease.holder.len(), 128);
    let mut controllers = ControllerServiceClient::new(channel.clone());
    let (code, message) = code_and_message(
        controllers
            .get_controller(pb::GetControllerRequest { controller_id: big })
            .await,
    );
    assert_eq!(code, Code::InvalidArgument);
    assert!(message.starts_with("controller_id: "), "{message}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn numbers_in_messages_are_in_short_form() {
    let daemon = Daemon::in_process("short-numbers").await;
    let channel = daemon.channel().await;
    let controller = create_preset(&channel, LawKind::TdeLinear).await;
    let (code, message) =
        code_and_message(start(&channel, &controller.id, 1e308, pb::Clock::Accelerated).await);
    assert_eq!(code, Code::InvalidArgument);
    assert!(message.ends_with("got 1e308"), "{message}");
    assert!(message.len() < SHORT, "{} bytes", message.len());
    let mut spec = grpc::preset_spec(&channel, "sim0", pb::Law::SynTdeSmc).await;
    if let Some(pb::law_gains::Gains::SynTdeSmc(g)) =
        spec.gains.as_mut().and_then(|g| g.gains.as_mut())
    {
        g.ksw[1] = -1e308;
    }
    let (code, message) = code_and_message(
        ControllerServiceClient::new(channel.clone())
            .create_controller(pb::CreateControllerRequest {
                rig_id: "sim0".into(),
                source: Some(pb::create_controller_request::Source::Spec(spec)),
                preset_switching: None,
            })
            .await,
    );
    assert_eq!(
        (code, message.as_str()),
        (
            Code::InvalidArgument,
            "spec.gains.syn_tde_smc.ksw[1]: must be finite and > 0, got -1e308"
        )
    );
}

/// A codec that sends its bytes as they are and keeps whatever comes back.
#[derive(Clone, Copy, Default)]
struct RawBytes;

impl Codec for RawBytes {
    type Encode = Vec<u8>;
    type Decode = Vec<u8>;
    type Encoder = RawBytes;
    type Decoder = RawBytes;

    fn encoder(&mut self) -> RawBytes {
        RawBytes
    }

    fn decoder(&mut self) -> RawBytes {
        RawBytes
    }
}

impl Encoder for RawBytes {
    type Item = Vec<u8>;
    type Error = Status;

    fn encode(&mut self, item: Vec<u8>, dst: &mut EncodeBuf<'_>) -> Result<(), Status> {
        dst.put_slice(&item);
        Ok(())
    }
}

impl Decoder for RawBytes {
    type Item = Vec<u8>;
    type Error = Status;

    fn decode(&mut self, src: &mut DecodeBuf<'_>) -> Result<Option<Vec<u8>>, Status> {
        Ok(Some(src.copy_to_bytes(src.remaining()).to_vec()))
    }
}

/// One gRPC frame of `body` to `path` over the channel's HTTP/2 connection.
async fn raw_call(channel: &Channel, path: &'static str, body: Vec<u8>) -> Result<Vec<u8>, Status> {
    let mut grpc = tonic::client::Grpc::new(channel.clone());
    grpc.ready().await.expect("the channel is ready");
    grpc.unary(
        tonic::Request::new(body),
        tonic::codegen::http::uri::PathAndQuery::from_static(path),
        RawBytes,
    )
    .await
    .map(tonic::Response::into_inner)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_body_that_is_not_protobuf_is_invalid_argument() {
    let daemon = Daemon::in_process("garbage").await;
    let channel = daemon.channel().await;
    // Field 1 with wire type 7 (there is none), then a varint that never ends.
    for body in [vec![0x0F, 0xFF, 0xFF], vec![0xFF; 11]] {
        for path in [
            "/ckcm.v1.RunService/GetRun",
            "/ckcm.v1.RunService/StartRun",
            "/ckcm.v1.ControllerService/CreateController",
        ] {
            let status = raw_call(&channel, path, body.clone())
                .await
                .expect_err("garbage is refused");
            assert_eq!(status.code(), Code::InvalidArgument, "{path}: {status:?}");
            assert!(
                status
                    .message()
                    .starts_with("the message is not valid protobuf: "),
                "{path}: {status:?}"
            );
        }
    }
    // The same path with a well-formed body gets the handler's answer.
    let status = raw_call(
        &channel,
        "/ckcm.v1.RunService/GetRun",
        prost::Message::encode_to_vec(&pb::GetRunRequest {
            run_id: "run-9".into(),
        }),
    )
    .await
    .expect_err("no such run");
    assert_eq!(status.code(), Code::NotFound);
}

/// The services a ListServices request to reflection version `$v` (`v1`, `v1alpha`:
/// two generated modules of the same shape) names.
macro_rules! listed_services {
    ($v:ident, $channel:expr) => {{
        use tonic_reflection::pb::$v::ServerReflectionRequest;
        use tonic_reflection::pb::$v::server_reflection_client::ServerReflectionClient;
        use tonic_reflection::pb::$v::server_reflection_request::MessageRequest;
        use tonic_reflection::pb::$v::server_reflection_response::MessageResponse;
        let request = ServerReflectionRequest {
            host: String::new(),
            message_request: Some(MessageRequest::ListServices(String::new())),
        };
        let mut stream = ServerReflectionClient::new($channel)
            .server_reflection_info(tokio_stream::iter(vec![request]))
            .await
            .unwrap()
            .into_inner();
        let response = stream.message().await.unwrap().unwrap();
        let Some(MessageResponse::ListServicesResponse(list)) = response.message_response else {
            panic!("unexpected {} answer", stringify!($v));
        };
        list.service
            .into_iter()
            .map(|s| s.name)
            .collect::<Vec<String>>()
    }};
}

/// Which of `services` reflection version `$v` cannot describe (FileContainingSymbol
/// answers no file for it): a tool such as `buf curl --list-methods` stops at the first.
macro_rules! undescribed_services {
    ($v:ident, $channel:expr, $services:expr) => {{
        use tonic_reflection::pb::$v::ServerReflectionRequest;
        use tonic_reflection::pb::$v::server_reflection_client::ServerReflectionClient;
        use tonic_reflection::pb::$v::server_reflection_request::MessageRequest;
        use tonic_reflection::pb::$v::server_reflection_response::MessageResponse;
        let mut missing = Vec::new();
        for service in $services {
            let request = ServerReflectionRequest {
                host: String::new(),
                message_request: Some(MessageRequest::FileContainingSymbol(service.clone())),
            };
            let mut stream = ServerReflectionClient::new($channel.clone())
                .server_reflection_info(tokio_stream::iter(vec![request]))
                .await
                .unwrap()
                .into_inner();
            match stream
                .message()
                .await
                .map(|r| r.and_then(|r| r.message_response))
            {
                Ok(Some(MessageResponse::FileDescriptorResponse(files)))
                    if !files.file_descriptor_proto.is_empty() => {}
                other => missing.push(format!("{service}: {other:?}")),
            }
        }
        missing
    }};
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn reflection_v1_and_v1alpha_list_the_api_health_and_themselves() {
    let daemon = Daemon::in_process("reflection").await;
    let channel = daemon.channel().await;
    let v1 = listed_services!(v1, channel.clone());
    let v1alpha = listed_services!(v1alpha, channel.clone());
    assert_eq!(v1, v1alpha);
    for want in [
        "ckcm.v1.RunService",
        "ckcm.v1.TelemetryService",
        "grpc.health.v1.Health",
        "grpc.reflection.v1.ServerReflection",
        "grpc.reflection.v1alpha.ServerReflection",
    ] {
        assert!(v1.iter().any(|n| n == want), "{want} missing from {v1:?}");
    }
    // Each version describes every service it lists, the other version included.
    assert_eq!(
        undescribed_services!(v1, channel, &v1),
        Vec::<String>::new()
    );
    assert_eq!(
        undescribed_services!(v1alpha, channel, &v1),
        Vec::<String>::new()
    );
}

/// StartRun's answer and GetRun's, a moment later, on a REALTIME run.
async fn elevation_at_start_and_later(daemon: &Daemon) -> (bool, bool) {
    let channel = daemon.channel().await;
    let run = start_preset(&channel, LawKind::TdeLinear, 5.0, pb::Clock::Realtime).await;
    tokio::time::sleep(std::time::Duration::from_millis(50)).await;
    let later = grpc::get_run(&channel, &run.id).await.unwrap();
    grpc::stop_run(&channel, &run.id, "").await.unwrap();
    (run.realtime_elevated, later.realtime_elevated)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn start_run_reports_realtime_elevation_as_get_run_does() {
    let daemon = Daemon::in_process("elevated").await;
    let (at_start, later) = elevation_at_start_and_later(&daemon).await;
    assert_eq!(at_start, later, "StartRun and GetRun disagree");
    let off = Setup::new("elevation-off")
        .toml("[server]\nrealtime_priority = 0\n")
        .start()
        .await;
    assert_eq!(elevation_at_start_and_later(&off).await, (false, false));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_absurd_gain_commands_at_most_the_default_force_limit() {
    let daemon = Daemon::in_process("force-limit").await;
    let channel = daemon.channel().await;
    let rig = grpc::get_rig(&channel, "sim0").await.unwrap();
    assert_eq!(rig.force_limit_n, [100.0, 100.0]);
    let mut spec = grpc::preset_spec(&channel, "sim0", pb::Law::SynTdeSmc).await;
    if let Some(pb::law_gains::Gains::SynTdeSmc(g)) =
        spec.gains.as_mut().and_then(|g| g.gains.as_mut())
    {
        g.ksw = vec![1e308, 1e308];
    }
    let controller = ControllerServiceClient::new(channel.clone())
        .create_controller(pb::CreateControllerRequest {
            rig_id: "sim0".into(),
            source: Some(pb::create_controller_request::Source::Spec(spec)),
            preset_switching: None,
        })
        .await
        .expect("a huge but finite gain is a valid gain")
        .into_inner();
    let run = start(&channel, &controller.id, 1.0, pb::Clock::Accelerated)
        .await
        .unwrap();
    let ended = grpc::wait_run(&channel, &run.id).await;
    let samples = grpc::recording(&channel, &run.id).await;
    assert!(!samples.is_empty());
    let peak = samples
        .iter()
        .flat_map(|s| s.force_n.iter().copied())
        .fold(0.0_f64, |m, f| m.max(f.abs()));
    assert_eq!(peak, 100.0, "tick 0 is clipped to the limit, not 1e307 N");
    assert!(
        samples[0].force_n.iter().all(|f| f.abs() == 100.0),
        "{:?}",
        samples[0].force_n
    );
    let saturated: u64 = ended.saturated_ticks.iter().sum();
    assert!(saturated >= 1, "{:?}", ended.saturated_ticks);
}

#[test]
fn logs_into_a_pipe_carry_no_colour_codes() {
    // At info, the daemon logs its shutdown: there is text to look at.
    let setup = Setup::new("no-ansi");
    let mut command = setup.command(env!("CARGO_BIN_EXE_ckcmd"));
    command
        .args(["--listen", "127.0.0.1:0"])
        .env("RUST_LOG", "info")
        .stderr(Stdio::piped());
    let mut ckcmd = Ckcmd::spawn(command, setup);
    let mut stderr = ckcmd.stderr().expect("piped");
    assert_eq!(ckcmd.terminate().code(), Some(0));
    let mut logs = Vec::new();
    stderr.read_to_end(&mut logs).unwrap();
    let text = String::from_utf8_lossy(&logs);
    assert!(text.contains("shutting down"), "{text}");
    assert!(
        !logs.contains(&0x1B),
        "an ESC byte in piped logs:\n{text:?}"
    );
}

#[test]
fn check_config_creates_nothing() {
    let dir = ScratchDir::new("check-config");
    let data_dir = dir.join("not-yet").join("data");
    // Stdout (the configuration printed) is not the point here: what is left on disk is.
    let status = Command::new(env!("CARGO_BIN_EXE_ckcmd"))
        .args(["--check-config", "--data-dir"])
        .arg(&data_dir)
        .stdout(Stdio::null())
        .status()
        .unwrap();
    assert!(status.success(), "{status:?}");
    assert!(
        !data_dir.exists(),
        "--check-config created {}",
        data_dir.display()
    );
    assert!(!dir.join("not-yet").exists());
}
