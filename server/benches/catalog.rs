//! The run catalog's figures: daemon start (the data dir scan) and the memory of an ended
//! run at 20,000 recordings; ListRuns latency (page_size 100: the first page and the
//! last, p50/p99) beside GetRun on the same daemon; samples lost by `kill -9` (the worst
//! of 10 REALTIME runs killed at random ticks, flush_interval_ms 100). Run with
//! `cargo bench -p ckcm-server --bench catalog` (release). It writes 20,000 distinct
//! recordings (about 2 GB) to a scratch dir and removes them at the end.

use std::path::Path;
use std::time::{Duration, Instant};

use ckcm_proto::v1 as pb;
use ckcm_server::config::{DaemonConfig, Overrides};
use ckcm_server::daemon::{Daemon, RunQuery};
use ckcm_testkit::{ScratchDir, Setup, grpc};
use pb::run_service_client::RunServiceClient;
use tonic::transport::Channel;

// The bench writes distinct files only; the tests use the rest.
#[allow(dead_code)]
#[path = "../../tests/e2e/generated.rs"]
mod generated;

const RUNS: usize = 20_000;
const CALLS: usize = 300;
const KILLS: usize = 10;

/// Resident memory of this process, bytes.
fn rss_bytes() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<u64>().ok())
        .map_or(0, |kb| kb * 1024)
}

/// p50 and p99 of `times`, µs.
fn percentiles(times: &mut [Duration]) -> (f64, f64) {
    times.sort();
    let at = |q: f64| times[((times.len() - 1) as f64 * q) as usize].as_secs_f64() * 1e6;
    (at(0.5), at(0.99))
}

/// `call` timed `CALLS` times.
async fn timed<F: Future<Output = ()>>(mut call: impl FnMut() -> F) -> (f64, f64) {
    let mut times = Vec::with_capacity(CALLS);
    for _ in 0..CALLS {
        let t = Instant::now();
        call().await;
        times.push(t.elapsed());
    }
    percentiles(&mut times)
}

async fn list(ch: &Channel, page_token: String) -> pb::ListRunsResponse {
    let request = pb::ListRunsRequest {
        page_size: 100,
        page_token,
        ..Default::default()
    };
    RunServiceClient::new(ch.clone())
        .list_runs(request)
        .await
        .expect("ListRuns")
        .into_inner()
}

/// Start time and memory of a daemon on `data_dir` (in this process, no gRPC).
fn scan_figures(data_dir: &Path) {
    let overrides = Overrides {
        data_dir: Some(data_dir.to_path_buf()),
        ..Overrides::default()
    };
    let config = DaemonConfig::load(None, Vec::new(), &overrides).expect("defaults load");
    let before = rss_bytes();
    let t = Instant::now();
    let daemon = Daemon::new(config);
    let scan = t.elapsed();
    let grown = rss_bytes().saturating_sub(before);
    println!(
        "daemon start at {RUNS} recordings (the scan, warm page cache): {:.0} ms",
        scan.as_secs_f64() * 1e3
    );
    println!(
        "memory of the catalog: {:.1} MiB, {} bytes per ended run (RSS growth)",
        grown as f64 / (1 << 20) as f64,
        grown / RUNS as u64
    );
    // The daemon's own cost, without gRPC: the first page, the last, one run.
    let query = |after: Option<String>| RunQuery {
        page_size: 100,
        after,
        rig_id: None,
        phases: Vec::new(),
        newest_first: false,
    };
    let last_after = Some(generated::generated_id(RUNS - 101));
    for (what, q) in [("first", query(None)), ("last", query(last_after))] {
        let mut times: Vec<Duration> = (0..CALLS)
            .map(|_| {
                let t = Instant::now();
                assert!(!daemon.list_runs(&q).runs.is_empty());
                t.elapsed()
            })
            .collect();
        let (p50, p99) = percentiles(&mut times);
        println!(
            "Daemon::list_runs page_size 100, {what} page (in-process): p50 {p50:.0} µs, p99 {p99:.0} µs"
        );
    }
    let id = generated::generated_id(RUNS / 2);
    let mut times: Vec<Duration> = (0..CALLS)
        .map(|_| {
            let t = Instant::now();
            daemon.get_run(&id).unwrap();
            t.elapsed()
        })
        .collect();
    let (p50, p99) = percentiles(&mut times);
    println!("Daemon::get_run (in-process): p50 {p50:.1} µs, p99 {p99:.1} µs");
    drop(daemon);
}

