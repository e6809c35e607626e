//! Load figures of the real `ckcmd` (release build) over gRPC on loopback:
//! REALTIME loop timing at 1 kHz with 16 subscribers and recording on, the highest
//! rate that holds the same p99, telemetry latency with 1/16/64 subscribers, accelerated
//! paper runs per second, and the daemon's RSS idle and with 8 runs going.
//!
//! `cargo bench -p ckcm-server --bench daemon` (add `-- --quick` for short runs).

use std::io::Write as _;
use std::time::{Duration, Instant};

use ckcm_proto::v1 as pb;
use ckcm_server::wall_clock::unix_now;
use ckcm_testkit::figures::{machine_jitter, print_timing, quantile, us};
use ckcm_testkit::{Ckcmd, Setup, grpc};
use pb::controller_service_client::ControllerServiceClient;
use pb::run_service_client::RunServiceClient;
use tonic::transport::Channel;

/// The release `ckcmd` with `rigs` simulated rigs, ready.
async fn start_daemon(rigs: usize) -> Ckcmd {
    let mut toml = String::from("[server]\nmax_accelerated_runs = 4\n");
    for i in 0..rigs {
        toml.push_str(&format!("[rigs.sim{i}]\nkind = \"simulated\"\n"));
    }
    Setup::new(&format!("bench-{rigs}"))
        .toml(&toml)
        .start_binary(env!("CARGO_BIN_EXE_ckcmd"))
        .await
}

fn rss_kib(pid: u32) -> u64 {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.trim().trim_end_matches(" kB").trim().parse().ok())
        .unwrap_or(0)
}

async fn controller(ch: &Channel, rig: &str, law: pb::Law, period_s: f64) -> String {
    // The preset's gains as the daemon reports them, at another period.
    let mut spec = grpc::preset_spec(ch, rig, law).await;
    spec.period_s = period_s;
    ControllerServiceClient::new(ch.clone())
        .create_controller(pb::CreateControllerRequest {
            rig_id: rig.into(),
            source: Some(pb::create_controller_request::Source::Spec(spec)),
            preset_switching: None,
        })
        .await
        .unwrap()
        .into_inner()
        .id
}

async fn start(ch: &Channel, controller_id: &str, duration_s: f64, clock: pb::Clock) -> pb::Run {
    // The bench sends no heartbeats: the longest window keeps its REALTIME runs.
    grpc::start_run(ch, grpc::paper_run(controller_id, duration_s, clock, 60.0))
        .await
        .unwrap()
}

/// Subscribes and returns each sample's latency from its tick's deadline, s.
async fn latencies(ch: Channel, run_id: String, period_s: f64) -> Vec<f64> {
    let mut stream = grpc::subscribe(&ch, &run_id, false).await;
    let mut started = 0.0;
    let mut out = Vec::new();
    while let Ok(Some(m)) = stream.message().await {
        let received = unix_now();
        match m.message {
            Some(pb::telemetry_message::Message::Batch(b)) => {
                if started == 0.0 {
                    started = grpc::get_run(&ch, &run_id).await.unwrap().started_unix_s;
                }
                for s in b.samples {
                    out.push(received - (started + s.tick as f64 * period_s));
                }
            }
            _ => break,
        }
    }
    out
}

/// One REALTIME run with `subscribers` readers; returns its timing and the latencies.
async fn realtime(
    ch: &Channel,
    rig: &str,
    period_s: f64,
    duration_s: f64,
    subscribers: usize,
) -> (pb::LoopTiming, Vec<f64>) {
    let (timing, lat, _) = realtime_run(ch, rig, period_s, duration_s, subscribers).await;
    (timing, lat)
}

/// As [`realtime`], also returning the ended run.
async fn realtime_run(
    ch: &Channel,
    rig: &str,
    period_s: f64,
    duration_s: f64,
    subscribers: usize,
) -> (pb::LoopTiming, Vec<f64>, pb::Run) {
    let id = controller(ch, rig, pb::Law::SynTdeNftsmc, period_s).await;
    let run = start(ch, &id, duration_s, pb::Clock::Realtime).await;
    let readers: Vec<_> = (0..subscribers)
        .map(|_| tokio::spawn(latencies(ch.clone(), run.id.clone(), period_s)))
        .collect();
    // Keep the run's deadman fed, as a following client does.
    let heartbeat = {
        let (mut client, run_id) = (RunServiceClient::new(ch.clone()), run.id.clone());
        tokio::spawn(async move {
            let mut every = tokio::time::interval(std::time::Duration::from_secs(1));
            loop {
                every.tick().await;
                let beat = pb::HeartbeatRequest {
                    run_id: run_id.clone(),
                };
                if client.heartbeat(beat).await.is_err() {
                    return;
                }
            }
        })
    };
    let ended = grpc::wait_run(ch, &run.id).await;
    heartbeat.abort();
    let mut all = Vec::new();
    for r in readers {
        all.extend(r.await.unwrap());
    }
    all.sort_by(f64::total_cmp);
    (ended.timing.unwrap(), all, ended)
}

