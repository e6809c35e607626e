//! The daemon on a bound listener: access log, TLS, the domain daemon, the services of
//! [`crate::router`] behind the auth layer, and the graceful shutdown (every run stopped
//! safely and recorded, then a grace period for calls that never end).

use std::future::Future;
use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

use tokio::net::TcpListener;
use tonic::transport::server::TcpIncoming;
use tonic_health::ServingStatus;

use crate::auth::{AuthLayer, Authenticator};
use crate::config::DaemonConfig;
use crate::daemon::Daemon;
use crate::{foxglove, metrics, router};

/// How long open calls may go on after every run has stopped at shutdown.
pub const SHUTDOWN_GRACE: Duration = Duration::from_secs(2);

/// Why the daemon could not serve.
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    /// A `[tls]` file could not be read.
    #[error("cannot read the [tls] files")]
    TlsFiles(#[source] std::io::Error),
    /// The `[tls]` files were read but do not make a TLS configuration.
    #[error("cannot set up TLS from [tls]")]
    Tls(#[source] tonic::transport::Error),
    /// The listener has no local address.
    #[error("cannot read the listening address")]
    LocalAddr(#[source] std::io::Error),
    /// The reflection service could not be built from the descriptor sets.
    #[error("cannot build the reflection service")]
    Reflection(#[source] tonic_reflection::server::Error),
    /// The gRPC server stopped with an error.
    #[error("gRPC server failed")]
    Server(#[source] tonic::transport::Error),
    /// `[metrics]` is enabled and its endpoint could not start.
    #[error("cannot serve [metrics]")]
    Metrics(#[source] metrics::MetricsError),
    /// `[foxglove]` is enabled and its server could not start.
    #[error("cannot serve [foxglove]")]
    Foxglove(#[source] foxglove::FoxgloveError),
}

/// Where a serving daemon listens: gRPC, and the side listeners that are enabled.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Listening {
    /// The gRPC API, health and reflection.
    pub grpc: SocketAddr,
    /// `[metrics]`: the Prometheus endpoint.
    pub metrics: Option<SocketAddr>,
    /// `[foxglove]`: the Foxglove WebSocket server.
    pub foxglove: Option<SocketAddr>,
}

/// Serves `config` on `listener` until `shutdown` resolves, then stops every run safely,
/// closes the recordings, and returns once the open calls end (or [`SHUTDOWN_GRACE`]
/// after every run stopped, whichever is first).
pub async fn serve(
    config: DaemonConfig,
    listener: TcpListener,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> Result<(), ServeError> {
    serve_with_ready(config, listener, shutdown, |_| {}).await
}

/// As [`serve`], calling `ready` with the bound addresses once TLS is set up, the side
/// listeners serve and every service is SERVING, just before the first call is accepted
/// (ckcmd prints its readiness lines there).
pub async fn serve_with_ready(
    config: DaemonConfig,
    listener: TcpListener,
    shutdown: impl Future<Output = ()> + Send + 'static,
    ready: impl FnOnce(&Listening),
) -> Result<(), ServeError> {
    let local = listener.local_addr().map_err(ServeError::LocalAddr)?;
    let auth = Authenticator::new(config.tokens());
    log_access(&config, &auth, local);
    let tls = config
        .tls
        .server_tls_config()
        .map_err(ServeError::TlsFiles)?;
    let tls_on = tls.is_some();
    let mut builder = tonic::transport::Server::builder();
    if let Some(tls) = tls {
        builder = builder.tls_config(tls).map_err(ServeError::Tls)?;
    }
    let max_message = config.server.max_message_bytes;
    let rigs: Vec<String> = config.rigs.keys().cloned().collect();
    let data_dir = config.server.data_dir.clone();
    let (metrics_config, foxglove_config) = (config.metrics.clone(), config.foxglove.clone());
    let daemon = Daemon::new(config);
    // Held until serve returns: dropping them stops them.
    let metrics = metrics::start(&metrics_config, Arc::clone(&daemon))
        .await
        .map_err(ServeError::Metrics)?;
    let foxglove = foxglove::start(&foxglove_config, Arc::clone(&daemon))
        .await
        .map_err(ServeError::Foxglove)?;
    // The live view's clients and drops in the Prometheus series (viewer="foxglove").
    if let (Some(metrics), Some(foxglove)) = (&metrics, &foxglove) {
        metrics.attach_viewer("foxglove", foxglove.viewer_counters());
    }
    let listening = Listening {
        grpc: local,
        metrics: metrics.as_ref().map(metrics::MetricsServer::addr),
        foxglove: foxglove.as_ref().map(foxglove::FoxgloveServer::addr),
    };
    let (health, routes) = router::routes(router::Api::new(Arc::clone(&daemon)), max_message)
        .await
        .map_err(ServeError::Reflection)?;

    let (drained_tx, drained_rx) = tokio::sync::oneshot::channel::<()>();
    let shutdown = async move {
        shutdown.await;
        health
            .set_service_status("", ServingStatus::NotServing)
            .await;
        health
            .set_service_status(router::RUN_SERVICE, ServingStatus::NotServing)
            .await;
        let unrecorded = daemon.shutdown().await;
        if unrecorded.is_empty() {
            tracing::info!("every run stopped and recorded");
        } else {
            tracing::error!(runs = ?unrecorded, "every run stopped; the recordings of these runs are incomplete");
        }
        let _ = drained_tx.send(());
    };
    // Graceful shutdown waits for open calls; endless ones (a health Watch, a client
    // that never reads) must not hold the daemon up once every run is safe and recorded.
    let deadline = async move {
        if drained_rx.await.is_ok() {
            tokio::time::sleep(SHUTDOWN_GRACE).await;
            tracing::warn!(
                grace_s = SHUTDOWN_GRACE.as_secs_f64(),
                "closing the calls still open"
            );
        } else {
            std::future::pending::<()>().await;
        }
    };

    tracing::info!(
        %local,
        metrics = ?listening.metrics,
        foxglove = ?listening.foxglove,
        ?rigs,
        data_dir = %data_dir.display(),
        tls = if tls_on { "on" } else { "off" },
        "ckcmd serving"
    );
    ready(&listening);
    // Outermost, so that calls the auth layer refuses are counted too.
    let rpc_layer = metrics.as_ref().map_or_else(
        metrics::RpcLayer::default,
        metrics::MetricsServer::rpc_layer,
    );
    let server = builder
        .layer(rpc_layer)
        .layer(AuthLayer::new(auth))
        .add_routes(routes)
        // TCP_NODELAY on every accepted connection: tonic sets it only on listeners it
        // binds itself, and without it each unary reply waited on the client's delayed
        // ACK (about 40 ms a call: GetRun took 44 ms over loopback, 0.4 µs in-process).
        .serve_with_incoming_shutdown(
            TcpIncoming::from(listener).with_nodelay(Some(true)),
            shutdown,
        );
    tokio::select! {
        served = server => served.map_err(ServeError::Server)?,
        () = deadline => {}
    }
    drop((metrics, foxglove));
    tracing::info!("ckcmd stopped");
    Ok(())
}

/// Logs how the daemon is reachable: TLS, client certificates, tokens, and a warning
/// when anyone who reaches the port may command the rig.
fn log_access(config: &DaemonConfig, auth: &Authenticator, local: SocketAddr) {
    let tls = config.tls.enabled();
    let client_certs = format!("{:?}", config.tls.client_certs()).to_lowercase();
    let tokens = config.auth.tokens.len();
    tracing::info!(
        tls = if tls { "on" } else { "off" },
        client_certs,
        tokens,
        auth = if auth.is_enabled() { "on" } else { "off" },
        "access"
    );
    let remote = !local.ip().is_loopback();
    if config.serves_remote_unauthenticated() {
        tracing::warn!(
            listen = %config.server.listen,
            "server.allow_unauthenticated_remote is set and no auth.tokens are configured: \
             anyone who can reach the port can command the rig"
        );
    } else if remote && !tls {
        tracing::warn!(
            listen = %config.server.listen,
            "serving a non-loopback address without [tls]: bearer tokens cross the network in clear text"
        );
    }
}
