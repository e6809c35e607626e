//! Figures of the rig link, side by side in one run of the release `ckcmd`: REALTIME loop
//! timing on the in-process plant and on a rig-clocked remote rig over loopback (with a
//! spin loop's gaps as the machine's baseline), round trip p50/p99 over loopback, over a
//! veth link between network namespaces and over that link impaired (0.2 ms ± 0.05 ms,
//! 5 % loss each way); ticks from a rig's loss to the safe stop, and the rig's own latch
//! time with ckcmd killed, each the worst of 20.
//!
//! `cargo bench -p ckcm-server --bench link` (add `-- --quick` for 5 s runs and 5 trials);
//! the netns part needs root and `cargo build --release -p ckcm-plant-sim --bins` first,
//! and is skipped, saying so, without them.

use std::net::SocketAddr;
use std::time::{Duration, Instant};

use ckcm_plant_sim::rig::{RigHandle, RigOptions, RigServer};
use ckcm_proto::v1 as pb;
use ckcm_testkit::figures::{machine_jitter, print_timing, quantile, us};
use ckcm_testkit::{Ckcmd, Setup, grpc};
use tonic::transport::Channel;

// The tests' lab of two namespaces (tests/netns); the bench uses part of it.
#[path = "../../tests/netns/lab.rs"]
#[allow(dead_code)]
mod lab;

/// The daemon's and the rig's `max_missed_in_row` (FCI's 20).
const N: u64 = 20;

/// The impaired link's N: as tests/netns, wide enough that a pause of this VM's vCPUs
/// does not end the run.
const N_IMPAIRED: u16 = 200;

fn rig() -> RigHandle {
    let options = RigOptions {
        realtime_priority: 70,
        ..RigOptions::default()
    };
    RigServer::bind("127.0.0.1:0".parse().unwrap(), options)
        .expect("bind the rig")
        .spawn()
}

/// The release ckcmd with the in-process rig `sim` and the remote rig `lab` at `rig`.
async fn ckcmd(name: &str, rig: SocketAddr) -> Ckcmd {
    let toml = format!(
        "[server]\ncpu_wakeup_latency_us = 0\n[rigs.sim]\nkind = \"simulated\"\n[rigs.lab]\nkind = \"remote\"\n[rigs.lab.remote]\naddress = \"{rig}\"\nmode = \"rig_clocked\"\nmax_missed_in_row = {N}\n"
    );
    Setup::new(name)
        .toml(&toml)
        .start_binary(env!("CARGO_BIN_EXE_ckcmd"))
        .await
}

async fn start(ch: &Channel, rig: &str, duration_s: f64) -> pb::Run {
    let controller = grpc::create_preset(ch, rig, pb::Law::SynTdeNftsmc).await;
    // No heartbeats: the longest deadman window.
    let request = grpc::paper_run(&controller.id, duration_s, pb::Clock::Realtime, 60.0);
    grpc::start_run(ch, request).await.unwrap()
}

/// A REALTIME Syn-TDE-NFTSMC run on `rig`, ended.
async fn realtime(ch: &Channel, rig: &str, duration_s: f64) -> pb::Run {
    let run = start(ch, rig, duration_s).await;
    grpc::wait_run(ch, &run.id).await
}

fn print_run(label: &str, run: &pb::Run) {
    print_timing(label, run.timing.as_ref().unwrap());
    if let Some(l) = &run.link {
        println!(
            "{label}: round trip p50 {} p99 {} max {} ({} samples); missing states {}, lost {}, rig missed {}, rig late {}, success rate {:.3}; end {:?}",
            us(l.rtt_p50_s),
            us(l.rtt_p99_s),
            us(l.rtt_max_s),
            l.rtt_samples,
            l.missing_states,
            l.lost,
            l.rig_missed_total,
            l.rig_late_total,
            l.success_rate,
            run.end_reason(),
        );
    }
}

fn worst_and_median(label: &str, unit: &str, mut values: Vec<f64>) {
    values.sort_by(f64::total_cmp);
    println!(
        "{label}: worst {:.3} {unit}, median {:.3} {unit}, best {:.3} {unit} (of {})",
        values.last().copied().unwrap_or(f64::NAN),
        quantile(&values, 0.5),
        values.first().copied().unwrap_or(f64::NAN),
        values.len()
    );
}

