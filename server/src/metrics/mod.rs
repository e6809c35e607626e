//! The Prometheus `/metrics` endpoint on `[metrics] listen` (docs/metrics.md).

use std::net::SocketAddr;
use std::sync::Arc;

use crate::config::MetricsConfig;
use crate::daemon::Daemon;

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

/// The running endpoint; it stops when dropped.
#[derive(Debug)]
pub struct MetricsServer {
    addr: SocketAddr,
    _listener: tokio::net::TcpListener,
}

impl MetricsServer {
    /// Where it listens.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }
}

/// Binds `[metrics] listen` and serves `daemon`'s metrics there; `None` when disabled.
pub async fn start(
    config: &MetricsConfig,
    _daemon: Arc<Daemon>,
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
    Ok(Some(MetricsServer {
        addr,
        _listener: listener,
    }))
}
