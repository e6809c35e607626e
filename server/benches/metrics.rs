//! Figures of the Prometheus endpoint, side by side in one run: the REALTIME loop's
//! period error with `[metrics]` off, on but not scraped, scraped once a second and
//! scraped ten times a second (release `ckcmd` binaries, the arms interleaved round by
//! round so that the machine's drift falls on all of them; the machine's own jitter as
//! the baseline); the cost of one scrape (a whole HTTP GET over loopback, and the
//! encoding alone in-process); and the RPC layer's cost per call against the same call
//! without it (the layer alone around a trivial service, and GetRig over loopback
//! against a daemon without metrics).
//!
//! `cargo bench -p ckcm-server --bench metrics` (add `-- --quick` for 5 s runs and 2
//! rounds).

use std::convert::Infallible;
use std::future::Future;
use std::net::SocketAddr;
use std::pin::Pin;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::task::{Context, Poll};
use std::time::{Duration, Instant};

use ckcm_proto::v1 as pb;
use ckcm_server::metrics::{RpcLayer, RpcMetrics};
use ckcm_testkit::figures::{machine_jitter, print_timing, quantile, us};
use ckcm_testkit::{Ckcmd, Setup, grpc, http};
use prometheus_client::registry::Registry;
use tonic::codegen::Service;
use tonic::codegen::http::{Request, Response};
use tonic::transport::Channel;
use tower_layer::Layer as _;

/// The release ckcmd, `[metrics]` on or off.
async fn ckcmd(name: &str, metrics: bool) -> Ckcmd {
    let toml = format!("[server]\ncpu_wakeup_latency_us = 0\n[metrics]\nenabled = {metrics}\n");
    Setup::new(name)
        .toml(&toml)
        .env("CKCM__METRICS__LISTEN", "127.0.0.1:0")
        .start_binary(env!("CARGO_BIN_EXE_ckcmd"))
        .await
}

/// Scrapes `/metrics` every `every` until `stop`; the scrapes made.
async fn scraper(addr: SocketAddr, every: Duration, stop: Arc<AtomicBool>) -> usize {
    let mut ticker = tokio::time::interval(every);
    let mut scrapes = 0;
    while !stop.load(Ordering::Relaxed) {
        ticker.tick().await;
        http::get_ok(addr, "/metrics").await;
        scrapes += 1;
    }
    scrapes
}

/// One REALTIME Syn-TDE-NFTSMC run of `duration_s` on sim0, scraped every `scrape`
/// (none: not scraped); its timing and the scrapes made.
async fn realtime_run(
    ch: &Channel,
    metrics: Option<SocketAddr>,
    scrape: Option<Duration>,
    duration_s: f64,
) -> (pb::LoopTiming, usize) {
    let controller = grpc::create_preset(ch, "sim0", pb::Law::SynTdeNftsmc).await;
    let request = grpc::paper_run(&controller.id, duration_s, pb::Clock::Realtime, 60.0);
    let stop = Arc::new(AtomicBool::new(false));
    let scraping = match (metrics, scrape) {
        (Some(addr), Some(every)) => Some(tokio::spawn(scraper(addr, every, Arc::clone(&stop)))),
        _ => None,
    };
    let run = grpc::start_run(ch, request).await.expect("the run starts");
    let ended = grpc::wait_run(ch, &run.id).await;
    stop.store(true, Ordering::Relaxed);
    let scrapes = match scraping {
        Some(task) => task.await.unwrap(),
        None => 0,
    };
    assert_eq!(ended.end_reason(), pb::EndReason::Completed, "{ended:?}");
    (ended.timing.expect("REALTIME timing"), scrapes)
}

/// The arms of the loop comparison.
const ARMS: [(&str, bool, Option<Duration>); 4] = [
    ("[metrics] off", false, None),
    ("[metrics] on, not scraped", true, None),
    ("scraped every 1 s", true, Some(Duration::from_secs(1))),
    (
        "scraped every 100 ms",
        true,
        Some(Duration::from_millis(100)),
    ),
];

async fn loop_figures(duration_s: f64, rounds: usize) -> (Ckcmd, Ckcmd) {
    let on = ckcmd("bench-metrics-on", true).await;
    let off = ckcmd("bench-metrics-off", false).await;
    let (on_ch, off_ch) = (on.channel().await, off.channel().await);
    let metrics = on.metrics_addr();
    assert!(metrics.is_some() && off.metrics_addr().is_none());
    let mut p99 = vec![Vec::new(); ARMS.len()];
    for round in 0..rounds {
        for (arm, (label, enabled, scrape)) in ARMS.iter().enumerate() {
            let ch = if *enabled { &on_ch } else { &off_ch };
            let (t, scrapes) = realtime_run(ch, metrics, *scrape, duration_s).await;
            print_timing(&format!("round {round}, {label} ({scrapes} scrapes)"), &t);
            p99[arm].push(t.period_error_p99_s);
        }
    }
    let baseline = median(&p99[0]);
    for (arm, (label, _, _)) in ARMS.iter().enumerate() {
        let m = median(&p99[arm]);
        println!(
            "{label}: p99 median of {rounds} runs {} (ratio to [metrics] off: {:.2})",
            us(m),
            m / baseline
        );
    }
    (on, off)
}

fn median(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    quantile(&v, 0.5)
}

fn print_spread(label: &str, mut seconds: Vec<f64>) {
    seconds.sort_by(f64::total_cmp);
    println!(
        "{label}: p50 {} p99 {} (of {})",
        us(quantile(&seconds, 0.5)),
        us(quantile(&seconds, 0.99)),
        seconds.len()
    );
}

