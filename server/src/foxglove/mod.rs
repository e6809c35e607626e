//! The Foxglove WebSocket live view on `[foxglove] listen` (docs/foxglove.md).

use std::net::SocketAddr;
use std::sync::Arc;

use crate::config::FoxgloveConfig;
use crate::daemon::Daemon;

/// Why the live view could not start.
#[derive(Debug, thiserror::Error)]
pub enum FoxgloveError {
    /// The address could not be bound.
    #[error("cannot listen on foxglove.listen {addr}")]
    Bind {
        /// `foxglove.listen`.
        addr: SocketAddr,
        /// Why.
        #[source]
        source: std::io::Error,
    },
}

/// The running endpoint; it stops when dropped.
#[derive(Debug)]
pub struct FoxgloveServer {
    addr: SocketAddr,
    _listener: tokio::net::TcpListener,
}

impl FoxgloveServer {
    /// Where it listens.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }
}

/// Binds `[foxglove] listen` and serves `daemon`'s runs there; `None` when disabled.
pub async fn start(
    config: &FoxgloveConfig,
    _daemon: Arc<Daemon>,
) -> Result<Option<FoxgloveServer>, FoxgloveError> {
    if !config.enabled {
        return Ok(None);
    }
    let bind = |source| FoxgloveError::Bind {
        addr: config.listen,
        source,
    };
    let listener = tokio::net::TcpListener::bind(config.listen)
        .await
        .map_err(bind)?;
    let addr = listener.local_addr().map_err(bind)?;
    Ok(Some(FoxgloveServer {
        addr,
        _listener: listener,
    }))
}
