//! A REALTIME run next to a sweep: the run's period error (p50, p99, max) and overruns
//! at 1 kHz on the real `ckcmd`, alone, with a daemon sweep on the default workers
//! (every core but one, SCHED_IDLE), with a daemon sweep on every core (SCHED_IDLE),
//! and, for comparison, with sweep points at normal priority on every core (what the
//! daemon's workers were before they ran SCHED_IDLE: here run by this bench's own
//! process, on the same engine).
//!
//! `cargo bench -p ckcm-server --bench sweep_priority` (add `-- --quick` for 3 s runs).

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use ckcm_control::LawKind;
use ckcm_proto::v1 as pb;
use ckcm_sweep::{Axis, AxisValues, PointSetup, SweepPlan};
use ckcm_testkit::figures::print_timing;
use ckcm_testkit::{Ckcmd, Setup, grpc};
use pb::run_service_client::RunServiceClient;
use pb::sweep_service_client::SweepServiceClient;
use tonic::transport::Channel;

async fn start_daemon(name: &str, toml: &str) -> Ckcmd {
    Setup::new(name)
        .toml(toml)
        .start_binary(env!("CARGO_BIN_EXE_ckcmd"))
        .await
}

/// A REALTIME run of `duration_s` at 1 kHz, heartbeats fed; its loop timing.
async fn realtime(ch: &Channel, duration_s: f64) -> pb::LoopTiming {
    let c = grpc::create_preset(ch, "sim0", pb::Law::SynTdeNftsmc).await;
    let run = grpc::start_run(
        ch,
        grpc::paper_run(&c.id, duration_s, pb::Clock::Realtime, 60.0),
    )
    .await
    .unwrap();
    let heartbeat = {
        let (mut client, run_id) = (RunServiceClient::new(ch.clone()), run.id.clone());
        tokio::spawn(async move {
            let mut every = tokio::time::interval(std::time::Duration::from_millis(500));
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
    ended.timing.unwrap()
}

/// A daemon sweep long enough to outlast the run: 2,000 points of 2 s.
async fn start_sweep(ch: &Channel) -> String {
    let c = grpc::create_preset(ch, "sim0", pb::Law::Linear).await;
    let spec = pb::SweepSpec {
        controller_id: c.id,
        trajectory: Some(pb::Trajectory {
            kind: Some(pb::trajectory::Kind::Paper(pb::trajectory::Paper {})),
        }),
        duration_s: 2.0,
        axes: vec![pb::SweepAxis {
            target: "gains.kd".into(),
            values: Some(pb::sweep_axis::Values::Linear(pb::SweepRange {
                first: 150.0,
                last: 250.0,
                count: 2000,
            })),
        }],
        ..Default::default()
    };
    let sweep = SweepServiceClient::new(ch.clone())
        .start_sweep(pb::StartSweepRequest {
            spec: Some(spec),
            workers: 0,
            record_points: false,
        })
        .await
        .unwrap()
        .into_inner();
    println!("  (sweep {} on {} workers)", sweep.sweep_id, sweep.workers);
    sweep.sweep_id
}

async fn cancel_sweep(ch: &Channel, id: &str) {
    SweepServiceClient::new(ch.clone())
        .cancel_sweep(pb::CancelSweepRequest {
            sweep_id: id.into(),
        })
        .await
        .unwrap();
}

/// Sweep points at normal priority on `workers` threads of this process until `stop`.
fn normal_priority_points(workers: usize, stop: Arc<AtomicBool>) -> std::thread::JoinHandle<()> {
    std::thread::spawn(move || {
        let plan = SweepPlan::product(
            PointSetup::paper(LawKind::Linear, 2.0),
            vec![Axis {
                target: "gains.kd".into(),
                values: Some(AxisValues::Linear {
                    from: 150.0,
                    to: 250.0,
                    count: 100_000,
                }),
            }],
        )
        .check()
        .unwrap();
        ckcm_sweep::pool::run_ordered(
            0..plan.len(),
            workers,
            4 * workers,
            &stop,
            |i| {
                let point = plan.point(i);
                let setup = plan.setup(&point);
                ckcm_sweep::run_point(i, point.values, setup, &stop, |_| {})
            },
            |_, _| {},
        );
    })
}

#[tokio::main(flavor = "multi_thread", worker_threads = 2)]
async fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let seconds = if quick { 3.0 } else { 15.0 };
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    println!(
        "a REALTIME run next to a sweep: 1 kHz, {seconds} s runs, {cores} cores, no SCHED_FIFO (server.realtime_priority = 0)"
    );
    let base = "[server]\nrealtime_priority = 0\n[recording]\nmin_free_bytes = 0\n";

    let mut daemon = start_daemon("bench-prio-default", base).await;
    let ch = daemon.channel().await;
    let alone = realtime(&ch, seconds).await;
    print_timing("alone", &alone);
    let sweep = start_sweep(&ch).await;
    let with = realtime(&ch, seconds).await;
    print_timing(
        "with a daemon sweep, default workers (cores - 1), SCHED_IDLE",
        &with,
    );
    cancel_sweep(&ch, &sweep).await;
    drop(ch);
    daemon.terminate();

    let every = format!("{base}[sweep]\nworkers = {cores}\n");
    let mut daemon = start_daemon("bench-prio-every", &every).await;
    let ch = daemon.channel().await;
    let sweep = start_sweep(&ch).await;
    let with = realtime(&ch, seconds).await;
    print_timing("with a daemon sweep on every core, SCHED_IDLE", &with);
    cancel_sweep(&ch, &sweep).await;

    let stop = Arc::new(AtomicBool::new(false));
    let hog = normal_priority_points(cores, Arc::clone(&stop));
    let with = realtime(&ch, seconds).await;
    print_timing(
        "with sweep points at normal priority on every core (as before)",
        &with,
    );
    stop.store(true, Ordering::Relaxed);
    hog.join().unwrap();
    drop(ch);
    daemon.terminate();
}
