//! `ckcmctl runs start|stop|get|list|delete|wait|follow` (`stream`: [`super::stream`]); every run argument may be
//! `latest`.

use crate::stdout::{out, outln};
use ckcm_proto::v1 as pb;
use pb::run_service_client::RunServiceClient;

use super::session::Session;
use crate::cli::{RunStateArg, RunsCommand};
use crate::failure::Failure;
use crate::follow;
use crate::output::{self, print_json, print_list};

/// One run, as a table row for people or its JSON.
fn show(r: &pb::Run, json: bool) {
    if json {
        print_json(&output::run_json(r));
    } else {
        out!("{}", output::run_rows(std::slice::from_ref(r)));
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
            follow,
            decimation,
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
            if *follow {
                // From tick 0: the samples between the start and the subscription too.
                if !s.json {
                    show(&run, false);
                }
                return follow::follow_run(&s.channel, run, *decimation, true, s.json).await;
            }
            show(&run, s.json);
            if run.heartbeat_window_s > 0.0 && !s.json {
                eprintln!(
                    "{} needs a heartbeat every {} s or it halts: keep `ckcmctl runs follow {}` running (or start it with --follow)",
                    run.id, run.heartbeat_window_s, run.id
                );
            }
        }
        RunsCommand::Stop { run } => {
            let request = pb::StopRunRequest {
                run_id: s.resolve_run(run).await?,
                lease_id: s.lease_id(),
            };
            show(&s.call(client.stop_run(request)).await?, s.json);
        }
        RunsCommand::Get { run } => {
            let request = pb::GetRunRequest {
                run_id: s.resolve_run(run).await?,
            };
            let run = s.call(client.get_run(request)).await?;
            if s.json {
                print_json(&output::run_json(&run));
            } else {
                out!("{}", crate::run_lines::run_lines(&run));
            }
        }
        RunsCommand::List {
            limit,
            rig,
            state,
            newest,
        } => {
            let list = list(s, &mut client, *limit, rig.as_deref(), *state, *newest).await?;
            print_list(s.json, "runs", &list, output::run_json, output::run_rows);
        }
        RunsCommand::Delete { run } => {
            let run_id = s.resolve_run(run).await?;
            let request = pb::DeleteRunRequest {
                run_id: run_id.clone(),
            };
            let freed = s.call(client.delete_run(request)).await?.bytes_freed;
            if s.json {
                print_json(&serde_json::json!({"run_id": run_id, "bytes_freed": freed}));
            } else {
                outln!("deleted {run_id} ({freed} bytes freed)");
            }
        }
        // Not bounded by --timeout either: a stream lasts as long as its points.
        RunsCommand::Stream { run, csv } => super::stream::stream(s, run, csv).await?,
        // Not bounded by --timeout: a run takes as long as it takes.
        RunsCommand::Wait { run } => {
            let request = pb::WaitRunRequest {
                run_id: s.resolve_run(run).await?,
            };
            show(&client.wait_run(request).await?.into_inner(), s.json);
        }
        RunsCommand::Follow {
            run,
            decimation,
            from_start,
        } => {
            let run = s.resolve_run(run).await?;
            follow::follow(&s.channel, &run, *decimation, *from_start, s.json).await?
        }
    }
    Ok(())
}

/// Every run the filter matches, page after page (at most `limit`).
async fn list(
    s: &Session,
    client: &mut RunServiceClient<crate::connect::Ch>,
    limit: Option<u64>,
    rig: Option<&str>,
    state: Option<RunStateArg>,
    newest: bool,
) -> Result<Vec<pb::Run>, Failure> {
    const PAGE: u64 = 1000;
    let mut runs = Vec::new();
    let mut request = pb::ListRunsRequest {
        page_size: 0,
        page_token: String::new(),
        rig_id: rig.unwrap_or_default().to_owned(),
        states: state
            .map(|st| match st {
                RunStateArg::Running => pb::RunState::Running,
                RunStateArg::Ended => pb::RunState::Ended,
                RunStateArg::Interrupted => pb::RunState::Interrupted,
            })
            .into_iter()
            .map(Into::into)
            .collect(),
        order: if newest {
            pb::RunOrder::NewestFirst
        } else {
            pb::RunOrder::OldestFirst
        }
        .into(),
    };
    loop {
        let left = limit.map_or(PAGE, |l| l - runs.len() as u64);
        if left == 0 {
            return Ok(runs);
        }
        request.page_size = left.min(PAGE) as u32;
        let page = s.call(client.list_runs(request.clone())).await?;
        runs.extend(page.runs);
        if page.next_page_token.is_empty() {
            return Ok(runs);
        }
        request.page_token = page.next_page_token;
    }
}