#[tokio::main(flavor = "multi_thread", worker_threads = 2)]
async fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let long = if quick { 10.0 } else { 60.0 };
    let short = if quick { 3.0 } else { 10.0 };
    println!(
        "ckcmd load figures ({}), {} cores",
        if quick { "quick" } else { "full" },
        std::thread::available_parallelism().map_or(0, |n| n.get())
    );

    let (count, total, max) = machine_jitter(short);
    println!(
        "machine: a spin loop alone (no daemon running) saw {count} gaps > 50 µs in {short} s, {:.1} ms in all, the longest {:.1} ms",
        total * 1e3,
        max * 1e3
    );

    let daemon = start_daemon(8).await;
    let ch = daemon.channel().await;
    println!("RSS idle: {} MiB", rss_kib(daemon.pid()) as f64 / 1024.0);

    for subscribers in [0, 1] {
        let (timing, _, run) = realtime_run(&ch, "sim0", 1e-3, short, subscribers).await;
        print_timing(
            &format!(
                "REALTIME 1 kHz, {short} s, {subscribers} subscriber(s) (SCHED_FIFO: {})",
                run.realtime_elevated
            ),
            &timing,
        );
    }
    if std::env::args().any(|a| a == "--baseline") {
        return;
    }

    let (timing, lat) = realtime(&ch, "sim0", 1e-3, long, 16).await;
    print_timing(
        &format!("REALTIME 1 kHz, {long} s, 16 subscribers, recording on"),
        &timing,
    );
    println!(
        "  telemetry latency over {} samples: p50 {} p99 {}",
        lat.len(),
        us(quantile(&lat, 0.5)),
        us(quantile(&lat, 0.99))
    );

    for subscribers in [1, 16, 64] {
        let (_, lat) = realtime(&ch, "sim1", 1e-3, short, subscribers).await;
        println!(
            "telemetry latency, {subscribers} subscriber(s), 1 kHz: p50 {} p99 {} ({} samples)",
            us(quantile(&lat, 0.5)),
            us(quantile(&lat, 0.99)),
            lat.len()
        );
    }

    let mut best = None;
    for rate_hz in [1000.0, 2000.0, 4000.0, 8000.0, 10000.0] {
        let (timing, _) = realtime(&ch, "sim2", 1.0 / rate_hz, short, 16).await;
        print_timing(
            &format!("REALTIME {rate_hz} Hz, {short} s, 16 subscribers"),
            &timing,
        );
        if timing.period_error_p99_s <= 50e-6 && timing.overruns == 0 {
            best = Some(rate_hz);
        }
    }
    println!(
        "highest rate holding p99 ≤ 50 µs with no overrun: {}",
        best.map_or("none".into(), |r| format!("{r} Hz"))
    );

    let id = controller(
        &ch,
        "sim3",
        pb::Law::SynTdeNftsmc,
        ckcm_control::params::PAPER_PERIOD_S,
    )
    .await;
    let n = if quick { 5 } else { 20 };
    let t0 = Instant::now();
    for _ in 0..n {
        let run = start(&ch, &id, 20.0, pb::Clock::Accelerated).await;
        grpc::wait_run(&ch, &run.id).await;
    }
    let elapsed = t0.elapsed().as_secs_f64();
    println!(
        "accelerated 20 s paper runs through the API, one after another: {:.1} runs/s ({n} in {elapsed:.2} s)",
        n as f64 / elapsed
    );

    let mut runs = Vec::new();
    for i in 0..8 {
        let id = controller(&ch, &format!("sim{i}"), pb::Law::SynTdeNftsmc, 1e-3).await;
        runs.push(start(&ch, &id, short, pb::Clock::Realtime).await);
    }
    tokio::time::sleep(Duration::from_secs_f64(short / 2.0)).await;
    println!(
        "RSS with 8 REALTIME runs going: {} MiB",
        rss_kib(daemon.pid()) as f64 / 1024.0
    );
    for r in runs {
        let ended = grpc::wait_run(&ch, &r.id).await;
        print_timing(
            &format!("  {} (one of 8 at once)", ended.rig_id),
            &ended.timing.unwrap(),
        );
    }
    std::io::stdout().flush().unwrap();
}
