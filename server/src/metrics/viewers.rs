//! What a live viewer server of the daemon (the Foxglove WebSocket server) counts of
//! itself, for the metrics: its clients now and the samples it dropped for slow ones.
//! The viewer owns a [`ViewerCounters`] and updates it with relaxed atomics; the
//! sampler reads every attached one once a second.

use std::sync::atomic::{AtomicU64, Ordering};

/// A viewer's own counts (shared as `Arc<ViewerCounters>`).
#[derive(Debug, Default)]
pub struct ViewerCounters {
    clients: AtomicU64,
    dropped_samples: AtomicU64,
}

impl ViewerCounters {
    /// A client connected.
    pub fn client_connected(&self) {
        self.clients.fetch_add(1, Ordering::Relaxed);
    }

    /// A client went away.
    pub fn client_disconnected(&self) {
        // Saturating: a stray extra call cannot wrap the gauge around.
        let _ = self
            .clients
            .fetch_update(Ordering::Relaxed, Ordering::Relaxed, |n| n.checked_sub(1));
    }

    /// `n` samples were dropped for a slow client.
    pub fn dropped(&self, n: u64) {
        self.dropped_samples.fetch_add(n, Ordering::Relaxed);
    }

    /// Its counts now.
    pub fn reading(&self) -> ViewerReading {
        ViewerReading {
            clients: self.clients.load(Ordering::Relaxed),
            dropped_samples: self.dropped_samples.load(Ordering::Relaxed),
        }
    }
}

/// A viewer's counts at one instant.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ViewerReading {
    /// Clients connected.
    pub clients: u64,
    /// Samples dropped so far.
    pub dropped_samples: u64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clients_come_and_go_and_drops_add_up() {
        let v = ViewerCounters::default();
        v.client_connected();
        v.client_connected();
        v.client_disconnected();
        v.dropped(5);
        v.dropped(2);
        assert_eq!(
            v.reading(),
            ViewerReading {
                clients: 1,
                dropped_samples: 7
            }
        );
        v.client_disconnected();
        v.client_disconnected();
        assert_eq!(v.reading().clients, 0, "never below zero");
    }
}
