//! Runs through the API: every law against the offline engine, a live update, slow and
//! late subscribers.

use std::time::Duration;

use ckcm_control::{ControllerConfig, LawKind, LawParams};
use ckcm_engine::reproduction::{PaperOptions, paper_engine, run_scheme};
use ckcm_proto::v1 as pb;
use ckcm_testkit::Daemon;
use ckcm_testkit::grpc::{follow_until_tick, preset_spec, recording, wait_run};
use pb::controller_service_client::ControllerServiceClient;
use pb::rig_service_client::RigServiceClient;
use tonic::transport::Channel;

use crate::{assert_contiguous, assert_same_samples, create_preset, follow, start, start_preset};

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_law_runs_accelerated_and_its_stream_recording_and_metrics_agree() {
    let daemon = Daemon::in_process("laws").await;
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
        let run = start_preset(&channel, kind, 20.0, pb::Clock::Accelerated).await;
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
    let daemon = Daemon::in_process("update").await;
    let channel = daemon.channel().await;
    let controller = create_preset(&channel, LawKind::SynTdeNftsmc).await;
    let mut config = ControllerConfig::paper(LawKind::SynTdeNftsmc, 2);
    if let LawParams::SynTdeNftsmc(p) = &mut config.law {
        p.ksw = vec![40.0, 40.0];
    }
    // The same change on the wire: the preset's gains as the daemon reports them.
    let mut spec = preset_spec(&channel, "sim0", pb::Law::SynTdeNftsmc).await;
    if let Some(pb::LawGains {
        gains: Some(pb::law_gains::Gains::SynTdeNftsmc(g)),
    }) = &mut spec.gains
    {
        g.ksw = vec![40.0, 40.0];
    }
    let run = start(&channel, &controller.id, 1.5, pb::Clock::Realtime)
        .await
        .unwrap();
    // Wait (on the stream) until the run is under way, then update.
    let stream = follow_until_tick(&channel, &run.id, 301).await;
    let reply = ControllerServiceClient::new(channel.clone())
        .update_controller(pb::UpdateControllerRequest {
            controller_id: controller.id.clone(),
            spec: Some(spec),
            ..Default::default()
        })
        .await
        .unwrap()
        .into_inner();
    assert!(reply.applied_to_run);
    let at = reply.effective_tick;
    assert!(at > 300 && at < 1500, "{at}");
    drop(stream);
    wait_run(&channel, &run.id).await;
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
    let daemon = Daemon::in_process("slow").await;
    let channel = daemon.channel().await;
    let run = start_preset(&channel, LawKind::TdeLinear, 3.0, pb::Clock::Realtime).await;
    // The slow reader's connection has small HTTP/2 windows (16 KiB), as a constrained
    // client would: with the 2 MiB defaults the network alone buffers a 3 s run.
    let small_windows = Channel::from_shared(daemon.url())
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
    let daemon = Daemon::in_process("late").await;
    let channel = daemon.channel().await;
    let run = start_preset(&channel, LawKind::SynTdeSmc, 1.0, pb::Clock::Realtime).await;
    let _live = follow_until_tick(&channel, &run.id, 401).await;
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