/// A whole scrape as Prometheus makes one (a new connection each time here).
async fn scrape_figures(metrics: SocketAddr, count: usize) {
    let mut took = Vec::with_capacity(count);
    let mut bytes = 0;
    for _ in 0..count {
        let t = Instant::now();
        bytes = http::get_ok(metrics, "/metrics").await.len();
        took.push(t.elapsed().as_secs_f64());
    }
    print_spread(
        &format!("one scrape over loopback (GET, connect to last byte, {bytes} bytes)"),
        took,
    );
}

/// The encoding alone: an in-process daemon's exposition, with the RPC series of every
/// method served, each seen once with OK.
async fn encode_figures(count: usize) {
    let setup = Setup::new("bench-metrics-encode");
    std::fs::create_dir_all(setup.data_dir()).unwrap();
    let config = ckcm_server::config::DaemonConfig::load(
        None,
        vec![("CKCM__METRICS__LISTEN".into(), "127.0.0.1:0".into())],
        &ckcm_server::config::Overrides {
            data_dir: Some(setup.data_dir()),
            ..Default::default()
        },
    )
    .expect("the defaults load");
    let daemon = ckcm_server::daemon::Daemon::new(config.clone());
    let server = ckcm_server::metrics::start(&config.metrics, daemon)
        .await
        .unwrap()
        .expect("enabled");
    let mut layered = server.rpc_layer().layer(Trailers);
    for path in ckcm_server::router::method_paths() {
        let response = layered.call(request(&path)).await.unwrap();
        drop(response);
    }
    let mut took = Vec::with_capacity(count);
    let mut bytes = 0;
    for _ in 0..count {
        let t = Instant::now();
        bytes = std::hint::black_box(server.exposition()).len();
        took.push(t.elapsed().as_secs_f64());
    }
    print_spread(
        &format!("encoding the exposition in-process ({bytes} bytes)"),
        took,
    );
}

/// A service that answers every call at once, trailers-only OK (as tonic answers).
#[derive(Clone)]
struct Trailers;

impl Service<Request<tonic::body::Body>> for Trailers {
    type Response = Response<tonic::body::Body>;
    type Error = Infallible;
    type Future = Pin<Box<dyn Future<Output = Result<Self::Response, Infallible>> + Send>>;

    fn poll_ready(&mut self, _: &mut Context<'_>) -> Poll<Result<(), Infallible>> {
        Poll::Ready(Ok(()))
    }

    fn call(&mut self, _: Request<tonic::body::Body>) -> Self::Future {
        Box::pin(std::future::ready(Ok(tonic::Status::ok("").into_http())))
    }
}

fn request(path: &str) -> Request<tonic::body::Body> {
    Request::builder()
        .uri(path)
        .body(tonic::body::Body::empty())
        .unwrap()
}

/// ns per call of `service`, over `calls` calls (each answered and dropped).
async fn per_call<S>(mut service: S, calls: u32) -> f64
where
    S: Service<Request<tonic::body::Body>, Error = Infallible>,
{
    let t = Instant::now();
    for _ in 0..calls {
        let response = service
            .call(request("/ckcm.v1.RigService/GetRig"))
            .await
            .unwrap();
        drop(std::hint::black_box(response));
    }
    t.elapsed().as_secs_f64() * 1e9 / f64::from(calls)
}

/// The layer alone (its counting, boxing and body wrapper) against the bare service,
/// and GetRig over loopback against the daemons with and without metrics.
async fn rpc_figures(on: &Ckcmd, off: &Ckcmd, calls: usize) {
    let mut registry = Registry::default();
    let metrics = RpcMetrics::register(&mut registry, &ckcm_server::router::method_paths());
    let layer = RpcLayer::new(Some(metrics));
    let (mut bare, mut layered) = (Vec::new(), Vec::new());
    for _ in 0..5 {
        bare.push(per_call(Trailers, 200_000).await);
        layered.push(per_call(layer.layer(Trailers), 200_000).await);
    }
    let (bare, layered) = (median(&bare), median(&layered));
    println!(
        "RPC layer alone: {layered:.0} ns per call against {bare:.0} ns without it (+{:.0} ns, median of 5 × 200000 calls)",
        layered - bare
    );

    let (on_ch, off_ch) = (on.channel().await, off.channel().await);
    let (mut with, mut without) = (Vec::new(), Vec::new());
    for _ in 0..calls {
        for (ch, into) in [(&on_ch, &mut with), (&off_ch, &mut without)] {
            let t = Instant::now();
            grpc::get_rig(ch, "sim0").await.unwrap();
            into.push(t.elapsed().as_secs_f64());
        }
    }
    print_spread("GetRig over loopback, [metrics] on (RPC layer)", with);
    print_spread("GetRig over loopback, [metrics] off (no layer)", without);
}

#[tokio::main(flavor = "multi_thread", worker_threads = 2)]
async fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let (duration_s, rounds) = if quick { (5.0, 2) } else { (20.0, 3) };

    let (gaps, total, max) = machine_jitter(duration_s);
    println!(
        "machine: a spin loop alone saw {gaps} gaps > 50 µs in {duration_s} s, {:.1} ms in all, the longest {}",
        total * 1e3,
        us(max)
    );
    let (on, off) = loop_figures(duration_s, rounds).await;
    let metrics = on.metrics_addr().unwrap();
    scrape_figures(metrics, 500).await;
    encode_figures(500).await;
    rpc_figures(&on, &off, 2000).await;
}
