//! The gRPC requests and reads the tests and benches repeat: presets, paper runs, a run
//! and a rig looked up, waiting for a run's end or for it to be under way, a subscription,
//! the safety requests, and a run's recording.

use ckcm_control::LawKind;
use ckcm_proto::v1 as pb;
use pb::controller_service_client::ControllerServiceClient;
use pb::recording_service_client::RecordingServiceClient;
use pb::rig_service_client::RigServiceClient;
use pb::run_service_client::RunServiceClient;
use pb::safety_service_client::SafetyServiceClient;
use pb::telemetry_service_client::TelemetryServiceClient;
use tonic::transport::Channel;
use tonic::{Code, Status};

/// A subscription's stream of telemetry messages.
pub type Telemetry = tonic::Streaming<pb::TelemetryMessage>;

/// Each law and its wire name, written out here independently of the daemon's mapping.
pub const LAWS: [(LawKind, pb::Law); 5] = [
    (LawKind::Linear, pb::Law::Linear),
    (LawKind::TdeLinear, pb::Law::TdeLinear),
    (LawKind::SynTdeLinear, pb::Law::SynTdeLinear),
    (LawKind::SynTdeSmc, pb::Law::SynTdeSmc),
    (LawKind::SynTdeNftsmc, pb::Law::SynTdeNftsmc),
];

/// The wire name of `kind`.
pub fn law(kind: LawKind) -> pb::Law {
    LAWS.iter()
        .find(|(k, _)| *k == kind)
        .map(|(_, law)| *law)
        .expect("every law is listed")
}

/// Creates a controller of `law` with Table 2's gains (a preset) on `rig`.
pub async fn create_preset(ch: &Channel, rig: &str, law: pb::Law) -> pb::Controller {
    ControllerServiceClient::new(ch.clone())
        .create_controller(pb::CreateControllerRequest {
            rig_id: rig.into(),
            source: Some(pb::create_controller_request::Source::Preset(law.into())),
            preset_switching: None,
        })
        .await
        .unwrap_or_else(|s| panic!("preset {law:?} on {rig}: {s:?}"))
        .into_inner()
}

/// The spec of the preset of `law` as the daemon reports it (a preset is created on
/// `rig` to read it, then deleted), to edit and send back as explicit gains.
pub async fn preset_spec(ch: &Channel, rig: &str, law: pb::Law) -> pb::ControllerSpec {
    let preset = create_preset(ch, rig, law).await;
    ControllerServiceClient::new(ch.clone())
        .delete_controller(pb::DeleteControllerRequest {
            controller_id: preset.id,
        })
        .await
        .expect("an idle preset can be deleted");
    preset.spec.expect("a controller has a spec")
}

/// A run of the paper's trajectory.
pub fn paper_run(
    controller_id: &str,
    duration_s: f64,
    clock: pb::Clock,
    heartbeat_window_s: f64,
) -> pb::StartRunRequest {
    pb::StartRunRequest {
        controller_id: controller_id.into(),
        trajectory: Some(pb::Trajectory {
            kind: Some(pb::trajectory::Kind::Paper(pb::trajectory::Paper {})),
        }),
        duration_s,
        clock: clock.into(),
        heartbeat_window_s,
        ..Default::default()
    }
}

/// Replaces the spec of controller `controller_id` (as `bearer`, a whole `authorization`
/// value such as `Bearer …`, when given); the reply names the effective tick.
pub async fn update_controller(
    ch: &Channel,
    bearer: Option<&str>,
    controller_id: &str,
    spec: pb::ControllerSpec,
) -> Result<pb::UpdateControllerResponse, Status> {
    let mut request = tonic::Request::new(pb::UpdateControllerRequest {
        controller_id: controller_id.into(),
        spec: Some(spec),
        ..Default::default()
    });
    if let Some(bearer) = bearer {
        let value = bearer
            .parse()
            .map_err(|_| Status::invalid_argument("a bearer value is ASCII"))?;
        request.metadata_mut().insert("authorization", value);
    }
    message(ControllerServiceClient::new(ch.clone()).update_controller(request)).await
}

/// Starts a run.
pub async fn start_run(ch: &Channel, request: pb::StartRunRequest) -> Result<pb::Run, Status> {
    RunServiceClient::new(ch.clone())
        .start_run(request)
        .await
        .map(|r| r.into_inner())
}

