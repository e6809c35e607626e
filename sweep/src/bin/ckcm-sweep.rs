//! ckcm-sweep: runs one shard of a sweep plan (or all of it) on this machine's cores and
//! writes its results file; no daemon, no network. Made for a Kubernetes Indexed Job:
//! the shard defaults to `JOB_COMPLETION_INDEX`. Exit 0 done, 64 bad usage or plan,
//! 1 failure.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use anyhow::Context;
use ckcm_sweep::plan::CheckedPlan;
use ckcm_sweep::results::{self, Header, ResultsReader};
use ckcm_sweep::{SweepPlan, pool};
use clap::Parser;

#[derive(Parser)]
#[command(
    name = "ckcm-sweep",
    version,
    about = "Run one shard of a ckcm sweep plan (no daemon, no network)"
)]
struct Args {
    /// The plan file (written by `ckcmctl sweep plan`).
    #[arg(long)]
    plan: PathBuf,
    /// Which shard, 0-based (a Kubernetes Indexed Job sets JOB_COMPLETION_INDEX).
    #[arg(long, env = "JOB_COMPLETION_INDEX", conflicts_with = "all")]
    shard: Option<u64>,
    /// Run every point into one results file (`results.jsonl`) instead of one shard.
    #[arg(long)]
    all: bool,
    /// Where to write (default: the plan file's directory).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Worker threads (default: every core this process may use).
    #[arg(long)]
    workers: Option<usize>,
}

enum Failure {
    Usage(String),
    Run(anyhow::Error),
}

fn main() -> ExitCode {
    let args = Args::parse();
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Usage(message)) => {
            eprintln!("ckcm-sweep: {message}");
            ExitCode::from(64)
        }
        Err(Failure::Run(e)) => {
            eprintln!("ckcm-sweep: {e:#}");
            ExitCode::from(1)
        }
    }
}

fn read_plan(path: &Path) -> Result<CheckedPlan, Failure> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| Failure::Usage(format!("--plan {}: {e}", path.display())))?;
    let plan: SweepPlan = serde_json::from_str(&text)
        .map_err(|e| Failure::Usage(format!("--plan {}: not a sweep plan: {e}", path.display())))?;
    plan.check()
        .map_err(|e| Failure::Usage(format!("--plan {}: {e}", path.display())))
}

fn run(args: &Args) -> Result<(), Failure> {
    let plan = read_plan(&args.plan)?;
    let workers = match args.workers {
        Some(0) => return Err(Failure::Usage("--workers: must be ≥ 1, got 0".into())),
        Some(n) => n,
        None => pool::default_workers(),
    };
    let dir = match &args.out {
        Some(dir) => dir.clone(),
        None => args
            .plan
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_else(|| PathBuf::from(".")),
    };
    let shards = plan.plan().shards;
    let (label, range, path) = if args.all {
        ("all".to_owned(), 0..plan.len(), dir.join("results.jsonl"))
    } else {
        let shard = match args.shard {
            Some(s) => s,
            None if shards == 1 => 0,
            None => {
                return Err(Failure::Usage(format!(
                    "--shard: the plan has {shards} shards; name one (or set JOB_COMPLETION_INDEX), or give --all"
                )));
            }
        };
        let range = plan.shard_range(shard).ok_or_else(|| {
            Failure::Usage(format!(
                "--shard: must be below the plan's {shards} shards, got {shard}"
            ))
        })?;
        (
            format!("shard {shard}"),
            range,
            results::shard_file(&dir, shard),
        )
    };
    std::fs::create_dir_all(&dir)
        .with_context(|| format!("--out {}", dir.display()))
        .map_err(Failure::Run)?;
    if let Ok((header, _)) = ResultsReader::open(&path)
        && header == Header::new(&plan, range.clone())
    {
        println!("ckcm-sweep: {label} already complete in {}", path.display());
        return Ok(());
    }
    let partial = results::partial_path(&path);
    if partial.exists() {
        eprintln!(
            "ckcm-sweep: {} is left from an earlier attempt; starting {label} again",
            partial.display()
        );
        std::fs::remove_file(&partial)
            .with_context(|| format!("removing {}", partial.display()))
            .map_err(Failure::Run)?;
    }
    let started = Instant::now();
    let cancel = Arc::new(AtomicBool::new(false));
    let mut counts = [0u64; 4];
    let mut ticks = 0u64;
    let written = results::run_to_file(&plan, range.clone(), workers, &cancel, &path, |row| {
        ticks += row.ticks;
        let slot = match row.outcome.word() {
            "completed" => 0,
            "halted" => 1,
            "faulted" => 2,
            _ => 3,
        };
        counts[slot] += 1;
    })
    .map_err(|e| Failure::Run(e.into()))?
    .ok_or_else(|| Failure::Run(anyhow::anyhow!("{label} was cancelled")))?;
    let seconds = started.elapsed().as_secs_f64();
    println!(
        "ckcm-sweep: {label}: points {}..{} on {workers} workers: {} completed, {} halted, {} faulted, {} invalid; {ticks} ticks in {seconds:.3} s ({:.0} ticks/s) → {}",
        range.start,
        range.end,
        counts[0],
        counts[1],
        counts[2],
        counts[3],
        ticks as f64 / seconds.max(1e-9),
        written.display()
    );
    Ok(())
}
