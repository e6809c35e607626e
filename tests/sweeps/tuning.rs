//! TuningService through the daemon: a tuning stores a preset whose controller runs, as
//! an ordinary run, to exactly the score the tuning reported; bad requests are refused
//! naming the field; presets and tunings survive a restart.

use std::time::{Duration, Instant};

use ckcm_proto::v1 as pb;
use ckcm_testkit::{ScratchDir, Setup, grpc};
use pb::controller_service_client::ControllerServiceClient;
use pb::tuning_service_client::TuningServiceClient;
use tonic::Code;
use tonic::transport::Channel;

fn request(controller_id: &str, preset: &str, budget: u64) -> pb::StartTuningRequest {
    pb::StartTuningRequest {
        controller_id: controller_id.into(),
        trajectory: Some(pb::Trajectory {
            kind: Some(pb::trajectory::Kind::Paper(pb::trajectory::Paper {})),
        }),
        duration_s: 0.3,
        params: vec![pb::TuneParam {
            target: "gains.kp".into(),
            low: 1000.0,
            high: 100_000.0,
            log: true,
            kind: pb::TuneKind::Real.into(),
        }],
        objective: Some(pb::TuneObjective {
            aate_weight: 1.0,
            chattering_weight: 0.1,
            ..Default::default()
        }),
        budget,
        seed: 2,
        preset_name: preset.into(),
        ..Default::default()
    }
}

