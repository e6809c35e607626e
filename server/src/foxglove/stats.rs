//! The live view's counters, shared by its rig feeds and the SDK's connection callbacks:
//! relaxed atomics, added to once per batch. Clients and dropped samples are kept in the
//! metrics' [`ViewerCounters`], which the Prometheus endpoint reads once a second
//! (`serve` attaches them as `viewer="foxglove"`); the rest here.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use crate::metrics::ViewerCounters;

/// What the live view has done since it started, all rigs together.
#[derive(Debug, Default)]
pub struct FoxgloveCounters {
    /// Clients connected, samples dropped: what the metrics export of a viewer.
    viewer: Arc<ViewerCounters>,
    samples_sent: AtomicU64,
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
        self.viewer.client_connected();
    }

    pub(super) fn client_disconnected(&self) {
        self.viewer.client_disconnected();
    }

    pub(super) fn add_samples_sent(&self, n: u64) {
        self.samples_sent.fetch_add(n, Ordering::Relaxed);
    }

    pub(super) fn add_samples_dropped(&self, n: u64) {
        self.viewer.dropped(n);
    }

    pub(super) fn add_scene(&self) {
        self.scenes_sent.fetch_add(1, Ordering::Relaxed);
    }

    pub(super) fn add_event(&self) {
        self.events_sent.fetch_add(1, Ordering::Relaxed);
    }

    /// The clients and dropped samples, as the metrics read a viewer.
    pub fn viewer(&self) -> Arc<ViewerCounters> {
        Arc::clone(&self.viewer)
    }

    /// The counters now.
    pub fn snapshot(&self) -> FoxgloveStats {
        let viewer = self.viewer.reading();
        FoxgloveStats {
            clients: viewer.clients,
            samples_sent: self.samples_sent.load(Ordering::Relaxed),
            samples_dropped: viewer.dropped_samples,
            scenes_sent: self.scenes_sent.load(Ordering::Relaxed),
            events_sent: self.events_sent.load(Ordering::Relaxed),
        }
    }
}

/// The SDK's connection callbacks, counting clients.
pub(super) struct ClientCounter(pub(super) Arc<FoxgloveCounters>);

impl foxglove::websocket::ServerListener for ClientCounter {
    fn on_client_connect(&self) {
        self.0.client_connected();
    }

    fn on_client_disconnect(&self) {
        self.0.client_disconnected();
    }
}
