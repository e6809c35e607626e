//! `ckcmctl`: the thin command-line client of the ckcm daemon. Every API operation is a
//! subcommand; tables for people, `--output json` for scripts (one document per
//! command). Exit codes: 0 success, 1 a server error (its status code name and message
//! are printed), 2 a usage error.

mod figures;
mod follow;
mod local_daemon;
mod output;
mod paper;
mod plot;
mod run_args;
mod safety;

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use ckcm_proto::v1 as pb;
use clap::parser::ValueSource;
use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};
use output::Format;
use pb::controller_service_client::ControllerServiceClient;
use pb::recording_service_client::RecordingServiceClient;
use pb::rig_service_client::RigServiceClient;
use pb::run_service_client::RunServiceClient;
use serde_json::json;
use tonic::metadata::{Ascii, MetadataValue};
use tonic::service::interceptor::InterceptedService;
use tonic::transport::{Certificate, Channel, ClientTlsConfig, Endpoint, Identity};

/// Command-line client of ckcmd, the ckcm controller daemon.
#[derive(Parser, Debug)]
#[command(version, about)]
struct Cli {
    /// Daemon address.
    #[arg(
        long,
        global = true,
        env = "CKCM_SERVER",
        default_value = "http://127.0.0.1:50051"
    )]
    server: String,
    /// Bearer token sent with every call.
    #[arg(long, global = true, env = "CKCM_TOKEN")]
    token: Option<String>,
    /// PEM CA bundle that signed the daemon's certificate (an https:// --server; without
    /// it the system's roots are trusted).
    #[arg(long, global = true, env = "CKCM_CA_CERT", value_name = "FILE")]
    ca_cert: Option<PathBuf>,
    /// PEM client certificate, for a daemon that verifies clients (with --client-key).
    #[arg(long, global = true, env = "CKCM_CLIENT_CERT", value_name = "FILE")]
    client_cert: Option<PathBuf>,
    /// PEM private key of --client-cert.
    #[arg(long, global = true, env = "CKCM_CLIENT_KEY", value_name = "FILE")]
    client_key: Option<PathBuf>,
    /// Name the daemon's certificate must carry (default: the --server host).
    #[arg(long, global = true, env = "CKCM_TLS_DOMAIN", value_name = "NAME")]
    tls_domain: Option<String>,
    /// Seconds allowed for connecting and for each single call (not for wait, follow, paper).
    #[arg(long, global = true, default_value_t = 10.0)]
    timeout: f64,
    /// Output form.
    #[arg(long, global = true, value_enum, default_value_t = Format::Table)]
    output: Format,
    /// The rig's lease, sent with commands on a leased rig (see `ckcmctl lease`).
    #[arg(long, global = true, env = "CKCM_LEASE")]
    lease: Option<String>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// The daemon's gRPC health.
    Health,
    /// Rigs.
    #[command(subcommand)]
    Rigs(RigsCommand),
    /// Controllers.
    #[command(subcommand)]
    Controllers(ControllersCommand),
    /// Runs.
    #[command(subcommand)]
    Runs(RunsCommand),
    /// Recordings of ended runs.
    #[command(subcommand)]
    Recordings(RecordingsCommand),
    /// The paper's comparison through the daemon: five laws, Table 2 gains, (52). With
    /// no --server given and no daemon answering, starts a private ckcmd (the one next
    /// to ckcmctl) on an ephemeral loopback port for the command.
    Paper(Box<PaperArgs>),
    /// Draws Figures 5-9 of ended runs (one or more, as in the paper) as SVG and PNG.
    Plot {
        /// Run ids; each becomes one line on every figure.
        #[arg(required = true)]
        runs: Vec<String>,
        /// Directory for the ten files (created if missing).
        #[arg(long)]
        out: std::path::PathBuf,
    },
    /// E-stops one rig (or every rig): zero force at the next tick, latched until reset.
    Estop(safety::EstopArgs),
    /// Clears a rig's e-stop and latched fault.
    Reset(safety::ResetArgs),
    /// Rig leases: acquire, retain, release, or hold one while a command runs.
    #[command(subcommand)]
    Lease(safety::LeaseCommand),
    /// Shell completions.
    Completions {
        /// bash, zsh, fish, elvish or powershell.
        shell: clap_complete::Shell,
    },
}

#[derive(Subcommand, Debug)]
enum RigsCommand {
    /// Every rig.
    List,
    /// One rig in full.
    Describe {
        /// Rig id.
        rig: String,
    },
}

