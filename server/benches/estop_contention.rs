//! EStop latency, idle against each contention the safety plane must not wait on: another
//! rig's StartRun whose rig never answers its HELLO (3 s), a 3,600 s ACCELERATED
//! StartRun's check of its whole path (3.6 M ticks), a 20,000-run catalog under
//! retention while short runs end back to back, and a sweep on every worker. Each sample
//! e-stops a going 1 kHz REALTIME run on sim0 through gRPC (the in-process daemon of the
//! test kit) and reads three figures: the reply time (the call returns once the run has
//! ended and its recording is closed), the ticks from the request to the zero-force tick
//! (the halt record), and the delay from the request's arrival to that tick's deadline.
//! Run with `cargo bench -p ckcm-server --bench estop_contention` (`-- --quick`: fewer).

use std::future::Future;
use std::path::Path;
use std::time::{Duration, Instant};

use ckcm_plant_sim::rig::{RigHandle, RigOptions, RigServer};
use ckcm_proto::v1 as pb;
use ckcm_testkit::figures::quantile;
use ckcm_testkit::grpc;
use ckcm_testkit::{Daemon, Setup};
use tonic::transport::Channel;

const CONFIG: &str = r#"
[server]
realtime_priority = 0
max_ticks = 40000000
[recording]
min_free_bytes = 0
max_runs = 20000
max_bytes = 0
max_age_days = 0
[rigs.sim0]
kind = "simulated"
[rigs.sim1]
kind = "simulated"
"#;

fn lab(address: std::net::SocketAddr) -> String {
    format!(
        "[rigs.lab]\nkind = \"remote\"\n[rigs.lab.remote]\naddress = \"{address}\"\nmode = \"lockstep\"\nconnect_timeout_ms = 3000\nlockstep_timeout_ms = 3000\n"
    )
}

/// One e-stop's figures.
#[derive(Default)]
struct Figures {
    reply_ms: Vec<f64>,
    ticks: Vec<f64>,
    act_delay_ms: Vec<f64>,
}

impl Figures {
    fn print(&mut self, label: &str, idle: Option<(f64, f64)>) -> (f64, f64) {
        for v in [&mut self.reply_ms, &mut self.ticks, &mut self.act_delay_ms] {
            v.sort_by(f64::total_cmp);
        }
        let (p50, p99) = (
            quantile(&self.reply_ms, 0.5),
            quantile(&self.reply_ms, 0.99),
        );
        let ratio = idle.map_or(String::new(), |(i50, i99)| {
            format!(" (×{:.2} / ×{:.2} of idle)", p50 / i50, p99 / i99)
        });
        println!(
            "{label:<44} n = {:>3}  reply p50 {p50:>7.2} ms  p99 {p99:>7.2} ms{ratio}  ticks to zero force max {:.0}  arrival → safe tick p50 {:.2} ms p99 {:.2} ms",
            self.reply_ms.len(),
            self.ticks.last().copied().unwrap_or(f64::NAN),
            quantile(&self.act_delay_ms, 0.5),
            quantile(&self.act_delay_ms, 0.99),
        );
        (p50, p99)
    }
}

async fn preset(ch: &Channel, rig: &str) -> String {
    grpc::create_preset(ch, rig, pb::Law::SynTdeNftsmc).await.id
}

/// E-stops a going REALTIME run of `sim0` once `contend` has begun (it returns once its
/// contention is in force and is awaited after the e-stop), and records the figures.
async fn sample<F: Future<Output = ()>>(
    ch: &Channel,
    sim0: &str,
    figures: &mut Figures,
    contend: impl FnOnce() -> F,
) {
    let run = grpc::start_run(ch, grpc::paper_run(sim0, 60.0, pb::Clock::Realtime, 60.0))
        .await
        .unwrap();
    while grpc::get_run(ch, &run.id).await.unwrap().ticks_done < 100 {
        tokio::time::sleep(Duration::from_millis(2)).await;
    }
    let contention = contend();
    let sent = Instant::now();
    grpc::e_stop(ch, "sim0", "bench").await.unwrap();
    figures.reply_ms.push(sent.elapsed().as_secs_f64() * 1e3);
    contention.await;
    let ended = grpc::wait_run(ch, &run.id).await;
    let halt = ended.halt.expect("an e-stop halt");
    figures.ticks.push((halt.tick - halt.trigger_tick) as f64);
    let safe_tick_deadline = ended.started_unix_s + halt.tick as f64 * ended.period_s;
    figures
        .act_delay_ms
        .push((safe_tick_deadline - halt.requested_unix_s) * 1e3);
    grpc::reset_rig(ch, "sim0", "bench").await.unwrap();
}

/// Fills `runs` with `n` hard links of one recording, ids in 2025 (oldest first).
fn fill_catalog(runs: &Path, template: &Path, n: usize) {
    std::fs::create_dir_all(runs).unwrap();
    for i in 0..n {
        let id = format!(
            "run-20250101-{:02}{:02}{:02}-{:03}",
            i / 3_600_000 % 24,
            i / 60_000 % 60,
            i / 1000 % 60,
            i % 1000
        );
        std::fs::hard_link(template, runs.join(format!("{id}.mcap"))).unwrap();
    }
}

