//! Starting a daemon: a [`Setup`] (configuration text, environment, scratch directory),
//! then either in-process through `serve()` ([`Daemon`]) or as the `ckcmd` binary
//! ([`Ckcmd`]). Both are ready once health says SERVING and are stopped when dropped.

use std::ffi::OsStr;
use std::io::{BufRead, BufReader};
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStderr, Command, ExitStatus, Stdio};

use ckcm_server::config::{DaemonConfig, Overrides};
use ckcm_server::{Listening, ServeError};
use tonic::transport::Channel;

use crate::connect::Connector;
use crate::scratch::ScratchDir;

/// ckcmd's readiness lines, as the binary prints them (defined once, in the server).
pub use ckcm_server::{FOXGLOVE_PREFIX, METRICS_PREFIX, READINESS_PREFIX};

/// The side listeners' addresses a setup leaves to the kernel (port 0), so that daemons
/// of tests running at once never contend for the default ports: each unless the test
/// set the variable or wrote the section itself.
const SIDE_LISTENERS: [(&str, &str); 2] = [
    ("CKCM__METRICS__LISTEN", "[metrics]"),
    ("CKCM__FOXGLOVE__LISTEN", "[foxglove]"),
];

/// What a daemon is started with: TOML layered over the defaults, environment variables
/// (for `token_env`, `CKCM__…`), and how readiness is checked.
#[derive(Debug)]
pub struct Setup {
    scratch: ScratchDir,
    toml: String,
    env: Vec<(String, String)>,
    connector: Connector,
}

impl Setup {
    /// The defaults (one simulated rig, `sim0`), in a fresh scratch directory.
    pub fn new(name: &str) -> Self {
        Setup {
            scratch: ScratchDir::new(name),
            toml: String::new(),
            env: Vec::new(),
            connector: Connector::default(),
        }
    }

    /// Adds `text` to the configuration file.
    pub fn toml(mut self, text: &str) -> Self {
        self.toml.push_str(text);
        self.toml.push('\n');
        self
    }

    /// Sets an environment variable the configuration sees.
    pub fn env(mut self, name: &str, value: &str) -> Self {
        self.env.push((name.into(), value.into()));
        self
    }

    /// Checks readiness through `connector` (TLS daemons).
    pub fn connector(mut self, connector: Connector) -> Self {
        self.connector = connector;
        self
    }

    /// The scratch directory (configuration file, data directory).
    pub fn dir(&self) -> &Path {
        self.scratch.path()
    }

    /// Where recordings go.
    pub fn data_dir(&self) -> PathBuf {
        self.scratch.join("data")
    }

    fn config_file(&self) -> PathBuf {
        self.scratch.write("ckcmd.toml", &self.toml)
    }

    /// The environment the daemon sees: the test's, and port 0 for each side listener
    /// the test left alone.
    fn environment(&self) -> Vec<(String, String)> {
        let mut env = self.env.clone();
        for (variable, section) in SIDE_LISTENERS {
            if !self.toml.contains(section) && !env.iter().any(|(k, _)| k == variable) {
                env.push((variable.into(), "127.0.0.1:0".into()));
            }
        }
        env
    }

    /// `ckcmd` (at `binary`) with this configuration file, data directory and
    /// environment (side listeners on port 0 unless set), `RUST_LOG=warn` and standard
    /// input closed; no `--listen`.
    pub fn command(&self, binary: impl AsRef<OsStr>) -> Command {
        let mut command = Command::new(binary);
        command
            .arg("--config")
            .arg(self.config_file())
            .arg("--data-dir")
            .arg(self.data_dir())
            .envs(self.environment())
            .env("RUST_LOG", "warn")
            .stdin(Stdio::null());
        command
    }

    /// The daemon in-process on 127.0.0.1:0, once it says SERVING.
    pub async fn start(self) -> Daemon {
        let daemon = self.launch();
        daemon.connector.wait_serving(daemon.addr).await;
        daemon
    }

    /// [`Setup::start`] for a test that is not async.
    pub fn start_blocking(self) -> Daemon {
        let daemon = self.launch();
        tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .expect("a runtime for the readiness check")
            .block_on(daemon.connector.wait_serving(daemon.addr));
        daemon
    }