#[derive(Subcommand, Debug)]
enum ControllersCommand {
    /// Creates a controller from a law's Table 2 preset.
    Create {
        /// Rig id.
        #[arg(long, default_value = "sim0")]
        rig: String,
        /// linear, tde-linear, syn-tde-linear, syn-tde-smc or syn-tde-nftsmc.
        #[arg(long)]
        law: String,
        /// sign, sat:PHI or tanh:PHI (sliding-mode laws).
        #[arg(long, default_value = "sign")]
        switching: String,
    },
    /// One controller.
    Get {
        /// Controller id.
        controller: String,
    },
    /// Controllers, optionally of one rig.
    List {
        /// Only this rig's.
        #[arg(long)]
        rig: Option<String>,
    },
    /// Changes gains (all at once; while running, at a tick boundary).
    Set {
        /// Controller id.
        controller: String,
        /// NAME=VALUE[,VALUE…]: a gain (mbar_kg, kp, kd, alpha, k1, k2, k, ke, ksw), an
        /// exponent (p1, q1, p2, q2), period_s, or switching=sign|sat:PHI|tanh:PHI.
        #[arg(long = "set", required = true)]
        assignments: Vec<String>,
    },
    /// Deletes a controller that is not running.
    Delete {
        /// Controller id.
        controller: String,
    },
}

#[derive(Subcommand, Debug)]
enum RunsCommand {
    /// Starts a run.
    Start {
        /// Controller id.
        #[arg(long)]
        controller: String,
        #[command(flatten)]
        trajectory: Box<run_args::TrajectoryArgs>,
        /// Run length, s.
        #[arg(long, default_value_t = 20.0)]
        duration: f64,
        /// realtime or accelerated.
        #[arg(long, default_value = "accelerated")]
        clock: String,
        /// Heartbeat window, s (0: the daemon's default). A REALTIME run halts when no
        /// heartbeat comes for this long: follow it (`runs follow`) to keep it alive.
        #[arg(long, default_value_t = 0.0)]
        heartbeat_window: f64,
        #[command(flatten)]
        simulation: Box<run_args::SimulationArgs>,
    },
    /// Stops a run.
    Stop {
        /// Run id.
        run: String,
    },
    /// One run.
    Get {
        /// Run id.
        run: String,
    },
    /// Every run.
    List,
    /// Waits until a run has ended.
    Wait {
        /// Run id.
        run: String,
    },
    /// Shows a run live — a progress bar (ACCELERATED) or live error figures (REALTIME)
    /// on a terminal, one line per batch otherwise — and its final metrics at the end.
    Follow {
        /// Run id.
        run: String,
        /// Every k-th tick.
        #[arg(long, default_value_t = 100)]
        decimation: u32,
        /// Start from tick 0.
        #[arg(long)]
        from_start: bool,
    },
}

#[derive(Subcommand, Debug)]
enum RecordingsCommand {
    /// Writes a run's recording as CSV (to stdout, or --out FILE).
    Export {
        /// Run id.
        run: String,
        /// Output file.
        #[arg(long)]
        out: Option<std::path::PathBuf>,
    },
}

#[derive(clap::Args, Debug)]
struct PaperArgs {
    /// Rig to run on.
    #[arg(long, default_value = "sim0")]
    rig: String,
    /// Print the JSON document of the offline example instead of the tables.
    #[arg(long)]
    json: bool,
    /// Run length, s.
    #[arg(long, default_value_t = 20.0)]
    duration: f64,
    /// Control period, s.
    #[arg(long, default_value_t = 9.999e-4)]
    period: f64,
    #[command(flatten)]
    trajectory: run_args::TrajectoryArgs,
    /// cyclic or tridiagonal.
    #[arg(long, default_value = "cyclic")]
    sync: String,
    /// measured or difference.
    #[arg(long, default_value = "measured")]
    velocity: String,
    /// sign, sat:PHI or tanh:PHI.
    #[arg(long, default_value = "sign")]
    switching: String,
    #[command(flatten)]
    simulation: run_args::SimulationArgs,
    /// Also write Figures 5-9 (SVG and PNG) into this directory.
    #[arg(long)]
    out: Option<std::path::PathBuf>,
}

/// Adds the bearer token to every call.
#[derive(Clone)]
struct Auth(Option<MetadataValue<Ascii>>);

impl tonic::service::Interceptor for Auth {
    fn call(
        &mut self,
        mut request: tonic::Request<()>,
    ) -> Result<tonic::Request<()>, tonic::Status> {
        if let Some(token) = &self.0 {
            request
                .metadata_mut()
                .insert("authorization", token.clone());
        }
        Ok(request)
    }
}

/// The channel every client uses.
type Ch = InterceptedService<Channel, Auth>;

/// What went wrong, and so the exit code.
#[derive(Debug)]
enum Failure {
    /// The daemon answered with an error status (exit 1).
    Server(tonic::Status),
    /// The daemon could not be reached, or a local file failed (exit 1).
    Other(String),
    /// The command line is wrong (exit 2).
    Usage(String),
}