fn rig_at(address: std::net::SocketAddr) -> RigHandle {
    RigServer::bind(address, RigOptions::default())
        .expect("bind the rig")
        .spawn()
}

#[tokio::main(flavor = "multi_thread")]
async fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let repeats = if quick { 5 } else { 30 };
    let mut rig = rig_at("127.0.0.1:0".parse().unwrap());
    let d: Daemon = Setup::new("bench-estop")
        .toml(&format!("{CONFIG}{}", lab(rig.local_addr())))
        .start()
        .await;
    let ch = d.channel().await;
    grpc::wait_link(&ch, "lab", pb::LinkState::Connected).await;
    let sim0 = preset(&ch, "sim0").await;
    let sim1 = preset(&ch, "sim1").await;
    let lab_ctl = preset(&ch, "lab").await;

    let mut idle = Figures::default();
    for _ in 0..repeats {
        sample(&ch, &sim0, &mut idle, || async {}).await;
    }
    let base = idle.print("idle", None);

    let mut remote = Figures::default();
    for _ in 0..repeats.min(10) {
        rig.stall_for(Duration::from_secs(60));
        let start = {
            let ch = ch.clone();
            let lab_ctl = lab_ctl.clone();
            tokio::spawn(async move {
                grpc::start_run(
                    &ch,
                    grpc::paper_run(&lab_ctl, 5.0, pb::Clock::Realtime, 60.0),
                )
                .await
            })
        };
        grpc::wait_rig_state(&ch, "lab", pb::RigState::Starting).await;
        sample(&ch, &sim0, &mut remote, || async {}).await;
        let refused = start.await.unwrap();
        assert!(
            refused.is_err(),
            "the silent rig's start fails: {refused:?}"
        );
        // The rig is power-cycled on its address, as a lab would, and the link finds it.
        let address = rig.local_addr();
        rig.stop();
        rig = rig_at(address);
        grpc::wait_link(&ch, "lab", pb::LinkState::Connected).await;
    }
    remote.print("another rig's start, its rig silent (3 s)", Some(base));

    let mut path = Figures::default();
    for _ in 0..repeats {
        let ch2 = ch.clone();
        let sim1 = sim1.clone();
        let start = tokio::spawn(async move {
            grpc::start_run(
                &ch2,
                grpc::paper_run(&sim1, 3600.0, pb::Clock::Accelerated, 0.0),
            )
            .await
        });
        grpc::wait_rig_state(&ch, "sim1", pb::RigState::Starting).await;
        sample(&ch, &sim0, &mut path, || async {}).await;
        let long = start.await.unwrap().unwrap();
        grpc::stop_run(&ch, &long.id, "").await.unwrap();
        grpc::wait_run(&ch, &long.id).await;
    }
    path.print("a 3.6 M-tick ACCELERATED start on sim1", Some(base));

    let mut sweep = Figures::default();
    let id = grpc::start_seed_sweep(&ch, &sim1, 100_000, 20.0).await;
    for _ in 0..repeats {
        sample(&ch, &sim0, &mut sweep, || async {}).await;
    }
    grpc::cancel_sweep(&ch, &id).await;
    sweep.print("a sweep on every worker (sim1)", Some(base));

    // Retention: a second daemon on a data dir of 20,000 runs, at its max_runs, while
    // short ACCELERATED runs on sim1 end back to back (each end: a janitor pass over the
    // catalog and one file deleted).
    let template = {
        let run = grpc::start_run(
            &ch,
            grpc::paper_run(&sim1, 0.5, pb::Clock::Accelerated, 0.0),
        )
        .await
        .unwrap();
        grpc::wait_run(&ch, &run.id).await;
        d.data_dir().join("runs").join(format!("{}.mcap", run.id))
    };
    let setup = Setup::new("bench-estop-retention").toml(CONFIG);
    fill_catalog(
        &setup.data_dir().join("runs"),
        &template,
        if quick { 2_000 } else { 20_000 },
    );
    let r = setup.start().await;
    let rch = r.channel().await;
    let r_sim0 = preset(&rch, "sim0").await;
    let r_sim1 = preset(&rch, "sim1").await;
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let churn = {
        let (rch, stop) = (rch.clone(), stop.clone());
        tokio::spawn(async move {
            let mut ended = 0u64;
            while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                let run = grpc::start_run(
                    &rch,
                    grpc::paper_run(&r_sim1, 0.05, pb::Clock::Accelerated, 0.0),
                )
                .await
                .unwrap();
                grpc::wait_run(&rch, &run.id).await;
                ended += 1;
            }
            ended
        })
    };
    let mut retention = Figures::default();
    for _ in 0..repeats {
        sample(&rch, &r_sim0, &mut retention, || async {}).await;
    }
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    let churned = churn.await.unwrap();
    retention.print(
        &format!("retention of a 20,000-run catalog ({churned} ends)"),
        Some(base),
    );
    rig.stop();
}
