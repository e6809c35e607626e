//! The daemon's memory over one long REALTIME run: the release `ckcmd` runs the paper's
//! path at 1 kHz for D seconds (recording on, one live subscriber reading every sample,
//! a heartbeat every 0.5 s), and its RSS (VmRSS of /proc/PID/status) is printed every
//! 10 s, then the spread after the first minute.
//!
//! `cargo bench -p ckcm-server --bench rss -- 3600` (D = 3600 s; default 60).

use std::time::{Duration, Instant};

use ckcm_proto::v1 as pb;
use ckcm_testkit::figures::rss_mib;
use ckcm_testkit::{Setup, grpc};
use pb::run_service_client::RunServiceClient;
use pb::telemetry_service_client::TelemetryServiceClient;

#[tokio::main(flavor = "multi_thread", worker_threads = 2)]
async fn main() {
    let duration_s: f64 = std::env::args()
        .skip(1)
        .find_map(|a| a.parse().ok())
        .unwrap_or(60.0);
    let daemon = Setup::new("bench-rss")
        .toml("[server]\nmax_duration_s = 86400\nmax_ticks = 100000000\n[recording]\nmin_free_bytes = 0\n")
        .start_binary(env!("CARGO_BIN_EXE_ckcmd"))
        .await;
    let pid = daemon.pid();
    let ch = daemon.channel().await;
    let controller = grpc::create_preset(&ch, "sim0", pb::Law::SynTdeNftsmc).await;
    let idle = rss_mib(pid);
    let run = grpc::start_run(
        &ch,
        grpc::paper_run(&controller.id, duration_s, pb::Clock::Realtime, 5.0),
    )
    .await
    .expect("the run starts");
    let beat_ch = ch.clone();
    let beat_id = run.id.clone();
    let heartbeat = tokio::spawn(async move {
        let mut client = RunServiceClient::new(beat_ch);
        let mut every = tokio::time::interval(Duration::from_millis(500));
        loop {
            every.tick().await;
            let beat = client.heartbeat(pb::HeartbeatRequest {
                run_id: beat_id.clone(),
            });
            if matches!(beat.await, Err(s) if s.code() == tonic::Code::FailedPrecondition) {
                return;
            }
        }
    });
    let mut stream = TelemetryServiceClient::new(ch.clone())
        .subscribe(pb::SubscribeRequest {
            run_id: run.id.clone(),
            decimation: 1,
            fields: vec![],
            from_start: false,
        })
        .await
        .expect("subscribed")
        .into_inner();
    let reader = tokio::spawn(async move {
        let mut samples = 0u64;
        while let Ok(Some(message)) = stream.message().await {
            if let Some(pb::telemetry_message::Message::Batch(b)) = message.message {
                samples += b.samples.len() as u64;
            }
        }
        samples
    });
    println!(
        "REALTIME run {} of {duration_s} s at 1 kHz; ckcmd RSS idle {idle:.1} MiB",
        run.id
    );
    let started = Instant::now();
    let mut after_first_minute: Vec<f64> = Vec::new();
    let mut every = tokio::time::interval(Duration::from_secs(10));
    loop {
        every.tick().await;
        let now = grpc::get_run(&ch, &run.id).await.expect("the run is known");
        let rss = rss_mib(pid);
        let t = started.elapsed().as_secs_f64();
        println!(
            "t = {t:7.1} s  ticks {:>9}  RSS {rss:6.1} MiB",
            now.ticks_done
        );
        if t >= 60.0 {
            after_first_minute.push(rss);
        }
        if now.state != pb::RunState::Running as i32 {
            println!("ended: {:?}", pb::EndReason::try_from(now.end_reason));
            break;
        }
    }
    heartbeat.abort();
    let delivered = reader.await.unwrap_or(0);
    if let (Some(lo), Some(hi)) = (
        after_first_minute.iter().copied().reduce(f64::min),
        after_first_minute.iter().copied().reduce(f64::max),
    ) {
        println!(
            "after the first minute: RSS {lo:.1} to {hi:.1} MiB (spread {:.1} MiB over {} readings); the subscriber got {delivered} samples",
            hi - lo,
            after_first_minute.len()
        );
    }
}
