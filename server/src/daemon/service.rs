//! The gRPC services: thin handlers that convert the request, call the daemon, and
//! convert the answer; plus the one mapping from daemon errors to status codes.

use std::sync::Arc;

use ckcm_proto::v1 as pb;
use tokio::sync::mpsc;
use tokio_stream::wrappers::ReceiverStream;
use tonic::{Request, Response, Status};

use super::convert::{self, FieldMask};
use super::{Daemon, DaemonError, StartRun};

impl From<DaemonError> for Status {
    fn from(e: DaemonError) -> Self {
        match e {
            DaemonError::InvalidArgument(m) => Status::invalid_argument(m),
            DaemonError::NotFound { .. } => Status::not_found(e.to_string()),
            DaemonError::FailedPrecondition(m) => Status::failed_precondition(m),
            DaemonError::ResourceExhausted(m) => Status::resource_exhausted(m),
            DaemonError::Unavailable(m) => Status::unavailable(m),
            DaemonError::Internal(m) => Status::internal(m),
        }
    }
}

/// Batches a subscriber's live channel holds before it starts losing samples.
const SUBSCRIBER_BATCHES: usize = 64;
/// Samples per batch when replaying history or a recording.
const REPLAY_BATCH: usize = 1024;

/// Every service, sharing one daemon.
#[derive(Clone)]
pub struct Api {
    daemon: Arc<Daemon>,
}

impl Api {
    /// The services over `daemon`.
    pub fn new(daemon: Arc<Daemon>) -> Self {
        Api { daemon }
    }
}

/// An empty string as `None`.
fn given(s: &str) -> Option<&str> {
    (!s.is_empty()).then_some(s)
}

/// A proto double where 0 means "the configured default".
fn or_default(v: f64) -> Option<f64> {
    (v != 0.0).then_some(v)
}

/// Who is calling, for the records (e-stop, reset, lease holder): the authenticated
/// token's name when there is one; otherwise the name the request gives, else
/// `anonymous`.
fn caller_name<T>(req: &Request<T>, named: &str) -> String {
    match req.extensions().get::<crate::auth::Caller>() {
        Some(caller) if caller.name != crate::auth::ANONYMOUS => caller.name.clone(),
        _ if named.is_empty() => crate::auth::ANONYMOUS.to_owned(),
        _ => named.chars().take(128).collect(),
    }
}

#[tonic::async_trait]
impl pb::rig_service_server::RigService for Api {
    async fn list_rigs(
        &self,
        _: Request<pb::ListRigsRequest>,
    ) -> Result<Response<pb::ListRigsResponse>, Status> {
        let rigs = self
            .daemon
            .list_rigs()
            .iter()
            .map(convert::rig_to_proto)
            .collect();
        Ok(Response::new(pb::ListRigsResponse { rigs }))
    }

    async fn get_rig(&self, req: Request<pb::GetRigRequest>) -> Result<Response<pb::Rig>, Status> {
        Ok(Response::new(convert::rig_to_proto(
            &self.daemon.get_rig(&req.into_inner().rig_id)?,
        )))
    }
}

#[tonic::async_trait]
impl pb::safety_service_server::SafetyService for Api {
    async fn e_stop(
        &self,
        req: Request<pb::EStopRequest>,
    ) -> Result<Response<pb::EStopResponse>, Status> {
        let by = caller_name(&req, &req.get_ref().by);
        let rigs = self
            .daemon
            .estop(given(&req.get_ref().rig_id), &by)
            .await?
            .iter()
            .map(convert::rig_to_proto)
            .collect();
        Ok(Response::new(pb::EStopResponse { rigs }))
    }

    async fn reset_rig(
        &self,
        req: Request<pb::ResetRigRequest>,
    ) -> Result<Response<pb::Rig>, Status> {
        let by = caller_name(&req, &req.get_ref().by);
        let view = self.daemon.reset_rig(&req.get_ref().rig_id, &by)?;
        Ok(Response::new(convert::rig_to_proto(&view)))
    }

    async fn acquire_lease(
        &self,
        req: Request<pb::AcquireLeaseRequest>,
    ) -> Result<Response<pb::Lease>, Status> {
        let holder = caller_name(&req, &req.get_ref().holder);
        let r = req.get_ref();
        let view =
            self.daemon
                .acquire_lease(&r.rig_id, &holder, or_default(r.timeout_s), r.take_over)?;
        Ok(Response::new(convert::lease_to_proto(&view)))
    }

