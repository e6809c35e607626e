//! The Foxglove live view: ckcmd serves the Foxglove WebSocket protocol (the `foxglove`
//! SDK's server) on `[foxglove] listen`, read-only, with per-rig channels of live
//! samples, run events, a scene of the CKCM and, for remote rigs, link statistics
//! (docs/foxglove.md).
//!
//! - `channels`: topics, schemas, the channels of one rig;
//! - `decimation`: how often a sample and a scene;
//! - `scene`: the CKCM as `foxglove.SceneUpdate` from a sample;
//! - `events`, `link`: the JSON messages;
//! - `feed`: one rig's hub reader;
//! - `server`: the SDK server and the feeds; `stats`: the counters.
//!
//! It reads the daemon like any subscriber (run notices, the hub, the run status) and
//! never takes a lock the loop takes. Memory per client is the SDK's queue of
//! `client_queue_messages` messages (it drops the oldest when full).

mod channels;
mod decimation;
mod events;
mod feed;
mod front;
mod link;
mod scene;
mod server;
mod stats;

use std::net::SocketAddr;
use std::sync::Arc;

use crate::config::FoxgloveConfig;
use crate::daemon::Daemon;

pub use channels::{LINK_JSON_SCHEMA, LINK_SCHEMA, leaf, rig_topic, view_topic};
pub use decimation::{Cadence, SCENE_RATE_HZ};
pub use scene::{CkcmGeometry, CkcmPose, FRAME_ID, MAX_PATH_POINTS, SceneBuilder, desired_path};
pub use server::{FoxgloveServer, ViewOptions};
pub use stats::{FoxgloveCounters, FoxgloveStats};

/// Why the live view could not start.
#[derive(Debug, thiserror::Error)]
pub enum FoxgloveError {
    /// A non-loopback address without `allow_remote` (the configuration refuses it
    /// first; the server checks again, so that no caller can bypass it).
    #[error(
        "foxglove.listen: {0} is not a loopback address and foxglove.allow_remote is false (the Foxglove protocol has no authentication)"
    )]
    RemoteRefused(SocketAddr),
    /// `[foxglove] rig` names no configured rig.
    #[error("foxglove.rig: `{0}` is not a configured rig")]
    UnknownRig(String),
    /// The daemon has no rigs.
    #[error("the live view needs at least one rig")]
    NoRigs,
    /// A channel could not be created.
    #[error("cannot create a Foxglove channel")]
    Channel(#[source] foxglove::FoxgloveError),
    /// The address could not be bound.
    #[error("cannot listen on foxglove.listen {addr}")]
    Bind {
        /// `foxglove.listen`.
        addr: SocketAddr,
        /// Why (the SDK's bind error, with the OS error as its source).
        #[source]
        source: foxglove::FoxgloveError,
    },
    /// The public listener in front of the SDK could not be bound.
    #[error("cannot listen on foxglove.listen {addr}")]
    Listen {
        /// `foxglove.listen`.
        addr: SocketAddr,
        /// Why.
        #[source]
        source: std::io::Error,
    },
}

/// The options `config` asks for, refused when its address is not loopback unless
/// `allow_remote`.
pub fn view_options(config: &FoxgloveConfig) -> Result<ViewOptions, FoxgloveError> {
    if !config.listen.ip().is_loopback() && !config.allow_remote {
        return Err(FoxgloveError::RemoteRefused(config.listen));
    }
    Ok(ViewOptions {
        listen: config.listen,
        sample_rate_hz: config.sample_rate_hz,
        rig: config.rig.clone(),
        client_queue_messages: config.client_queue_messages,
    })
}

/// Binds `[foxglove] listen` and serves `daemon`'s runs there; `None` when disabled.
pub async fn start(
    config: &FoxgloveConfig,
    daemon: Arc<Daemon>,
) -> Result<Option<FoxgloveServer>, FoxgloveError> {
    if !config.enabled {
        return Ok(None);
    }
    let options = view_options(config)?;
    FoxgloveServer::start(&options, daemon).await.map(Some)
}

#[cfg(test)]
mod tests;