impl From<tonic::Status> for Failure {
    fn from(s: tonic::Status) -> Self {
        Failure::Server(s)
    }
}

/// The canonical gRPC name of a status code (NOT_FOUND, …).
fn code_name(code: tonic::Code) -> String {
    let debug = format!("{code:?}");
    let mut out = String::new();
    for (i, c) in debug.chars().enumerate() {
        if c.is_uppercase() && i > 0 {
            out.push('_');
        }
        out.push(c.to_ascii_uppercase());
    }
    if code == tonic::Code::Ok {
        "OK".into()
    } else {
        out
    }
}

fn main() -> ExitCode {
    let matches = Cli::command().get_matches();
    let cli = match Cli::from_arg_matches(&matches) {
        Ok(cli) => cli,
        Err(e) => e.exit(),
    };
    // `paper` may start its own daemon only when the user named none.
    let server_named = !matches!(
        matches.value_source("server"),
        None | Some(ValueSource::DefaultValue)
    );
    let runtime = match tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
    {
        Ok(rt) => rt,
        Err(e) => {
            eprintln!("error: cannot start the runtime: {e}");
            return ExitCode::from(1);
        }
    };
    let plaintext = cli.server.starts_with("http://");
    match runtime.block_on(run(cli, server_named)) {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Server(status)) => {
            // A transport failure says only "transport error"; its causes say why.
            let mut message = status.message().to_owned();
            if let Some(source) = std::error::Error::source(&status) {
                let why = error_chain(source);
                if why.starts_with(&message) {
                    message = why;
                } else if !message.ends_with(&why) {
                    message = format!("{message}: {why}");
                }
            }
            // A plaintext client talking to a TLS port sees only a broken HTTP/2 stream.
            let transport = matches!(
                status.code(),
                tonic::Code::Unknown | tonic::Code::Internal | tonic::Code::Unavailable
            ) && (message.contains("h2 protocol error")
                || message.contains("transport error"));
            let hint = if plaintext && transport {
                " (does the daemon serve TLS? then use an https:// --server)"
            } else if !plaintext && is_tls_error(&message) {
                " (TLS: check --ca-cert, --tls-domain, --client-cert and --client-key)"
            } else {
                ""
            };
            eprintln!("error: {}: {message}{hint}", code_name(status.code()));
            ExitCode::from(1)
        }
        Err(Failure::Other(message)) => {
            eprintln!("error: {message}");
            ExitCode::from(1)
        }
        Err(Failure::Usage(message)) => {
            eprintln!("error: {message}");
            ExitCode::from(2)
        }
    }
}

/// Why a connection was not made.
enum ConnectError {
    /// Nothing answered there.
    Unreachable(Failure),
    /// The options are wrong.
    Options(Failure),
}

impl From<ConnectError> for Failure {
    fn from(e: ConnectError) -> Self {
        match e {
            ConnectError::Unreachable(f) | ConnectError::Options(f) => f,
        }
    }
}

async fn connect(cli: &Cli) -> Result<Ch, Failure> {
    Ok(connect_to(cli, &cli.server).await?)
}

async fn connect_to(cli: &Cli, server: &str) -> Result<Ch, ConnectError> {
    let options = |m: String| ConnectError::Options(Failure::Usage(m));
    let timeout = Duration::from_secs_f64(cli.timeout.max(0.001));
    let token = match &cli.token {
        Some(t) => Some(
            format!("Bearer {t}")
                .parse::<MetadataValue<Ascii>>()
                .map_err(|_| options("--token: must be printable ASCII".into()))?,
        ),
        None => None,
    };
    let tls = tls_config(cli, server).map_err(options)?;
    let mut endpoint = Endpoint::from_shared(server.to_owned())
        .map_err(|e| options(format!("--server: not a URL ({e}): {server}")))?
        .connect_timeout(timeout);
    if let Some(tls) = tls {
        endpoint = endpoint.tls_config(tls).map_err(|e| {
            options(format!(
                "--ca-cert/--client-cert/--client-key: not usable for TLS: {}",
                error_chain(&e)
            ))
        })?;
    }
    let channel = endpoint.connect().await.map_err(|e| {
        let why = error_chain(&e);
        ConnectError::Unreachable(Failure::Other(if is_tls_error(&why) {
            format!(
                "TLS with {server} failed: {why} (check --ca-cert, --tls-domain, --client-cert)"
            )
        } else {
            let hint = if server.starts_with("http://")
                && !why.contains("tcp connect error")
                && !why.contains("timed out")
            {
                " (does the daemon serve TLS? then use an https:// --server)"
            } else {
                ""
            };
            format!("cannot reach {server}: {why}{hint}")
        }))
    })?;
    Ok(InterceptedService::new(channel, Auth(token)))
}