    async fn retain_lease(
        &self,
        req: Request<pb::RetainLeaseRequest>,
    ) -> Result<Response<pb::Lease>, Status> {
        let view = self.daemon.retain_lease(&req.get_ref().lease_id)?;
        Ok(Response::new(convert::lease_to_proto(&view)))
    }

    async fn release_lease(
        &self,
        req: Request<pb::ReleaseLeaseRequest>,
    ) -> Result<Response<pb::ReleaseLeaseResponse>, Status> {
        self.daemon.release_lease(&req.get_ref().lease_id)?;
        Ok(Response::new(pb::ReleaseLeaseResponse {}))
    }
}

#[tonic::async_trait]
impl pb::controller_service_server::ControllerService for Api {
    async fn create_controller(
        &self,
        req: Request<pb::CreateControllerRequest>,
    ) -> Result<Response<pb::Controller>, Status> {
        let req = req.into_inner();
        let config = convert::create_request(&req)?;
        let view = self.daemon.create_controller(&req.rig_id, config)?;
        Ok(Response::new(convert::controller_to_proto(&view)))
    }

    async fn get_controller(
        &self,
        req: Request<pb::GetControllerRequest>,
    ) -> Result<Response<pb::Controller>, Status> {
        let view = self
            .daemon
            .get_controller(&req.into_inner().controller_id)?;
        Ok(Response::new(convert::controller_to_proto(&view)))
    }

    async fn list_controllers(
        &self,
        req: Request<pb::ListControllersRequest>,
    ) -> Result<Response<pb::ListControllersResponse>, Status> {
        let rig = req.into_inner().rig_id;
        let controllers = self
            .daemon
            .list_controllers((!rig.is_empty()).then_some(rig.as_str()))
            .iter()
            .map(convert::controller_to_proto)
            .collect();
        Ok(Response::new(pb::ListControllersResponse { controllers }))
    }

    async fn update_controller(
        &self,
        req: Request<pb::UpdateControllerRequest>,
    ) -> Result<Response<pb::UpdateControllerResponse>, Status> {
        let req = req.into_inner();
        let config = convert::spec_from_proto(req.spec.as_ref(), "spec.")?;
        convert::validate_spec(&config, "spec.")?;
        let (view, effective) = self
            .daemon
            .update_controller(&req.controller_id, config, given(&req.lease_id))
            .await?;
        Ok(Response::new(pb::UpdateControllerResponse {
            controller: Some(convert::controller_to_proto(&view)),
            applied_to_run: effective.is_some(),
            effective_tick: effective.unwrap_or(0),
        }))
    }

    async fn delete_controller(
        &self,
        req: Request<pb::DeleteControllerRequest>,
    ) -> Result<Response<pb::DeleteControllerResponse>, Status> {
        self.daemon
            .delete_controller(&req.into_inner().controller_id)?;
        Ok(Response::new(pb::DeleteControllerResponse {}))
    }
}

#[tonic::async_trait]
impl pb::run_service_server::RunService for Api {
    async fn start_run(
        &self,
        req: Request<pb::StartRunRequest>,
    ) -> Result<Response<pb::Run>, Status> {
        let req = req.into_inner();
        let start = StartRun {
            controller_id: req.controller_id.clone(),
            trajectory: convert::trajectory_from_proto(req.trajectory.as_ref())?,
            duration_s: req.duration_s,
            clock: convert::clock_from_proto(req.clock)?,
            simulation: convert::simulation_from_proto(req.simulation.as_ref())?,
            heartbeat_window_s: or_default(req.heartbeat_window_s),
            lease_id: given(&req.lease_id).map(str::to_owned),
        };
        let daemon = Arc::clone(&self.daemon);
        // Setting a run up checks every tick of its path: keep that off the async workers.
        let view = tokio::task::spawn_blocking(move || daemon.start_run(start))
            .await
            .map_err(|e| Status::internal(format!("start_run task failed: {e}")))??;
        Ok(Response::new(convert::run_to_proto(&view)))
    }

    async fn stop_run(
        &self,
        req: Request<pb::StopRunRequest>,
    ) -> Result<Response<pb::Run>, Status> {
        let req = req.into_inner();
        let view = self.daemon.stop_run(&req.run_id, given(&req.lease_id))?;
        Ok(Response::new(convert::run_to_proto(&view)))
    }