/// The message of a unary call's response, or the call's status.
async fn message<T>(
    call: impl Future<Output = Result<tonic::Response<T>, Status>>,
) -> Result<T, Status> {
    Ok(call.await?.into_inner())
}

/// The run `run_id` as the daemon reports it now.
pub async fn get_run(ch: &Channel, run_id: &str) -> Result<pb::Run, Status> {
    let run_id = run_id.into();
    let request = pb::GetRunRequest { run_id };
    message(RunServiceClient::new(ch.clone()).get_run(request)).await
}

/// Every run the daemon knows.
pub async fn list_runs(ch: &Channel) -> Vec<pb::Run> {
    let request = pb::ListRunsRequest::default();
    let listed = message(RunServiceClient::new(ch.clone()).list_runs(request)).await;
    listed.expect("ListRuns").runs
}

/// Stops the run `run_id` (under `lease_id`, empty for none).
pub async fn stop_run(ch: &Channel, run_id: &str, lease_id: &str) -> Result<pb::Run, Status> {
    let (run_id, lease_id) = (run_id.into(), lease_id.into());
    let request = pb::StopRunRequest { run_id, lease_id };
    message(RunServiceClient::new(ch.clone()).stop_run(request)).await
}

/// The rig `rig_id` as the daemon reports it now.
pub async fn get_rig(ch: &Channel, rig_id: &str) -> Result<pb::Rig, Status> {
    let rig_id = rig_id.into();
    let request = pb::GetRigRequest { rig_id };
    message(RigServiceClient::new(ch.clone()).get_rig(request)).await
}

/// E-stops `rig_id` (every rig when empty) in the name of `by`.
pub async fn e_stop(ch: &Channel, rig_id: &str, by: &str) -> Result<pb::EStopResponse, Status> {
    let (rig_id, by) = (rig_id.into(), by.into());
    let request = pb::EStopRequest { rig_id, by };
    message(SafetyServiceClient::new(ch.clone()).e_stop(request)).await
}

/// Clears the latch of `rig_id` in the name of `by`.
pub async fn reset_rig(ch: &Channel, rig_id: &str, by: &str) -> Result<pb::Rig, Status> {
    let (rig_id, by) = (rig_id.into(), by.into());
    let request = pb::ResetRigRequest { rig_id, by };
    message(SafetyServiceClient::new(ch.clone()).reset_rig(request)).await
}

/// A remote rig's link as GetRig shows it; panics if the rig is unknown or has none.
pub async fn rig_link(ch: &Channel, rig_id: &str) -> pb::RigLink {
    get_rig(ch, rig_id)
        .await
        .unwrap_or_else(|s| panic!("GetRig {rig_id}: {s:?}"))
        .link
        .unwrap_or_else(|| panic!("rig {rig_id} is not remote: no link"))
}

/// Polls GetRig every 20 ms until `done` holds for the rig's link (the daemon's idle
/// thread connects and reconnects on its own); panics after 20 s with the last view,
/// saying the link never did `what`.
pub async fn link_until(
    ch: &Channel,
    rig_id: &str,
    what: &str,
    done: impl Fn(&pb::RigLink) -> bool,
) -> pb::RigLink {
    let give_up = std::time::Instant::now() + std::time::Duration::from_secs(20);
    loop {
        let link = rig_link(ch, rig_id).await;
        if done(&link) {
            return link;
        }
        assert!(
            std::time::Instant::now() < give_up,
            "the link of {rig_id} never {what}: {link:?}"
        );
        tokio::time::sleep(std::time::Duration::from_millis(20)).await;
    }
}

/// [`link_until`] the link is in `state`; CONNECTED also waits for the rig's first idle
/// STATE (a rig time to show).
pub async fn wait_link(ch: &Channel, rig_id: &str, state: pb::LinkState) -> pb::RigLink {
    let what = format!("became {state:?}");
    link_until(ch, rig_id, &what, |l| {
        l.state() == state && (state != pb::LinkState::Connected || !l.rig_time_s.is_nan())
    })
    .await
}

/// Waits until the run has ended and returns it. WaitRun is asked again when the call
/// itself times out (a channel's per-call timeout is shorter than a long run); panics
/// on any other error, or after 10 minutes.
pub async fn wait_run(ch: &Channel, run_id: &str) -> pb::Run {
    let give_up = std::time::Instant::now() + std::time::Duration::from_secs(600);
    loop {
        let request = pb::WaitRunRequest {
            run_id: run_id.into(),
        };
        match RunServiceClient::new(ch.clone()).wait_run(request).await {
            Ok(run) => return run.into_inner(),
            Err(s)
                if matches!(s.code(), Code::Cancelled | Code::DeadlineExceeded)
                    && std::time::Instant::now() < give_up => {}
            Err(s) => panic!("WaitRun {run_id}: {s:?}"),
        }
    }
}