/// Whether an error text speaks of the TLS layer.
fn is_tls_error(text: &str) -> bool {
    let text = text.to_ascii_lowercase();
    ["tls", "certificate", "handshake", "alert"]
        .iter()
        .any(|w| text.contains(w))
}

/// An error and its sources, `: `-separated (tonic's own Display says only "transport error").
fn error_chain(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        let next = s.to_string();
        if !text.ends_with(&next) {
            text.push_str(": ");
            text.push_str(&next);
        }
        source = s.source();
    }
    text
}

/// The TLS settings for an `https://` server from --ca-cert, --client-cert, --client-key
/// and --tls-domain; `None` for `http://`. Errors are usage errors naming the flag.
fn tls_config(cli: &Cli, server: &str) -> Result<Option<ClientTlsConfig>, String> {
    let https = server
        .get(..8)
        .is_some_and(|s| s.eq_ignore_ascii_case("https://"));
    if !https {
        let flag = [
            (cli.ca_cert.is_some(), "--ca-cert"),
            (cli.client_cert.is_some(), "--client-cert"),
            (cli.client_key.is_some(), "--client-key"),
            (cli.tls_domain.is_some(), "--tls-domain"),
        ]
        .into_iter()
        .find_map(|(given, flag)| given.then_some(flag));
        return match flag {
            Some(flag) => Err(format!(
                "{flag}: TLS options need an https:// --server, got {server}"
            )),
            None => Ok(None),
        };
    }
    // Read here, so a wrong path is a usage error naming the flag; tonic parses them later.
    let read = |flag: &str, path: &PathBuf| {
        let pem = std::fs::read(path)
            .map_err(|e| format!("{flag} {}: cannot read: {e}", path.display()))?;
        let text = String::from_utf8_lossy(&pem);
        let (marker, what) = if flag == "--client-key" {
            ("PRIVATE KEY-----", "PEM private key")
        } else {
            ("-----BEGIN CERTIFICATE-----", "PEM certificate")
        };
        if !text.contains(marker) {
            return Err(format!("{flag} {}: holds no {what}", path.display()));
        }
        Ok(pem)
    };
    let mut tls = match &cli.ca_cert {
        Some(path) => {
            ClientTlsConfig::new().ca_certificate(Certificate::from_pem(read("--ca-cert", path)?))
        }
        None => ClientTlsConfig::new().with_native_roots(),
    };
    match (&cli.client_cert, &cli.client_key) {
        (Some(cert), Some(key)) => {
            tls = tls.identity(Identity::from_pem(
                read("--client-cert", cert)?,
                read("--client-key", key)?,
            ));
        }
        (Some(_), None) => return Err("--client-cert: needs --client-key".into()),
        (None, Some(_)) => return Err("--client-key: needs --client-cert".into()),
        (None, None) => {}
    }
    if let Some(domain) = &cli.tls_domain {
        tls = tls.domain_name(domain.clone());
    }
    Ok(Some(tls))
}

/// Bounds one unary call by --timeout.
async fn call<T>(
    cli: &Cli,
    fut: impl std::future::Future<Output = Result<tonic::Response<T>, tonic::Status>>,
) -> Result<T, Failure> {
    match tokio::time::timeout(Duration::from_secs_f64(cli.timeout.max(0.001)), fut).await {
        Ok(r) => Ok(r?.into_inner()),
        Err(_) => Err(Failure::Server(tonic::Status::deadline_exceeded(format!(
            "no answer within {} s (--timeout)",
            cli.timeout
        )))),
    }
}

fn print_json(value: &serde_json::Value) {
    println!(
        "{}",
        serde_json::to_string_pretty(value).unwrap_or_default()
    );
}

fn law_value(name: &str) -> Result<pb::Law, Failure> {
    paper::LAWS
        .iter()
        .find(|(_, kind)| kind.name() == name)
        .map(|(l, _)| *l)
        .ok_or_else(|| Failure::Usage(format!("--law: expected one of linear, tde-linear, syn-tde-linear, syn-tde-smc, syn-tde-nftsmc, got `{name}`")))
}