    async fn heartbeat(
        &self,
        req: Request<pb::HeartbeatRequest>,
    ) -> Result<Response<pb::HeartbeatResponse>, Status> {
        let (view, window) = self.daemon.heartbeat(&req.into_inner().run_id)?;
        Ok(Response::new(pb::HeartbeatResponse {
            window_s: window.unwrap_or(0.0),
            ticks_done: view.ticks_done,
        }))
    }

    async fn get_run(&self, req: Request<pb::GetRunRequest>) -> Result<Response<pb::Run>, Status> {
        Ok(Response::new(convert::run_to_proto(
            &self.daemon.get_run(&req.into_inner().run_id)?,
        )))
    }

    async fn list_runs(
        &self,
        _: Request<pb::ListRunsRequest>,
    ) -> Result<Response<pb::ListRunsResponse>, Status> {
        let runs = self
            .daemon
            .list_runs()
            .iter()
            .map(convert::run_to_proto)
            .collect();
        Ok(Response::new(pb::ListRunsResponse { runs }))
    }

    async fn wait_run(
        &self,
        req: Request<pb::WaitRunRequest>,
    ) -> Result<Response<pb::Run>, Status> {
        let view = self.daemon.wait_run(&req.into_inner().run_id).await?;
        Ok(Response::new(convert::run_to_proto(&view)))
    }
}

/// Samples a subscription from `start_tick` on is owed by a run whose last tick is
/// `last_tick − 1`: the multiples of `decimation` in [start_tick, last_tick).
fn owed_samples(start_tick: u64, last_tick: u64, decimation: u64) -> u64 {
    if last_tick > start_tick {
        // There may be none: (last_tick − 1) / d + 1 can be below ⌈start_tick / d⌉.
        ((last_tick - 1) / decimation + 1).saturating_sub(start_tick.div_ceil(decimation))
    } else {
        0
    }
}

type MessageStream = ReceiverStream<Result<pb::TelemetryMessage, Status>>;

fn batch_message(
    samples: &[ckcm_engine::Sample<2>],
    decimation: u64,
    mask: FieldMask,
    lost_before: u64,
    lost_total: u64,
) -> pb::TelemetryMessage {
    pb::TelemetryMessage {
        message: Some(pb::telemetry_message::Message::Batch(pb::SampleBatch {
            first_sequence: samples.first().map_or(0, |s| s.tick / decimation),
            samples: samples
                .iter()
                .map(|s| convert::sample_to_proto(s, mask))
                .collect(),
            lost_before,
            lost_total,
        })),
    }
}

#[tonic::async_trait]
impl pb::telemetry_service_server::TelemetryService for Api {
    type SubscribeStream = MessageStream;

    async fn subscribe(
        &self,
        req: Request<pb::SubscribeRequest>,
    ) -> Result<Response<Self::SubscribeStream>, Status> {
        let req = req.into_inner();
        let mask = FieldMask::from_proto(&req.fields)?;
        let decimation = u64::from(req.decimation.max(1));
        let (hub, mut end) = self.daemon.telemetry(&req.run_id)?;
        let mut sub = hub.subscribe(decimation, SUBSCRIBER_BATCHES, req.from_start);
        drop(hub);
        let (tx, rx) = mpsc::channel(16);
        let daemon = Arc::clone(&self.daemon);
        tokio::spawn(async move {
            let start_tick = match (req.from_start, sub.closed) {
                (true, _) => 0,
                (false, false) => sub.live_from_tick,
                // Live only, and the run is over: nothing is owed.
                (false, true) => u64::MAX,
            };
            let mut delivered: u64 = 0;
            let history = if sub.closed {
                // The run is over and its samples are released: replay the recording.
                if end.wait_for(Option::is_some).await.is_err() {
                    return;
                }
                if req.from_start {
                    match read_recording(&daemon, &req.run_id).await {
                        Ok(r) => r
                            .samples
                            .into_iter()
                            .filter(|s| s.tick.is_multiple_of(decimation))
                            .collect(),
                        Err(status) => {
                            let _ = tx.send(Err(status)).await;
                            return;
                        }
                    }
                } else {
                    Vec::new()
                }
            } else {
                std::mem::take(&mut sub.history)
            };
            for chunk in history.chunks(REPLAY_BATCH) {
                delivered += chunk.len() as u64;
                if tx
                    .send(Ok(batch_message(chunk, decimation, mask, 0, 0)))
                    .await
                    .is_err()
                {
                    return;
                }
            }
            drop(history);
            while let Some(batch) = sub.live.recv().await {
                delivered += batch.samples.len() as u64;
                let message = batch_message(
                    &batch.samples,
                    decimation,
                    mask,
                    batch.lost_before,
                    batch.lost_total,
                );
                if tx.send(Ok(message)).await.is_err() {
                    return;
                }
            }
            if end.wait_for(Option::is_some).await.is_err() {
                return;
            }
            let Ok(run) = daemon.get_run(&req.run_id) else {
                return;
            };
            let last_tick = run.ended.as_ref().map_or(run.ticks_done, |e| e.ticks);
            let owed = owed_samples(start_tick, last_tick, decimation);
            let _ = tx
                .send(Ok(pb::TelemetryMessage {
                    message: Some(pb::telemetry_message::Message::End(pb::RunEnd {
                        run: Some(convert::run_to_proto(&run)),
                        lost_total: owed.saturating_sub(delivered),
                        delivered,
                    })),
                }))
                .await;
        });
        Ok(Response::new(ReceiverStream::new(rx)))
    }
}

