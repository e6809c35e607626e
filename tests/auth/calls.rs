//! Calling the daemon's methods for the access tests: each typed RPC of the table with
//! its request message, and any method of a descriptor set with an empty one.

use ckcm_proto::v1 as pb;
use prost::Message as _;
use tonic::Status;
use tonic::codegen::http::uri::PathAndQuery;

use crate::{Ch, Needs};

/// Sends `request` to `path`, unary or server-streaming (then reads the first message);
/// the answer's content is not looked at, only whether the call was let through.
async fn send<M>(ch: Ch, path: &str, streaming: bool, request: M) -> Result<(), Status>
where
    M: prost::Message + Send + Sync + 'static,
{
    let mut grpc = tonic::client::Grpc::new(ch);
    grpc.ready()
        .await
        .map_err(|e| Status::unavailable(e.to_string()))?;
    let path = PathAndQuery::try_from(path).expect("a method path");
    let codec = tonic_prost::ProstCodec::<M, ()>::default();
    if streaming {
        let mut stream = grpc
            .server_streaming(tonic::Request::new(request), path, codec)
            .await?
            .into_inner();
        stream.message().await.map(drop)
    } else {
        grpc.unary(tonic::Request::new(request), path, codec)
            .await
            .map(drop)
    }
}

/// Calls `/ckcm.v1.{service}/{method}` with its typed request; `variant` picks the
/// argument set. Arguments name things that do not exist, so a call that passes
/// authorization changes nothing.
pub async fn call(service: &str, method: &str, variant: usize, ch: Ch) -> Result<(), Status> {
    let path = format!("/ckcm.v1.{service}/{method}");
    // Each arm moves the ids it needs; only one arm runs.
    let run_id = "run-missing".to_owned();
    let controller_id = "ctl-missing".to_owned();
    let rig_id = "rig-missing".to_owned();
    let lease_id = "lease-missing".to_owned();
    let by = String::new();
    let (p, ch) = (path.as_str(), ch);
    match method {
        "ListRigs" => send(ch, p, false, pb::ListRigsRequest {}).await,
        "GetRig" => {
            let rig_id = "no-such-rig".into();
            send(ch, p, false, pb::GetRigRequest { rig_id }).await
        }
        "CreateController" => {
            let request = pb::CreateControllerRequest {
                rig_id: if variant == 0 { "no-such-rig" } else { "" }.into(),
                source: (variant == 0)
                    .then(|| pb::create_controller_request::Source::Preset(pb::Law::Linear.into())),
                preset_switching: None,
            };
            send(ch, p, false, request).await
        }
        "GetController" => send(ch, p, false, pb::GetControllerRequest { controller_id }).await,
        "ListControllers" => send(ch, p, false, pb::ListControllersRequest::default()).await,
        "UpdateController" => {
            let request = pb::UpdateControllerRequest {
                controller_id,
                ..Default::default()
            };
            send(ch, p, false, request).await
        }
        "DeleteController" => {
            send(ch, p, false, pb::DeleteControllerRequest { controller_id }).await
        }
        "StartRun" => {
            let request = pb::StartRunRequest {
                controller_id,
                trajectory: (variant > 0).then_some(pb::Trajectory {
                    kind: Some(pb::trajectory::Kind::Paper(pb::trajectory::Paper {})),
                }),
                duration_s: if variant > 0 { 1.0 } else { 0.0 },
                clock: pb::Clock::Accelerated.into(),
                ..Default::default()
            };
            send(ch, p, false, request).await
        }
        "StopRun" => {
            let run_id = if variant > 0 { String::new() } else { run_id };
            let request = pb::StopRunRequest {
                run_id,
                ..Default::default()
            };
            send(ch, p, false, request).await
        }
        "GetRun" => send(ch, p, false, pb::GetRunRequest { run_id }).await,
        "ListRuns" => send(ch, p, false, pb::ListRunsRequest::default()).await,
        "WaitRun" => send(ch, p, false, pb::WaitRunRequest { run_id }).await,
        "Subscribe" => {
            let request = pb::SubscribeRequest {
                run_id,
                decimation: 1,
                fields: vec![],
                from_start: false,
            };
            send(ch, p, true, request).await
        }
        "ReadRecording" => send(ch, p, true, pb::ReadRecordingRequest { run_id }).await,
        "ExportCsv" => send(ch, p, true, pb::ExportCsvRequest { run_id }).await,
        "Heartbeat" => send(ch, p, false, pb::HeartbeatRequest { run_id }).await,
        "EStop" => send(ch, p, false, pb::EStopRequest { rig_id, by }).await,
        "ResetRig" => send(ch, p, false, pb::ResetRigRequest { rig_id, by }).await,
        "AcquireLease" => {
            let request = pb::AcquireLeaseRequest {
                rig_id,
                ..Default::default()
            };
            send(ch, p, false, request).await
        }
        "RetainLease" => send(ch, p, false, pb::RetainLeaseRequest { lease_id }).await,
        "ReleaseLease" => send(ch, p, false, pb::ReleaseLeaseRequest { lease_id }).await,
        other => panic!("no typed call for {other}: add it to RPCS and call()"),
    }
}

/// A method of the descriptor sets: its path and whether each side streams.
pub struct Method {
    pub path: String,
    pub client_streaming: bool,
    pub server_streaming: bool,
}

pub fn methods(descriptor_set: &[u8]) -> Vec<Method> {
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
pub async fn raw_call(ch: Ch, m: &Method) -> Result<(), Status> {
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
pub fn documented_needs(path: &str) -> Option<Needs> {
    if path.starts_with("/grpc.health.v1.Health/") {
        return None;
    }
    if path.starts_with("/grpc.reflection.") {
        return Some(Needs::Viewer);
    }
    let method = path.rsplit('/').next().unwrap();
    let read = [
        "Get",
        "List",
        "Wait",
        "Subscribe",
        "Read",
        "Export",
        "Download",
    ]
    .iter()
    .any(|v| method.starts_with(v));
    Some(if read { Needs::Viewer } else { Needs::Operator })
}
