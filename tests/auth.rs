//! Access control of the real `ckcmd`: bearer tokens and roles on every RPC of every
//! service (and on every method the descriptor set lists, so a new RPC is covered the
//! day it appears), open health, the loopback rule, TLS with and without client
//! certificates, the message size limit, and the redaction of tokens.

#[path = "support/certs.rs"]
mod certs;

use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use ckcm_proto::v1 as pb;
use pb::controller_service_client::ControllerServiceClient;
use pb::recording_service_client::RecordingServiceClient;
use pb::rig_service_client::RigServiceClient;
use pb::run_service_client::RunServiceClient;
use pb::safety_service_client::SafetyServiceClient;
use pb::telemetry_service_client::TelemetryServiceClient;
use prost::Message as _;
use tonic::codegen::http::uri::PathAndQuery;
use tonic::metadata::MetadataValue;
use tonic::service::interceptor::InterceptedService;
use tonic::transport::{Certificate, Channel, ClientTlsConfig, Endpoint, Identity};
use tonic::{Code, Status};
use tonic_health::pb::HealthCheckRequest;
use tonic_health::pb::health_check_response::ServingStatus;
use tonic_health::pb::health_client::HealthClient;

const OPERATOR_TOKEN: &str = "operator-token-0123456789abcdef";
const VIEWER_TOKEN: &str = "viewer-token-from-env-0123456789";
const VIEWER_ENV: &str = "CKCM_TEST_DASH_TOKEN";

/// `[auth]` with an operator token inline and a viewer token from the environment.
const TOKENS_TOML: &str = r#"
[[auth.tokens]]
name = "alice"
role = "operator"
token = "operator-token-0123456789abcdef"

[[auth.tokens]]
name = "dash"
role = "viewer"
token_env = "CKCM_TEST_DASH_TOKEN"
"#;

fn scratch_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ckcm-auth-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// How a test client reaches the daemon.
#[derive(Clone, Default)]
struct Connector {
    /// `Some`: TLS trusting this CA (PEM); `None`: plaintext.
    ca: Option<Vec<u8>>,
    /// TLS without any trusted root (the server's certificate cannot verify).
    tls_without_roots: bool,
    /// Client certificate and key (PEM).
    identity: Option<(Vec<u8>, Vec<u8>)>,
}

impl Connector {
    fn tls(pki: &certs::Pki) -> Self {
        Connector {
            ca: Some(std::fs::read(&pki.ca).unwrap()),
            ..Connector::default()
        }
    }

    fn with_client_cert(mut self, pki: &certs::Pki) -> Self {
        self.identity = Some((
            std::fs::read(&pki.client_cert).unwrap(),
            std::fs::read(&pki.client_key).unwrap(),
        ));
        self
    }

    fn is_tls(&self) -> bool {
        self.ca.is_some() || self.tls_without_roots
    }

    async fn channel(&self, addr: &str) -> Result<Channel, String> {
        let scheme = if self.is_tls() { "https" } else { "http" };
        let mut endpoint = Endpoint::from_shared(format!("{scheme}://{addr}"))
            .unwrap()
            .connect_timeout(Duration::from_secs(5))
            .timeout(Duration::from_secs(10));
        if self.is_tls() {
            let mut tls = ClientTlsConfig::new().domain_name("localhost");
            if let Some(ca) = &self.ca {
                tls = tls.ca_certificate(Certificate::from_pem(ca));
            }
            if let Some((cert, key)) = &self.identity {
                tls = tls.identity(Identity::from_pem(cert, key));
            }
            endpoint = endpoint.tls_config(tls).map_err(|e| format!("{e:?}"))?;
        }
        endpoint.connect().await.map_err(|e| format!("{e:?}"))
    }

