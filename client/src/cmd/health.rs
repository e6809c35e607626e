//! `ckcmctl health`: the daemon's gRPC health, with an exit status a probe can read.

use crate::stdout::outln;
use serde_json::json;
use tonic_health::pb::health_check_response::ServingStatus;
use tonic_health::pb::{HealthCheckRequest, health_client::HealthClient};

use super::session::Session;
use crate::failure::Failure;
use crate::output::print_json;

/// `ckcmctl health`: exits 1 unless the daemon is SERVING.
pub async fn health(s: &Session) -> Result<(), Failure> {
    let answer = s
        .call(
            HealthClient::new(s.channel.clone()).check(HealthCheckRequest {
                service: String::new(),
            }),
        )
        .await?;
    let status = ServingStatus::try_from(answer.status).map_or("UNKNOWN", |s| s.as_str_name());
    if s.json {
        print_json(&json!({"server": s.server, "status": status}));
    } else {
        outln!("{}: {status}", s.server);
    }
    // A probe (a container HEALTHCHECK, a script) reads the exit status.
    if status != "SERVING" {
        return Err(Failure::Other(format!("{} is {status}", s.server)));
    }
    Ok(())
}
