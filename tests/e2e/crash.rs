//! `kill -9` of the real binary mid-run, one REALTIME and one ACCELERATED run going: the
//! restarted daemon lists both INTERRUPTED with the samples of every flushed chunk, no
//! earlier file changes, and a new run gets a new id.

use ckcm_control::LawKind;
use ckcm_proto::v1 as pb;
use ckcm_testkit::{ScratchDir, Setup, grpc};
use pb::recording_service_client::RecordingServiceClient;
use std::time::Instant;
use tonic::transport::Channel;

use super::catalog::{files, on_data_dir, runs_dir};
use super::create_preset;

/// Chunks are flushed at least this often (the default, set explicitly).
const FLUSH_INTERVAL_S: f64 = 0.1;
/// Slack over the flush interval, s: one drain cycle (0.5 ms) plus the descheduling
/// stalls of this 2-core VM (up to about 160 ms measured, docs/daemon.md).
const SLACK_S: f64 = 0.2;

const CONFIG: &str = "[recording]\nflush_interval_ms = 100\nmin_free_bytes = 0\n\n[rigs.sim1]\nkind = \"simulated\"\n";

/// A run's ticks done now, and its mean rate since `started`, ticks/s.
async fn ticks_and_rate(ch: &Channel, run_id: &str, started: Instant) -> (u64, f64) {
    let done = grpc::get_run(ch, run_id).await.unwrap().ticks_done;
    (done, done as f64 / started.elapsed().as_secs_f64())
}

/// The lines of a run's CSV export.
async fn export_csv_lines(ch: &Channel, run_id: &str) -> usize {
    let mut stream = RecordingServiceClient::new(ch.clone())
        .export_csv(pb::ExportCsvRequest {
            run_id: run_id.into(),
        })
        .await
        .unwrap()
        .into_inner();
    let mut lines = 0;
    while let Some(chunk) = stream.message().await.unwrap() {
        lines += chunk.data.iter().filter(|b| **b == b'\n').count();
    }
    lines
}

#[tokio::test]
async fn a_kill_9_leaves_interrupted_runs_with_every_flushed_sample_and_changes_no_file() {
    let shared = ScratchDir::new("crash-data");
    let mut first = on_data_dir(Setup::new("crash-first").toml(CONFIG), shared.path())
        .start_binary(env!("CARGO_BIN_EXE_ckcmd"))
        .await;
    let ch = first.channel().await;
    // An ended run before the kill: its file must not change.
    let ended = super::start_preset(&ch, LawKind::Linear, 0.2, pb::Clock::Accelerated).await;
    let ended = grpc::wait_run(&ch, &ended.id).await;
    // ACCELERATED, slowed to about 1 ms a tick by 10,000 RK4 substeps, so the kill finds
    // it mid-run; REALTIME at 1 kHz with the longest heartbeat window.
    let fast = create_preset(&ch, LawKind::SynTdeNftsmc).await;
    let mut slow = grpc::paper_run(&fast.id, 60.0, pb::Clock::Accelerated, 0.0);
    slow.simulation = Some(pb::SimulationOptions {
        substeps: 10_000,
        ..Default::default()
    });
    let accelerated = grpc::start_run(&ch, slow).await.unwrap();
    let realtime_controller = grpc::create_preset(&ch, "sim1", pb::Law::SynTdeNftsmc).await;
    let realtime = grpc::start_run(
        &ch,
        grpc::paper_run(&realtime_controller.id, 60.0, pb::Clock::Realtime, 60.0),
    )
    .await
    .unwrap();
    let started = Instant::now();
    drop(grpc::follow_until_tick(&ch, &accelerated.id, 300).await);
    drop(grpc::follow_until_tick(&ch, &realtime.id, 1500).await);
    let (acc_done, acc_rate) = ticks_and_rate(&ch, &accelerated.id, started).await;
    let (rt_done, rt_rate) = ticks_and_rate(&ch, &realtime.id, started).await;
    let status = std::process::Command::new("kill")
        .args(["-9", &first.pid().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let exit = first.kill();
    assert!(!exit.success(), "{exit:?}");
    let runs = runs_dir(shared.path());
    let after_kill = files(&runs);
    assert_eq!(after_kill.len(), 3);

    let second = on_data_dir(Setup::new("crash-second").toml(CONFIG), shared.path())
        .start_binary(env!("CARGO_BIN_EXE_ckcmd"))
        .await;
    let ch = second.channel().await;
    let listed = grpc::list_runs(&ch).await;
    let states: Vec<(&str, pb::RunState)> =
        listed.iter().map(|r| (r.id.as_str(), r.state())).collect();
    assert_eq!(
        states,
        [
            (ended.id.as_str(), pb::RunState::Ended),
            (accelerated.id.as_str(), pb::RunState::Interrupted),
            (realtime.id.as_str(), pb::RunState::Interrupted),
        ]
    );
    assert_eq!(listed[0].metrics, ended.metrics);
    for (run, done_before, rate) in [
        (&listed[1], acc_done, acc_rate),
        (&listed[2], rt_done, rt_rate),
    ] {
        assert_eq!(run.end_reason(), pb::EndReason::Unspecified);
        let samples = grpc::recording(&ch, &run.id).await;
        super::assert_contiguous(&samples, 0, samples.len() as u64);
        assert_eq!(run.ticks_done, samples.len() as u64, "{}", run.id);
        let lost = done_before.saturating_sub(samples.len() as u64);
        let bound = ((FLUSH_INTERVAL_S + SLACK_S) * rate).ceil() as u64;
        eprintln!(
            "{}: {done_before} ticks before the kill, {} read back, lost {lost} (bound {bound} at {rate:.0} ticks/s)",
            run.id,
            samples.len()
        );
        assert!(lost <= bound, "{}: lost {lost} > {bound}", run.id);
        assert!(!samples.is_empty());
        // The CSV export serves the same samples.
        let csv = export_csv_lines(&ch, &run.id).await;
        assert_eq!(csv, samples.len() + 1);
    }
    let new = super::start_preset(&ch, LawKind::Linear, 0.05, pb::Clock::Accelerated).await;
    assert!(
        listed.iter().all(|r| r.id < new.id),
        "{} after {listed:?}",
        new.id
    );
    grpc::wait_run(&ch, &new.id).await;
    let now = files(&runs);
    assert_eq!(now.len(), 4);
    assert!(
        after_kill.iter().all(|f| now.contains(f)),
        "a file changed after the restart"
    );
    assert_eq!(
        after_kill
            .iter()
            .find(|(n, _)| n.starts_with(&ended.id))
            .map(|f| f.1.len() as u64),
        Some(ended.recording_bytes)
    );
}
