//! Streamed setpoints through the real `ckcmd` (release build) over gRPC on loopback:
//! setpoint arrival → the first tick that uses it (the tick whose reference took it into
//! its buffer, from the recording's `/setpoints`), p50/p99, against the gRPC unary round
//! trip (GetRun) of the same run as the baseline, with the ratio; and the memory of a
//! run's setpoint buffer at its bound, computed from its capacity and measured as the
//! daemon's RSS growth with the buffer full, against a paper run's growth.
//!
//! `cargo bench -p ckcm-server --bench setpoints` (add `-- --quick` for 2 s instead of 10).

use std::time::{Duration, Instant};

use ckcm_engine::setpoints::{DEFAULT_SETPOINT_CAPACITY, setpoint_memory_bytes};
use ckcm_proto::v1 as pb;
use ckcm_recording::SetpointEvent;
use ckcm_server::wall_clock::unix_now;
use ckcm_testkit::figures::{machine_jitter, quantile, rss_mib, us};
use ckcm_testkit::{Setup, grpc};
use pb::run_service_client::RunServiceClient;
use tokio::sync::mpsc;
use tokio_stream::wrappers::ReceiverStream;
use tonic::transport::Channel;

/// Points per second of the stream, and how far ahead of its time each is sent, s.
const RATE_HZ: f64 = 100.0;
const LEAD_S: f64 = 0.1;
const CENTRE: [f64; 2] = [0.3683, -0.4183];

fn eight(t: f64) -> Vec<f64> {
    let w = 2.0 * std::f64::consts::PI / 5.0;
    vec![
        CENTRE[0] + 0.03 * (w * t).sin(),
        CENTRE[1] + 0.015 * (2.0 * w * t).sin(),
    ]
}

fn streamed() -> pb::Trajectory {
    pb::Trajectory {
        kind: Some(pb::trajectory::Kind::Streamed(pb::trajectory::Streamed {
            lookahead_s: 0.0,
            max_gap_s: 0.0,
            interpolation: 0,
            start: Some(pb::Point {
                x_m: CENTRE[0],
                y_m: CENTRE[1],
            }),
            first_point_timeout_s: None,
        })),
    }
}

async fn start(
    ch: &Channel,
    controller: &str,
    trajectory: pb::Trajectory,
    duration_s: f64,
) -> pb::Run {
    grpc::start_run(
        ch,
        pb::StartRunRequest {
            controller_id: controller.into(),
            trajectory: Some(trajectory),
            duration_s,
            clock: pb::Clock::Realtime.into(),
            simulation: None,
            heartbeat_window_s: 60.0,
            lease_id: String::new(),
        },
    )
    .await
    .unwrap()
}

fn message(points: Vec<pb::Setpoint>, run_id: &str) -> pb::SetpointMessage {
    pb::SetpointMessage {
        run_id: run_id.into(),
        lease_id: String::new(),
        points,
        end: false,
    }
}

fn point(t_s: f64) -> pb::Setpoint {
    pb::Setpoint {
        t_s,
        position_m: eight(t_s),
        velocity_m_s: vec![],
        acceleration_m_s2: vec![],
    }
}

fn p50_p99(mut v: Vec<f64>) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    (quantile(&v, 0.5), quantile(&v, 0.99))
}

