//! The sampler: a tokio task that observes the daemon once a second
//! ([`Daemon::observe`]: the registry's lock, which run threads never take, and each
//! going run's lock-free side counters) and the attached viewers' counters, and stores
//! the result for scrapes to encode. Scrapes never observe the daemon themselves, so
//! however often Prometheus scrapes, the daemon is read once a second.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use super::series::{DaemonSeries, Exposed};
use super::viewers::ViewerCounters;
use crate::daemon::Daemon;

/// How often the daemon is observed.
pub const SAMPLE_EVERY: Duration = Duration::from_secs(1);

/// The viewers attached so far, by name.
pub type Viewers = Arc<Mutex<Vec<(&'static str, Arc<ViewerCounters>)>>>;

/// What the sampler reads and where it stores.
pub struct Sampler {
    daemon: Arc<Daemon>,
    series: Arc<DaemonSeries>,
    viewers: Viewers,
    samples: u64,
}

impl Sampler {
    /// A sampler of `daemon` and `viewers` into `series`.
    pub fn new(daemon: Arc<Daemon>, series: Arc<DaemonSeries>, viewers: Viewers) -> Self {
        Sampler {
            daemon,
            series,
            viewers,
            samples: 0,
        }
    }

    /// Observes once and stores it.
    pub fn sample(&mut self) {
        let observation = self.daemon.observe();
        let viewers = crate::sync::lock(&self.viewers)
            .iter()
            .map(|(name, counters)| (*name, counters.reading()))
            .collect();
        self.samples += 1;
        self.series.store(Exposed {
            observation,
            viewers,
            samples: self.samples,
        });
    }

    /// Samples every [`SAMPLE_EVERY`] until dropped (its task aborted). A late tick is
    /// taken late, never twice in a row.
    pub async fn run(mut self) {
        let mut every = tokio::time::interval(SAMPLE_EVERY);
        every.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        loop {
            every.tick().await;
            self.sample();
        }
    }
}