async fn read_recording(
    daemon: &Daemon,
    run_id: &str,
) -> Result<crate::recorder::Recording, Status> {
    let path = daemon.recording_path(run_id)?;
    tokio::task::spawn_blocking(move || crate::recorder::read(&path))
        .await
        .map_err(|e| Status::internal(format!("recording reader failed: {e}")))?
        .map_err(|e| Status::internal(e.to_string()))
}

#[tonic::async_trait]
impl pb::recording_service_server::RecordingService for Api {
    type ReadRecordingStream = ReceiverStream<Result<pb::SampleBatch, Status>>;
    type ExportCsvStream = ReceiverStream<Result<pb::CsvChunk, Status>>;

    async fn read_recording(
        &self,
        req: Request<pb::ReadRecordingRequest>,
    ) -> Result<Response<Self::ReadRecordingStream>, Status> {
        let recording = read_recording(&self.daemon, &req.into_inner().run_id).await?;
        let (tx, rx) = mpsc::channel(4);
        tokio::spawn(async move {
            for chunk in recording.samples.chunks(REPLAY_BATCH) {
                let batch = pb::SampleBatch {
                    first_sequence: chunk[0].tick,
                    samples: chunk
                        .iter()
                        .map(|s| convert::sample_to_proto(s, FieldMask::ALL))
                        .collect(),
                    lost_before: 0,
                    lost_total: 0,
                };
                if tx.send(Ok(batch)).await.is_err() {
                    return;
                }
            }
        });
        Ok(Response::new(ReceiverStream::new(rx)))
    }

    async fn export_csv(
        &self,
        req: Request<pb::ExportCsvRequest>,
    ) -> Result<Response<Self::ExportCsvStream>, Status> {
        let recording = read_recording(&self.daemon, &req.into_inner().run_id).await?;
        let (tx, rx) = mpsc::channel(4);
        tokio::spawn(async move {
            let mut text = String::from(crate::recorder::CSV_HEADER);
            for s in &recording.samples {
                text.push_str(&crate::recorder::csv_line(s));
                if text.len() >= 1 << 16 {
                    let data = std::mem::take(&mut text).into_bytes();
                    if tx.send(Ok(pb::CsvChunk { data })).await.is_err() {
                        return;
                    }
                }
            }
            if !text.is_empty() {
                let _ = tx
                    .send(Ok(pb::CsvChunk {
                        data: text.into_bytes(),
                    }))
                    .await;
            }
        });
        Ok(Response::new(ReceiverStream::new(rx)))
    }
}

#[cfg(test)]
mod tests {
    use super::owed_samples;

    #[test]
    fn owed_samples_counts_the_decimated_ticks_and_never_underflows() {
        // Ticks 0..10 every 3rd: 0, 3, 6, 9.
        assert_eq!(owed_samples(0, 10, 3), 4);
        assert_eq!(owed_samples(4, 10, 3), 2);
        assert_eq!(owed_samples(0, 10, 1), 10);
        // Live from tick 5, run ended after tick 5, every 4th: nothing is owed (this
        // used to subtract 2 from 1 and panic in the subscription task).
        assert_eq!(owed_samples(5, 6, 4), 0);
        assert_eq!(owed_samples(1, 2, u64::from(u32::MAX)), 0);
        assert_eq!(owed_samples(u64::MAX, 10, 3), 0);
    }
}