    /// Connects and asks health; either failing is an error.
    async fn health(&self, addr: &str) -> Result<ServingStatus, String> {
        let channel = self.channel(addr).await?;
        let status = HealthClient::new(channel)
            .check(HealthCheckRequest {
                service: String::new(),
            })
            .await
            .map_err(|s| format!("{s:?}"))?
            .into_inner()
            .status;
        Ok(ServingStatus::try_from(status).unwrap())
    }
}

/// A running `ckcmd`, killed when dropped.
struct Ckcmd {
    child: Child,
    addr: String,
    dir: PathBuf,
}

impl Drop for Ckcmd {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

fn ckcmd(dir: &Path, config: &str, extra: &[&str]) -> Command {
    let path = dir.join("ckcmd.toml");
    std::fs::write(&path, config).unwrap();
    let mut command = Command::new(env!("CARGO_BIN_EXE_ckcmd"));
    command
        .arg("--config")
        .arg(&path)
        .arg("--data-dir")
        .arg(dir.join("data"))
        .args(extra)
        .env(VIEWER_ENV, VIEWER_TOKEN)
        .env("RUST_LOG", "warn")
        .stdin(Stdio::null());
    command
}

/// Reads the readiness line and returns the address it names.
fn readiness(child: &mut Child) -> String {
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    line.trim()
        .strip_prefix("ckcmd listening on ")
        .unwrap_or_else(|| panic!("unexpected first line {line:?}"))
        .to_owned()
}

impl Ckcmd {
    /// Starts ckcmd with `config` on 127.0.0.1:0 and waits until `connector` sees it
    /// SERVING.
    async fn start(name: &str, config: &str, connector: &Connector) -> Ckcmd {
        let dir = scratch_dir(name);
        let mut child = ckcmd(&dir, config, &["--listen", "127.0.0.1:0"])
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("ckcmd starts");
        let addr = tokio::task::spawn_blocking(move || {
            let addr = readiness(&mut child);
            (child, addr)
        })
        .await
        .unwrap();
        let daemon = Ckcmd {
            child: addr.0,
            addr: addr.1,
            dir,
        };
        let mut last = String::new();
        for _ in 0..200 {
            match connector.health(&daemon.addr).await {
                Ok(ServingStatus::Serving) => return daemon,
                Ok(other) => last = format!("{other:?}"),
                Err(e) => last = e,
            }
            // Between health probes only; readiness itself is the health answer.
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
        panic!("ckcmd never reported SERVING: {last}");
    }
}

/// Adds `authorization` as given (a whole header value) to every call.
#[derive(Clone)]
struct Header(Option<&'static str>);

impl tonic::service::Interceptor for Header {
    fn call(&mut self, mut request: tonic::Request<()>) -> Result<tonic::Request<()>, Status> {
        if let Some(value) = self.0 {
            request
                .metadata_mut()
                .insert("authorization", MetadataValue::from_static(value));
        }
        Ok(request)
    }
}

type Ch = InterceptedService<Channel, Header>;

/// Who calls.
#[derive(Clone, Copy, Debug, PartialEq)]
enum As {
    NoToken,
    BadToken,
    Viewer,
    Operator,
}

impl As {
    const ALL: [As; 4] = [As::NoToken, As::BadToken, As::Viewer, As::Operator];

    fn header(self) -> Header {
        Header(match self {
            As::NoToken => None,
            As::BadToken => Some("Bearer not-a-configured-token-at-all"),
            As::Viewer => Some("Bearer viewer-token-from-env-0123456789"),
            As::Operator => Some("Bearer operator-token-0123456789abcdef"),
        })
    }
}

/// What a method needs.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Needs {
    Viewer,
    Operator,
}

/// Every RPC of every ckcm.v1 service, with what it needs. Arguments name things that
/// do not exist, so a call that passes authorization changes nothing.
const RPCS: [(&str, &str, Needs); 24] = [
    ("RigService", "ListRigs", Needs::Viewer),
    ("RigService", "GetRig", Needs::Viewer),
    ("ControllerService", "CreateController", Needs::Operator),
    ("ControllerService", "GetController", Needs::Viewer),
    ("ControllerService", "ListControllers", Needs::Viewer),
    ("ControllerService", "UpdateController", Needs::Operator),
    ("ControllerService", "DeleteController", Needs::Operator),
    ("RunService", "StartRun", Needs::Operator),
    ("RunService", "StopRun", Needs::Operator),
    ("RunService", "GetRun", Needs::Viewer),
    ("RunService", "ListRuns", Needs::Viewer),
    ("RunService", "WaitRun", Needs::Viewer),
    ("TelemetryService", "Subscribe", Needs::Viewer),
    ("RecordingService", "ReadRecording", Needs::Viewer),
    ("RecordingService", "ExportCsv", Needs::Viewer),
    ("RunService", "Heartbeat", Needs::Operator),
    ("SafetyService", "EStop", Needs::Operator),
    ("SafetyService", "ResetRig", Needs::Operator),
    ("SafetyService", "AcquireLease", Needs::Operator),
    ("SafetyService", "RetainLease", Needs::Operator),
    ("SafetyService", "ReleaseLease", Needs::Operator),
    // Same RPCs, valid-looking arguments that still refer to nothing.
    ("RunService", "StartRun", Needs::Operator),
    ("ControllerService", "CreateController", Needs::Operator),
    ("RunService", "StopRun", Needs::Operator),
];

/// Calls `method` through the generated client; `variant` picks the argument set.
async fn call(method: &str, variant: usize, ch: Ch) -> Result<(), Status> {
    let missing_run = || "run-missing".to_owned();
    let missing_ctl = || "ctl-missing".to_owned();
    match method {
        "ListRigs" => RigServiceClient::new(ch)
            .list_rigs(pb::ListRigsRequest {})
            .await
            .map(drop),
        "GetRig" => RigServiceClient::new(ch)
            .get_rig(pb::GetRigRequest {
                rig_id: "no-such-rig".into(),
            })
            .await
            .map(drop),
        "CreateController" => ControllerServiceClient::new(ch)
            .create_controller(pb::CreateControllerRequest {
                rig_id: if variant == 0 { "no-such-rig" } else { "" }.into(),
                source: (variant == 0)
                    .then(|| pb::create_controller_request::Source::Preset(pb::Law::Linear.into())),
                preset_switching: None,
            })
            .await
            .map(drop),
        "GetController" => ControllerServiceClient::new(ch)
            .get_controller(pb::GetControllerRequest {
                controller_id: missing_ctl(),
            })
            .await
            .map(drop),
        "ListControllers" => ControllerServiceClient::new(ch)
            .list_controllers(pb::ListControllersRequest {
                rig_id: String::new(),
            })
            .await
            .map(drop),
        "UpdateController" => ControllerServiceClient::new(ch)
            .update_controller(pb::UpdateControllerRequest {
                controller_id: missing_ctl(),
                spec: None,
                ..Default::default()
            })
            .await
            .map(drop),
        "DeleteController" => ControllerServiceClient::new(ch)
            .delete_controller(pb::DeleteControllerRequest {
                controller_id: missing_ctl(),
            })
            .await
            .map(drop),
        "StartRun" => RunServiceClient::new(ch)
            .start_run(pb::StartRunRequest {
                controller_id: missing_ctl(),
                trajectory: (variant > 0).then_some(pb::Trajectory {
                    kind: Some(pb::trajectory::Kind::Paper(pb::trajectory::Paper {})),
                }),
                duration_s: if variant > 0 { 1.0 } else { 0.0 },
                clock: pb::Clock::Accelerated.into(),
                simulation: None,
                ..Default::default()
            })
            .await
            .map(drop),
        "StopRun" => RunServiceClient::new(ch)
            .stop_run(pb::StopRunRequest {
                run_id: if variant > 0 {
                    String::new()
                } else {
                    missing_run()
                },
                ..Default::default()
            })
            .await
            .map(drop),
        "GetRun" => RunServiceClient::new(ch)
            .get_run(pb::GetRunRequest {
                run_id: missing_run(),
            })
            .await
            .map(drop),
        "ListRuns" => RunServiceClient::new(ch)
            .list_runs(pb::ListRunsRequest {})
            .await
            .map(drop),
        "WaitRun" => RunServiceClient::new(ch)
            .wait_run(pb::WaitRunRequest {
                run_id: missing_run(),
            })
            .await
            .map(drop),
        "Subscribe" => {
            let mut stream = TelemetryServiceClient::new(ch)
                .subscribe(pb::SubscribeRequest {
                    run_id: missing_run(),
                    decimation: 1,
                    fields: vec![],
                    from_start: false,
                })
                .await?
                .into_inner();
            stream.message().await.map(drop)
        }
        "ReadRecording" => {
            let mut stream = RecordingServiceClient::new(ch)
                .read_recording(pb::ReadRecordingRequest {
                    run_id: missing_run(),
                })
                .await?
                .into_inner();
            stream.message().await.map(drop)
        }
        "ExportCsv" => {
            let mut stream = RecordingServiceClient::new(ch)
                .export_csv(pb::ExportCsvRequest {
                    run_id: missing_run(),
                })
                .await?
                .into_inner();
            stream.message().await.map(drop)
        }
        "Heartbeat" => RunServiceClient::new(ch)
            .heartbeat(pb::HeartbeatRequest {
                run_id: missing_run(),
            })
            .await
            .map(drop),
        "EStop" => SafetyServiceClient::new(ch)
            .e_stop(pb::EStopRequest {
                rig_id: "rig-missing".into(),
                by: String::new(),
            })
            .await
            .map(drop),
        "ResetRig" => SafetyServiceClient::new(ch)
            .reset_rig(pb::ResetRigRequest {
                rig_id: "rig-missing".into(),
                by: String::new(),
            })
            .await
            .map(drop),
        "AcquireLease" => SafetyServiceClient::new(ch)
            .acquire_lease(pb::AcquireLeaseRequest {
                rig_id: "rig-missing".into(),
                ..Default::default()
            })
            .await
            .map(drop),
        "RetainLease" => SafetyServiceClient::new(ch)
            .retain_lease(pb::RetainLeaseRequest {
                lease_id: "lease-missing".into(),
            })
            .await
            .map(drop),
        "ReleaseLease" => SafetyServiceClient::new(ch)
            .release_lease(pb::ReleaseLeaseRequest {
                lease_id: "lease-missing".into(),
            })
            .await
            .map(drop),
        other => panic!("no typed call for {other}: add it to RPCS and call()"),
    }
}

/// Checks one outcome; a mismatch is described.
fn judge(path: &str, needs: Needs, who: As, outcome: &Result<(), Status>) -> Option<String> {
    let code = outcome.as_ref().err().map(Status::code);
    let message = outcome
        .as_ref()
        .err()
        .map(|s| s.message().to_owned())
        .unwrap_or_default();
    let ok = match (who, needs) {
        (As::NoToken, _) => {
            code == Some(Code::Unauthenticated) && message.contains("missing bearer token")
        }
        (As::BadToken, _) => code == Some(Code::Unauthenticated) && message == "unknown token",
        (As::Viewer, Needs::Operator) => {
            code == Some(Code::PermissionDenied)
                && message == format!("token `dash` has role viewer; {path} needs operator")
        }
        (As::Viewer, Needs::Viewer) | (As::Operator, _) => {
            !matches!(code, Some(Code::Unauthenticated | Code::PermissionDenied))
        }
    };
    (!ok).then(|| format!("{path} as {who:?} (needs {needs:?}): got {code:?} {message:?}"))
}

#[tokio::test]
async fn every_rpc_of_every_service_checks_token_and_role() {
    let daemon = Ckcmd::start("table", TOKENS_TOML, &Connector::default()).await;
    let channel = Connector::default().channel(&daemon.addr).await.unwrap();
    let mut wrong = Vec::new();
    let mut checked = 0;
    for (i, (service, method, needs)) in RPCS.iter().enumerate() {
        let variant = usize::from(i >= 15);
        let path = format!("/ckcm.v1.{service}/{method}");
        for who in As::ALL {
            let ch = InterceptedService::new(channel.clone(), who.header());
            let outcome = call(method, variant, ch).await;
            wrong.extend(judge(&path, *needs, who, &outcome));
            checked += 1;
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
    assert_eq!(checked, RPCS.len() * 4);

    // The records name the authenticated caller, whatever the request says.
    let ch = InterceptedService::new(channel.clone(), As::Operator.header());
    let lease = SafetyServiceClient::new(ch)
        .acquire_lease(pb::AcquireLeaseRequest {
            rig_id: "sim0".into(),
            holder: "someone-else".into(),
            ..Default::default()
        })
        .await
        .unwrap()
        .into_inner();
    assert_eq!(lease.holder, "alice");

    // Health is open: no token, a bad one, a good one.
    for who in As::ALL {
        let ch = InterceptedService::new(channel.clone(), who.header());
        let status = HealthClient::new(ch)
            .check(HealthCheckRequest {
                service: "ckcm.v1.RunService".into(),
            })
            .await
            .unwrap_or_else(|s| panic!("health as {who:?}: {s:?}"))
            .into_inner()
            .status;
        assert_eq!(status, ServingStatus::Serving as i32);
    }
}

/// A method of the descriptor sets: its path and whether each side streams.
struct Method {
    path: String,
    client_streaming: bool,
    server_streaming: bool,
}

fn methods(descriptor_set: &[u8]) -> Vec<Method> {
    let set = prost_types::FileDescriptorSet::decode(descriptor_set).unwrap();
    let mut out = Vec::new();
    for file in set.file {
        for service in &file.service {
            for m in &service.method {
                out.push(Method {
                    path: format!("/{}.{}/{}", file.package(), service.name(), m.name()),
                    client_streaming: m.client_streaming(),
                    server_streaming: m.server_streaming(),
                });
            }
        }
    }
    out
}

/// Calls any method with an empty request message (valid for every protobuf message).
async fn raw_call(ch: Ch, m: &Method) -> Result<(), Status> {
    let mut grpc = tonic::client::Grpc::new(ch);
    grpc.ready()
        .await
        .map_err(|e| Status::unavailable(e.to_string()))?;
    let path = PathAndQuery::try_from(m.path.as_str()).unwrap();
    let codec = tonic_prost::ProstCodec::<(), ()>::default();
    let one = || tonic::Request::new(tokio_stream::iter([()]));
    match (m.client_streaming, m.server_streaming) {
        (false, false) => grpc
            .unary(tonic::Request::new(()), path, codec)
            .await
            .map(drop),
        (false, true) => grpc
            .server_streaming(tonic::Request::new(()), path, codec)
            .await
            .map(drop),
        (true, false) => grpc.client_streaming(one(), path, codec).await.map(drop),
        (true, true) => grpc.streaming(one(), path, codec).await.map(drop),
    }
}

/// The documented rule, written out independently of the daemon's code.
fn documented_needs(path: &str) -> Option<Needs> {
    if path.starts_with("/grpc.health.v1.Health/") {
        return None;
    }
    if path.starts_with("/grpc.reflection.") {
        return Some(Needs::Viewer);
    }
    let method = path.rsplit('/').next().unwrap();
    let read = ["Get", "List", "Wait", "Subscribe", "Read", "Export"]
        .iter()
        .any(|v| method.starts_with(v));
    Some(if read { Needs::Viewer } else { Needs::Operator })
}

#[tokio::test]
async fn every_method_the_daemon_serves_is_default_deny_for_non_readers() {
    let daemon = Ckcmd::start("sweep", TOKENS_TOML, &Connector::default()).await;
    let channel = Connector::default().channel(&daemon.addr).await.unwrap();
    let mut all = methods(ckcm_proto::FILE_DESCRIPTOR_SET);
    let known: Vec<String> = RPCS
        .iter()
        .map(|(s, m, _)| format!("/ckcm.v1.{s}/{m}"))
        .collect();
    for m in &all {
        // The typed table must keep up with the API (future RPCs are swept below too).
        if !known.contains(&m.path) {
            eprintln!(
                "note: {} has no typed row in RPCS; swept generically",
                m.path
            );
        }
    }
    assert!(all.len() >= 15, "{} methods", all.len());
    all.extend(methods(tonic_health::pb::FILE_DESCRIPTOR_SET));
    for path in [
        "/grpc.reflection.v1.ServerReflection/ServerReflectionInfo",
        "/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo",
    ] {
        all.push(Method {
            path: path.into(),
            client_streaming: true,
            server_streaming: true,
        });
    }
    // An RPC no service has yet: refused before routing, as an operator's.
    all.push(Method {
        path: "/ckcm.v1.RigService/EStopEverything".into(),
        client_streaming: false,
        server_streaming: false,
    });
    let mut wrong = Vec::new();
    for m in &all {
        for who in As::ALL {
            let ch = InterceptedService::new(channel.clone(), who.header());
            let outcome = raw_call(ch, m).await;
            match documented_needs(&m.path) {
                Some(needs) => wrong.extend(judge(&m.path, needs, who, &outcome)),
                None => {
                    if let Err(s) = &outcome {
                        wrong.push(format!("{} as {who:?} is open: got {s:?}", m.path));
                    }
                }
            }
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

#[tokio::test]
async fn without_tokens_every_call_is_allowed_on_loopback() {
    let daemon = Ckcmd::start("open", "", &Connector::default()).await;
    let channel = Connector::default().channel(&daemon.addr).await.unwrap();
    for (i, (service, method, needs)) in RPCS.iter().enumerate() {
        let path = format!("/ckcm.v1.{service}/{method}");
        let ch = InterceptedService::new(channel.clone(), As::NoToken.header());
        let outcome = call(method, usize::from(i >= 15), ch).await;
        let failure = judge(&path, *needs, As::Operator, &outcome);
        assert!(failure.is_none(), "{failure:?}");
    }
}

#[tokio::test]
async fn oversized_requests_are_refused_by_max_message_bytes() {
    let config = format!("[server]\nmax_message_bytes = 1024\n{TOKENS_TOML}");
    let daemon = Ckcmd::start("size", &config, &Connector::default()).await;
    let channel = Connector::default().channel(&daemon.addr).await.unwrap();
    let ch = InterceptedService::new(channel, As::Viewer.header());
    let get = |len: usize| {
        let mut client = RigServiceClient::new(ch.clone());
        async move {
            client
                .get_rig(pb::GetRigRequest {
                    rig_id: "r".repeat(len),
                })
                .await
                .map(drop)
        }
    };
    let small = get(900).await.unwrap_err();
    assert_eq!(small.code(), Code::NotFound, "{small:?}");
    let big = get(2000).await.unwrap_err();
    assert!(
        matches!(big.code(), Code::ResourceExhausted | Code::OutOfRange),
        "{big:?}"
    );
    assert!(big.message().contains("too large"), "{big:?}");
}

#[test]
fn check_config_never_prints_a_token() {
    let dir = scratch_dir("check");
    let out = ckcmd(&dir, TOKENS_TOML, &["--check-config"])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{out:?}");
    assert!(stdout.contains("<redacted>"), "{stdout}");
    assert!(stdout.contains("CKCM_TEST_DASH_TOKEN"), "{stdout}");
    for secret in [OPERATOR_TOKEN, VIEWER_TOKEN] {
        assert!(!stdout.contains(secret), "token printed:\n{stdout}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn token_errors_exit_64_naming_the_key_before_binding() {
    let dir = scratch_dir("token-errors");
    let config = "[[auth.tokens]]\nname = \"dash\"\nrole = \"viewer\"\ntoken_env = \"CKCM_TEST_UNSET_TOKEN\"\n\n[[auth.tokens]]\nname = \"dash\"\nrole = \"admin\"\ntoken = \"short\"\n";
    let out = ckcmd(&dir, config, &["--listen", "127.0.0.1:0"])
        .env_remove("CKCM_TEST_UNSET_TOKEN")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(64), "{stderr}");
    assert!(out.stdout.is_empty(), "bound anyway: {out:?}");
    for expected in [
        "auth.tokens[0].token_env: environment variable CKCM_TEST_UNSET_TOKEN is not set",
        "auth.tokens[1].name: duplicate name `dash`",
        "auth.tokens[1].role: unknown role `admin`",
        "auth.tokens[1].token: tokens must be at least 16 characters",
    ] {
        assert!(stderr.contains(expected), "{expected:?} missing:\n{stderr}");
    }
    assert!(!stderr.contains("short\""), "{stderr}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_non_loopback_address_without_tokens_is_refused_unless_allowed() {
    let dir = scratch_dir("remote");
    let out = ckcmd(&dir, "", &["--listen", "0.0.0.0:0"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(64), "{stderr}");
    assert!(out.stdout.is_empty(), "bound anyway: {out:?}");
    assert!(
        stderr.contains("server.listen: `0.0.0.0:0` is not a loopback address")
            && stderr.contains("allow_unauthenticated_remote"),
        "{stderr}"
    );

    // Allowed by the flag: it serves, and says at start that anyone may command the rig.
    let mut child = ckcmd(
        &dir,
        "",
        &["--listen", "0.0.0.0:0", "--allow-unauthenticated-remote"],
    )
    .stdout(Stdio::piped())
    .stderr(Stdio::piped())
    .spawn()
    .unwrap();
    let addr = readiness(&mut child);
    assert!(addr.starts_with("0.0.0.0:"), "{addr}");
    child.kill().unwrap();
    child.wait().unwrap();
    let mut stderr = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut stderr)
        .unwrap();
    assert!(
        stderr.contains("WARN")
            && stderr.contains("anyone who can reach the port can command the rig"),
        "{stderr}"
    );

    // Tokens make a non-loopback address acceptable without the flag.
    let mut child = ckcmd(&dir, TOKENS_TOML, &["--listen", "0.0.0.0:0"])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let addr = readiness(&mut child);
    assert!(addr.starts_with("0.0.0.0:"), "{addr}");
    child.kill().unwrap();
    child.wait().unwrap();
    let _ = std::fs::remove_dir_all(&dir);
}

fn tls_toml(pki: &certs::Pki, client_ca: Option<(&Path, Option<bool>)>) -> String {
    let mut text = format!(
        "[tls]\ncert_path = {:?}\nkey_path = {:?}\n",
        pki.server_cert, pki.server_key
    );
    if let Some((ca, require)) = client_ca {
        text += &format!("client_ca_path = {ca:?}\n");
        if let Some(require) = require {
            text += &format!("require_client_cert = {require}\n");
        }
    }
    text
}

#[tokio::test]
async fn tls_serves_clients_that_trust_the_ca_and_refuses_plaintext() {
    let dir = scratch_dir("tls-pki");
    let pki = certs::generate(&dir);
    let config = format!("{}{TOKENS_TOML}", tls_toml(&pki, None));
    let with_ca = Connector::tls(&pki);
    let daemon = Ckcmd::start("tls", &config, &with_ca).await;

    // The handshake succeeds with the CA, and tokens still apply over TLS.
    let channel = with_ca.channel(&daemon.addr).await.unwrap();
    let viewer = InterceptedService::new(channel.clone(), As::Viewer.header());
    let rigs = RigServiceClient::new(viewer.clone())
        .list_rigs(pb::ListRigsRequest {})
        .await
        .unwrap()
        .into_inner()
        .rigs;
    assert_eq!(rigs.len(), 1);
    let denied = call("StopRun", 0, viewer).await.unwrap_err();
    assert_eq!(denied.code(), Code::PermissionDenied);

    // A client that does not trust the CA, or one that trusts another CA, fails.
    let no_roots = Connector {
        tls_without_roots: true,
        ..Connector::default()
    };
    assert!(no_roots.health(&daemon.addr).await.is_err());
    let other = Connector {
        ca: Some(std::fs::read(&pki.other_ca).unwrap()),
        ..Connector::default()
    };
    let err = other.health(&daemon.addr).await.unwrap_err();
    assert!(
        err.contains("UnknownIssuer") || err.contains("certificate"),
        "{err}"
    );
    // Plaintext against the TLS port fails.
    assert!(Connector::default().health(&daemon.addr).await.is_err());
    let _ = std::fs::remove_dir_all(&dir);
}

#[tokio::test]
async fn client_certificates_are_required_or_optional_as_configured() {
    let dir = scratch_dir("mtls-pki");
    let pki = certs::generate(&dir);
    let with_cert = Connector::tls(&pki).with_client_cert(&pki);
    let without_cert = Connector::tls(&pki);

    // Required (the default once client_ca_path is set).
    let config = tls_toml(&pki, Some((&pki.ca, None)));
    let daemon = Ckcmd::start("mtls", &config, &with_cert).await;
    assert_eq!(
        with_cert.health(&daemon.addr).await,
        Ok(ServingStatus::Serving)
    );
    assert!(
        without_cert.health(&daemon.addr).await.is_err(),
        "a client without a certificate got in"
    );
    // A certificate from a CA the daemon does not trust is refused too.
    let foreign = scratch_dir("mtls-foreign");
    let foreign_pki = certs::generate(&foreign);
    let foreign_cert = Connector::tls(&pki).with_client_cert(&foreign_pki);
    assert!(foreign_cert.health(&daemon.addr).await.is_err());
    drop(daemon);

    // Optional: both get in.
    let config = tls_toml(&pki, Some((&pki.ca, Some(false))));
    let daemon = Ckcmd::start("mtls-optional", &config, &without_cert).await;
    assert_eq!(
        without_cert.health(&daemon.addr).await,
        Ok(ServingStatus::Serving)
    );
    assert_eq!(
        with_cert.health(&daemon.addr).await,
        Ok(ServingStatus::Serving)
    );
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_dir_all(&foreign);
}

#[test]
fn broken_tls_files_exit_64_naming_the_key() {
    let dir = scratch_dir("tls-broken");
    let pki = certs::generate(&dir.join("pki"));
    let garbage = dir.join("garbage.pem");
    std::fs::write(&garbage, "not a key\n").unwrap();
    let config = format!(
        "[tls]\ncert_path = {:?}\nkey_path = {garbage:?}\nclient_ca_path = {:?}\n",
        dir.join("missing.pem"),
        pki.client_key
    );
    let out = ckcmd(&dir, &config, &["--listen", "127.0.0.1:0"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(64), "{stderr}");
    assert!(out.stdout.is_empty(), "bound anyway: {out:?}");
    for key in [
        "tls.cert_path: cannot read",
        "tls.key_path:",
        "tls.client_ca_path:",
    ] {
        assert!(stderr.contains(key), "{key:?} missing:\n{stderr}");
    }
    // Only one of the pair.
    let config = format!("[tls]\ncert_path = {:?}\n", pki.server_cert);
    let out = ckcmd(&dir, &config, &["--listen", "127.0.0.1:0"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(64), "{stderr}");
    assert!(
        stderr.contains("tls.key_path: must be set together with tls.cert_path"),
        "{stderr}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
