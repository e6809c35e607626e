//! Offline reproduction of the paper's Tables 3-5: the five laws with Table 2's gains on
//! the simulated 2-DOF CKCM, no daemon involved; the laws run side by side on every core
//! (`--workers 1`: one after another).
//!
//! `cargo run --release -p ckcm-engine --example paper -- --json`

use anyhow::Result;
use ckcm_control::{Switching, SyncKind, VelocitySource};
use ckcm_engine::pool::default_workers;
use ckcm_engine::reproduction::{PaperOptions, PaperTrajectory, render_tables, run_paper_on};
use clap::Parser;

/// Runs LINEAR, TDE-LINEAR, Syn-TDE-LINEAR, Syn-TDE-SMC and Syn-TDE-NFTSMC on (52) and
/// prints Tables 3-5 next to the paper's values (or one JSON object with --json).
#[derive(Parser, Debug)]
#[command(version, about)]
struct Args {
    /// Print one JSON object instead of the tables.
    #[arg(long)]
    json: bool,
    /// Run length, s.
    #[arg(long, default_value_t = 20.0)]
    duration: f64,
    /// Control period = TDE delay L, s.
    #[arg(long, default_value_t = 9.999e-4)]
    period: f64,
    /// RK4 substeps per control period.
    #[arg(long, default_value_t = 10)]
    substeps: u32,
    /// Desired path: `paper` (52) as printed, or `circle` (the true circle).
    #[arg(long, default_value = "paper")]
    trajectory: PaperTrajectory,
    /// Synchronization matrix: `cyclic` (12) or `tridiagonal`.
    #[arg(long, default_value = "cyclic")]
    sync: SyncKind,
    /// Source of ė: `measured` plant velocity or backward `difference`.
    #[arg(long, default_value = "measured")]
    velocity: VelocitySource,
    /// Switching function of the sliding-mode laws: `sign`, `sat:PHI` or `tanh:PHI`.
    #[arg(long, default_value = "sign")]
    switching: Switching,
    /// Worker threads, one law each (default: every core).
    #[arg(long)]
    workers: Option<usize>,
}

fn main() -> Result<()> {
    let args = Args::parse();
    let options = PaperOptions {
        duration_s: args.duration,
        period_s: args.period,
        substeps: args.substeps,
        trajectory: args.trajectory,
        sync: args.sync,
        velocity: args.velocity,
        switching: args.switching,
    };
    let report = run_paper_on(&options, args.workers.unwrap_or_else(default_workers))?;
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        print!("{}", render_tables(&report));
    }
    Ok(())
}
