//! `ckcmctl recordings export` (a run's recording as CSV) and `ckcmctl recordings
//! download` (its MCAP file), streamed from the daemon.

use std::io::Write as _;
use std::path::Path;

use ckcm_proto::v1 as pb;
use pb::recording_service_client::RecordingServiceClient;
use serde_json::json;

use super::session::Session;
use crate::cli::RecordingsCommand;
use crate::failure::Failure;
use crate::output::print_json;

/// `ckcmctl recordings …`.
pub async fn recordings(s: &Session, command: &RecordingsCommand) -> Result<(), Failure> {
    let (run, out) = match command {
        RecordingsCommand::Export { run, out } => (run, out),
        RecordingsCommand::Download { run, out } => return download(s, run, out).await,
    };
    let mut stream = RecordingServiceClient::new(s.channel.clone())
        .export_csv(pb::ExportCsvRequest {
            run_id: run.clone(),
        })
        .await?
        .into_inner();
    let mut data = Vec::new();
    while let Some(chunk) = stream.message().await? {
        data.extend(chunk.data);
    }
    let Some(path) = out else {
        return std::io::stdout()
            .write_all(&data)
            .map_err(|e| Failure::Other(e.to_string()));
    };
    std::fs::write(path, &data)
        .map_err(|e| Failure::Other(format!("--out {}: {e}", path.display())))?;
    if s.json {
        print_json(&json!({"run_id": run, "path": path, "bytes": data.len()}));
    } else {
        println!("wrote {} bytes to {}", data.len(), path.display());
    }
    Ok(())
}

/// `recordings download`: the MCAP file of `run` to `out`, and what was written.
async fn download(s: &Session, run: &str, out: &Path) -> Result<(), Failure> {
    let written = download_to(s, run, out).await?;
    if s.json {
        print_json(&json!({"run_id": run, "path": out, "bytes": written}));
    } else {
        println!("wrote {written} bytes to {}", out.display());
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
    let mut stream = RecordingServiceClient::new(s.channel.clone())
        .download_recording(pb::DownloadRecordingRequest {
            run_id: run.to_owned(),
        })
        .await?
        .into_inner();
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