async fn list_figures(setup: Setup) {
    let daemon = setup.start().await;
    let ch = daemon.channel().await;
    let first = list(&ch, String::new()).await;
    assert_eq!(first.total_size, RUNS as u64);
    // The token of the last page: page through once.
    let mut token = first.next_page_token.clone();
    let mut last_token = String::new();
    while !token.is_empty() {
        last_token = token.clone();
        token = list(&ch, token).await.next_page_token;
    }
    let (p50, p99) = timed(|| async { drop(list(&ch, String::new()).await) }).await;
    println!(
        "ListRuns page_size 100, first page: p50 {p50:.0} µs, p99 {p99:.0} µs ({CALLS} calls)"
    );
    let (p50, p99) = timed(|| async { drop(list(&ch, last_token.clone()).await) }).await;
    println!("ListRuns page_size 100, last page: p50 {p50:.0} µs, p99 {p99:.0} µs");
    let id = generated::generated_id(RUNS / 2);
    let (p50, p99) = timed(|| async { drop(grpc::get_run(&ch, &id).await.unwrap()) }).await;
    println!("GetRun (baseline, same daemon): p50 {p50:.0} µs, p99 {p99:.0} µs");
}

/// A small xorshift: the kill ticks, different on every run of the bench.
fn kill_ticks() -> Vec<u64> {
    let mut x = Instant::now().elapsed().as_nanos() as u64 | 1;
    x ^= std::process::id() as u64 * 0x9e37_79b9_7f4a_7c15;
    (0..KILLS)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            300 + x % 2700
        })
        .collect()
}

const KILL_CONFIG: &str = "[recording]\nflush_interval_ms = 100\nmin_free_bytes = 0\n";

async fn kill_figures() {
    let mut worst = 0;
    let mut all = Vec::new();
    for tick in kill_ticks() {
        let shared = ScratchDir::new("bench-kill");
        let setup = Setup::new("bench-kill-first").toml(KILL_CONFIG);
        std::os::unix::fs::symlink(shared.path(), setup.data_dir()).unwrap();
        let mut first = setup.start_binary(env!("CARGO_BIN_EXE_ckcmd")).await;
        let ch = first.channel().await;
        let controller = grpc::create_preset(&ch, "sim0", pb::Law::SynTdeNftsmc).await;
        let run = grpc::start_run(
            &ch,
            grpc::paper_run(&controller.id, 60.0, pb::Clock::Realtime, 60.0),
        )
        .await
        .unwrap();
        drop(grpc::follow_until_tick(&ch, &run.id, tick).await);
        let before = grpc::get_run(&ch, &run.id).await.unwrap().ticks_done;
        std::process::Command::new("kill")
            .args(["-9", &first.pid().to_string()])
            .status()
            .unwrap();
        first.kill();
        let setup = Setup::new("bench-kill-second").toml(KILL_CONFIG);
        std::os::unix::fs::symlink(shared.path(), setup.data_dir()).unwrap();
        let second = setup.start_binary(env!("CARGO_BIN_EXE_ckcmd")).await;
        let read = grpc::recording(&second.channel().await, &run.id)
            .await
            .len() as u64;
        let lost = before.saturating_sub(read);
        all.push(lost);
        worst = worst.max(lost);
    }
    println!(
        "samples lost by kill -9, {KILLS} REALTIME 1 kHz runs, flush_interval_ms 100: worst {worst} ({all:?}; GetRun's ticks_done just before the kill minus samples read back)"
    );
}

#[tokio::main]
async fn main() {
    println!(
        "ckcm catalog figures, {} cores",
        std::thread::available_parallelism().map_or(1, |n| n.get())
    );
    let setup = Setup::new("bench-catalog").toml("[recording]\nmin_free_bytes = 0\n");
    let t = Instant::now();
    generated::generate(
        &setup.data_dir().join("runs"),
        RUNS,
        generated::Layout::Distinct,
    );
    let bytes: u64 = std::fs::read_dir(setup.data_dir().join("runs"))
        .unwrap()
        .filter_map(|e| e.ok()?.metadata().ok())
        .map(|m| m.len())
        .sum();
    println!(
        "wrote {RUNS} recordings ({:.0} MB, 1 in 100 interrupted) in {:.1} s",
        bytes as f64 / 1e6,
        t.elapsed().as_secs_f64()
    );
    scan_figures(&setup.data_dir());
    list_figures(setup).await;
    kill_figures().await;
}