/// GetTuning until it has ended (a bounded wait on its state, not on time alone).
pub(crate) async fn wait_tuning(ch: &Channel, id: &str) -> pb::Tuning {
    let deadline = Instant::now() + Duration::from_secs(120);
    loop {
        let t = TuningServiceClient::new(ch.clone())
            .get_tuning(pb::GetTuningRequest {
                tuning_id: id.into(),
            })
            .await
            .unwrap()
            .into_inner();
        if t.state() != pb::TuningState::Running {
            return t;
        }
        assert!(
            Instant::now() < deadline,
            "tuning {id} still running: {t:?}"
        );
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_tuning_stores_a_preset_whose_controller_runs_to_the_reported_score() {
    let shared = ScratchDir::new("tuning-shared");
    let on_shared = |name| {
        let setup = Setup::new(name);
        std::os::unix::fs::symlink(shared.path(), setup.data_dir()).unwrap();
        setup
    };
    let daemon = on_shared("tuning-1").start().await;
    let ch = daemon.channel().await;
    let base = grpc::create_preset(&ch, "sim0", pb::Law::TdeLinear).await;
    let mut tunings = TuningServiceClient::new(ch.clone());
    let started = tunings
        .start_tuning(request(&base.id, "tde-kp", 24))
        .await
        .unwrap()
        .into_inner();
    assert_eq!(
        (started.state(), started.budget, started.rig_id.as_str()),
        (pb::TuningState::Running, 24, "sim0")
    );
    let again = tunings
        .start_tuning(request(&base.id, "tde-kp", 24))
        .await
        .unwrap_err();
    assert!(
        matches!(again.code(), Code::AlreadyExists | Code::ResourceExhausted),
        "{again:?}"
    );
    let done = wait_tuning(&ch, &started.tuning_id).await;
    assert_eq!(done.state(), pb::TuningState::Completed, "{}", done.error);
    assert!(done.runs <= 24 && done.runs > 2, "{}", done.runs);
    let (start, best) = (done.start.unwrap(), done.best.unwrap());
    assert!(best.value < start.value, "{best:?} vs {start:?}");
    assert_eq!(done.history.first().unwrap().phase, "start");
    assert_eq!(done.history.last().unwrap().runs, done.runs);

    let preset = tunings
        .get_preset(pb::GetPresetRequest {
            name: "tde-kp".into(),
        })
        .await
        .unwrap()
        .into_inner();
    assert_eq!(
        (preset.law(), preset.tuning_id.as_str()),
        (pb::Law::TdeLinear, started.tuning_id.as_str())
    );
    assert_eq!(preset.values, done.values);
    let created = ControllerServiceClient::new(ch.clone())
        .create_controller(pb::CreateControllerRequest {
            rig_id: "sim0".into(),
            source: Some(pb::create_controller_request::Source::TunedPreset(
                "tde-kp".into(),
            )),
            preset_switching: None,
        })
        .await
        .unwrap()
        .into_inner();
    let Some(pb::law_gains::Gains::TdeLinear(g)) =
        created.spec.clone().unwrap().gains.unwrap().gains
    else {
        unreachable!()
    };
    assert_eq!(g.kp, vec![done.values[0]; 2]);
    // The preset's controller, run as any run, scores what the tuning said.
    let run = grpc::start_run(&ch, {
        let mut r = grpc::paper_run(&created.id, 0.3, pb::Clock::Accelerated, 60.0);
        r.trajectory = request("", "", 0).trajectory;
        r
    })
    .await
    .unwrap();
    let run = grpc::wait_run(&ch, &run.id).await;
    let m = run.metrics.unwrap();
    let aate = (m.aate_mm[0] + m.aate_mm[1]) / 2.0;
    let chattering = (m.chattering_n[0] + m.chattering_n[1]) / 2.0;
    assert_eq!(aate, best.aate_mm);
    assert_eq!(chattering, best.chattering_n);
    assert_eq!(aate + 0.1 * chattering, best.value);
    let missing = ControllerServiceClient::new(ch.clone())
        .create_controller(pb::CreateControllerRequest {
            rig_id: "sim0".into(),
            source: Some(pb::create_controller_request::Source::TunedPreset(
                "nope".into(),
            )),
            preset_switching: None,
        })
        .await
        .unwrap_err();
    assert_eq!(missing.code(), Code::NotFound);
    drop(tunings);
    daemon.stop().await.unwrap();

    let second = on_shared("tuning-2").start().await;
    let ch = second.channel().await;
    let mut tunings = TuningServiceClient::new(ch.clone());
    let listed = tunings
        .list_presets(pb::ListPresetsRequest {})
        .await
        .unwrap()
        .into_inner();
    // Compared as bytes: the history's NaN σ is not equal to itself.
    use prost::Message as _;
    assert_eq!(listed.presets.len(), 1);
    assert_eq!(listed.presets[0].encode_to_vec(), preset.encode_to_vec());
    let after = tunings
        .get_tuning(pb::GetTuningRequest {
            tuning_id: started.tuning_id.clone(),
        })
        .await
        .unwrap()
        .into_inner();
    assert_eq!(
        (after.state(), after.values),
        (pb::TuningState::Completed, done.values)
    );
    tunings
        .delete_preset(pb::DeletePresetRequest {
            name: "tde-kp".into(),
        })
        .await
        .unwrap();
    assert_eq!(
        tunings
            .get_preset(pb::GetPresetRequest {
                name: "tde-kp".into()
            })
            .await
            .unwrap_err()
            .code(),
        Code::NotFound
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_bad_tuning_is_refused_naming_the_field() {
    let daemon = Setup::new("tuning-bad").start().await;
    let ch = daemon.channel().await;
    let base = grpc::create_preset(&ch, "sim0", pb::Law::TdeLinear).await;
    let mut tunings = TuningServiceClient::new(ch.clone());
    let mut cases = Vec::new();
    cases.push((
        request(&base.id, "bad name!", 10),
        "preset_name: must be 1-64 of A-Z a-z 0-9 . _ -",
    ));
    let mut r = request(&base.id, "ok", 10);
    r.params[0].target = "gains.kq".into();
    cases.push((
        r,
        "params[0].target: `controller.law.kq` is not in the base setup",
    ));
    let mut r = request(&base.id, "ok", 10);
    r.params[0].low = 0.0;
    cases.push((r, "params[0].low: must be > 0 on a log scale, got 0"));
    let mut r = request(&base.id, "ok", 0);
    r.budget = 0;
    cases.push((r, "budget: must be 1 to 10000000 runs, got 0"));
    let mut r = request(&base.id, "ok", 10);
    r.objective = Some(pb::TuneObjective {
        aate_weight: -1.0,
        ..Default::default()
    });
    cases.push((r, "objective.aate_weight: must be finite and ≥ 0, got -1"));
    for (r, message) in cases {
        let e = tunings.start_tuning(r).await.unwrap_err();
        assert_eq!(e.code(), Code::InvalidArgument, "{}", e.message());
        assert!(e.message().contains(message), "{}", e.message());
    }
    let listed = tunings
        .list_tunings(pb::ListTuningsRequest {})
        .await
        .unwrap()
        .into_inner();
    assert!(listed.tunings.is_empty(), "nothing started");
}
