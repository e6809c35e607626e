//! `ckcmctl`: the thin command-line client of the ckcm daemon. Every API operation is a
//! subcommand; tables for people, `--output json` for scripts (one document per
//! command). Exit codes: 0 success, 1 a server error (its status code name and message
//! are printed), 2 a usage error.

mod cli;
mod cmd;
mod connect;
mod failure;
mod figures;
mod follow;
mod job_spec;
mod local_daemon;
mod output;
mod run_lines;
mod stdout;
mod sweep_spec;
mod text;
mod tune_spec;
mod units;

use std::process::ExitCode;

fn main() -> ExitCode {
    let (cli, server_named) = cli::Cli::parse_args();
    let runtime = match tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
    {
        Ok(runtime) => runtime,
        Err(e) => {
            eprintln!("error: cannot start the runtime: {e}");
            return ExitCode::from(1);
        }
    };
    let plaintext = cli.connection.server.starts_with("http://");
    match runtime.block_on(cmd::run(cli, server_named)) {
        Ok(()) => ExitCode::SUCCESS,
        Err(failure) => {
            eprintln!("{}", connect::render(&failure, plaintext));
            ExitCode::from(failure.exit_code())
        }
    }
}
