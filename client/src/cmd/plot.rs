//! `ckcmctl plot` and `paper --out`: reads ended runs' recordings over gRPC and draws
//! the figures of [`crate::figures`] from them.

use crate::stdout::out;
use std::path::Path;

use ckcm_proto::v1 as pb;
use pb::recording_service_client::RecordingServiceClient;
use pb::run_service_client::RunServiceClient;
use serde_json::{Value, json};

use super::session::Session;
use crate::connect::Ch;
use crate::failure::Failure;
use crate::figures::{self, FigureFile, Series};
use crate::output::{self, print_json};

/// `ckcmctl plot RUN… --out DIR`.
pub async fn plot(s: &Session, ids: &[String], out: &Path) -> Result<(), Failure> {
    let mut resolved = Vec::with_capacity(ids.len());
    for id in ids {
        resolved.push(s.resolve_run(id).await?);
    }
    let runs = get_runs(&s.channel, &resolved).await?;
    let files = plot_runs(&s.channel, &runs, out).await?;
    if s.json {
        print_json(&json!({"files": files_json(&files)}));
    } else {
        out!("{}", files_text(&files));
    }
    Ok(())
}

/// Every recorded sample of one ended run.
async fn recorded_series(ch: &Ch, run: &pb::Run, label: &str) -> Result<Series, Failure> {
    let run_id = run.id.as_str();
    let mut stream = RecordingServiceClient::new(ch.clone())
        .read_recording(pb::ReadRecordingRequest {
            run_id: run_id.to_owned(),
        })
        .await?
        .into_inner();
    let mut series = Series::new(label, law_place(run.law));
    while let Some(batch) = stream.message().await? {
        for s in &batch.samples {
            series.push(s);
        }
    }
    Ok(series)
}

/// The place of a law in the paper's order (its colour on the figures); past the five
/// for a law this client does not know.
fn law_place(law: i32) -> usize {
    output::LAWS
        .iter()
        .position(|(l, _)| *l as i32 == law)
        .unwrap_or(output::LAWS.len())
}

/// The legend label of a run: its law, with the run id when two runs share a law.
fn labels(runs: &[pb::Run]) -> Vec<String> {
    let laws: Vec<String> = runs.iter().map(|r| output::law_label(r.law)).collect();
    laws.iter()
        .zip(runs)
        .map(|(law, r)| {
            if laws.iter().filter(|l| *l == law).count() > 1 {
                format!("{law} ({})", r.id)
            } else {
                law.clone()
            }
        })
        .collect()
}

/// Draws the figures of these ended runs into `dir`.
pub async fn plot_runs(ch: &Ch, runs: &[pb::Run], dir: &Path) -> Result<Vec<FigureFile>, Failure> {
    let mut series = Vec::with_capacity(runs.len());
    for (run, label) in runs.iter().zip(labels(runs)) {
        series.push(recorded_series(ch, run, &label).await?);
    }
    figures::write_all(dir, &series).map_err(|e| Failure::Other(format!("--out: {e}")))
}

/// Fetches runs by id (NOT_FOUND names the one missing).
async fn get_runs(ch: &Ch, ids: &[String]) -> Result<Vec<pb::Run>, Failure> {
    let mut client = RunServiceClient::new(ch.clone());
    let mut runs = Vec::with_capacity(ids.len());
    for id in ids {
        runs.push(
            client
                .get_run(pb::GetRunRequest { run_id: id.clone() })
                .await?
                .into_inner(),
        );
    }
    Ok(runs)
}

/// The files as one JSON value: `[{"path","format","width","height"}]`.
fn files_json(files: &[FigureFile]) -> Value {
    files
        .iter()
        .map(|f| json!({"path": f.path, "format": f.format, "width": f.width, "height": f.height}))
        .collect()
}

/// One line per file, for people.
pub fn files_text(files: &[FigureFile]) -> String {
    files
        .iter()
        .map(|f| {
            format!(
                "wrote {} ({} × {} px)\n",
                f.path.display(),
                f.width,
                f.height
            )
        })
        .collect()
}
