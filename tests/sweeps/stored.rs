//! What the daemon stores reads back after a restart, and what does not read says so:
//! controllers keep their ids and gains (and an id is never handed out twice), a killed
//! tuning shows how far it had got, a damaged preset is DATA_LOSS naming its file (and
//! DeletePreset frees its name), a damaged recording is DATA_LOSS.

use ckcm_proto::v1 as pb;
use ckcm_testkit::{ScratchDir, Setup, grpc};
use pb::controller_service_client::ControllerServiceClient;
use pb::recording_service_client::RecordingServiceClient;
use pb::tuning_service_client::TuningServiceClient;
use tonic::Code;
use tonic::transport::Channel;

fn on_shared(shared: &ScratchDir, name: &str) -> Setup {
    let setup = Setup::new(name);
    std::os::unix::fs::symlink(shared.path(), setup.data_dir()).unwrap();
    setup
}

async fn controllers(ch: &Channel) -> Vec<pb::Controller> {
    ControllerServiceClient::new(ch.clone())
        .list_controllers(pb::ListControllersRequest::default())
        .await
        .unwrap()
        .into_inner()
        .controllers
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn controllers_survive_a_restart_and_their_ids_are_never_reused() {
    let shared = ScratchDir::new("stored-ctl");
    let first = on_shared(&shared, "stored-ctl-1").start().await;
    let ch = first.channel().await;
    let a = grpc::create_preset(&ch, "sim0", pb::Law::Linear).await;
    let b = grpc::create_preset(&ch, "sim0", pb::Law::TdeLinear).await;
    let mut spec = a.spec.clone().unwrap();
    let Some(pb::law_gains::Gains::Linear(g)) = spec.gains.as_mut().unwrap().gains.as_mut() else {
        unreachable!()
    };
    g.kp = vec![1234.5, 2345.25];
    grpc::update_controller(&ch, None, &a.id, spec.clone())
        .await
        .unwrap();
    ControllerServiceClient::new(ch.clone())
        .delete_controller(pb::DeleteControllerRequest {
            controller_id: b.id.clone(),
        })
        .await
        .unwrap();
    let before = controllers(&ch).await;
    first.stop().await.unwrap();

    let second = on_shared(&shared, "stored-ctl-2").start().await;
    let ch = second.channel().await;
    let after = controllers(&ch).await;
    assert_eq!(after, before, "the same controllers, ids and gains");
    assert_eq!(after.len(), 1);
    assert_eq!(after[0].spec.as_ref().unwrap(), &spec);
    // A new one never takes an id handed out before, the deleted one's included.
    let c = grpc::create_preset(&ch, "sim0", pb::Law::Linear).await;
    let n = |id: &str| id.strip_prefix("ctl-").unwrap().parse::<u64>().unwrap();
    assert!(
        n(&c.id) > n(&b.id) && n(&b.id) > n(&a.id),
        "{} {} {}",
        a.id,
        b.id,
        c.id
    );
}

fn tuning(controller_id: &str, preset: &str, budget: u64) -> pb::StartTuningRequest {
    pb::StartTuningRequest {
        controller_id: controller_id.into(),
        trajectory: Some(pb::Trajectory {
            kind: Some(pb::trajectory::Kind::Paper(pb::trajectory::Paper {})),
        }),
        duration_s: 0.05,
        params: vec![pb::TuneParam {
            target: "gains.kp".into(),
            low: 1000.0,
            high: 100_000.0,
            log: true,
            kind: pb::TuneKind::Real.into(),
        }],
        budget,
        seed: 2,
        preset_name: preset.into(),
        ..Default::default()
    }
}

async fn get_tuning(ch: &Channel, id: &str) -> pb::Tuning {
    TuningServiceClient::new(ch.clone())
        .get_tuning(pb::GetTuningRequest {
            tuning_id: id.into(),
        })
        .await
        .unwrap()
        .into_inner()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_tuning_cut_short_shows_its_progress_after_a_restart() {
    let shared = ScratchDir::new("stored-progress");
    let first = on_shared(&shared, "stored-progress-1").start().await;
    let ch = first.channel().await;
    let base = grpc::create_preset(&ch, "sim0", pb::Law::TdeLinear).await;
    let started = TuningServiceClient::new(ch.clone())
        .start_tuning(tuning(&base.id, "cut", 60))
        .await
        .unwrap()
        .into_inner();
    let done = crate::tuning::wait_tuning(&ch, &started.tuning_id).await;
    assert_eq!(done.state(), pb::TuningState::Completed, "{}", done.error);
    first.stop().await.unwrap();
    // As a daemon killed before the end was written leaves it.
    let dir = shared.path().join("tunings");
    std::fs::remove_file(dir.join(format!("{}.end.json", started.tuning_id))).unwrap();
    let progress: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join(format!("{}.progress.json", started.tuning_id))).unwrap(),
    )
    .unwrap();
    let stored_runs = progress["runs"].as_u64().unwrap();

    let second = on_shared(&shared, "stored-progress-2").start().await;
    let ch = second.channel().await;
    let after = get_tuning(&ch, &started.tuning_id).await;
    assert_eq!(after.state(), pb::TuningState::Interrupted);
    assert!(
        stored_runs >= 1 && stored_runs <= done.runs,
        "{stored_runs} of {}",
        done.runs
    );
    assert_eq!(after.runs, stored_runs, "not 0/60");
    assert_eq!(after.history.first().unwrap().phase, "start");
    assert_eq!(after.history.last().unwrap().runs, stored_runs);
    // The completed tuning's preset reads back whatever its floats are.
    let preset = TuningServiceClient::new(ch.clone())
        .get_preset(pb::GetPresetRequest { name: "cut".into() })
        .await
        .unwrap()
        .into_inner();
    assert_eq!(preset.values, done.values);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_damaged_preset_is_data_loss_and_delete_preset_frees_its_name() {
    let daemon = Setup::new("stored-preset").start().await;
    let ch = daemon.channel().await;
    let base = grpc::create_preset(&ch, "sim0", pb::Law::TdeLinear).await;
    let presets = daemon.data_dir().join("presets");
    std::fs::create_dir_all(&presets).unwrap();
    let file = presets.join("broken.json");
    std::fs::write(&file, "{\"name\": \"broken\", \"controller\": ").unwrap();
    let mut tunings = TuningServiceClient::new(ch.clone());
    let e = tunings
        .get_preset(pb::GetPresetRequest {
            name: "broken".into(),
        })
        .await
        .unwrap_err();
    assert_eq!(e.code(), Code::DataLoss, "{}", e.message());
    assert!(
        e.message().starts_with(&format!(
            "preset `broken`: its file {} is damaged: EOF while parsing",
            file.display()
        )),
        "{}",
        e.message()
    );
    let listed = tunings
        .list_presets(pb::ListPresetsRequest {})
        .await
        .unwrap()
        .into_inner();
    assert!(listed.presets.is_empty());
    let e = tunings
        .start_tuning(tuning(&base.id, "broken", 10))
        .await
        .unwrap_err();
    assert_eq!(e.code(), Code::AlreadyExists);
    assert!(e.message().contains("is damaged"), "{}", e.message());
    tunings
        .delete_preset(pb::DeletePresetRequest {
            name: "broken".into(),
        })
        .await
        .unwrap();
    let again = tunings
        .start_tuning(tuning(&base.id, "broken", 10))
        .await
        .unwrap()
        .into_inner();
    let done = crate::tuning::wait_tuning(&ch, &again.tuning_id).await;
    assert_eq!(done.state(), pb::TuningState::Completed, "{}", done.error);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_damaged_recording_reads_as_data_loss() {
    let daemon = Setup::new("stored-recording").start().await;
    let ch = daemon.channel().await;
    let c = grpc::create_preset(&ch, "sim0", pb::Law::Linear).await;
    let run = grpc::start_run(
        &ch,
        grpc::paper_run(&c.id, 0.5, pb::Clock::Accelerated, 60.0),
    )
    .await
    .unwrap();
    let run = grpc::wait_run(&ch, &run.id).await;
    let path = daemon
        .data_dir()
        .join("runs")
        .join(format!("{}.mcap", run.id));
    let mut bytes = std::fs::read(&path).unwrap();
    let (middle, span) = (bytes.len() / 2, 4096.min(bytes.len() / 4));
    for b in &mut bytes[middle..middle + span] {
        *b ^= 0x5a;
    }
    std::fs::write(&path, &bytes).unwrap();
    let mut stream = RecordingServiceClient::new(ch.clone())
        .read_recording(pb::ReadRecordingRequest {
            run_id: run.id.clone(),
        })
        .await
        .unwrap()
        .into_inner();
    let status = loop {
        match stream.message().await {
            Ok(Some(_)) => continue,
            Ok(None) => panic!("a damaged recording read whole"),
            Err(s) => break s,
        }
    };
    assert_eq!(status.code(), Code::DataLoss, "{}", status.message());
    assert!(status.message().contains("damaged"), "{}", status.message());
}