/// Subscribes to every sample of the run, all fields, from tick 0 if `from_start` (else
/// from now on).
pub async fn subscribe(ch: &Channel, run_id: &str, from_start: bool) -> Telemetry {
    TelemetryServiceClient::new(ch.clone())
        .subscribe(pb::SubscribeRequest {
            run_id: run_id.into(),
            decimation: 1,
            fields: vec![],
            from_start,
        })
        .await
        .unwrap_or_else(|s| panic!("Subscribe {run_id}: {s:?}"))
        .into_inner()
}

/// Reads the run's live telemetry until a sample at or past `tick` arrives (the run is
/// under way: readiness by data, not time) and returns the still open subscription.
pub async fn follow_until_tick(ch: &Channel, run_id: &str, tick: u64) -> Telemetry {
    let mut stream = subscribe(ch, run_id, false).await;
    while let Some(m) = stream.message().await.expect("telemetry") {
        match m.message {
            Some(pb::telemetry_message::Message::Batch(b))
                if b.samples.last().is_some_and(|s| s.tick >= tick) =>
            {
                return stream;
            }
            Some(pb::telemetry_message::Message::End(_)) => {
                panic!("{run_id} ended before tick {tick}")
            }
            _ => {}
        }
    }
    panic!("the subscription to {run_id} closed before tick {tick}");
}

/// Every sample of the run's recording.
pub async fn recording(ch: &Channel, run_id: &str) -> Vec<pb::Sample> {
    let mut stream = RecordingServiceClient::new(ch.clone())
        .read_recording(pb::ReadRecordingRequest {
            run_id: run_id.into(),
        })
        .await
        .unwrap_or_else(|s| panic!("ReadRecording {run_id}: {s:?}"))
        .into_inner();
    let mut samples = Vec::new();
    while let Some(batch) = stream.message().await.expect("recording") {
        samples.extend(batch.samples);
    }
    samples
}

/// Polls GetRig every 2 ms until rig `rig_id` is in `state`; panics after 60 s with the
/// last view.
pub async fn wait_rig_state(ch: &Channel, rig_id: &str, state: pb::RigState) {
    let give_up = std::time::Instant::now() + std::time::Duration::from_secs(60);
    loop {
        let now = get_rig(ch, rig_id).await.unwrap();
        if now.state == state as i32 {
            return;
        }
        assert!(
            std::time::Instant::now() < give_up,
            "rig {rig_id} never became {state:?}: {now:?}"
        );
        tokio::time::sleep(std::time::Duration::from_millis(2)).await;
    }
}

/// Starts a sweep of seeds 1..=`points` of `duration_s` paper runs of `controller_id` on
/// every sweep worker; returns its id.
pub async fn start_seed_sweep(
    ch: &Channel,
    controller_id: &str,
    points: i64,
    duration_s: f64,
) -> String {
    use pb::sweep_service_client::SweepServiceClient;
    let spec = pb::SweepSpec {
        controller_id: controller_id.into(),
        trajectory: Some(pb::Trajectory {
            kind: Some(pb::trajectory::Kind::Paper(pb::trajectory::Paper {})),
        }),
        duration_s,
        axes: vec![pb::SweepAxis {
            target: "seed".into(),
            values: Some(pb::sweep_axis::Values::Integers(pb::SweepIntegers {
                first: 1,
                last: points,
                step: 1,
            })),
        }],
        ..Default::default()
    };
    SweepServiceClient::new(ch.clone())
        .start_sweep(pb::StartSweepRequest {
            spec: Some(spec),
            workers: 0,
            record_points: false,
        })
        .await
        .expect("the sweep starts")
        .into_inner()
        .sweep_id
}

/// Cancels sweep `sweep_id`.
pub async fn cancel_sweep(ch: &Channel, sweep_id: &str) {
    use pb::sweep_service_client::SweepServiceClient;
    SweepServiceClient::new(ch.clone())
        .cancel_sweep(pb::CancelSweepRequest {
            sweep_id: sweep_id.into(),
        })
        .await
        .expect("the sweep is cancelled");
}
