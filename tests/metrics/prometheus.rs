//! A real Prometheus server (Debian's `prometheus` package, which scripts/test installs)
//! started by the test on loopback with its own storage directory and a 1 s scrape
//! interval, scraping an in-process daemon through a REALTIME run; the test asks
//! Prometheus's HTTP API for the loop, run and RPC series. Readiness is Prometheus's
//! `/-/ready`, and every value is waited for as a query result, with deadlines.

use std::net::SocketAddr;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use ckcm_proto::v1 as pb;
use ckcm_testkit::{ScratchDir, grpc, http};
use serde_json::Value;

use super::{daemon, exclusive, start};

/// How long Prometheus has to start, and a query to give the awaited answer.
const PROMETHEUS_WITHIN: Duration = Duration::from_secs(60);

/// A Prometheus server, killed when dropped.
struct Prometheus {
    child: Child,
    addr: SocketAddr,
}

impl Drop for Prometheus {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// A loopback TCP port free now (bound, read, released).
fn free_port() -> SocketAddr {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
}

impl Prometheus {
    /// Prometheus scraping `target` every second, its data in `dir`; ready.
    async fn start(dir: &Path, target: SocketAddr) -> Prometheus {
        let config = format!(
            "global:\n  scrape_interval: 1s\n  scrape_timeout: 900ms\n  evaluation_interval: 1s\nscrape_configs:\n  - job_name: ckcmd\n    static_configs:\n      - targets: ['{target}']\n"
        );
        let config_file = dir.join("prometheus.yml");
        std::fs::write(&config_file, config).unwrap();
        let addr = free_port();
        let child = Command::new(crate::prometheus_tool("prometheus"))
            .arg(format!("--config.file={}", config_file.display()))
            .arg(format!(
                "--storage.tsdb.path={}",
                dir.join("tsdb").display()
            ))
            .arg(format!("--web.listen-address={addr}"))
            .arg("--log.level=warn")
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::inherit())
            .spawn()
            .unwrap_or_else(|e| {
                panic!("cannot start `prometheus` ({e}): `scripts/test --setup-only` installs it")
            });
        let mut prometheus = Prometheus { child, addr };
        let deadline = Instant::now() + PROMETHEUS_WITHIN;
        loop {
            if let Ok(r) = http::request(addr, "GET", "/-/ready", &[]).await
                && r.status == 200
            {
                return prometheus;
            }
            if let Ok(Some(status)) = prometheus.child.try_wait() {
                panic!("prometheus exited before it was ready: {status}");
            }
            assert!(
                Instant::now() < deadline,
                "prometheus not ready in {PROMETHEUS_WITHIN:?}"
            );
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
    }

    /// The instant vector of `query`, as (labels, value) pairs.
    async fn query(&self, query: &str) -> Vec<(Value, f64)> {
        let target = format!("/api/v1/query?query={}", http::url_encode(query));
        let body = http::get_ok(self.addr, &target).await;
        let answer: Value = serde_json::from_str(&body).unwrap();
        assert_eq!(answer["status"], "success", "{query}: {body}");
        answer["data"]["result"]
            .as_array()
            .unwrap_or_else(|| panic!("{query}: {body}"))
            .iter()
            .map(|r| {
                let value = r["value"][1].as_str().unwrap().parse::<f64>().unwrap();
                (r["metric"].clone(), value)
            })
            .collect()
    }

    /// Asks `query` until it has exactly one sample whose value satisfies `accept`;
    /// returns that value.
    async fn until(&self, query: &str, accept: impl Fn(f64) -> bool) -> f64 {
        let deadline = Instant::now() + PROMETHEUS_WITHIN;
        loop {
            let result = self.query(query).await;
            if let [(_, value)] = result.as_slice()
                && accept(*value)
            {
                return *value;
            }
            assert!(
                Instant::now() < deadline,
                "{query}: last answer {result:?} after {PROMETHEUS_WITHIN:?}"
            );
            tokio::time::sleep(Duration::from_millis(200)).await;
        }
    }
}

#[tokio::test]
async fn a_real_prometheus_scrapes_a_realtime_run_and_its_calls() {
    let _one = exclusive().await;
    let (_daemon, ch, metrics) = daemon("metrics-prometheus", "").await;
    let dir = ScratchDir::new("metrics-prometheus-tsdb");
    let prometheus = Prometheus::start(dir.path(), metrics).await;
    prometheus.until("up{job=\"ckcmd\"}", |v| v == 1.0).await;

    let run = start(&ch, "sim0", 4.0, pb::Clock::Realtime).await;
    // Seen going by Prometheus itself (scraped while the run went).
    prometheus
        .until("max_over_time(ckcm_runs_active{rig=\"sim0\"}[10m])", |v| {
            v == 1.0
        })
        .await;
    let going_ticks = prometheus
        .until(
            "max_over_time(ckcm_run_ticks_done{rig=\"sim0\"}[10m])",
            |v| v > 0.0,
        )
        .await;
    assert!(going_ticks <= 4000.0, "{going_ticks}");
    let ended = grpc::wait_run(&ch, &run.id).await;
    assert_eq!(ended.end_reason(), pb::EndReason::Completed);
    let timing = ended.timing.unwrap();

    prometheus
        .until(
            "ckcm_runs_ended_total{rig=\"sim0\",reason=\"completed\"}",
            |v| v == 1.0,
        )
        .await;
    assert_eq!(
        prometheus
            .until("ckcm_runs_started_total{rig=\"sim0\"}", |v| v >= 1.0)
            .await,
        1.0
    );
    // The loop: every tick, and a 99th percentile inside the histogram's range.
    let count = prometheus
        .until("ckcm_loop_period_error_seconds_count{rig=\"sim0\"}", |v| {
            v == timing.samples as f64
        })
        .await;
    assert_eq!(count, 4000.0);
    let p99 = prometheus
        .until(
            "histogram_quantile(0.99, ckcm_loop_period_error_seconds_bucket{rig=\"sim0\"})",
            f64::is_finite,
        )
        .await;
    assert!(p99 > 0.0 && p99 <= 0.1, "p99 {p99} s");
    let overruns = prometheus
        .until("ckcm_loop_overruns_total{rig=\"sim0\"}", |v| v >= 0.0)
        .await;
    assert_eq!(overruns, timing.overruns as f64);
    // The calls: this test's StartRun, and WaitRun's whole life in its duration.
    let start_ok = prometheus
        .until(
            "ckcm_rpc_handled_total{service=\"ckcm.v1.RunService\",method=\"StartRun\",code=\"OK\"}",
            |v| v >= 1.0,
        )
        .await;
    assert_eq!(start_ok, 1.0);
    let wait_s = prometheus
        .until(
            "sum(ckcm_rpc_duration_seconds_sum{method=\"WaitRun\",code=\"OK\"})",
            |v| v > 0.0,
        )
        .await;
    assert!(
        wait_s > 1.0 && wait_s < 60.0,
        "WaitRun lasted most of the 4 s run: {wait_s} s"
    );
    let scrapes = prometheus
        .until("ckcm_metrics_samples_total", |v| v >= 3.0)
        .await;
    assert!(scrapes >= 3.0, "{scrapes}");
}
