//! The command line of `ckcmctl`: the clap tree (global flags, subcommands and their
//! arguments). Enum-valued flags are [`clap::ValueEnum`]s ([`values`]), so clap rejects
//! a bad value (exit 2) before anything connects; the run's path and plant options are
//! in [`run_args`].

pub mod run_args;
pub mod sweep_args;
pub mod values;

use std::path::PathBuf;

use ckcm_proto::v1 as pb;
use clap::parser::ValueSource;
use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};

use crate::output::Format;
use run_args::{SimulationArgs, TrajectoryArgs};
pub use sweep_args::{PresetsCommand, SweepCommand, SweepSpecArgs, TuneCommand};
use values::{Clock, Law, Sync, Velocity};

/// Command-line client of ckcmd, the ckcm controller daemon.
#[derive(Parser, Debug)]
#[command(version, about)]
pub struct Cli {
    #[command(flatten)]
    pub connection: ConnectionArgs,
    /// Seconds allowed for connecting and for each single call (not for wait, follow, paper).
    #[arg(long, global = true, default_value_t = 10.0)]
    pub timeout: f64,
    /// Output form.
    #[arg(long, global = true, value_enum, default_value_t = Format::Table)]
    pub output: Format,
    /// The rig's lease, sent with commands on a leased rig (see `ckcmctl lease`).
    #[arg(long, global = true, env = "CKCM_LEASE")]
    pub lease: Option<String>,
    #[command(subcommand)]
    pub command: Command,
}

/// Where the daemon is and how to reach it: address, token, TLS.
#[derive(clap::Args, Debug, Clone)]
pub struct ConnectionArgs {
    /// Daemon address.
    #[arg(
        long,
        global = true,
        env = "CKCM_SERVER",
        default_value = "http://127.0.0.1:50051"
    )]
    pub server: String,
    /// Bearer token sent with every call.
    #[arg(long, global = true, env = "CKCM_TOKEN")]
    pub token: Option<String>,
    /// PEM CA bundle that signed the daemon's certificate (an https:// --server; without
    /// it the system's roots are trusted).
    #[arg(long, global = true, env = "CKCM_CA_CERT", value_name = "FILE")]
    pub ca_cert: Option<PathBuf>,
    /// PEM client certificate, for a daemon that verifies clients (with --client-key).
    #[arg(long, global = true, env = "CKCM_CLIENT_CERT", value_name = "FILE")]
    pub client_cert: Option<PathBuf>,
    /// PEM private key of --client-cert.
    #[arg(long, global = true, env = "CKCM_CLIENT_KEY", value_name = "FILE")]
    pub client_key: Option<PathBuf>,
    /// Name the daemon's certificate must carry (default: the --server host).
    #[arg(long, global = true, env = "CKCM_TLS_DOMAIN", value_name = "NAME")]
    pub tls_domain: Option<String>,
}

impl Cli {
    /// Parses the process's arguments (exiting 2 with clap's message when they are
    /// wrong), and says whether --server was given (flag or environment): `paper` may
    /// start its own daemon only when the user named none.
    pub fn parse_args() -> (Self, bool) {
        let matches = Self::command().get_matches();
        let cli = Self::from_arg_matches(&matches).unwrap_or_else(|e| e.exit());
        let server_named = !matches!(
            matches.value_source("server"),
            None | Some(ValueSource::DefaultValue)
        );
        (cli, server_named)
    }
}

#[derive(Subcommand, Debug)]
pub enum Command {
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
    /// Re-simulates a simulated-rig run offline from its recording (the manifest and the
    /// update and halt events) and compares every sample bit for bit; exit 0 if all
    /// match, 1 at the first mismatch.
    Replay(ReplayArgs),
    /// The paper's comparison through the daemon: five laws, Table 2 gains, (52). With
    /// no --server given and no daemon answering, starts a private ckcmd (the one next
    /// to ckcmctl) on an ephemeral loopback port for the command.
    Paper(Box<PaperArgs>),
    /// Draws Figures 5-9 of ended runs (one or more, as in the paper) as SVG and PNG.
    Plot {
        /// Run ids (`latest`: the newest run); each becomes one line on every figure.
        #[arg(required = true)]
        runs: Vec<String>,
        /// Directory for the ten files (created if missing).
        #[arg(long)]
        out: PathBuf,
    },
    /// E-stops one rig (or every rig): zero force at the next tick, latched until reset.
    Estop(EstopArgs),
    /// Clears a rig's e-stop and latched fault.
    Reset(ResetArgs),
    /// Rig leases: acquire, retain, release, or hold one while a command runs.
    #[command(subcommand)]
    Lease(LeaseCommand),
    /// Sweeps: many ACCELERATED runs of one base on the simulation twin (docs/tuning.md).
    #[command(subcommand)]
    Sweep(Box<SweepCommand>),
    /// Tunings: a law's gains searched on the simulation twin (CMA-ES, then Nelder–Mead).
    #[command(subcommand)]
    Tune(Box<TuneCommand>),
    /// The presets tunings stored (`controllers create --preset NAME` uses one).
    #[command(subcommand)]
    Presets(PresetsCommand),
    /// Shell completions.
    Completions {
        /// bash, zsh, fish, elvish or powershell.
        shell: clap_complete::Shell,
    },
}

