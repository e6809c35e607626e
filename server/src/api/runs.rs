//! RunService: starting, stopping, watching and keeping runs alive.

use std::sync::Arc;

use ckcm_proto::v1 as pb;
use tonic::{Request, Status};

use super::convert::{id, optional_id};
use super::{Api, Reply, reply};
use crate::daemon::StartRun;

#[tonic::async_trait]
impl pb::run_service_server::RunService for Api {
    async fn start_run(&self, request: Request<pb::StartRunRequest>) -> Reply<pb::Run> {
        let start = StartRun::try_from(request.into_inner())?;
        let daemon = Arc::clone(&self.daemon);
        // Setting a run up checks every tick of its path: keep that off the async workers.
        let view = tokio::task::spawn_blocking(move || daemon.start_run(start))
            .await
            .map_err(|e| Status::internal(format!("start_run task failed: {e}")))??;
        reply(&view)
    }

    async fn stop_run(&self, request: Request<pb::StopRunRequest>) -> Reply<pb::Run> {
        let pb::StopRunRequest { run_id, lease_id } = request.into_inner();
        let run_id = id("run_id", run_id)?;
        let lease_id = optional_id("lease_id", lease_id)?;
        let view = self.daemon.stop_run(&run_id, lease_id.as_deref())?;
        reply(&view)
    }

    async fn heartbeat(
        &self,
        request: Request<pb::HeartbeatRequest>,
    ) -> Reply<pb::HeartbeatResponse> {
        let pb::HeartbeatRequest { run_id } = request.into_inner();
        let run_id = id("run_id", run_id)?;
        let (view, window) = self.daemon.heartbeat(&run_id)?;
        reply(pb::HeartbeatResponse {
            window_s: window.unwrap_or(0.0),
            ticks_done: view.ticks_done,
        })
    }

    async fn get_run(&self, request: Request<pb::GetRunRequest>) -> Reply<pb::Run> {
        let pb::GetRunRequest { run_id } = request.into_inner();
        let run_id = id("run_id", run_id)?;
        let view = self.daemon.get_run(&run_id)?;
        reply(&view)
    }

    async fn list_runs(
        &self,
        request: Request<pb::ListRunsRequest>,
    ) -> Reply<pb::ListRunsResponse> {
        // PLACEHOLDER (issue 10, the catalog): paging and filters are being built.
        let pb::ListRunsRequest {
            page_size: _,
            page_token: _,
            rig_id: _,
            states: _,
            order: _,
        } = request.into_inner();
        let runs: Vec<pb::Run> = self.daemon.list_runs().iter().map(pb::Run::from).collect();
        reply(pb::ListRunsResponse {
            total_size: runs.len() as u64,
            runs,
            next_page_token: String::new(),
        })
    }

    async fn delete_run(
        &self,
        _request: Request<pb::DeleteRunRequest>,
    ) -> Reply<pb::DeleteRunResponse> {
        // PLACEHOLDER (issue 10, the catalog).
        Err(Status::unimplemented("DeleteRun is not built yet"))
    }

    async fn wait_run(&self, request: Request<pb::WaitRunRequest>) -> Reply<pb::Run> {
        let pb::WaitRunRequest { run_id } = request.into_inner();
        let run_id = id("run_id", run_id)?;
        let view = self.daemon.wait_run(&run_id).await?;
        reply(&view)
    }
}