fn switching_value(text: &str, flag: &str) -> Result<pb::Switching, Failure> {
    use pb::switching::Kind;
    let bad = || {
        Failure::Usage(format!(
            "{flag}: expected sign, sat:PHI or tanh:PHI with PHI > 0, got `{text}`"
        ))
    };
    let (kind, phi) = match text.split_once(':') {
        None if text == "sign" => {
            return Ok(pb::Switching {
                kind: Kind::Sign.into(),
                phi: 0.0,
            });
        }
        None => return Err(bad()),
        Some((k, p)) => (k, p.parse::<f64>().map_err(|_| bad())?),
    };
    if !(phi.is_finite() && phi > 0.0) {
        return Err(bad());
    }
    let kind = match kind {
        "sat" => Kind::Sat,
        "tanh" => Kind::Tanh,
        _ => return Err(bad()),
    };
    Ok(pb::Switching {
        kind: kind.into(),
        phi,
    })
}

/// Applies `NAME=VALUE[,VALUE…]` to a controller specification.
fn apply_assignment(spec: &mut pb::ControllerSpec, assignment: &str) -> Result<(), Failure> {
    use pb::law_gains::Gains;
    let usage = |m: String| Failure::Usage(format!("--set {assignment}: {m}"));
    let (name, value) = assignment
        .split_once('=')
        .ok_or_else(|| usage("expected NAME=VALUE".into()))?;
    if name == "period_s" {
        spec.period_s = value
            .parse()
            .map_err(|_| usage("period_s takes one number".into()))?;
        return Ok(());
    }
    let gains = spec
        .gains
        .as_mut()
        .and_then(|g| g.gains.as_mut())
        .ok_or_else(|| usage("the controller has no gains".into()))?;
    if name == "switching" {
        let s = switching_value(value, "--set switching")?;
        return match gains {
            Gains::SynTdeSmc(g) => {
                g.switching = Some(s);
                Ok(())
            }
            Gains::SynTdeNftsmc(g) => {
                g.switching = Some(s);
                Ok(())
            }
            _ => Err(usage(
                "only the sliding-mode laws have a switching function".into(),
            )),
        };
    }
    if matches!(name, "p1" | "q1" | "p2" | "q2") {
        let Gains::SynTdeNftsmc(g) = gains else {
            return Err(usage(format!("{name} exists only for syn-tde-nftsmc")));
        };
        let v: i64 = value
            .parse()
            .map_err(|_| usage(format!("{name} takes one integer")))?;
        match name {
            "p1" => g.p1 = v,
            "q1" => g.q1 = v,
            "p2" => g.p2 = v,
            _ => g.q2 = v,
        }
        return Ok(());
    }
    let values: Vec<f64> = value
        .split(',')
        .map(|v| v.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| usage("values must be numbers separated by commas".into()))?;
    let slot: Option<&mut Vec<f64>> = match (gains, name) {
        (Gains::Linear(g) | Gains::TdeLinear(g), "mbar_kg") => Some(&mut g.mbar_kg),
        (Gains::Linear(g) | Gains::TdeLinear(g), "kp") => Some(&mut g.kp),
        (Gains::Linear(g) | Gains::TdeLinear(g), "kd") => Some(&mut g.kd),
        (Gains::SynTdeLinear(g), "mbar_kg") => Some(&mut g.mbar_kg),
        (Gains::SynTdeLinear(g), "kp") => Some(&mut g.kp),
        (Gains::SynTdeLinear(g), "kd") => Some(&mut g.kd),
        (Gains::SynTdeLinear(g), "alpha") => Some(&mut g.alpha),
        (Gains::SynTdeSmc(g), "mbar_kg") => Some(&mut g.mbar_kg),
        (Gains::SynTdeSmc(g), "k1") => Some(&mut g.k1),
        (Gains::SynTdeSmc(g), "ke") => Some(&mut g.ke),
        (Gains::SynTdeSmc(g), "ksw") => Some(&mut g.ksw),
        (Gains::SynTdeSmc(g), "alpha") => Some(&mut g.alpha),
        (Gains::SynTdeNftsmc(g), "mbar_kg") => Some(&mut g.mbar_kg),
        (Gains::SynTdeNftsmc(g), "k1") => Some(&mut g.k1),
        (Gains::SynTdeNftsmc(g), "k2") => Some(&mut g.k2),
        (Gains::SynTdeNftsmc(g), "k") => Some(&mut g.k),
        (Gains::SynTdeNftsmc(g), "ksw") => Some(&mut g.ksw),
        (Gains::SynTdeNftsmc(g), "alpha") => Some(&mut g.alpha),
        _ => None,
    };
    let slot = slot.ok_or_else(|| usage(format!("this controller's law has no gain `{name}`")))?;
    *slot = values;
    Ok(())
}

