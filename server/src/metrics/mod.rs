//! The Prometheus `/metrics` endpoint on `[metrics] listen` (docs/metrics.md): one
//! `prometheus-client` registry per daemon holding the RPC series ([`rpc`], fed live by
//! the tower layer in `serve.rs`) and the daemon's series ([`series`], what the
//! [`sampler`] last observed, once a second), served over HTTP by [`http`].
//!
//! A registry per daemon, not the `metrics` facade's one process-wide recorder: the
//! test binaries run many daemons in one process, and each must expose its own series
//! only.
//!
//! Nothing here touches a run thread: the sampler reads the daemon's registry (a lock
//! run threads never take) and each run's side counters (atomics), and scrapes read the
//! sampler's last observation.

mod encode;
pub mod http;
pub mod rpc;
pub mod sampler;
pub mod series;
pub mod viewers;

use std::net::SocketAddr;
use std::sync::{Arc, Mutex};

use prometheus_client::registry::Registry;
use tokio::task::AbortHandle;

use crate::config::MetricsConfig;
use crate::daemon::Daemon;

pub use rpc::{RpcLayer, RpcMetrics};
pub use viewers::{ViewerCounters, ViewerReading};

/// Why the metrics endpoint could not start.
#[derive(Debug, thiserror::Error)]
pub enum MetricsError {
    /// The address could not be bound.
    #[error("cannot listen on metrics.listen {addr}")]
    Bind {
        /// `metrics.listen`.
        addr: SocketAddr,
        /// Why.
        #[source]
        source: std::io::Error,
    },
}

/// The running endpoint and sampler; both stop when it is dropped.
#[derive(Debug)]
pub struct MetricsServer {
    addr: SocketAddr,
    registry: Arc<Registry>,
    rpc: Arc<RpcMetrics>,
    viewers: sampler::Viewers,
    tasks: [AbortHandle; 2],
}

impl MetricsServer {
    /// Where it listens.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// The layer that counts every gRPC call into this endpoint's series.
    pub fn rpc_layer(&self) -> RpcLayer {
        RpcLayer::new(Some(Arc::clone(&self.rpc)))
    }

    /// Exports a live viewer's counts (the Foxglove server's) as
    /// `ckcm_viewer_clients{viewer=name}` and `ckcm_viewer_dropped_samples_total`, from
    /// the next sample on. `name` is a fixed word of the code: a label value.
    pub fn attach_viewer(&self, name: &'static str, counters: Arc<ViewerCounters>) {
        let mut viewers = crate::sync::lock(&self.viewers);
        viewers.retain(|(n, _)| *n != name);
        viewers.push((name, counters));
    }

    /// The exposition now, as a scrape gets it.
    pub fn exposition(&self) -> String {
        http::exposition(&self.registry)
    }
}

impl Drop for MetricsServer {
    fn drop(&mut self) {
        for task in &self.tasks {
            task.abort();
        }
    }
}

/// Binds `[metrics] listen`, observes `daemon` once now and then every second, and
/// serves the exposition; `None` when disabled. The gRPC methods counted by name are
/// those the router serves; any other path is counted as `unknown`.
pub async fn start(
    config: &MetricsConfig,
    daemon: Arc<Daemon>,
) -> Result<Option<MetricsServer>, MetricsError> {
    if !config.enabled {
        return Ok(None);
    }
    let bind = |source| MetricsError::Bind {
        addr: config.listen,
        source,
    };
    let listener = tokio::net::TcpListener::bind(config.listen)
        .await
        .map_err(bind)?;
    let addr = listener.local_addr().map_err(bind)?;

    let mut registry = Registry::default();
    let rpc = RpcMetrics::register(&mut registry, &crate::router::method_paths());
    let daemon_series = Arc::new(series::DaemonSeries::default());
    registry.register_collector(Box::new(Arc::clone(&daemon_series)));
    let registry = Arc::new(registry);
    let viewers: sampler::Viewers = Arc::new(Mutex::new(Vec::new()));

    let mut sampler = sampler::Sampler::new(daemon, daemon_series, Arc::clone(&viewers));
    // The first scrape already sees the daemon.
    sampler.sample();
    let sampling = tokio::spawn(sampler.run()).abort_handle();
    let serving = tokio::spawn(http::serve(listener, Arc::clone(&registry))).abort_handle();
    Ok(Some(MetricsServer {
        addr,
        registry,
        rpc,
        viewers,
        tasks: [sampling, serving],
    }))
}
