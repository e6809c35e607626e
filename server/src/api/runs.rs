//! RunService: starting, stopping, watching and keeping runs alive; listing them in
//! pages and deleting ended ones.

use crate::daemon::{LeaseId, RunId};
use std::sync::Arc;

use ckcm_proto::v1 as pb;
use tonic::{Request, Status};

use super::convert::{IntoStatus, id, optional_id};
use super::{Api, Reply, reply};
use crate::daemon::{RunQuery, StartRun};

#[tonic::async_trait]
impl pb::run_service_server::RunService for Api {
    async fn start_run(&self, request: Request<pb::StartRunRequest>) -> Reply<pb::Run> {
        let start = StartRun::try_from(request.into_inner()).into_status()?;
        let daemon = Arc::clone(&self.daemon);
        // Setting a run up checks every tick of its path: keep that off the async workers.
        let view = tokio::task::spawn_blocking(move || daemon.start_run(start))
            .await
            .map_err(|e| Status::internal(format!("start_run task failed: {e}")))??;
        reply(&view)
    }

    async fn stop_run(&self, request: Request<pb::StopRunRequest>) -> Reply<pb::Run> {
        let pb::StopRunRequest { run_id, lease_id } = request.into_inner();
        let run_id = id::<RunId>("run_id", run_id).into_status()?;
        let lease_id = optional_id::<LeaseId>("lease_id", lease_id).into_status()?;
        let view = self.daemon.stop_run(&run_id, lease_id.as_deref())?;
        reply(&view)
    }

    async fn heartbeat(
        &self,
        request: Request<pb::HeartbeatRequest>,
    ) -> Reply<pb::HeartbeatResponse> {
        let pb::HeartbeatRequest { run_id } = request.into_inner();
        let run_id = id::<RunId>("run_id", run_id).into_status()?;
        let (ticks_done, window) = self.daemon.heartbeat(&run_id)?;
        reply(pb::HeartbeatResponse {
            window_s: window.unwrap_or(0.0),
            ticks_done,
        })
    }

    async fn get_run(&self, request: Request<pb::GetRunRequest>) -> Reply<pb::Run> {
        let pb::GetRunRequest { run_id } = request.into_inner();
        let run_id = id::<RunId>("run_id", run_id).into_status()?;
        let view = self.daemon.get_run(&run_id)?;
        reply(&view)
    }

    async fn list_runs(
        &self,
        request: Request<pb::ListRunsRequest>,
    ) -> Reply<pb::ListRunsResponse> {
        let query = RunQuery::try_from(request.into_inner()).into_status()?;
        reply(pb::ListRunsResponse::from(self.daemon.list_runs(&query)))
    }

    async fn delete_run(
        &self,
        request: Request<pb::DeleteRunRequest>,
    ) -> Reply<pb::DeleteRunResponse> {
        let pb::DeleteRunRequest { run_id } = request.into_inner();
        let run_id = id::<RunId>("run_id", run_id).into_status()?;
        let daemon = Arc::clone(&self.daemon);
        // Unlinking a file may wait on the disk: off the async workers.
        let bytes_freed = tokio::task::spawn_blocking(move || daemon.delete_run(&run_id))
            .await
            .map_err(|e| Status::internal(format!("delete_run task failed: {e}")))??;
        reply(pb::DeleteRunResponse { bytes_freed })
    }

    type StreamSetpointsStream = std::pin::Pin<
        Box<dyn tokio_stream::Stream<Item = Result<pb::SetpointAck, Status>> + Send + 'static>,
    >;

    async fn stream_setpoints(
        &self,
        _request: Request<tonic::Streaming<pb::SetpointMessage>>,
    ) -> Reply<Self::StreamSetpointsStream> {
        Err(Status::unimplemented(
            "StreamSetpoints is being wired (issue 22)",
        ))
    }

    async fn wait_run(&self, request: Request<pb::WaitRunRequest>) -> Reply<pb::Run> {
        let pb::WaitRunRequest { run_id } = request.into_inner();
        let run_id = id::<RunId>("run_id", run_id).into_status()?;
        let view = self.daemon.wait_run(&run_id).await?;
        reply(&view)
    }
}
