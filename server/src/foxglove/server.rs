//! The live view's WebSocket server: the Foxglove SDK's server on its own [`Context`]
//! (one per daemon: the tests run many daemons in one process), no capabilities (so
//! clients can neither publish, nor set parameters, nor call services), each client's
//! queue bounded to [`ViewOptions::client_queue_messages`] messages, behind the
//! [`Front`] on `listen` (which also accepts `foxglove.websocket.v1`), and one feed task
//! per rig. Dropping the [`FoxgloveServer`] stops it: the listener closes, the clients
//! are disconnected and the feeds end.

use std::net::SocketAddr;
use std::sync::Arc;

use foxglove::{Context, WebSocketServer, WebSocketServerHandle};
use tokio::task::JoinSet;

use super::FoxgloveError;
use super::channels::RigChannels;
use super::feed::RigFeed;
use super::front::Front;
use super::stats::{ClientCounter, FoxgloveCounters, FoxgloveStats};
use crate::config::RigKindConfig;
use crate::daemon::Daemon;

/// What the server is started with (from `[foxglove]`, checked there).
#[derive(Clone, Debug, PartialEq)]
pub struct ViewOptions {
    /// Where to listen (port 0: any free one).
    pub listen: SocketAddr,
    /// Samples per second of run time.
    pub sample_rate_hz: f64,
    /// The rig whose channels are also served without the `/rigs/ID` prefix (`None`:
    /// the first rig in id order).
    pub rig: Option<String>,
    /// Messages each client's queue holds before the SDK drops its oldest.
    pub client_queue_messages: usize,
}

/// The running live view; stops when dropped.
pub struct FoxgloveServer {
    addr: SocketAddr,
    front: Option<Front>,
    view_rig: String,
    handle: Option<WebSocketServerHandle>,
    counters: Arc<FoxgloveCounters>,
    feeds: JoinSet<()>,
    // Held so that the channels stay advertised for as long as the server runs.
    _context: Arc<Context>,
}

impl std::fmt::Debug for FoxgloveServer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FoxgloveServer")
            .field("addr", &self.addr)
            .field("view_rig", &self.view_rig)
            .finish_non_exhaustive()
    }
}

impl FoxgloveServer {
    /// Binds `options.listen` and serves the rigs of `daemon`.
    pub async fn start(options: &ViewOptions, daemon: Arc<Daemon>) -> Result<Self, FoxgloveError> {
        let rigs: Vec<(String, bool)> = daemon
            .config()
            .rigs
            .iter()
            .map(|(id, rig)| (id.clone(), rig.kind == RigKindConfig::Remote))
            .collect();
        let view_rig = match &options.rig {
            Some(rig) if rigs.iter().any(|(id, _)| id == rig) => rig.clone(),
            Some(rig) => return Err(FoxgloveError::UnknownRig(rig.clone())),
            None => rigs
                .first()
                .map(|(id, _)| id.clone())
                .ok_or(FoxgloveError::NoRigs)?,
        };
        let context = Context::new();
        let counters = Arc::new(FoxgloveCounters::default());
        let mut channels = Vec::with_capacity(rigs.len());
        for (rig_id, remote) in &rigs {
            let set = RigChannels::advertise(&context, rig_id, *rig_id == view_rig, *remote)
                .map_err(FoxgloveError::Channel)?;
            channels.push((rig_id.clone(), set));
        }
        // The SDK listens on a loopback port of its own; viewers reach it through the
        // front on `listen`, which also speaks the protocol's original subprotocol name.
        let host = match options.listen {
            SocketAddr::V4(_) => "127.0.0.1".to_owned(),
            SocketAddr::V6(_) => "[::1]".to_owned(),
        };
        let handle = WebSocketServer::new()
            .name(format!("ckcmd {}", env!("CARGO_PKG_VERSION")))
            .context(&context)
            .bind(host, 0)
            .message_backlog_size(options.client_queue_messages)
            .listener(Arc::new(ClientCounter(Arc::clone(&counters))))
            .start()
            .await
            .map_err(|source| FoxgloveError::Bind {
                addr: options.listen,
                source,
            })?;
        let sdk_ip = match options.listen {
            SocketAddr::V4(_) => std::net::Ipv4Addr::LOCALHOST.into(),
            SocketAddr::V6(_) => std::net::Ipv6Addr::LOCALHOST.into(),
        };
        let front = Front::bind(options.listen, SocketAddr::new(sdk_ip, handle.port()))
            .await
            .map_err(|source| FoxgloveError::Listen {
                addr: options.listen,
                source,
            })?;
        let addr = front.addr();
        let mut feeds = JoinSet::new();
        for (rig_id, channels) in channels {
            feeds.spawn(
                RigFeed {
                    daemon: Arc::clone(&daemon),
                    rig_id,
                    channels,
                    sample_rate_hz: options.sample_rate_hz,
                    counters: Arc::clone(&counters),
                }
                .run(),
            );
        }
        tracing::info!(%addr, view_rig = %view_rig, sample_rate_hz = options.sample_rate_hz, client_queue_messages = options.client_queue_messages, "foxglove live view serving");
        Ok(FoxgloveServer {
            addr,
            front: Some(front),
            view_rig,
            handle: Some(handle),
            counters,
            feeds,
            _context: context,
        })
    }

    /// The address it listens on.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// The rig served on the unprefixed topics too.
    pub fn view_rig(&self) -> &str {
        &self.view_rig
    }

    /// WebSocket clients connected now.
    pub fn clients(&self) -> u64 {
        self.counters.snapshot().clients
    }

    /// Sample messages sent so far (see [`FoxgloveStats::samples_sent`]).
    pub fn samples_sent(&self) -> u64 {
        self.counters.snapshot().samples_sent
    }

    /// Samples lost before they reached the SDK (see [`FoxgloveStats::samples_dropped`]).
    pub fn samples_dropped(&self) -> u64 {
        self.counters.snapshot().samples_dropped
    }

    /// Every counter at once.
    pub fn stats(&self) -> FoxgloveStats {
        self.counters.snapshot()
    }

    /// The counters, for an exporter that reads them from its own task.
    pub fn counters(&self) -> Arc<FoxgloveCounters> {
        Arc::clone(&self.counters)
    }

    /// Its clients and dropped samples as the metrics export a viewer's
    /// (`MetricsServer::attach_viewer`).
    pub fn viewer_counters(&self) -> Arc<crate::metrics::ViewerCounters> {
        self.counters.viewer()
    }
}

impl Drop for FoxgloveServer {
    fn drop(&mut self) {
        drop(self.front.take());
        self.feeds.abort_all();
        if let Some(handle) = self.handle.take() {
            // Dropping the shutdown handle aborts the client tasks at once: the daemon
            // is going, and a viewer has nothing left to flush.
            drop(handle.stop());
        }
    }
}
