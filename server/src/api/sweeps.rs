//! SweepService: starting, planning, reading, cancelling and following sweeps; their
//! rows streamed from the results file (never held by the daemon), a batch at a time.

use crate::daemon::SweepId;
use ckcm_proto::v1 as pb;
use tokio::sync::mpsc;
use tokio_stream::wrappers::ReceiverStream;
use tonic::{Request, Response, Status};

use super::convert::{IntoStatus, ToProto, id};
use super::{Api, Reply};
use crate::daemon::{Follow, SweepRequest};

type Piped<M> = ReceiverStream<Result<M, Status>>;

/// Most rows in one streamed message (about 200 KiB of protobuf).
const ROWS_PER_MESSAGE: usize = 256;
/// Messages a stream buffers ahead of a slow client.
const STREAM_MESSAGES: usize = 8;

fn request_of(spec: Option<pb::SweepSpec>) -> Result<SweepRequest, Status> {
    let spec = spec.ok_or_else(|| Status::invalid_argument("spec: is required"))?;
    SweepRequest::try_from(spec)
        .map_err(|e| e.at("spec"))
        .into_status()
}

/// Streams `follow`'s rows (and, when `updates`, the sweep's state with each batch and
/// a last message when it ends) through a bounded channel; stops when the client goes.
fn stream<M: Send + 'static>(
    mut follow: Follow,
    make: fn(&Follow, Vec<pb::SweepRow>) -> M,
) -> mpsc::Receiver<Result<M, Status>> {
    let (tx, rx) = mpsc::channel(STREAM_MESSAGES);
    tokio::spawn(async move {
        loop {
            let read = tokio::task::spawn_blocking(move || {
                let rows = follow.read_available(ROWS_PER_MESSAGE);
                (follow, rows)
            })
            .await;
            let Ok((f, rows)) = read else { break };
            follow = f;
            let rows = match rows {
                Ok(rows) => rows,
                Err(e) => {
                    let _ = tx.send(Err(Status::from(e))).await;
                    break;
                }
            };
            let full = rows.len() == ROWS_PER_MESSAGE;
            let ended = rows.is_empty() && follow.exhausted();
            if !rows.is_empty() || ended {
                let rows = rows.iter().map(ToProto::to_proto).collect();
                if tx.send(Ok(make(&follow, rows))).await.is_err() {
                    break;
                }
            }
            if ended {
                break;
            }
            if !full {
                tokio::select! {
                    () = follow.changed() => {}
                    () = tx.closed() => break,
                }
            }
        }
    });
    rx
}

#[tonic::async_trait]
impl pb::sweep_service_server::SweepService for Api {
    type WatchSweepStream = Piped<pb::SweepUpdate>;
    type ReadSweepResultsStream = Piped<pb::SweepRowBatch>;
    type DownloadSweepResultsStream = Piped<pb::FileChunk>;

    async fn start_sweep(&self, request: Request<pb::StartSweepRequest>) -> Reply<pb::Sweep> {
        let pb::StartSweepRequest {
            spec,
            workers,
            record_points,
        } = request.into_inner();
        let spec = request_of(spec)?;
        let daemon = std::sync::Arc::clone(&self.daemon);
        let workers = (workers != 0).then_some(workers);
        // Resolving checks the base's whole path: off the async workers.
        let view =
            tokio::task::spawn_blocking(move || daemon.start_sweep(&spec, workers, record_points))
                .await
                .map_err(|e| Status::internal(format!("start_sweep task failed: {e}")))??;
        Ok(Response::new(pb::Sweep::from(view)))
    }

    async fn plan_sweep(&self, request: Request<pb::PlanSweepRequest>) -> Reply<pb::SweepPlanFile> {
        let pb::PlanSweepRequest { spec, shards } = request.into_inner();
        let spec = request_of(spec)?;
        let daemon = std::sync::Arc::clone(&self.daemon);
        let plan = tokio::task::spawn_blocking(move || daemon.plan_sweep(&spec, shards))
            .await
            .map_err(|e| Status::internal(format!("plan_sweep task failed: {e}")))??;
        Ok(Response::new(pb::SweepPlanFile::from(&plan)))
    }

    async fn get_sweep(&self, request: Request<pb::GetSweepRequest>) -> Reply<pb::Sweep> {
        let pb::GetSweepRequest { sweep_id } = request.into_inner();
        let sweep_id = id::<SweepId>("sweep_id", sweep_id).into_status()?;
        Ok(Response::new(self.daemon.get_sweep(&sweep_id)?.into()))
    }

    async fn list_sweeps(
        &self,
        _: Request<pb::ListSweepsRequest>,
    ) -> Reply<pb::ListSweepsResponse> {
        let sweeps = self
            .daemon
            .list_sweeps()
            .into_iter()
            .map(pb::Sweep::from)
            .collect();
        Ok(Response::new(pb::ListSweepsResponse { sweeps }))
    }

    async fn cancel_sweep(&self, request: Request<pb::CancelSweepRequest>) -> Reply<pb::Sweep> {
        let pb::CancelSweepRequest { sweep_id } = request.into_inner();
        let sweep_id = id::<SweepId>("sweep_id", sweep_id).into_status()?;
        Ok(Response::new(self.daemon.cancel_sweep(&sweep_id)?.into()))
    }

    async fn watch_sweep(
        &self,
        request: Request<pb::WatchSweepRequest>,
    ) -> Reply<Self::WatchSweepStream> {
        let pb::WatchSweepRequest {
            sweep_id,
            from_index,
        } = request.into_inner();
        let sweep_id = id::<SweepId>("sweep_id", sweep_id).into_status()?;
        let follow = self.daemon.follow_sweep(&sweep_id, from_index, true)?;
        let rx = stream(follow, |f, rows| pb::SweepUpdate {
            sweep: Some(f.view().into()),
            rows,
        });
        Ok(Response::new(ReceiverStream::new(rx)))
    }

    async fn read_sweep_results(
        &self,
        request: Request<pb::ReadSweepResultsRequest>,
    ) -> Reply<Self::ReadSweepResultsStream> {
        let pb::ReadSweepResultsRequest { sweep_id } = request.into_inner();
        let sweep_id = id::<SweepId>("sweep_id", sweep_id).into_status()?;
        let follow = self.daemon.follow_sweep(&sweep_id, 0, false)?;
        let rx = stream(follow, |_, rows| pb::SweepRowBatch { rows });
        Ok(Response::new(ReceiverStream::new(rx)))
    }

    async fn download_sweep_results(
        &self,
        request: Request<pb::DownloadSweepResultsRequest>,
    ) -> Reply<Self::DownloadSweepResultsStream> {
        let pb::DownloadSweepResultsRequest { sweep_id } = request.into_inner();
        let sweep_id = id::<SweepId>("sweep_id", sweep_id).into_status()?;
        let path = self.daemon.sweep_results_path(&sweep_id)?;
        let file = self
            .daemon
            .file_pieces(path, |piece| pb::FileChunk {
                offset: piece.offset,
                data: piece.data,
                total_bytes: piece.total_bytes,
            })
            .await?;
        Ok(Response::new(ReceiverStream::new(file)))
    }
}
