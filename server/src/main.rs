//! `ckcmd`: the ckcm controller daemon. Loads and validates the configuration (exit 64
//! on any error, before binding), then serves the `ckcm.v1` API, gRPC health and
//! reflection (behind bearer-token roles and optional TLS: `ckcm_server::auth`) until
//! SIGTERM or SIGINT, when it stops every run safely, closes the recordings, reports
//! NOT_SERVING and exits 0.

use std::io::IsTerminal as _;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context as _;
use ckcm_server::config::{DaemonConfig, LogFormat, Overrides};
use clap::Parser;
use tokio::net::TcpListener;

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
    /// Address of the Prometheus /metrics endpoint (default 127.0.0.1:9464; port 0 picks
    /// a free one); same as metrics.listen.
    #[arg(long)]
    metrics_listen: Option<String>,
    /// Address of the Foxglove WebSocket live view (default 127.0.0.1:8765; port 0 picks
    /// a free one); same as foxglove.listen.
    #[arg(long)]
    foxglove_listen: Option<String>,
}

/// Exit status for a configuration error (EX_CONFIG-style "usage" code of sysexits).
const EXIT_CONFIG: u8 = 64;

fn main() -> ExitCode {
    ckcm_server::memory::use_one_arena();
    let args = Args::parse();
    let overrides = Overrides {
        listen: args.listen.clone(),
        data_dir: args.data_dir.clone(),
        log_format: args.log_format.clone(),
        allow_unauthenticated_remote: args.allow_unauthenticated_remote,
        metrics_listen: args.metrics_listen.clone(),
        foxglove_listen: args.foxglove_listen.clone(),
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
    // A check creates nothing: the data dir is made only by a daemon that will serve.
    if args.check_config {
        println!(
            "{}",
            serde_json::to_string_pretty(&config).unwrap_or_default()
        );
        return ExitCode::SUCCESS;
    }
    if let Err(e) = std::fs::create_dir_all(&config.server.data_dir) {
        eprintln!(
            "ckcmd: invalid configuration (1 error):\n  server.data_dir: cannot create {}: {e}",
            config.server.data_dir.display()
        );
        return ExitCode::from(EXIT_CONFIG);
    }
    init_tracing(config.server.log_format);
    // Before the runtime's threads exist, so that their stacks are locked too.
    lock_memory_if_asked(config.server.lock_memory);
    // Held until main returns.
    let _wakeup_latency = hold_wakeup_latency_if_asked(config.server.cpu_wakeup_latency_us);
    tracing::info!(
        realtime_priority = config.server.realtime_priority,
        cpu_affinity = ?config.server.cpu_affinity,
        memory_locked = ckcm_server::memory::is_locked(),
        "real-time settings (what each REALTIME run got: GetRun realtime_elevated, realtime_cpus)"
    );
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
    let served = runtime.block_on(bind_and_serve(config, args.exit_on_stdin_eof));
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

/// `server.cpu_wakeup_latency_us`: the PM QoS request, or a warning and none.
fn hold_wakeup_latency_if_asked(asked: Option<u32>) -> Option<std::fs::File> {
    let us = asked?;
    match ckcm_server::cpu_latency::hold(us) {
        Ok(file) => {
            tracing::info!(us, "CPU wake-up latency held (/dev/cpu_dma_latency)");
            Some(file)
        }
        Err(e) => {
            tracing::warn!(us, error = %e, "server.cpu_wakeup_latency_us: cannot hold /dev/cpu_dma_latency; idle CPUs may take ~100 µs to wake");
            None
        }
    }
}

/// `server.lock_memory`: locks every page, or warns once and goes on unlocked.
fn lock_memory_if_asked(asked: bool) {
    if !asked {
        return;
    }
    match ckcm_server::memory::lock_all() {
        Ok(()) => tracing::info!("memory locked (mlockall MCL_CURRENT | MCL_FUTURE)"),
        Err(e) => tracing::warn!(
            error = %e,
            "server.lock_memory: cannot lock the daemon's memory; pages may be paged out under a run"
        ),
    }
}

fn init_tracing(format: LogFormat) {
    let filter =
        tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info".into());
    let builder = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        // Colour codes only for a person at a terminal, never into a file or a journal.
        .with_ansi(std::io::stderr().is_terminal());
    match format {
        LogFormat::Text => builder.init(),
        LogFormat::Json => builder.json().init(),
    }
}

/// Watches SIGTERM and SIGINT from now on (registered before the readiness line, so a
/// signal sent right after it is not met by the default action) and resolves with the
/// first of them, or the end of standard input.
fn shutdown_signal(
    exit_on_stdin_eof: bool,
) -> anyhow::Result<impl Future<Output = &'static str> + Send + 'static> {
    use tokio::signal::unix::{SignalKind, signal};
    let mut term = signal(SignalKind::terminate()).context("cannot watch SIGTERM")?;
    let mut int = signal(SignalKind::interrupt()).context("cannot watch SIGINT")?;
    Ok(async move {
        let stdin_closed = async {
            if exit_on_stdin_eof {
                stdin_eof().await
            } else {
                std::future::pending().await
            }
        };
        tokio::select! {
            _ = term.recv() => "SIGTERM",
            _ = int.recv() => "SIGINT",
            () = stdin_closed => "end of standard input",
        }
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

/// Binds the configured address and serves until a signal (or end of standard input).
async fn bind_and_serve(config: DaemonConfig, exit_on_stdin_eof: bool) -> anyhow::Result<()> {
    let listener = TcpListener::bind(config.server.listen)
        .await
        .with_context(|| format!("cannot listen on {}", config.server.listen))?;
    let signals = shutdown_signal(exit_on_stdin_eof);
    let shutdown = async move {
        match signals {
            Ok(signal) => {
                let signal = signal.await;
                tracing::info!(signal, "shutting down: stopping runs, closing recordings")
            }
            Err(e) => tracing::error!(error = %e, "signal handling failed; shutting down"),
        }
    };
    // The readiness lines tests and scripts read to learn the ports (port 0 picks one):
    // the side listeners first, then the gRPC line, which says that everything serves.
    let ready = |at: &ckcm_server::Listening| {
        if let Some(metrics) = at.metrics {
            println!("{}{metrics}", ckcm_server::METRICS_PREFIX);
        }
        if let Some(foxglove) = at.foxglove {
            println!("{}{foxglove}", ckcm_server::FOXGLOVE_PREFIX);
        }
        println!("{}{}", ckcm_server::READINESS_PREFIX, at.grpc);
    };
    ckcm_server::serve_with_ready(config, listener, shutdown, ready).await?;
    Ok(())
}