async fn run(cli: Cli, server_named: bool) -> Result<(), Failure> {
    if let Command::Completions { shell } = &cli.command {
        clap_complete::generate(
            *shell,
            &mut Cli::command(),
            "ckcmctl",
            &mut std::io::stdout(),
        );
        return Ok(());
    }
    if let Command::Paper(p) = &cli.command {
        return paper_command(&cli, p, server_named).await;
    }
    let ch = connect(&cli).await?;
    let json = cli.output == Format::Json;
    match &cli.command {
        Command::Completions { .. } => unreachable!("handled above"),
        Command::Health => {
            let mut health = tonic_health::pb::health_client::HealthClient::new(ch.clone());
            let answer = call(
                &cli,
                health.check(tonic_health::pb::HealthCheckRequest {
                    service: String::new(),
                }),
            )
            .await?;
            let status =
                tonic_health::pb::health_check_response::ServingStatus::try_from(answer.status)
                    .map_or("UNKNOWN", |s| s.as_str_name());
            if json {
                print_json(&json!({"server": cli.server, "status": status}));
            } else {
                println!("{}: {status}", cli.server);
            }
            // A probe (a container HEALTHCHECK, a script) reads the exit status.
            if status != "SERVING" {
                return Err(Failure::Other(format!("{} is {status}", cli.server)));
            }
        }
        Command::Rigs(RigsCommand::List) => {
            let rigs = call(
                &cli,
                RigServiceClient::new(ch.clone()).list_rigs(pb::ListRigsRequest {}),
            )
            .await?
            .rigs;
            if json {
                print_json(&json!({"rigs": rigs.iter().map(output::rig_json).collect::<Vec<_>>()}));
            } else {
                let rows: Vec<Vec<String>> = rigs
                    .iter()
                    .map(|r| {
                        let j = output::rig_json(r);
                        vec![
                            r.id.clone(),
                            j["kind"].as_str().unwrap_or("").into(),
                            r.dof.to_string(),
                            j["state"].as_str().unwrap_or("").into(),
                            r.active_run_id.clone(),
                        ]
                    })
                    .collect();
                print!(
                    "{}",
                    output::table(&["RIG", "KIND", "DOF", "STATE", "ACTIVE RUN"], &rows)
                );
            }
        }
        Command::Rigs(RigsCommand::Describe { rig }) => {
            let r = call(
                &cli,
                RigServiceClient::new(ch.clone()).get_rig(pb::GetRigRequest {
                    rig_id: rig.clone(),
                }),
            )
            .await?;
            print_json(&output::rig_json(&r));
        }
        Command::Controllers(c) => controllers(&cli, &ch, c, json).await?,
        Command::Runs(r) => runs(&cli, &ch, r, json).await?,
        Command::Recordings(RecordingsCommand::Export { run, out }) => {
            let mut stream = RecordingServiceClient::new(ch.clone())
                .export_csv(pb::ExportCsvRequest {
                    run_id: run.clone(),
                })
                .await?
                .into_inner();
            let mut data = Vec::new();
            while let Some(chunk) = stream.message().await? {
                data.extend(chunk.data);
            }
            match out {
                Some(path) => {
                    std::fs::write(path, &data)
                        .map_err(|e| Failure::Other(format!("--out {}: {e}", path.display())))?;
                    if json {
                        print_json(&json!({"run_id": run, "path": path, "bytes": data.len()}));
                    } else {
                        println!("wrote {} bytes to {}", data.len(), path.display());
                    }
                }
                None => {
                    use std::io::Write as _;
                    std::io::stdout()
                        .write_all(&data)
                        .map_err(|e| Failure::Other(e.to_string()))?;
                }
            }
        }
        Command::Estop(a) => safety::estop(&cli, &ch, a, json).await?,
        Command::Reset(a) => safety::reset(&cli, &ch, a, json).await?,
        Command::Lease(c) => safety::lease(&cli, &ch, c, json).await?,
        Command::Paper(_) => unreachable!("handled above"),
        Command::Plot { runs, out } => {
            let runs = plot::get_runs(&ch, runs).await?;
            let files = plot::plot_runs(&ch, &runs, out).await?;
            if json {
                print_json(&json!({"files": plot::files_json(&files)}));
            } else {
                print!("{}", plot::files_text(&files));
            }
        }
    }
    Ok(())
}

