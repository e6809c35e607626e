//! `ckcmctl runs start|stop|get|list|wait|follow`.

use ckcm_proto::v1 as pb;
use pb::run_service_client::RunServiceClient;

use super::session::Session;
use crate::cli::RunsCommand;
use crate::failure::Failure;
use crate::follow;
use crate::output::{self, print_json, print_list};

/// One run, as a table row for people or its JSON.
fn show(r: &pb::Run, json: bool) {
    if json {
        print_json(&output::run_json(r));
    } else {
        print!("{}", output::run_rows(std::slice::from_ref(r)));
    }
}

/// `ckcmctl runs …`.
pub async fn runs(s: &Session, command: &RunsCommand) -> Result<(), Failure> {
    let mut client = RunServiceClient::new(s.channel.clone());
    match command {
        RunsCommand::Start {
            controller,
            trajectory,
            length,
            clock,
            heartbeat_window,
            simulation,
        } => {
            let request = pb::StartRunRequest {
                controller_id: controller.clone(),
                trajectory: Some(trajectory.to_proto()?),
                duration_s: length.duration,
                clock: pb::Clock::from(*clock).into(),
                simulation: Some(simulation.to_proto()?),
                heartbeat_window_s: *heartbeat_window,
                lease_id: s.lease_id(),
            };
            let run = s.call(client.start_run(request)).await?;
            show(&run, s.json);
            if run.heartbeat_window_s > 0.0 && !s.json {
                eprintln!(
                    "{} needs a heartbeat every {} s or it halts: keep `ckcmctl runs follow {}` running",
                    run.id, run.heartbeat_window_s, run.id
                );
            }
        }
        RunsCommand::Stop { run } => {
            let request = pb::StopRunRequest {
                run_id: run.clone(),
                lease_id: s.lease_id(),
            };
            show(&s.call(client.stop_run(request)).await?, s.json);
        }
        RunsCommand::Get { run } => {
            let request = pb::GetRunRequest {
                run_id: run.clone(),
            };
            show(&s.call(client.get_run(request)).await?, s.json);
        }
        RunsCommand::List => {
            let list = s
                .call(client.list_runs(pb::ListRunsRequest::default()))
                .await?
                .runs;
            print_list(s.json, "runs", &list, output::run_json, output::run_rows);
        }
        // Not bounded by --timeout: a run takes as long as it takes.
        RunsCommand::Wait { run } => {
            let request = pb::WaitRunRequest {
                run_id: run.clone(),
            };
            show(&client.wait_run(request).await?.into_inner(), s.json);
        }
        RunsCommand::Follow {
            run,
            decimation,
            from_start,
        } => follow::follow(&s.channel, run, *decimation, *from_start, s.json).await?,
    }
    Ok(())
}
