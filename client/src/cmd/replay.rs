//! `ckcmctl replay RUN`: re-simulates a simulated-rig run offline from its recording —
//! downloaded from the daemon into a temporary file, or `--file run.mcap` — with
//! ckcm-recording's replay, and says whether every sample matches bit for bit (exit 0),
//! or where the first one differs (exit 1).

use crate::stdout::outln;
use std::path::{Path, PathBuf};

use ckcm_recording::replay::{ReplayReport, replay as resimulate};
use serde_json::json;

use super::recordings::download_to;
use super::session::Session;
use crate::cli::ReplayArgs;
use crate::failure::Failure;
use crate::output::print_json;

/// `ckcmctl replay`: with `--file`, that file (no session needed); otherwise the run's
/// recording, downloaded through `session`.
pub async fn replay(
    session: Option<&Session>,
    args: &ReplayArgs,
    json: bool,
) -> Result<(), Failure> {
    let report = match (&args.file, session) {
        (Some(file), _) => replay_file(&args.run, file, "--file")?,
        (None, Some(session)) => {
            let run = session.resolve_run(&args.run).await?;
            let temporary = TemporaryFile::for_run(&run);
            download_to(session, &run, &temporary.0).await?;
            replay_file(&run, &temporary.0, "the downloaded recording")?
        }
        (None, None) => unreachable!("`run` gives a session to a replay without --file"),
    };
    print_report(&report, json);
    match &report.mismatch {
        None => Ok(()),
        Some(m) => Err(Failure::Other(format!(
            "replay {}: the recording is not reproduced (first mismatch at tick {}, {})",
            report.run_id, m.tick, m.field
        ))),
    }
}

/// Reads `path` (named `what` in errors), checks it is `run`'s, and re-simulates it.
fn replay_file(run: &str, path: &Path, what: &str) -> Result<ReplayReport, Failure> {
    let recording = ckcm_recording::read(path)
        .map_err(|e| Failure::Other(format!("{what} {}: {e}", path.display())))?;
    if recording.manifest.identity.run_id != run {
        return Err(Failure::Other(format!(
            "{what} {} holds run `{}`, not `{run}`",
            path.display(),
            recording.manifest.identity.run_id
        )));
    }
    resimulate(&recording).map_err(|e| Failure::Other(format!("replay: {e}")))
}

fn print_report(report: &ReplayReport, json: bool) {
    let run = &report.run_id;
    if json {
        print_json(&json!({
            "run_id": run,
            "samples": report.recorded,
            "compared": report.compared,
            "updates": report.updates,
            "halts_injected": report.halts_injected,
            "complete": report.complete,
            "match": report.matches(),
            "mismatch": report.mismatch.as_ref().map(|m| json!({
                "tick": m.tick,
                "field": m.field,
                "recorded": m.recorded,
                "replayed": m.replayed,
            })),
        }));
        return;
    }
    let interrupted = if report.complete {
        ""
    } else {
        " (an interrupted recording: replayed up to its last sample)"
    };
    match &report.mismatch {
        None => outln!(
            "replay {run}: {} samples, all match{interrupted}",
            report.recorded
        ),
        Some(m) => outln!(
            "replay {run}: mismatch at tick {}, {}: recorded {}, replayed {} ({} of {} samples matched before it){interrupted}",
            m.tick,
            m.field,
            m.recorded,
            m.replayed,
            report.compared,
            report.recorded
        ),
    }
}

/// A file in the temporary directory, removed when dropped (a recording can be hundreds
/// of MB: it is not held in memory as bytes).
struct TemporaryFile(PathBuf);

impl TemporaryFile {
    fn for_run(run: &str) -> Self {
        let name: String = run
            .chars()
            .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
            .collect();
        TemporaryFile(
            std::env::temp_dir().join(format!("ckcmctl-replay-{}-{name}.mcap", std::process::id())),
        )
    }
}

impl Drop for TemporaryFile {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}