#[derive(Subcommand, Debug)]
pub enum RigsCommand {
    /// Every rig.
    List,
    /// One rig in full.
    Describe {
        /// Rig id.
        rig: String,
    },
}

#[derive(Subcommand, Debug)]
pub enum ControllersCommand {
    /// Creates a controller from a law's Table 2 preset, from a tuning's preset, or
    /// (`--law custom --module FILE.wasm`) from a WebAssembly module of your own.
    Create {
        /// Rig id.
        #[arg(long, default_value = "sim0")]
        rig: String,
        /// The law, with its Table 2 gains; `custom`: the module given by --module.
        #[arg(
            long,
            value_enum,
            required_unless_present = "preset",
            conflicts_with = "preset"
        )]
        law: Option<Law>,
        /// A preset a tuning stored (`ckcmctl presets list`): its gains and options.
        #[arg(long)]
        preset: Option<String>,
        /// sign, sat:PHI or tanh:PHI (sliding-mode laws).
        #[arg(long, default_value = "sign", value_parser = values::switching)]
        switching: pb::Switching,
        #[command(flatten)]
        custom: CustomLawArgs,
    },
    /// One controller (a custom law's module digest, parameters and dry run too).
    #[command(visible_alias = "describe")]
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
        /// exponent (p1, q1, p2, q2), period_s, or switching=sign|sat:PHI|tanh:PHI; for
        /// a custom law, one of its module's parameters, or fuel_per_tick.
        #[arg(long = "set", required_unless_present = "module")]
        assignments: Vec<String>,
        /// A custom law's new module (a .wasm file), swapped in with its parameters:
        /// dry-run first, then, while running, at a tick boundary.
        #[arg(long)]
        module: Option<std::path::PathBuf>,
    },
    /// Deletes a controller that is not running.
    Delete {
        /// Controller id.
        controller: String,
    },
}

/// The options of `controllers create --law custom`.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct CustomLawArgs {
    /// The custom law's WebAssembly module (ckcm-law ABI 1; at most 1 MiB).
    #[arg(long)]
    pub module: Option<std::path::PathBuf>,
    /// NAME=VALUE: a parameter the module declares (repeat; undeclared names and
    /// values out of the declared range are refused; an absent one takes its default).
    #[arg(long = "param", value_name = "NAME=VALUE")]
    pub params: Vec<String>,
    /// The module's budget per tick, in fuel units (0: the daemon's default).
    #[arg(long, default_value_t = 0)]
    pub fuel_per_tick: u64,
    /// The control period of a custom law, s (Table 2's L by default).
    #[arg(long, default_value_t = ckcm_control::params::PAPER_PERIOD_S)]
    pub period: f64,
}

/// `--duration`, the run length of `runs start` and of each of `paper`'s runs.
#[derive(clap::Args, Debug, Clone, Copy)]
pub struct RunLength {
    /// Run length, s.
    #[arg(long, default_value_t = 20.0)]
    pub duration: f64,
}

