//! `ckcmctl recordings export`: a run's recording as CSV, streamed from the daemon.

use std::io::Write as _;

use ckcm_proto::v1 as pb;
use pb::recording_service_client::RecordingServiceClient;
use serde_json::json;

use super::session::Session;
use crate::cli::RecordingsCommand;
use crate::failure::Failure;
use crate::output::print_json;

/// `ckcmctl recordings …`.
pub async fn recordings(s: &Session, command: &RecordingsCommand) -> Result<(), Failure> {
    let RecordingsCommand::Export { run, out } = command;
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