    /// The binary on 127.0.0.1:0, once it says SERVING.
    pub async fn start_binary(self, binary: impl AsRef<OsStr>) -> Ckcmd {
        let connector = self.connector.clone();
        let mut command = self.command(binary);
        command.args(["--listen", "127.0.0.1:0"]);
        let ckcmd = tokio::task::spawn_blocking(move || Ckcmd::spawn(command, self))
            .await
            .expect("the launcher does not panic");
        connector.wait_serving(ckcmd.addr()).await;
        ckcmd
    }

    /// Binds, loads the configuration as ckcmd would (with `--listen` the bound address
    /// and `--data-dir`), and serves on a thread of its own with its own runtime, so the
    /// daemon outlives any test runtime and stops cleanly when dropped.
    fn launch(self) -> Daemon {
        let listener = std::net::TcpListener::bind("127.0.0.1:0").expect("bind 127.0.0.1:0");
        listener
            .set_nonblocking(true)
            .expect("non-blocking listener");
        let addr = listener.local_addr().expect("bound address");
        let overrides = Overrides {
            listen: Some(addr.to_string()),
            data_dir: Some(self.data_dir()),
            ..Overrides::default()
        };
        let config = DaemonConfig::load(Some(&self.config_file()), self.environment(), &overrides)
            .unwrap_or_else(|errors| panic!("invalid configuration: {errors:#?}"));
        std::fs::create_dir_all(&config.server.data_dir).expect("data directory");
        let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
        let (listening_tx, listening_rx) = std::sync::mpsc::sync_channel::<Listening>(1);
        let thread = std::thread::Builder::new()
            .name("ckcmd-in-process".into())
            .spawn(move || {
                let runtime = tokio::runtime::Builder::new_multi_thread()
                    .worker_threads(2)
                    .thread_name("ckcm-io")
                    .enable_all()
                    .build()
                    .expect("the daemon's runtime");
                runtime.block_on(async move {
                    let listener =
                        tokio::net::TcpListener::from_std(listener).expect("tokio listener");
                    let ready = move |at: &Listening| {
                        let _ = listening_tx.send(*at);
                    };
                    let stopped = async move {
                        let _ = stopped.await;
                    };
                    ckcm_server::serve_with_ready(config, listener, stopped, ready).await
                })
            })
            .expect("the daemon's thread");
        let Ok(listening) = listening_rx.recv() else {
            let served = thread.join().expect("the daemon's thread does not panic");
            panic!("the daemon did not start: {served:?}");
        };
        Daemon {
            addr,
            listening,
            connector: self.connector,
            stop: Some(stop),
            thread: Some(thread),
            scratch: self.scratch,
        }
    }
}

/// The daemon in-process (through `ckcm_server::serve`), stopped as on SIGTERM when
/// dropped or on [`Daemon::stop`]: every run halted safely and its recording closed.
#[derive(Debug)]
pub struct Daemon {
    addr: SocketAddr,
    listening: Listening,
    connector: Connector,
    stop: Option<tokio::sync::oneshot::Sender<()>>,
    thread: Option<std::thread::JoinHandle<Result<(), ServeError>>>,
    scratch: ScratchDir,
}

impl Daemon {
    /// The defaults (one simulated rig, `sim0`), ready.
    pub async fn in_process(name: &str) -> Daemon {
        Setup::new(name).start().await
    }

    /// Where it listens.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Where `/metrics` is served, when `[metrics]` is enabled.
    pub fn metrics_addr(&self) -> Option<SocketAddr> {
        self.listening.metrics
    }

    /// Where the Foxglove live view is served, when `[foxglove]` is enabled.
    pub fn foxglove_addr(&self) -> Option<SocketAddr> {
        self.listening.foxglove
    }

    /// `http://ADDR` (or `https://` for a TLS setup).
    pub fn url(&self) -> String {
        self.connector.url(self.addr)
    }

    /// Where recordings go.
    pub fn data_dir(&self) -> PathBuf {
        self.scratch.join("data")
    }

    /// The scratch directory.
    pub fn dir(&self) -> &Path {
        self.scratch.path()
    }

    /// A channel through the setup's connector.
    pub async fn channel(&self) -> Channel {
        self.connector
            .channel(self.addr)
            .await
            .unwrap_or_else(|e| panic!("cannot connect to the daemon: {e}"))
    }

    /// Shuts down as on SIGTERM and waits until it has stopped.
    pub async fn stop(mut self) -> Result<(), ServeError> {
        let thread = self.signal_stop().expect("stopped only once");
        tokio::task::spawn_blocking(move || thread.join())
            .await
            .expect("joined")
            .expect("the daemon's thread does not panic")
    }

