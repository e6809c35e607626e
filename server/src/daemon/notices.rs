//! Run notices: what the daemon tells watchers beside the gRPC API (the Foxglove live
//! view) the moment it happens: a run started, with the manifest its recording opens
//! with; a run took a controller update, as its recording logs it. A run's samples, halt
//! and end come from its hub and its end watch ([`super::Daemon::telemetry`]).
//!
//! One bounded `tokio::sync::broadcast` channel, sent to from the request handlers (never
//! from a run thread) without waiting: a watcher that falls more than
//! [`NOTICE_CAPACITY`] notices behind is told how many it missed and looks the rigs up
//! again ([`super::Daemon::list_rigs`]).

use std::sync::Arc;

use tokio::sync::broadcast;

use crate::recorder::{Manifest, UpdateEvent};

/// Notices a watcher may fall behind by before it loses the oldest.
pub const NOTICE_CAPACITY: usize = 256;

/// Something that happened to a run.
#[derive(Clone, Debug)]
pub enum RunNotice {
    /// A run started (its threads are going and its recording holds the manifest).
    Started {
        /// The run.
        run_id: String,
        /// Its rig.
        rig_id: String,
        /// What it was started with: the recording's first event.
        manifest: Arc<Manifest>,
    },
    /// A going run took a controller update at `update.tick`.
    Updated {
        /// The run.
        run_id: String,
        /// Its rig.
        rig_id: String,
        /// The update, as the recording's `update` event holds it.
        update: Arc<UpdateEvent>,
    },
}

impl RunNotice {
    /// The rig the notice is about.
    pub fn rig_id(&self) -> &str {
        match self {
            RunNotice::Started { rig_id, .. } | RunNotice::Updated { rig_id, .. } => rig_id,
        }
    }

    /// The run the notice is about.
    pub fn run_id(&self) -> &str {
        match self {
            RunNotice::Started { run_id, .. } | RunNotice::Updated { run_id, .. } => run_id,
        }
    }
}

/// The sending side, one per daemon.
pub(super) struct Notices {
    tx: broadcast::Sender<RunNotice>,
}

impl Notices {
    pub(super) fn new() -> Self {
        Notices {
            tx: broadcast::channel(NOTICE_CAPACITY).0,
        }
    }

    /// Tells every watcher; nobody watching is fine.
    pub(super) fn send(&self, notice: RunNotice) {
        let _ = self.tx.send(notice);
    }

    pub(super) fn subscribe(&self) -> broadcast::Receiver<RunNotice> {
        self.tx.subscribe()
    }
}
