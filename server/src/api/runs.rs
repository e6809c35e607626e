//! RunService: starting, stopping, watching and keeping runs alive; listing them in
//! pages and deleting ended ones.

use crate::daemon::{LeaseId, RunId};
use std::sync::Arc;

use ckcm_proto::v1 as pb;
use tokio_stream::wrappers::ReceiverStream;
use tonic::{Request, Response, Status, Streaming};

use super::convert::{IntoStatus, id, optional_id, setpoint};
use super::{Api, Reply, reply};
use crate::daemon::{MAX_BATCH_POINTS, RunQuery, SetpointStream, StartRun};

/// Acks a stream may have queued for a client that reads them slowly; past it, the
/// handler stops reading the client's messages (HTTP/2 flow control then slows the
/// client) rather than buffering.
const ACKS_IN_FLIGHT: usize = 16;

/// A message above [`MAX_BATCH_POINTS`] is refused whole.
fn check_batch(points: &[pb::Setpoint]) -> Result<(), Status> {
    if points.len() > MAX_BATCH_POINTS {
        return Err(Status::invalid_argument(format!(
            "points: at most {MAX_BATCH_POINTS} points a message, got {}",
            points.len()
        )));
    }
    Ok(())
}

/// One message's points through the stream, as its ack.
fn submit(stream: &mut SetpointStream, points: &[pb::Setpoint]) -> Result<pb::SetpointAck, Status> {
    let converted = points.iter().enumerate().map(|(i, p)| setpoint(i, p));
    Ok(stream.submit(converted)?.into())
}

/// A message after the first: points only (and maybe the end).
fn later_message(
    stream: &mut SetpointStream,
    message: pb::SetpointMessage,
) -> Result<pb::SetpointAck, Status> {
    let pb::SetpointMessage {
        run_id,
        lease_id,
        points,
        end: _,
    } = message;
    if !run_id.is_empty() || !lease_id.is_empty() {
        return Err(Status::invalid_argument(format!(
            "run_id, lease_id: only the first message of a stream names the run (this stream feeds `{}`); later messages carry points only",
            stream.run_id()
        )));
    }
    check_batch(&points)?;
    submit(stream, &points)
}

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

    type StreamSetpointsStream = ReceiverStream<Result<pb::SetpointAck, Status>>;

    /// The first message names the run (and may carry points); each message gets one
    /// ack, in order. The points go through the gate here, in the API task, never in
    /// the loop. A clean half-close closes the feed; a broken stream leaves it open
    /// (the run starves unless a new stream takes it up).
    async fn stream_setpoints(
        &self,
        request: Request<Streaming<pb::SetpointMessage>>,
    ) -> Reply<Self::StreamSetpointsStream> {
        let mut inbound = request.into_inner();
        let Some(first) = inbound.message().await? else {
            return Err(Status::invalid_argument(
                "run_id: the first message must name the run; the stream ended before one came",
            ));
        };
        let pb::SetpointMessage {
            run_id,
            lease_id,
            points,
            end,
        } = first;
        if run_id.is_empty() {
            return Err(Status::invalid_argument(
                "run_id: the first message of a stream must name the run (is required)",
            ));
        }
        let run_id = id::<RunId>("run_id", run_id).into_status()?;
        let lease_id = optional_id::<LeaseId>("lease_id", lease_id).into_status()?;
        check_batch(&points)?;
        let mut stream = self
            .daemon
            .open_setpoint_stream(&run_id, lease_id.as_deref())?;
        let first_ack = submit(&mut stream, &points)?;
        let (tx, rx) = tokio::sync::mpsc::channel(ACKS_IN_FLIGHT);
        tx.send(Ok(first_ack))
            .await
            .map_err(|_| Status::cancelled("the client went away"))?;
        if end {
            stream.close();
            return Ok(Response::new(ReceiverStream::new(rx)));
        }
        tokio::spawn(async move {
            loop {
                let (answer, end) = match inbound.message().await {
                    Ok(Some(message)) => {
                        let end = message.end;
                        (later_message(&mut stream, message), end)
                    }
                    // The request side ended without a message marked `end`: a client
                    // that cancelled or crashed looks the same here as one that is
                    // done, so only `end` closes the feed; this is a break (the run
                    // starves unless a new stream takes it up).
                    Ok(None) => return,
                    // Broken (client gone, transport error): the feed stays open.
                    Err(_) => return,
                };
                let failed = answer.is_err();
                if !failed && end {
                    // The points of the last message are in: the feed closes (the run
                    // ends at its last point), then the last ack goes out.
                    stream.close();
                    let _ = tx.send(answer).await;
                    return;
                }
                if tx.send(answer).await.is_err() || failed {
                    return;
                }
            }
        });
        Ok(Response::new(ReceiverStream::new(rx)))
    }

    async fn wait_run(&self, request: Request<pb::WaitRunRequest>) -> Reply<pb::Run> {
        let pb::WaitRunRequest { run_id } = request.into_inner();
        let run_id = id::<RunId>("run_id", run_id).into_status()?;
        let view = self.daemon.wait_run(&run_id).await?;
        reply(&view)
    }
}