    fn signal_stop(&mut self) -> Option<std::thread::JoinHandle<Result<(), ServeError>>> {
        if let Some(stop) = self.stop.take() {
            let _ = stop.send(());
        }
        self.thread.take()
    }
}

impl Drop for Daemon {
    fn drop(&mut self) {
        if let Some(thread) = self.signal_stop() {
            // Run threads are the daemon's: none may outlive it into the next test.
            let _ = thread.join();
        }
    }
}

/// The real `ckcmd` process, killed when dropped.
#[derive(Debug)]
pub struct Ckcmd {
    child: Child,
    listening: Listening,
    setup: Setup,
}

impl Ckcmd {
    /// Spawns `command` (from [`Setup::command`], with its `--listen`) with standard
    /// output piped and reads its readiness line (blocking); does not wait for health.
    pub fn spawn(mut command: Command, setup: Setup) -> Ckcmd {
        let mut child = command
            .stdout(Stdio::piped())
            .spawn()
            .expect("ckcmd starts");
        let stdout = BufReader::new(child.stdout.take().expect("piped"));
        let listening = read_readiness(stdout).unwrap_or_else(|e| panic!("{e}"));
        Ckcmd {
            child,
            listening,
            setup,
        }
    }

    /// Where it listens, as its readiness line said.
    pub fn addr(&self) -> SocketAddr {
        self.listening.grpc
    }

    /// Where `/metrics` is served, as its start said (`[metrics]` enabled).
    pub fn metrics_addr(&self) -> Option<SocketAddr> {
        self.listening.metrics
    }

    /// Where the Foxglove live view is served, as its start said (`[foxglove]` enabled).
    pub fn foxglove_addr(&self) -> Option<SocketAddr> {
        self.listening.foxglove
    }

    /// `http://ADDR` (or `https://` for a TLS setup).
    pub fn url(&self) -> String {
        self.setup.connector.url(self.listening.grpc)
    }

    /// Its process id.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// Where recordings go.
    pub fn data_dir(&self) -> PathBuf {
        self.setup.data_dir()
    }

    /// A channel through the setup's connector.
    pub async fn channel(&self) -> Channel {
        self.setup
            .connector
            .channel(self.listening.grpc)
            .await
            .unwrap_or_else(|e| panic!("cannot connect to ckcmd: {e}"))
    }

    /// Its standard error, if the command piped it.
    pub fn stderr(&mut self) -> Option<ChildStderr> {
        self.child.stderr.take()
    }

    /// Sends SIGTERM and waits for the exit (blocking).
    pub fn terminate(&mut self) -> ExitStatus {
        let status = Command::new("kill")
            .args(["-TERM", &self.child.id().to_string()])
            .status()
            .expect("kill runs");
        assert!(status.success(), "kill -TERM failed");
        self.child.wait().expect("ckcmd exits")
    }

    /// Kills it and waits for the exit (blocking).
    pub fn kill(&mut self) -> ExitStatus {
        let _ = self.child.kill();
        self.child.wait().expect("ckcmd exits")
    }
}

/// Reads ckcmd's start lines up to the readiness line: the side listeners' addresses,
/// then the gRPC one.
fn read_readiness(mut stdout: impl BufRead) -> Result<Listening, String> {
    let (mut metrics, mut foxglove) = (None, None);
    loop {
        let mut line = String::new();
        let read = stdout
            .read_line(&mut line)
            .map_err(|e| format!("ckcmd's standard output: {e}"))?;
        if read == 0 {
            return Err("ckcmd exited before its readiness line".into());
        }
        let line = line.trim();
        let addr = |rest: &str| {
            rest.parse::<SocketAddr>()
                .map_err(|e| format!("start line {line:?}: {e}"))
        };
        if let Some(rest) = line.strip_prefix(METRICS_PREFIX) {
            metrics = Some(addr(rest)?);
        } else if let Some(rest) = line.strip_prefix(FOXGLOVE_PREFIX) {
            foxglove = Some(addr(rest)?);
        } else if let Some(rest) = line.strip_prefix(READINESS_PREFIX) {
            return Ok(Listening {
                grpc: addr(rest)?,
                metrics,
                foxglove,
            });
        } else {
            return Err(format!("unexpected start line {line:?}"));
        }
    }
}

impl Drop for Ckcmd {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}
