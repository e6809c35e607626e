//! `ckcmd`: the ckcm controller daemon. Loads and validates the configuration (exit 64
//! on any error, before binding), then serves the `ckcm.v1` API, gRPC health and
//! reflection (behind bearer-token roles and optional TLS: `ckcm_server::auth`) until
//! SIGTERM or SIGINT, when it stops every run safely, closes the recordings, reports
//! NOT_SERVING and exits 0.

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;

use anyhow::Context as _;
use ckcm_proto::v1 as pb;
use ckcm_server::api::Api;
use ckcm_server::auth::{AuthLayer, Authenticator};
use ckcm_server::config::{DaemonConfig, LogFormat, Overrides};
use ckcm_server::daemon::Daemon;
use clap::Parser;
use tokio::net::TcpListener;
use tokio_stream::wrappers::TcpListenerStream;

/// The ckcm controller daemon.
#[derive(Parser, Debug)]
#[command(version, about)]
struct Args {
    /// TOML configuration file (layered over the compiled-in defaults).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Address to listen on (default 127.0.0.1:50051; port 0 picks a free one).
    #[arg(long)]
    listen: Option<String>,
    /// Directory for recordings.
    #[arg(long)]
    data_dir: Option<PathBuf>,
    /// Log format: text or json.
    #[arg(long)]
    log_format: Option<String>,
    /// Validate the configuration, print it, and exit.
    #[arg(long)]
    check_config: bool,
    /// Shut down (as on SIGTERM) when standard input reaches end of file: a parent that
    /// starts ckcmd for itself keeps the pipe open, and the daemon cannot outlive it.
    #[arg(long)]
    exit_on_stdin_eof: bool,
    /// Serve a non-loopback --listen address without [auth] tokens (anyone who can reach
    /// the port can command the rig); same as server.allow_unauthenticated_remote = true.
    #[arg(long)]
    allow_unauthenticated_remote: bool,
}

/// How long open calls may go on after every run has stopped at shutdown.
const SHUTDOWN_GRACE: std::time::Duration = std::time::Duration::from_secs(2);

/// Exit status for a configuration error (EX_CONFIG-style "usage" code of sysexits).
const EXIT_CONFIG: u8 = 64;

fn main() -> ExitCode {
    let args = Args::parse();
    let overrides = Overrides {
        listen: args.listen.clone(),
        data_dir: args.data_dir.clone(),
        log_format: args.log_format.clone(),
        allow_unauthenticated_remote: args.allow_unauthenticated_remote,
    };
    let config = match DaemonConfig::load(args.config.as_deref(), std::env::vars(), &overrides) {
        Ok(config) => config,
        Err(errors) => {
            eprintln!(
                "ckcmd: invalid configuration ({} error{}):",
                errors.len(),
                if errors.len() == 1 { "" } else { "s" }
            );
            for e in errors {
                eprintln!("  {e}");
            }
            return ExitCode::from(EXIT_CONFIG);
        }
    };
    if let Err(e) = std::fs::create_dir_all(&config.server.data_dir) {
        eprintln!(
            "ckcmd: invalid configuration (1 error):\n  server.data_dir: cannot create {}: {e}",
            config.server.data_dir.display()
        );
        return ExitCode::from(EXIT_CONFIG);
    }
    if args.check_config {
        println!(
            "{}",
            serde_json::to_string_pretty(&config).unwrap_or_default()
        );
        return ExitCode::SUCCESS;
    }
    init_tracing(config.server.log_format);
    let runtime = match tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .thread_name("ckcm-io")
        .build()
    {
        Ok(rt) => rt,
        Err(e) => {
            eprintln!("ckcmd: cannot start the runtime: {e}");
            return ExitCode::FAILURE;
        }
    };
    let served = runtime.block_on(serve(config, args.exit_on_stdin_eof));
    // A blocking read of stdin may still be parked in the pool; it holds nothing.
    runtime.shutdown_timeout(std::time::Duration::from_millis(100));
    match served {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!(error = format!("{e:#}"), "ckcmd failed");
            eprintln!("ckcmd: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn init_tracing(format: LogFormat) {
    let filter =
        tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info".into());
    let builder = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr);
    match format {
        LogFormat::Text => builder.init(),
        LogFormat::Json => builder.json().init(),
    }
}

async fn shutdown_signal(exit_on_stdin_eof: bool) -> anyhow::Result<&'static str> {
    use tokio::signal::unix::{SignalKind, signal};
    let mut term = signal(SignalKind::terminate()).context("cannot watch SIGTERM")?;
    let mut int = signal(SignalKind::interrupt()).context("cannot watch SIGINT")?;
    let stdin_closed = async {
        if exit_on_stdin_eof {
            stdin_eof().await
        } else {
            std::future::pending().await
        }
    };
    Ok(tokio::select! {
        _ = term.recv() => "SIGTERM",
        _ = int.recv() => "SIGINT",
        () = stdin_closed => "end of standard input",
    })
}

