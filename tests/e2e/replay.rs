//! Reproducible runs through the API: an ACCELERATED run with three updates of different
//! laws (with auth on) records each update on `/events` with the tick UpdateController
//! reported and the token's name, and re-simulates bit for bit from its recording; a
//! stopped REALTIME run records its halt before the end and replays too.

use ckcm_control::{Controller, LawKind};
use ckcm_proto::v1 as pb;
use ckcm_recording::replay::replay;
use ckcm_recording::{Event, Recording};
use ckcm_testkit::{Daemon, Setup, grpc};
use pb::controller_service_client::ControllerServiceClient;
use pb::run_service_client::RunServiceClient;
use tonic::metadata::MetadataValue;
use tonic::service::interceptor::InterceptedService;
use tonic::transport::Channel;
use tonic::{Request, Status};

const OPERATOR_TOKEN: &str = "Bearer operator-token-0123456789abcdef";

/// One operator token, alice's.
const AUTH: &str = "[[auth.tokens]]\nname = \"alice\"\nrole = \"operator\"\ntoken = \"operator-token-0123456789abcdef\"\n";

type Bearer = fn(Request<()>) -> Result<Request<()>, Status>;

/// Adds alice's token to a call.
fn as_alice(mut request: Request<()>) -> Result<Request<()>, Status> {
    request
        .metadata_mut()
        .insert("authorization", MetadataValue::from_static(OPERATOR_TOKEN));
    Ok(request)
}

fn controllers(channel: &Channel) -> ControllerServiceClient<InterceptedService<Channel, Bearer>> {
    ControllerServiceClient::with_interceptor(channel.clone(), as_alice as Bearer)
}

fn runs(channel: &Channel) -> RunServiceClient<InterceptedService<Channel, Bearer>> {
    RunServiceClient::with_interceptor(channel.clone(), as_alice as Bearer)
}

/// A preset controller of `kind` on sim0, created as alice.
async fn preset(channel: &Channel, kind: LawKind) -> pb::Controller {
    controllers(channel)
        .create_controller(pb::CreateControllerRequest {
            rig_id: "sim0".into(),
            source: Some(pb::create_controller_request::Source::Preset(
                grpc::law(kind).into(),
            )),
            preset_switching: None,
        })
        .await
        .unwrap()
        .into_inner()
}

/// The run's recording, read from the daemon's data dir.
fn recording_of(daemon: &Daemon, run_id: &str) -> Recording {
    let path = daemon
        .data_dir()
        .join("runs")
        .join(format!("{run_id}.mcap"));
    ckcm_recording::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn law_of(config: &ckcm_control::ControllerConfig) -> LawKind {
    Controller::<2>::new(config)
        .expect("recorded specs build")
        .kind()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_accelerated_run_with_three_updates_replays_bit_for_bit() {
    let daemon = Setup::new("replay-updates").toml(AUTH).start().await;
    let channel = daemon.channel().await;
    let controller = preset(&channel, LawKind::SynTdeNftsmc).await;
    let laws = [
        LawKind::TdeLinear,
        LawKind::SynTdeSmc,
        LawKind::SynTdeLinear,
    ];
    let mut specs = Vec::new();
    for kind in laws {
        specs.push(preset(&channel, kind).await.spec.unwrap());
    }
    // 2,000 RK4 substeps a tick: the accelerated run lasts long enough (about a second)
    // for three updates to reach it mid-run.
    let mut start = grpc::paper_run(&controller.id, 3.0, pb::Clock::Accelerated, 60.0);
    start.simulation = Some(pb::SimulationOptions {
        substeps: 2000,
        ..Default::default()
    });
    let run = runs(&channel).start_run(start).await.unwrap().into_inner();
    let mut ticks = Vec::new();
    for spec in specs {
        let reply = grpc::update_controller(&channel, Some(OPERATOR_TOKEN), &controller.id, spec)
            .await
            .unwrap();
        assert!(
            reply.applied_to_run,
            "the run ended before update {}",
            ticks.len() + 1
        );
        ticks.push(reply.effective_tick);
    }
    let ended = runs(&channel)
        .wait_run(pb::WaitRunRequest {
            run_id: run.id.clone(),
        })
        .await
        .unwrap()
        .into_inner();
    assert_eq!(ended.end_reason(), pb::EndReason::Completed);
    assert_eq!(ended.updates, 3);
    assert!(
        ticks.is_sorted() && ticks[2] < ended.ticks_done,
        "{ticks:?}"
    );

    let recording = recording_of(&daemon, &run.id);
    let updates: Vec<_> = recording.updates().collect();
    assert_eq!(updates.len(), 3);
    for (i, update) in updates.iter().enumerate() {
        assert_eq!(update.tick, ticks[i], "update {}", i + 1);
        assert_eq!(update.caller, "alice");
        assert_eq!(update.sequence, i as u64 + 1);
        assert_eq!(law_of(&update.controller), laws[i]);
    }
    let end = recording.end.as_ref().expect("an end event");
    assert_eq!(end.updates, 3);
    assert_eq!(
        end.controller.as_ref().map(law_of),
        Some(LawKind::SynTdeLinear)
    );
    assert_eq!(recording.samples.len() as u64, ended.ticks_done);

    let report = replay(&recording).unwrap();
    assert_eq!(report.mismatch, None);
    assert_eq!((report.compared, report.updates), (ended.ticks_done, 3));
    // The replay is not vacuous: without the updates the run is not reproduced, and
    // the first difference is at the first update's tick.
    let mut without = recording.clone();
    without.events.clear();
    let mismatch = replay(&without).unwrap().mismatch.expect("a mismatch");
    assert_eq!(mismatch.tick, ticks[0], "{mismatch}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_stopped_realtime_run_has_its_halt_event_and_replays() {
    let daemon = Daemon::in_process("replay-stopped").await;
    let channel = daemon.channel().await;
    let controller = grpc::create_preset(&channel, "sim0", grpc::law(LawKind::SynTdeNftsmc)).await;
    let run = grpc::start_run(
        &channel,
        grpc::paper_run(&controller.id, 5.0, pb::Clock::Realtime, 60.0),
    )
    .await
    .unwrap();
    let stream = grpc::follow_until_tick(&channel, &run.id, 200).await;
    grpc::stop_run(&channel, &run.id, "").await.unwrap();
    drop(stream);
    let ended = grpc::wait_run(&channel, &run.id).await;
    assert_eq!(ended.end_reason(), pb::EndReason::Stopped);

    let recording = recording_of(&daemon, &run.id);
    let halt_events = recording
        .events
        .iter()
        .filter(|e| matches!(e, Event::Halt { .. }))
        .count();
    let end = recording.end.as_ref().expect("an end event");
    let halt = end.halt.expect("a stopped run has a halt");
    assert_eq!(halt_events, 1);
    let recorded = recording.halt().expect("a halt event");
    assert_eq!(
        (recorded.rule, recorded.tick, recorded.trigger_tick),
        (ckcm_engine::HaltRule::Stopped, halt.tick, halt.trigger_tick)
    );
    assert_eq!(recording.samples.last().map(|s| s.tick), Some(halt.tick));

    let report = replay(&recording).unwrap();
    assert_eq!(report.mismatch, None);
    assert_eq!(report.compared, ended.ticks_done);
    assert_eq!(report.halts_injected, 1);
}