#[derive(Subcommand, Debug)]
pub enum RunsCommand {
    /// Starts a run.
    Start {
        /// Controller id.
        #[arg(long)]
        controller: String,
        #[command(flatten)]
        trajectory: Box<TrajectoryArgs>,
        #[command(flatten)]
        length: RunLength,
        /// The run's clock.
        #[arg(long, value_enum, default_value_t = Clock::Accelerated)]
        clock: Clock,
        /// Heartbeat window, s (0: the daemon's default). A REALTIME run halts when no
        /// heartbeat comes for this long: `--follow` (or `runs follow`) keeps it alive.
        #[arg(long, default_value_t = 0.0)]
        heartbeat_window: f64,
        #[command(flatten)]
        simulation: Box<SimulationArgs>,
        /// Then follow the run as `runs follow` does, heartbeating it from the start,
        /// until it ends; exit 3 if it ended in a fault.
        #[arg(long)]
        follow: bool,
        /// With --follow: every k-th tick.
        #[arg(long, default_value_t = 100, requires = "follow")]
        decimation: u32,
    },
    /// Stops a run.
    Stop {
        /// Run id (`latest`: the newest run).
        run: String,
    },
    /// One run.
    Get {
        /// Run id (`latest`: the newest run).
        run: String,
    },
    /// Runs, oldest first, every page (or the first --limit).
    List {
        /// At most this many runs.
        #[arg(long)]
        limit: Option<u64>,
        /// Only this rig's runs.
        #[arg(long)]
        rig: Option<String>,
        /// Only runs in this state.
        #[arg(long, value_enum)]
        state: Option<RunStateArg>,
        /// Newest first.
        #[arg(long)]
        newest: bool,
    },
    /// Deletes an ended or interrupted run: its recording and its entry.
    Delete {
        /// Run id (`latest`: the newest run).
        run: String,
    },
    /// Feeds a `streamed` run its setpoints from `t,x,y` lines (header optional; t on
    /// the run's clock, s; x, y m), in batches; prints each refused point with its line;
    /// waits for the run's end. Exit 0 if every point was accepted and the run
    /// COMPLETED; 1 if a point was refused; 3 if the run ended otherwise. The end of the
    /// input closes the stream (the run completes at its last point); a bad line cuts
    /// it (the run ends SETPOINTS_STARVED) and exits 2. docs/setpoints.md.
    Stream {
        /// Run id (`latest`: the newest run).
        run: String,
        /// The points: a file, or `-` for stdin (streamed as lines arrive).
        #[arg(long, value_name = "FILE|-")]
        csv: PathBuf,
    },
    /// Waits until a run has ended.
    Wait {
        /// Run id (`latest`: the newest run).
        run: String,
    },
    /// Shows a run live — a progress bar (ACCELERATED) or live error figures (REALTIME)
    /// on a terminal, one line per batch otherwise — and its final metrics at the end;
    /// heartbeats it while it follows; exit 3 if the run ended in a fault (any end but
    /// COMPLETED and STOPPED).
    Follow {
        /// Run id (`latest`: the newest run).
        run: String,
        /// Every k-th tick.
        #[arg(long, default_value_t = 100)]
        decimation: u32,
        /// Start from tick 0.
        #[arg(long)]
        from_start: bool,
    },
}

/// The text format of `ckcmctl recordings export`.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum ExportFormat {
    /// CSV: a header, then one line per tick.
    Csv,
    /// JSON Lines: the manifest, every sample and event, the end.
    Jsonl,
}

/// `runs list --state`.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum RunStateArg {
    /// Going.
    Running,
    /// Ended (with an end record).
    Ended,
    /// Its daemon was killed mid-run.
    Interrupted,
}