#[tokio::main(flavor = "multi_thread", worker_threads = 2)]
async fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let path_s = if quick { 2.0 } else { 10.0 };
    let daemon = Setup::new("bench-setpoints")
        .start_binary(env!("CARGO_BIN_EXE_ckcmd"))
        .await;
    let ch = daemon.channel().await;
    let controller =
        grpc::create_preset(&ch, "sim0", grpc::law(ckcm_control::LawKind::SynTdeNftsmc)).await;
    let (jitter_count, _, jitter_max) = machine_jitter(1.0);
    println!(
        "machine: {jitter_count} gaps > 50 µs in 1 s of a spinning thread, longest {}",
        us(jitter_max)
    );

    // Latency: one point a message at 100 Hz, each LEAD_S ahead; GetRun every 10 ms on
    // the same run and connection as the baseline.
    let run = start(&ch, &controller.id, streamed(), path_s + 1.0).await;
    let (tx, rx) = mpsc::channel(64);
    tx.send(message(vec![], &run.id)).await.unwrap();
    let mut acks = RunServiceClient::new(ch.clone())
        .stream_setpoints(ReceiverStream::new(rx))
        .await
        .unwrap()
        .into_inner();
    let reader = tokio::spawn(async move {
        let mut refused = 0;
        while let Some(ack) = acks.message().await.unwrap() {
            refused += ack.refused.len();
        }
        refused
    });
    let n = (path_s * RATE_HZ) as u32;
    let mut sent_unix_s = Vec::with_capacity(n as usize);
    let mut get_run_s = Vec::with_capacity(n as usize);
    let mut runs = RunServiceClient::new(ch.clone());
    let tick0 = Instant::now() - Duration::from_secs_f64(unix_now() - run.started_unix_s);
    for k in 1..=n {
        let t = f64::from(k) / RATE_HZ;
        let due = tick0 + Duration::from_secs_f64(t) - Duration::from_secs_f64(LEAD_S);
        tokio::time::sleep_until(due.into()).await;
        sent_unix_s.push(unix_now());
        tx.send(message(vec![point(t)], "")).await.unwrap();
        let asked = Instant::now();
        runs.get_run(pb::GetRunRequest {
            run_id: run.id.clone(),
        })
        .await
        .unwrap();
        get_run_s.push(asked.elapsed().as_secs_f64());
    }
    // The clean close: a last message marked `end`.
    let mut end = message(vec![], "");
    end.end = true;
    let _ = tx.send(end).await;
    drop(tx);
    let refused = reader.await.unwrap();
    let ended = grpc::wait_run(&ch, &run.id).await;
    let path = daemon
        .data_dir()
        .join("runs")
        .join(format!("{}.mcap", run.id));
    let recording = ckcm_recording::read(&path).unwrap();
    let period_s = ended.period_s;
    let arrival: Vec<f64> = recording
        .setpoints
        .iter()
        .filter_map(|e| match e {
            SetpointEvent::Accepted(a) => Some(a),
            SetpointEvent::Closed { .. } => None,
        })
        .zip(&sent_unix_s)
        .map(|(a, sent)| ended.started_unix_s + a.tick as f64 * period_s - sent)
        .collect();
    let (a50, a99) = p50_p99(arrival.clone());
    let (g50, g99) = p50_p99(get_run_s);
    println!(
        "setpoint arrival → first tick using it ({} points, {refused} refused, run {:?}): p50 {} p99 {}",
        arrival.len(),
        pb::EndReason::try_from(ended.end_reason).unwrap(),
        us(a50),
        us(a99)
    );
    println!(
        "GetRun unary round trip, same run and connection (baseline): p50 {} p99 {}; ratio p50 {:.2}, p99 {:.2}",
        us(g50),
        us(g99),
        a50 / g50,
        a99 / g99
    );

    // Memory at the bound: a streamed run whose buffer holds DEFAULT_SETPOINT_CAPACITY
    // points (sent 40 s ahead), against a paper run, each from the idle daemon.
    let computed = setpoint_memory_bytes(DEFAULT_SETPOINT_CAPACITY);
    let idle = rss_mib(daemon.pid());
    let paper = grpc::start_run(
        &ch,
        grpc::paper_run(&controller.id, 60.0, pb::Clock::Realtime, 60.0),
    )
    .await
    .unwrap();
    let with_paper = rss_mib(daemon.pid());
    grpc::stop_run(&ch, &paper.id, "").await.unwrap();
    grpc::wait_run(&ch, &paper.id).await;
    let base = rss_mib(daemon.pid());
    let run = start(&ch, &controller.id, streamed(), 60.0).await;
    let (tx, rx) = mpsc::channel(64);
    tx.send(message(vec![], &run.id)).await.unwrap();
    let mut acks = RunServiceClient::new(ch.clone())
        .stream_setpoints(ReceiverStream::new(rx))
        .await
        .unwrap()
        .into_inner();
    acks.message().await.unwrap();
    let mut k = 1u32;
    let full_at = loop {
        let batch: Vec<_> = (k..k + 512)
            .map(|i| point(1.0 + f64::from(i) / RATE_HZ))
            .collect();
        k += 512;
        tx.send(message(batch, "")).await.unwrap();
        let ack = acks.message().await.unwrap().unwrap();
        if !ack.refused.is_empty() {
            assert!(
                ack.refused[0].rule.contains("buffer is full"),
                "{:?}",
                ack.refused[0]
            );
            break ack.buffer_depth;
        }
    };
    let with_full = rss_mib(daemon.pid());
    println!(
        "setpoint buffer at its bound ({full_at} points, capacity {DEFAULT_SETPOINT_CAPACITY}): computed {computed} bytes ({:.2} MiB); daemon RSS {base:.1} → {with_full:.1} MiB with the streamed run and its buffer full (+{:.2} MiB), against a paper run's {idle:.1} → {with_paper:.1} MiB (+{:.2} MiB): the buffer's share {:.2} MiB",
        computed as f64 / (1 << 20) as f64,
        with_full - base,
        with_paper - idle,
        (with_full - base) - (with_paper - idle)
    );
    // The clean close: a last message marked `end`.
    let mut end = message(vec![], "");
    end.end = true;
    let _ = tx.send(end).await;
    drop(tx);
    grpc::stop_run(&ch, &run.id, "").await.unwrap();
}
