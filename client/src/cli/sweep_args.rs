//! The arguments of `ckcmctl sweep`, `tune` and `presets`: the spec file and trajectory
//! of a sweep or tuning, and each subcommand's flags.

use std::path::PathBuf;

use clap::Subcommand;

use super::ExportFormat;
use super::run_args::TrajectoryArgs;

/// The spec file of a sweep and the trajectory of its points.
#[derive(clap::Args, Debug)]
pub struct SweepSpecArgs {
    /// The spec file: TOML (JSON if it ends in .json), docs/tuning.md.
    pub spec: PathBuf,
    #[command(flatten)]
    pub trajectory: Box<TrajectoryArgs>,
}

/// `ckcmctl sweep …`.
#[derive(Subcommand, Debug)]
pub enum SweepCommand {
    /// Starts a sweep from a spec file.
    Start {
        #[command(flatten)]
        spec: SweepSpecArgs,
        /// Worker threads (0: the daemon's sweep.workers).
        #[arg(long, default_value_t = 0)]
        workers: u32,
        /// Follow it to its end (as `sweep watch`).
        #[arg(long)]
        follow: bool,
        /// Record every tick of every point (one MCAP recording per point in the
        /// daemon's DATA_DIR/sweeps/ID/; `ckcmctl replay --file` reads one).
        #[arg(long)]
        record: bool,
    },
    /// Writes the plan `ckcm-sweep` runs (a Kubernetes Indexed Job's shards), resolved by
    /// the daemon as a sweep would be; with no --server and none answering, by a private
    /// ckcmd.
    Plan {
        #[command(flatten)]
        spec: SweepSpecArgs,
        /// How many shards.
        #[arg(long, default_value_t = 1)]
        shards: u64,
        /// The plan file to write (refused if it exists).
        #[arg(long)]
        out: PathBuf,
    },
    /// Joins the shard files `ckcm-sweep` wrote (shard-0.jsonl …) into one results file,
    /// byte for byte the file of the whole plan on one machine. No daemon.
    Reduce {
        /// The shards' directory.
        dir: PathBuf,
        /// The plan they ran.
        #[arg(long)]
        plan: PathBuf,
        /// The results file to write (refused if it exists).
        #[arg(long)]
        out: PathBuf,
    },
    /// Draws a metric (mean over the joints, log scale) against an axis from results
    /// files (a download, `ckcm-sweep`'s output, a reduce), one line per file and value
    /// of the other axes, x in log for log-spaced values, as OUT.svg and OUT.png. No
    /// daemon.
    Plot {
        /// Results files.
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// The axis on x (a target of the files' sweeps).
        #[arg(long)]
        x: String,
        /// aate_mm, aase_mm, aace_mm, aaee_n, rms_e_mm, max_abs_e_mm or chattering_n.
        #[arg(long, default_value = "aate_mm")]
        metric: String,
        /// Only rows FIRST..END (point indices).
        #[arg(long, value_parser = rows)]
        rows: Option<std::ops::Range<u64>>,
        /// The figure's title.
        #[arg(long, default_value = "")]
        title: String,
        /// Output path without extension (OUT.svg and OUT.png are written).
        #[arg(long)]
        out: PathBuf,
        /// x on a log scale (without it: when the x values are log-spaced).
        #[arg(long)]
        log_x: bool,
    },
    /// Every sweep, newest first.
    List,
    /// One sweep.
    Get {
        /// Sweep id.
        sweep: String,
    },
    /// Cancels a sweep (its rows done are kept).
    Cancel {
        /// Sweep id.
        sweep: String,
    },
    /// Follows a sweep to its end (JSON: one row a line).
    Watch {
        /// Sweep id.
        sweep: String,
        /// The first row wanted.
        #[arg(long, default_value_t = 0)]
        from: u64,
    },
    /// Writes a sweep's rows as CSV (to stdout or --out), or its stored JSON Lines file.
    Export {
        /// Sweep id.
        sweep: String,
        /// `csv` (a line per point) or `jsonl` (the stored results file; needs --out).
        #[arg(long, value_enum, default_value_t = ExportFormat::Csv)]
        format: ExportFormat,
        /// Output file.
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

/// `FIRST..END`, the rows of `sweep plot --rows`.
fn rows(text: &str) -> Result<std::ops::Range<u64>, String> {
    let (a, b) = text
        .split_once("..")
        .ok_or_else(|| format!("expected FIRST..END, got `{text}`"))?;
    let parse = |v: &str| {
        v.parse::<u64>()
            .map_err(|_| format!("expected FIRST..END with whole numbers, got `{text}`"))
    };
    Ok(parse(a)?..parse(b)?)
}

/// `ckcmctl tune …`.
#[derive(Subcommand, Debug)]
pub enum TuneCommand {
    /// Starts a tuning from a spec file (docs/tuning.md).
    Start {
        #[command(flatten)]
        spec: SweepSpecArgs,
        /// Worker threads (0: the daemon's sweep.workers).
        #[arg(long, default_value_t = 0)]
        workers: u32,
        /// Follow it to its end, printing each new best.
        #[arg(long)]
        follow: bool,
    },
    /// Every tuning, newest first.
    List,
    /// One tuning, with its values and its last steps (JSON).
    Get {
        /// Tuning id.
        tuning: String,
    },
    /// Cancels a tuning (no preset is stored).
    Cancel {
        /// Tuning id.
        tuning: String,
    },
}

/// `ckcmctl presets …`.
#[derive(Subcommand, Debug)]
pub enum PresetsCommand {
    /// Every stored preset.
    List,
    /// One preset: its gains, scores and the objective's history.
    Get {
        /// Preset name.
        name: String,
    },
    /// Deletes a preset (controllers made from it keep their gains).
    Delete {
        /// Preset name.
        name: String,
    },
}
