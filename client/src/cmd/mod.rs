//! The handlers of ckcmctl's subcommands, one file per command group, and what they
//! share: the [`Session`] (the channel, the call timeout, the lease, the output form).

pub mod controllers;
pub mod health;
pub mod paper;
pub mod plot;
pub mod recordings;
pub mod rigs;
pub mod runs;
pub mod safety;

use std::time::Duration;

use clap::CommandFactory;

use crate::cli::{Cli, Command};
use crate::connect::{Ch, connect_to};
use crate::failure::Failure;
use crate::output::Format;

/// A connected command's context.
pub struct Session {
    /// The channel to the daemon.
    pub channel: Ch,
    /// The --server address, as given.
    pub server: String,
    /// --timeout, s.
    timeout_s: f64,
    /// --lease, sent with the commands that act on a leased rig.
    lease: Option<String>,
    /// `--output json`: one JSON document instead of text for people.
    pub json: bool,
}

impl Session {
    /// Bounds one unary call by --timeout.
    pub async fn call<T>(
        &self,
        fut: impl Future<Output = Result<tonic::Response<T>, tonic::Status>>,
    ) -> Result<T, Failure> {
        let limit = Duration::from_secs_f64(self.timeout_s.max(0.001));
        match tokio::time::timeout(limit, fut).await {
            Ok(reply) => Ok(reply?.into_inner()),
            Err(_) => Err(Failure::Server(tonic::Status::deadline_exceeded(format!(
                "no answer within {} s (--timeout)",
                self.timeout_s
            )))),
        }
    }

    /// The lease id to send (empty: none).
    pub fn lease_id(&self) -> String {
        self.lease.clone().unwrap_or_default()
    }
}

/// Runs the command the user gave.
pub async fn run(cli: Cli, server_named: bool) -> Result<(), Failure> {
    let json = cli.output == Format::Json;
    match cli.command {
        Command::Completions { shell } => {
            clap_complete::generate(
                shell,
                &mut Cli::command(),
                "ckcmctl",
                &mut std::io::stdout(),
            );
            Ok(())
        }
        // `paper` connects by itself: it may start a private daemon.
        Command::Paper(args) => {
            paper::paper(&cli.connection, cli.timeout, server_named, &args, json).await
        }
        command => {
            let channel = connect_to(&cli.connection, &cli.connection.server, cli.timeout).await?;
            let session = Session {
                channel,
                server: cli.connection.server,
                timeout_s: cli.timeout,
                lease: cli.lease,
                json,
            };
            dispatch(&session, command).await
        }
    }
}

async fn dispatch(session: &Session, command: Command) -> Result<(), Failure> {
    match command {
        Command::Health => health::health(session).await,
        Command::Rigs(c) => rigs::rigs(session, &c).await,
        Command::Controllers(c) => controllers::controllers(session, &c).await,
        Command::Runs(c) => runs::runs(session, &c).await,
        Command::Recordings(c) => recordings::recordings(session, &c).await,
        Command::Plot { runs, out } => plot::plot(session, &runs, &out).await,
        Command::Estop(a) => safety::estop(session, &a).await,
        Command::Reset(a) => safety::reset(session, &a).await,
        Command::Lease(c) => safety::lease(session, &c).await,
        Command::Paper(_) | Command::Completions { .. } => {
            unreachable!("`run` handles the commands that need no session")
        }
    }
}
