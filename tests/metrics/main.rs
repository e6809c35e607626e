//! The Prometheus `/metrics` endpoint of ckcmd (docs/metrics.md): the daemon in-process
//! through the test kit, scraped over HTTP; the exposition's exact values after runs and
//! failing calls, its paths and methods, `promtool check metrics` on it; a real
//! Prometheus server scraping it during a REALTIME run; and the Grafana dashboard's
//! queries against the series it exports.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::Duration;

use ckcm_proto::v1 as pb;
use ckcm_testkit::exposition::{Exposition, scrape_until};
use ckcm_testkit::{Daemon, Setup, grpc};
use tonic::transport::Channel;

mod dashboard;
mod endpoint;
mod prometheus;
mod values;

/// How long a test waits for the sampler (once a second) to show something.
const SAMPLED_WITHIN: Duration = Duration::from_secs(15);

/// One REALTIME run at a time in this binary: two 1 kHz loops spinning the end of each
/// period on a 2-core machine would make each other late. Held for a test's life.
async fn exclusive() -> tokio::sync::MutexGuard<'static, ()> {
    static REALTIME: tokio::sync::Mutex<()> = tokio::sync::Mutex::const_new(());
    REALTIME.lock().await
}

/// A tool of Debian's `prometheus` package (`prometheus`, `promtool`) found on PATH, or
/// a panic naming the command that installs it: the tests that need one fail saying
/// what to run, never with a bare "No such file or directory".
fn prometheus_tool(name: &str) -> PathBuf {
    let path = std::env::var_os("PATH").unwrap_or_default();
    std::env::split_paths(&path)
        .map(|dir| dir.join(name))
        .find(|candidate| candidate.is_file())
        .unwrap_or_else(|| {
            panic!(
                "`{name}` is not on PATH: this test needs Debian's package `prometheus` \
                 (prometheus and promtool); run `scripts/test --setup-only` from the \
                 workspace to install it (or `apt-get install -y prometheus`)"
            )
        })
}

#[test]
#[should_panic(
    expected = "`no-such-promtool` is not on PATH: this test needs Debian's package `prometheus` (prometheus and promtool); run `scripts/test --setup-only`"
)]
fn a_missing_prometheus_tool_names_the_command_that_installs_it() {
    prometheus_tool("no-such-promtool");
}

/// A daemon (the defaults: rig `sim0`, metrics on port 0) and a channel to it.
async fn daemon(name: &str, toml: &str) -> (Daemon, Channel, SocketAddr) {
    let daemon = Setup::new(name).toml(toml).start().await;
    let channel = daemon.channel().await;
    let metrics = daemon.metrics_addr().expect("[metrics] is on by default");
    (daemon, channel, metrics)
}

/// Starts a paper run of a new Syn-TDE-NFTSMC preset on `rig` (heartbeat window 60 s,
/// so a REALTIME run needs no heartbeats).
async fn start(ch: &Channel, rig: &str, duration_s: f64, clock: pb::Clock) -> pb::Run {
    let controller = grpc::create_preset(ch, rig, pb::Law::SynTdeNftsmc).await;
    grpc::start_run(ch, grpc::paper_run(&controller.id, duration_s, clock, 60.0))
        .await
        .expect("the run starts")
}

/// Scrapes until `ckcm_runs_ended_total` of `rig` adds up to `ended`.
async fn until_ended(metrics: SocketAddr, rig: &str, ended: f64) -> Exposition {
    scrape_until(
        metrics,
        &format!("{ended} runs ended on {rig}"),
        SAMPLED_WITHIN,
        |e| {
            e.all("ckcm_runs_ended_total")
                .filter(|s| s.labels["rig"] == rig)
                .map(|s| s.value)
                .sum::<f64>()
                == ended
        },
    )
    .await
}

/// The value of `name` for rig `rig`.
fn of_rig(e: &Exposition, name: &str, rig: &str) -> f64 {
    e.get(name, &[("rig", rig)])
}

/// `ckcm_rpc_handled_total` of one method and code (0 when it was never seen).
fn handled(e: &Exposition, service: &str, method: &str, code: &str) -> f64 {
    e.value(
        "ckcm_rpc_handled_total",
        &[("service", service), ("method", method), ("code", code)],
    )
    .unwrap_or(0.0)
}
