//! `ckcmctl recordings export` (a run's recording as CSV or JSON Lines) and `ckcmctl
//! recordings download` (its MCAP file), streamed from the daemon and written as each
//! chunk arrives (nothing is held in memory).

use crate::stdout::outln;
use std::io::Write as _;
use std::path::Path;

use ckcm_proto::v1 as pb;
use pb::recording_service_client::RecordingServiceClient;
use serde_json::json;

use super::session::Session;
use crate::cli::{ExportFormat, RecordingsCommand};
use crate::failure::Failure;
use crate::output::print_json;

/// The chunks of an export, whichever its format.
enum Chunks {
    Csv(tonic::Streaming<pb::CsvChunk>),
    Jsonl(tonic::Streaming<pb::JsonlChunk>),
}

impl Chunks {
    async fn next(&mut self) -> Result<Option<Vec<u8>>, tonic::Status> {
        Ok(match self {
            Chunks::Csv(s) => s.message().await?.map(|c| c.data),
            Chunks::Jsonl(s) => s.message().await?.map(|c| c.data),
        })
    }
}

/// `ckcmctl recordings …`.
pub async fn recordings(s: &Session, command: &RecordingsCommand) -> Result<(), Failure> {
    let (run, format, out) = match command {
        RecordingsCommand::Export { run, format, out } => {
            (&s.resolve_run(run).await?, *format, out)
        }
        RecordingsCommand::Download { run, out } => {
            return download(s, &s.resolve_run(run).await?, out).await;
        }
    };
    let mut client = RecordingServiceClient::new(s.channel.clone());
    let run_id = run.clone();
    let mut chunks = match format {
        ExportFormat::Csv => Chunks::Csv(
            client
                .export_csv(pb::ExportCsvRequest { run_id })
                .await?
                .into_inner(),
        ),
        ExportFormat::Jsonl => Chunks::Jsonl(
            client
                .export_jsonl(pb::ExportJsonlRequest { run_id })
                .await?
                .into_inner(),
        ),
    };
    let Some(path) = out else {
        while let Some(data) = chunks.next().await? {
            crate::stdout::write_bytes(&data);
        }
        return Ok(());
    };
    let io = |e: std::io::Error| Failure::Other(format!("--out {}: {e}", path.display()));
    let mut file = std::io::BufWriter::new(std::fs::File::create(path).map_err(io)?);
    let mut written = 0usize;
    while let Some(data) = chunks.next().await? {
        file.write_all(&data).map_err(io)?;
        written += data.len();
    }
    file.flush().map_err(io)?;
    if s.json {
        print_json(&json!({"run_id": run, "path": path, "bytes": written}));
    } else {
        outln!("wrote {written} bytes to {}", path.display());
    }
    Ok(())
}

/// `recordings download`: the MCAP file of `run` to `out`, and what was written.
async fn download(s: &Session, run: &str, out: &Path) -> Result<(), Failure> {
    let written = download_to(s, run, out).await?;
    if s.json {
        print_json(&json!({"run_id": run, "path": out, "bytes": written}));
    } else {
        outln!("wrote {written} bytes to {}", out.display());
    }
    Ok(())
}

/// Writes the MCAP file of `run` to `out`: into `out.part` first (created new), renamed
/// once every byte the daemon announced has arrived in order, so a cut transfer never
/// leaves a file that looks whole. Returns the bytes written.
pub(crate) async fn download_to(s: &Session, run: &str, out: &Path) -> Result<u64, Failure> {
    if out.exists() {
        return Err(Failure::Other(format!(
            "--out {}: exists; choose a new file name",
            out.display()
        )));
    }
    let stream = RecordingServiceClient::new(s.channel.clone())
        .download_recording(pb::DownloadRecordingRequest {
            run_id: run.to_owned(),
        })
        .await?
        .into_inner();
    save_file(stream, out).await
}

/// Writes a file the daemon streams to `out` (see [`download_to`]).
pub(crate) async fn save_file(
    mut stream: tonic::Streaming<pb::FileChunk>,
    out: &Path,
) -> Result<u64, Failure> {
    if out.exists() {
        return Err(Failure::Other(format!(
            "--out {}: exists; choose a new file name",
            out.display()
        )));
    }
    let part = out.with_extension("part");
    let io = |e: std::io::Error| Failure::Other(format!("--out {}: {e}", part.display()));
    let mut file = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&part)
        .map_err(io)?;
    let mut written = 0u64;
    let mut total = None;
    let result = async {
        while let Some(chunk) = stream.message().await? {
            if chunk.offset != written {
                return Err(Failure::Other(format!(
                    "the daemon sent bytes at offset {} after {written} bytes; try again",
                    chunk.offset
                )));
            }
            total = Some(chunk.total_bytes);
            file.write_all(&chunk.data).map_err(io)?;
            written += chunk.data.len() as u64;
        }
        if total.is_some_and(|t| t != written) {
            return Err(Failure::Other(format!(
                "the transfer ended after {written} of {} bytes; try again",
                total.unwrap_or_default()
            )));
        }
        file.sync_all().map_err(io)?;
        std::fs::rename(&part, out).map_err(io)
    }
    .await;
    if result.is_err() {
        let _ = std::fs::remove_file(&part);
    }
    result?;
    Ok(written)
}
