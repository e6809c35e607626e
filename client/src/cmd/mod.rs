//! The handlers of ckcmctl's subcommands, one file per command group, and the dispatch
//! to them. What the handlers share is [`session::Session`] (the channel, the call
//! timeout, the lease, the output form); they import it, never this module.

pub mod controllers;
pub mod health;
pub mod paper;
pub mod plot;
pub mod recordings;
pub mod replay;
pub mod rigs;
pub mod runs;
pub mod safety;
pub mod session;
pub mod stream;
pub mod sweep;
pub mod sweep_plot;
pub mod tune;

use clap::CommandFactory;

use crate::cli::{Cli, Command};
use crate::connect::connect_to;
use crate::failure::Failure;
use crate::output::Format;
use session::Session;

/// Runs the command the user gave.
pub async fn run(cli: Cli, server_named: bool) -> Result<(), Failure> {
    let json = cli.output == Format::Json;
    match cli.command {
        Command::Completions { shell } => {
            clap_complete::generate(
                shell,
                &mut Cli::command(),
                "ckcmctl",
                &mut crate::stdout::Stdout,
            );
            Ok(())
        }
        // `paper` connects by itself: it may start a private daemon.
        Command::Paper(args) => {
            paper::paper(&cli.connection, cli.timeout, server_named, &args, json).await
        }
        // `sweep reduce` joins local files: no daemon needed.
        Command::Sweep(c) if matches!(*c, crate::cli::SweepCommand::Reduce { .. }) => {
            let crate::cli::SweepCommand::Reduce { dir, plan, out } = *c else {
                unreachable!("matched above")
            };
            sweep::reduce(&plan, &dir, &out, json)
        }
        // `sweep plot` draws local files: no daemon needed.
        Command::Sweep(c) if matches!(*c, crate::cli::SweepCommand::Plot { .. }) => {
            let crate::cli::SweepCommand::Plot {
                files,
                x,
                metric,
                rows,
                title,
                out,
                log_x,
            } = *c
            else {
                unreachable!("matched above")
            };
            let request = sweep_plot::PlotRequest {
                files: &files,
                x: &x,
                metric: &metric,
                rows,
                title: &title,
                out: &out,
                log_x,
            };
            sweep_plot::plot(request, json)
        }
        // `sweep plan` may start a private daemon, as `paper` does.
        Command::Sweep(c) if matches!(*c, crate::cli::SweepCommand::Plan { .. }) => {
            let (channel, local) =
                paper::connect_or_local(&cli.connection, cli.timeout, server_named).await?;
            let session = Session {
                channel,
                server: cli.connection.server,
                timeout_s: cli.timeout,
                lease: cli.lease,
                json,
            };
            let outcome = sweep::sweep(&session, &c).await;
            if let Some(local) = local {
                local.stop().await;
            }
            outcome
        }
        // `replay --file` reads a local file: no daemon needed.
        Command::Replay(args) if args.file.is_some() => replay::replay(None, &args, json).await,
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
        Command::Replay(args) => replay::replay(Some(session), &args, session.json).await,
        Command::Plot { runs, out } => plot::plot(session, &runs, &out).await,
        Command::Estop(a) => safety::estop(session, &a).await,
        Command::Reset(a) => safety::reset(session, &a).await,
        Command::Lease(c) => safety::lease(session, &c).await,
        Command::Sweep(c) => sweep::sweep(session, &c).await,
        Command::Tune(c) => tune::tune(session, &c).await,
        Command::Presets(c) => tune::presets(session, &c).await,
        Command::Paper(_) | Command::Completions { .. } => {
            unreachable!("`run` handles the commands that need no session")
        }
    }
}
