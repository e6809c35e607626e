//! The live view's counters, shared by its rig feeds and the SDK's connection callbacks,
//! and read by whoever exports them (the Prometheus metrics, through
//! [`super::FoxgloveServer::counters`]): relaxed atomics, added to once per batch.

use std::sync::atomic::{AtomicU64, Ordering};

/// What the live view has done since it started, all rigs together.
#[derive(Debug, Default)]
pub struct FoxgloveCounters {
    clients: AtomicU64,
    samples_sent: AtomicU64,
    samples_dropped: AtomicU64,
    scenes_sent: AtomicU64,
    events_sent: AtomicU64,
}

/// A copy of the counters and the clients connected, at one moment.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FoxgloveStats {
    /// WebSocket clients connected now.
    pub clients: u64,
    /// Sample messages handed to the SDK for at least one subscribed client (a message
    /// on both a rig's own topic and the unprefixed one counts once).
    pub samples_sent: u64,
    /// Samples the live view owed its clients and lost before handing them to the SDK:
    /// its hub subscription fell behind (the gRPC subscriber's `lost_total`, summed over
    /// the runs it followed).
    pub samples_dropped: u64,
    /// Scene updates handed to the SDK.
    pub scenes_sent: u64,
    /// Run events (and link statistics) handed to the SDK.
    pub events_sent: u64,
}

impl FoxgloveCounters {
    pub(super) fn client_connected(&self) {
        self.clients.fetch_add(1, Ordering::Relaxed);
    }

    pub(super) fn client_disconnected(&self) {
        // Saturating: a disconnect is never counted before its connect, but a wrap
        // would show 2^64 clients.
        let _ = self
            .clients
            .fetch_update(Ordering::Relaxed, Ordering::Relaxed, |n| n.checked_sub(1));
    }

    pub(super) fn add_samples_sent(&self, n: u64) {
        self.samples_sent.fetch_add(n, Ordering::Relaxed);
    }

    pub(super) fn add_samples_dropped(&self, n: u64) {
        self.samples_dropped.fetch_add(n, Ordering::Relaxed);
    }

    pub(super) fn add_scene(&self) {
        self.scenes_sent.fetch_add(1, Ordering::Relaxed);
    }

    pub(super) fn add_event(&self) {
        self.events_sent.fetch_add(1, Ordering::Relaxed);
    }

    /// The counters now.
    pub fn snapshot(&self) -> FoxgloveStats {
        FoxgloveStats {
            clients: self.clients.load(Ordering::Relaxed),
            samples_sent: self.samples_sent.load(Ordering::Relaxed),
            samples_dropped: self.samples_dropped.load(Ordering::Relaxed),
            scenes_sent: self.scenes_sent.load(Ordering::Relaxed),
            events_sent: self.events_sent.load(Ordering::Relaxed),
        }
    }
}

/// The SDK's connection callbacks, counting clients.
pub(super) struct ClientCounter(pub(super) std::sync::Arc<FoxgloveCounters>);

impl foxglove::websocket::ServerListener for ClientCounter {
    fn on_client_connect(&self) {
        self.0.client_connected();
    }

    fn on_client_disconnect(&self) {
        self.0.client_disconnected();
    }
}