/// Stalls the rig mid-run `trials` times: ticks from the last STATE received to the
/// tick the run ended PLANT_LINK_LOST.
async fn stall_trials(ch: &Channel, rig: &RigHandle, trials: usize) -> Vec<f64> {
    let mut ticks = Vec::new();
    for trial in 0..trials {
        let run = start(ch, "lab", 30.0).await;
        // Spread the stall over the period's phase.
        grpc::follow_until_tick(ch, &run.id, 300 + 37 * trial as u64).await;
        rig.stall_for(Duration::from_millis(400));
        let end = grpc::wait_run(ch, &run.id).await;
        if end.end_reason() != pb::EndReason::PlantLinkLost {
            println!(
                "stall trial {trial}: ended {:?} ({})",
                end.end_reason(),
                end.fault
            );
            continue;
        }
        let samples = grpc::recording(ch, &run.id).await;
        let last = samples.iter().rposition(|s| !s.state_missing).unwrap() as u64;
        ticks.push((end.ticks_done - last) as f64);
        grpc::wait_link(ch, "lab", pb::LinkState::Faulted).await;
        while !rig.counters().latched {
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
        grpc::reset_rig(ch, "lab", "bench").await.unwrap();
        grpc::wait_link(ch, "lab", pb::LinkState::Connected).await;
    }
    ticks
}

/// Kills ckcmd mid-run `trials` times, each with a fresh rig: the rig's periods and rig
/// time from its last command to its latch.
async fn kill_trials(trials: usize) -> (Vec<f64>, Vec<f64>) {
    let (mut periods, mut seconds) = (Vec::new(), Vec::new());
    for trial in 0..trials {
        let rig = rig();
        let mut daemon = ckcmd(&format!("bench-link-kill-{trial}"), rig.local_addr()).await;
        let ch = daemon.channel().await;
        grpc::wait_link(&ch, "lab", pb::LinkState::Connected).await;
        let run = start(&ch, "lab", 30.0).await;
        grpc::follow_until_tick(&ch, &run.id, 300 + 37 * trial as u64).await;
        tokio::task::block_in_place(|| daemon.kill());
        let give_up = Instant::now() + Duration::from_secs(10);
        while !rig.counters().latched && Instant::now() < give_up {
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
        let c = rig.counters();
        if c.latched {
            periods.push(c.latch_after_periods as f64);
            seconds.push(c.latch_time_s * 1e3);
        } else {
            println!("kill trial {trial}: the rig did not latch: {c:?}");
        }
        rig.stop();
    }
    (periods, seconds)
}

/// One run over the namespaces' link; None where namespaces cannot be made.
async fn netns_run(name: &str, impairment: lab::LinkImpairment, n: u16, duration_s: f64) {
    let Some(lab) = lab::Lab::start(name, impairment, &[], n).await else {
        return;
    };
    grpc::wait_link(&lab.channel, "lab", pb::LinkState::Connected).await;
    let run = realtime(&lab.channel, "lab", duration_s).await;
    let label = format!(
        "netns link, {} µs ± {} µs, {} % loss each way ({}; N = {n})",
        impairment.delay_us,
        impairment.jitter_us,
        impairment.loss * 100.0,
        if lab.netem {
            "netem"
        } else {
            "userspace relay"
        }
    );
    print_run(&label, &run);
}

#[tokio::main(flavor = "multi_thread", worker_threads = 2)]
async fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let (duration_s, trials) = if quick { (5.0, 5) } else { (10.0, 20) };

    let (gaps, total, max) = machine_jitter(duration_s);
    println!(
        "machine: a spin loop alone saw {gaps} gaps > 50 µs in {duration_s} s, {:.1} ms in all, the longest {}",
        total * 1e3,
        us(max)
    );

    let rig = rig();
    let daemon = ckcmd("bench-link", rig.local_addr()).await;
    let ch = daemon.channel().await;
    grpc::wait_link(&ch, "lab", pb::LinkState::Connected).await;
    print_run(
        &format!("in-process plant, {duration_s} s REALTIME 1 kHz"),
        &realtime(&ch, "sim", duration_s).await,
    );
    print_run(
        &format!("remote rig over loopback, rig-clocked, {duration_s} s"),
        &realtime(&ch, "lab", duration_s).await,
    );
    worst_and_median(
        &format!("rig stalled (N = {N}): ticks from the last STATE to PLANT_LINK_LOST"),
        "ticks",
        stall_trials(&ch, &rig, trials).await,
    );
    drop(daemon);
    rig.stop();

    let (periods, ms) = kill_trials(trials).await;
    worst_and_median(
        &format!("ckcmd killed (N = {N}): rig periods from its last command to its latch"),
        "periods",
        periods,
    );
    worst_and_median("the same in rig time", "ms", ms);

    let plant = std::path::Path::new(env!("CARGO_BIN_EXE_ckcmd")).with_file_name("ckcm-plant");
    if !plant.is_file() {
        println!(
            "SKIP the netns link: {} is missing (cargo build --release -p ckcm-plant-sim --bins)",
            plant.display()
        );
        return;
    }
    netns_run(
        "bench-netns",
        lab::LinkImpairment::default(),
        N as u16,
        duration_s,
    )
    .await;
    let impaired = lab::LinkImpairment {
        delay_us: 200,
        jitter_us: 50,
        loss: 0.05,
    };
    netns_run("bench-netns-impaired", impaired, N_IMPAIRED, duration_s).await;
}