#[derive(Subcommand, Debug)]
pub enum RecordingsCommand {
    /// Writes a run's recording as CSV or JSON Lines (to stdout, or --out FILE), as it
    /// arrives.
    Export {
        /// Run id.
        run: String,
        /// `csv` (one line per tick) or `jsonl` (the events and samples, docs/recordings.md).
        #[arg(long, value_enum, default_value_t = ExportFormat::Csv)]
        format: ExportFormat,
        /// Output file.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Downloads a run's MCAP recording file, byte for byte (open it in Foxglove, or read
    /// it with Python's `mcap` package). The file appears at --out only when complete.
    Download {
        /// Run id.
        run: String,
        /// Output file (refused if it exists).
        #[arg(long)]
        out: PathBuf,
    },
}

/// `ckcmctl replay RUN`.
#[derive(clap::Args, Debug)]
pub struct ReplayArgs {
    /// Run id.
    pub run: String,
    /// Replay this MCAP file (from `recordings download`) instead of downloading the
    /// run's recording; no daemon is contacted.
    #[arg(long)]
    pub file: Option<PathBuf>,
}

/// `ckcmctl paper`: the comparison's modelling choices, each applied to all five laws.
#[derive(clap::Args, Debug)]
pub struct PaperArgs {
    /// Rig to run on.
    #[arg(long, default_value = "sim0")]
    pub rig: String,
    /// Print the JSON document of the offline example instead of the tables.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub length: RunLength,
    /// Control period, s.
    #[arg(long, default_value_t = 9.999e-4)]
    pub period: f64,
    #[command(flatten)]
    pub trajectory: TrajectoryArgs,
    /// Synchronization matrix.
    #[arg(long, value_enum, default_value_t = Sync::Cyclic)]
    pub sync: Sync,
    /// Source of the error rate ė.
    #[arg(long, value_enum, default_value_t = Velocity::Measured)]
    pub velocity: Velocity,
    /// sign, sat:PHI or tanh:PHI.
    #[arg(long, default_value = "sign", value_parser = values::switching)]
    pub switching: pb::Switching,
    #[command(flatten)]
    pub simulation: SimulationArgs,
    /// Also write Figures 5-9 (SVG and PNG) into this directory.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// `ckcmctl estop`.
#[derive(clap::Args, Debug)]
pub struct EstopArgs {
    /// The rig; every rig when left out.
    pub rig: Option<String>,
    /// Who presses it, for the record (the token's name wins when there is one).
    #[arg(long, default_value = "ckcmctl")]
    pub by: String,
}

/// `ckcmctl reset`.
#[derive(clap::Args, Debug)]
pub struct ResetArgs {
    /// The rig.
    pub rig: String,
    /// Who resets it, for the record.
    #[arg(long, default_value = "ckcmctl")]
    pub by: String,
}

/// What `lease acquire` and `lease hold` ask for.
#[derive(clap::Args, Debug)]
pub struct AcquireArgs {
    /// The rig.
    pub rig: String,
    /// Seconds without a retain before it goes stale (0: the daemon's default). Not
    /// `--timeout`: that is the global call timeout.
    #[arg(long, default_value_t = 0.0)]
    pub lease_timeout: f64,
    /// Take a live lease from its holder (its runs halt LEASE_REVOKED).
    #[arg(long)]
    pub take_over: bool,
    /// Holder name, for the record (the token's name wins when there is one).
    #[arg(long, default_value = "ckcmctl")]
    pub holder: String,
}

/// `ckcmctl lease …`.
#[derive(Subcommand, Debug)]
pub enum LeaseCommand {
    /// Acquires a rig's lease and prints its id (pass it as --lease or CKCM_LEASE).
    Acquire(AcquireArgs),
    /// Keeps a lease alive once.
    Retain {
        /// Lease id.
        lease: String,
    },
    /// Gives a lease back.
    Release {
        /// Lease id.
        lease: String,
    },
    /// Acquires a rig's lease and retains it until interrupted (Ctrl-C), then releases it.
    Hold(AcquireArgs),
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
            Command::Lease(LeaseCommand::Acquire(a)) => assert_eq!(a.lease_timeout, 0.0),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn the_clap_tree_is_consistent() {
        Cli::command().debug_assert();
    }

    /// Enum flags are checked by clap: a bad value is a usage error before any
    /// connection, and the defaults are the ones the help states.
    #[test]
    fn enum_flags_parse_their_names_and_reject_others() {
        use clap::error::ErrorKind::{InvalidValue, ValueValidation};
        let paper = |args: &[&str]| {
            Cli::try_parse_from(["ckcmctl", "paper"].iter().chain(args)).map(|cli| {
                match cli.command {
                    Command::Paper(p) => *p,
                    other => panic!("{other:?}"),
                }
            })
        };
        let p = paper(&[]).unwrap();
        assert_eq!((p.sync, p.velocity), (Sync::Cyclic, Velocity::Measured));
        assert_eq!(p.switching.kind, pb::switching::Kind::Sign as i32);
        assert_eq!((p.length.duration, p.period), (20.0, 9.999e-4));
        let p = paper(&["--sync", "tridiagonal", "--velocity", "difference"]).unwrap();
        assert_eq!(
            (p.sync, p.velocity),
            (Sync::Tridiagonal, Velocity::Difference)
        );
        for bad in [
            &["--sync", "x"][..],
            &["--velocity", "y"],
            &["--switching", "sat:-1"],
            &["--trajectory", "spiral"],
        ] {
            let e = paper(bad).unwrap_err();
            // A value enum's unknown name, or a value its parser refused.
            assert!(
                matches!(e.kind(), InvalidValue | ValueValidation),
                "{bad:?}: {:?}",
                e.kind()
            );
            assert_eq!(e.exit_code(), 2, "{bad:?}");
        }
        let e = Cli::try_parse_from(["ckcmctl", "controllers", "create", "--law", "bogus"])
            .unwrap_err();
        assert_eq!(e.kind(), InvalidValue);
        let cli = Cli::try_parse_from(["ckcmctl", "runs", "start", "--controller", "c"]).unwrap();
        let Command::Runs(RunsCommand::Start { clock, length, .. }) = cli.command else {
            panic!("not runs start")
        };
        assert_eq!((clock, length.duration), (Clock::Accelerated, 20.0));
    }
}