/// `ckcmctl paper`: on the named daemon, or on a private one when none is named and the
/// default address does not answer.
async fn paper_command(cli: &Cli, p: &PaperArgs, server_named: bool) -> Result<(), Failure> {
    let options = paper::Options {
        rig: p.rig.clone(),
        duration_s: p.duration,
        period_s: p.period,
        trajectory: p.trajectory.to_proto()?,
        sync: match p.sync.as_str() {
            "cyclic" => pb::SyncMatrix::Cyclic,
            "tridiagonal" => pb::SyncMatrix::Tridiagonal,
            other => {
                return Err(Failure::Usage(format!(
                    "--sync: expected cyclic or tridiagonal, got `{other}`"
                )));
            }
        },
        velocity: match p.velocity.as_str() {
            "measured" => pb::VelocitySource::Measured,
            "difference" => pb::VelocitySource::Difference,
            other => {
                return Err(Failure::Usage(format!(
                    "--velocity: expected measured or difference, got `{other}`"
                )));
            }
        },
        switching: switching_value(&p.switching, "--switching")?,
        simulation: p.simulation.to_proto()?,
    };
    let (ch, local) = match connect_to(cli, &cli.server).await {
        Ok(ch) => (ch, None),
        Err(ConnectError::Unreachable(_)) if !server_named => {
            let local = local_daemon::LocalDaemon::start()
                .await
                .map_err(|e| Failure::Other(format!("no daemon at {}; {e}", cli.server)))?;
            eprintln!(
                "no daemon at {}; started a private ckcmd at {} for this command",
                cli.server, local.url
            );
            (connect_to(cli, &local.url).await?, Some(local))
        }
        Err(e) => return Err(e.into()),
    };
    let outcome = paper_on(cli, p, &options, &ch).await;
    if let Some(local) = local {
        local.stop().await;
    }
    outcome
}

async fn paper_on(
    cli: &Cli,
    p: &PaperArgs,
    options: &paper::Options,
    ch: &Ch,
) -> Result<(), Failure> {
    let ended = paper::run(ch, options).await?;
    if p.json || cli.output == Format::Json {
        println!("{}", paper::json_report(options, &ended));
    } else {
        print!("{}", paper::tables(options, &ended));
    }
    if let Some(dir) = &p.out {
        let files = plot::plot_runs(ch, &ended, dir).await?;
        // stdout carries the tables or the JSON document; the file list goes to stderr.
        eprint!("{}", plot::files_text(&files));
    }
    Ok(())
}

async fn controllers(
    cli: &Cli,
    ch: &Ch,
    command: &ControllersCommand,
    json: bool,
) -> Result<(), Failure> {
    let mut client = ControllerServiceClient::new(ch.clone());
    let show = |c: &pb::Controller| {
        if json {
            print_json(&output::controller_json(c));
        } else {
            println!(
                "{} on {}: {} (period {} s){}",
                c.id,
                c.rig_id,
                output::law_name(c.law),
                c.spec.as_ref().map_or(0.0, |s| s.period_s),
                if c.active_run_id.is_empty() {
                    String::new()
                } else {
                    format!(", running {}", c.active_run_id)
                }
            );
        }
    };
    match command {
        ControllersCommand::Create {
            rig,
            law,
            switching,
        } => {
            let request = pb::CreateControllerRequest {
                rig_id: rig.clone(),
                source: Some(pb::create_controller_request::Source::Preset(
                    law_value(law)?.into(),
                )),
                preset_switching: Some(switching_value(switching, "--switching")?),
            };
            show(&call(cli, client.create_controller(request)).await?);
        }
        ControllersCommand::Get { controller } => {
            show(
                &call(
                    cli,
                    client.get_controller(pb::GetControllerRequest {
                        controller_id: controller.clone(),
                    }),
                )
                .await?,
            );
        }
        ControllersCommand::List { rig } => {
            let list = call(
                cli,
                client.list_controllers(pb::ListControllersRequest {
                    rig_id: rig.clone().unwrap_or_default(),
                }),
            )
            .await?
            .controllers;
            if json {
                print_json(
                    &json!({"controllers": list.iter().map(output::controller_json).collect::<Vec<_>>()}),
                );
            } else {
                let rows: Vec<Vec<String>> = list
                    .iter()
                    .map(|c| {
                        vec![
                            c.id.clone(),
                            c.rig_id.clone(),
                            output::law_name(c.law),
                            c.active_run_id.clone(),
                        ]
                    })
                    .collect();
                print!(
                    "{}",
                    output::table(&["CONTROLLER", "RIG", "LAW", "ACTIVE RUN"], &rows)
                );
            }
        }
        ControllersCommand::Set {
            controller,
            assignments,
        } => {
            let current = call(
                cli,
                client.get_controller(pb::GetControllerRequest {
                    controller_id: controller.clone(),
                }),
            )
            .await?;
            let mut spec = current.spec.unwrap_or_default();
            for a in assignments {
                apply_assignment(&mut spec, a)?;
            }
            let reply = call(
                cli,
                client.update_controller(pb::UpdateControllerRequest {
                    controller_id: controller.clone(),
                    spec: Some(spec),
                    lease_id: cli.lease.clone().unwrap_or_default(),
                }),
            )
            .await?;
            let updated = reply.controller.unwrap_or_default();
            if json {
                print_json(
                    &json!({"controller": output::controller_json(&updated), "applied_to_run": reply.applied_to_run, "effective_tick": reply.effective_tick}),
                );
            } else if reply.applied_to_run {
                println!(
                    "{}: updated; the running loop uses the new gains from tick {}",
                    updated.id, reply.effective_tick
                );
            } else {
                println!("{}: updated (not running)", updated.id);
            }
        }
        ControllersCommand::Delete { controller } => {
            call(
                cli,
                client.delete_controller(pb::DeleteControllerRequest {
                    controller_id: controller.clone(),
                }),
            )
            .await?;
            if json {
                print_json(&json!({"deleted": controller}));
            } else {
                println!("{controller}: deleted");
            }
        }
    }
    Ok(())
}