/// Resolves when standard input reaches end of file (or fails).
async fn stdin_eof() {
    use tokio::io::AsyncReadExt as _;
    let mut stdin = tokio::io::stdin();
    let mut buf = [0u8; 256];
    while let Ok(n) = stdin.read(&mut buf).await {
        if n == 0 {
            break;
        }
    }
}

/// Logs how the daemon is reachable: TLS, client certificates, tokens, and a warning
/// when anyone who reaches the port may command the rig.
fn log_access(config: &DaemonConfig, auth: &Authenticator) {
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
    let remote = !config.server.listen.ip().is_loopback();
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

async fn serve(config: DaemonConfig, exit_on_stdin_eof: bool) -> anyhow::Result<()> {
    let auth = Authenticator::new(config.tokens());
    log_access(&config, &auth);
    let tls = config
        .tls
        .server_tls_config()
        .context("cannot read the [tls] files")?;
    let tls_on = tls.is_some();
    let mut builder = tonic::transport::Server::builder();
    if let Some(tls) = tls {
        builder = builder
            .tls_config(tls)
            .context("cannot set up TLS from [tls]")?;
    }
    let max_message = config.server.max_message_bytes;
    let listener = TcpListener::bind(config.server.listen)
        .await
        .with_context(|| format!("cannot listen on {}", config.server.listen))?;
    let local = listener.local_addr()?;
    let rigs: Vec<String> = config.rigs.keys().cloned().collect();
    let data_dir = config.server.data_dir.clone();
    let daemon = Daemon::new(config);
    let api = Api::new(Arc::clone(&daemon));

    let (health, health_service) = tonic_health::server::health_reporter();
    let health_service = health_service.max_decoding_message_size(max_message);
    health
        .set_serving::<pb::rig_service_server::RigServiceServer<Api>>()
        .await;
    health
        .set_serving::<pb::controller_service_server::ControllerServiceServer<Api>>()
        .await;
    health
        .set_serving::<pb::run_service_server::RunServiceServer<Api>>()
        .await;
    health
        .set_serving::<pb::telemetry_service_server::TelemetryServiceServer<Api>>()
        .await;
    health
        .set_serving::<pb::recording_service_server::RecordingServiceServer<Api>>()
        .await;
    health
        .set_serving::<pb::safety_service_server::SafetyServiceServer<Api>>()
        .await;
    health
        .set_service_status("", tonic_health::ServingStatus::Serving)
        .await;
    let reflection = tonic_reflection::server::Builder::configure()
        .register_encoded_file_descriptor_set(ckcm_proto::FILE_DESCRIPTOR_SET)
        .register_encoded_file_descriptor_set(tonic_health::pb::FILE_DESCRIPTOR_SET)
        .build_v1()
        .context("cannot build the reflection service")?
        .max_decoding_message_size(max_message);

    let shutdown_daemon = Arc::clone(&daemon);
    let shutdown_health = health.clone();
    let (drained_tx, drained_rx) = tokio::sync::oneshot::channel::<()>();
    let shutdown = async move {
        match shutdown_signal(exit_on_stdin_eof).await {
            Ok(signal) => {
                tracing::info!(signal, "shutting down: stopping runs, closing recordings")
            }
            Err(e) => tracing::error!(error = %e, "signal handling failed; shutting down"),
        }
        shutdown_health
            .set_service_status("", tonic_health::ServingStatus::NotServing)
            .await;
        shutdown_health
            .set_not_serving::<pb::run_service_server::RunServiceServer<Api>>()
            .await;
        shutdown_daemon.shutdown().await;
        tracing::info!("every run stopped and recorded");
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
        ?rigs,
        data_dir = %data_dir.display(),
        tls = if tls_on { "on" } else { "off" },
        "ckcmd serving"
    );
    // The readiness line tests and scripts read to learn the port (port 0 picks one).
    println!("ckcmd listening on {local}");
    let server = builder
        .layer(AuthLayer::new(auth))
        .add_service(health_service)
        .add_service(reflection)
        .add_service(
            pb::rig_service_server::RigServiceServer::new(api.clone())
                .max_decoding_message_size(max_message),
        )
        .add_service(
            pb::controller_service_server::ControllerServiceServer::new(api.clone())
                .max_decoding_message_size(max_message),
        )
        .add_service(
            pb::run_service_server::RunServiceServer::new(api.clone())
                .max_decoding_message_size(max_message),
        )
        .add_service(
            pb::telemetry_service_server::TelemetryServiceServer::new(api.clone())
                .max_decoding_message_size(max_message),
        )
        .add_service(
            pb::recording_service_server::RecordingServiceServer::new(api.clone())
                .max_decoding_message_size(max_message),
        )
        .add_service(
            pb::safety_service_server::SafetyServiceServer::new(api)
                .max_decoding_message_size(max_message),
        )
        .serve_with_incoming_shutdown(TcpListenerStream::new(listener), shutdown);
    tokio::select! {
        served = server => served.context("gRPC server failed")?,
        () = deadline => {}
    }
    tracing::info!("ckcmd stopped");
    Ok(())
}