async fn runs(cli: &Cli, ch: &Ch, command: &RunsCommand, json: bool) -> Result<(), Failure> {
    let mut client = RunServiceClient::new(ch.clone());
    let show = |r: &pb::Run| {
        if json {
            print_json(&output::run_json(r));
        } else {
            print!("{}", output::run_rows(std::slice::from_ref(r)));
        }
    };
    match command {
        RunsCommand::Start {
            controller,
            trajectory,
            duration,
            clock,
            heartbeat_window,
            simulation,
        } => {
            let clock = match clock.as_str() {
                "realtime" => pb::Clock::Realtime,
                "accelerated" => pb::Clock::Accelerated,
                other => {
                    return Err(Failure::Usage(format!(
                        "--clock: expected realtime or accelerated, got `{other}`"
                    )));
                }
            };
            let request = pb::StartRunRequest {
                controller_id: controller.clone(),
                trajectory: Some(trajectory.to_proto()?),
                duration_s: *duration,
                clock: clock.into(),
                simulation: Some(simulation.to_proto()?),
                heartbeat_window_s: *heartbeat_window,
                lease_id: cli.lease.clone().unwrap_or_default(),
            };
            let run = call(cli, client.start_run(request)).await?;
            show(&run);
            if run.heartbeat_window_s > 0.0 && !json {
                eprintln!(
                    "{} needs a heartbeat every {} s or it halts: keep `ckcmctl runs follow {}` running",
                    run.id, run.heartbeat_window_s, run.id
                );
            }
        }
        RunsCommand::Stop { run } => show(
            &call(
                cli,
                client.stop_run(pb::StopRunRequest {
                    run_id: run.clone(),
                    lease_id: cli.lease.clone().unwrap_or_default(),
                }),
            )
            .await?,
        ),
        RunsCommand::Get { run } => show(
            &call(
                cli,
                client.get_run(pb::GetRunRequest {
                    run_id: run.clone(),
                }),
            )
            .await?,
        ),
        RunsCommand::List => {
            let list = call(cli, client.list_runs(pb::ListRunsRequest {}))
                .await?
                .runs;
            if json {
                print_json(&json!({"runs": list.iter().map(output::run_json).collect::<Vec<_>>()}));
            } else {
                print!("{}", output::run_rows(&list));
            }
        }
        RunsCommand::Wait { run } => show(
            &client
                .wait_run(pb::WaitRunRequest {
                    run_id: run.clone(),
                })
                .await?
                .into_inner(),
        ),
        RunsCommand::Follow {
            run,
            decimation,
            from_start,
        } => follow::follow(ch, run, *decimation, *from_start, json).await?,
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A subcommand option must not share the global `--timeout`'s id: clap would let
    /// the subcommand's default overwrite the global value (this once made `lease
    /// acquire` call with a 1 ms deadline).
    #[test]
    fn the_global_timeout_survives_every_subcommand() {
        for args in [
            &["ckcmctl", "--timeout", "7", "lease", "acquire", "sim0"][..],
            &[
                "ckcmctl",
                "lease",
                "hold",
                "sim0",
                "--lease-timeout",
                "3",
                "--timeout",
                "7",
            ],
            &[
                "ckcmctl",
                "--timeout",
                "7",
                "runs",
                "start",
                "--controller",
                "ctl-1",
            ],
            &["ckcmctl", "--timeout", "7", "paper"],
            &["ckcmctl", "--timeout", "7", "estop"],
        ] {
            let cli = Cli::try_parse_from(args).unwrap();
            assert_eq!(cli.timeout, 7.0, "{args:?}");
        }
        let cli = Cli::try_parse_from(["ckcmctl", "lease", "acquire", "sim0"]).unwrap();
        assert_eq!(cli.timeout, 10.0, "the default");
        match cli.command {
            Command::Lease(safety::LeaseCommand::Acquire(a)) => assert_eq!(a.lease_timeout, 0.0),
            other => panic!("{other:?}"),
        }
    }
}
