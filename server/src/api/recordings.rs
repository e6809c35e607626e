//! RecordingService: a run's recording as sample batches, CSV or JSON Lines text, or
//! the MCAP file itself. The daemon's producers read the file as the client consumes
//! and convert each item with the function given here (`crate::daemon::Produced`).

use crate::daemon::RunId;
use ckcm_proto::v1 as pb;
use tokio_stream::wrappers::ReceiverStream;
use tonic::{Request, Response, Status};

use super::convert::{FieldMask, IntoStatus, id};
use super::{Api, Reply};

type Piped<M> = ReceiverStream<Result<M, Status>>;

#[tonic::async_trait]
impl pb::recording_service_server::RecordingService for Api {
    type ReadRecordingStream = Piped<pb::SampleBatch>;
    type ExportCsvStream = Piped<pb::CsvChunk>;
    type ExportJsonlStream = Piped<pb::JsonlChunk>;
    type DownloadRecordingStream = Piped<pb::FileChunk>;

    async fn read_recording(
        &self,
        request: Request<pb::ReadRecordingRequest>,
    ) -> Reply<Self::ReadRecordingStream> {
        let pb::ReadRecordingRequest { run_id } = request.into_inner();
        let run_id = id::<RunId>("run_id", run_id).into_status()?;
        let batches = self
            .daemon
            .recorded_batches(&run_id, |b| FieldMask::ALL.batch(&b))
            .await?;
        Ok(Response::new(ReceiverStream::new(batches)))
    }

    async fn export_csv(
        &self,
        request: Request<pb::ExportCsvRequest>,
    ) -> Reply<Self::ExportCsvStream> {
        let pb::ExportCsvRequest { run_id } = request.into_inner();
        let run_id = id::<RunId>("run_id", run_id).into_status()?;
        let chunks = self
            .daemon
            .export_csv(&run_id, |text| pb::CsvChunk {
                data: text.into_bytes(),
            })
            .await?;
        Ok(Response::new(ReceiverStream::new(chunks)))
    }

    async fn export_jsonl(
        &self,
        request: Request<pb::ExportJsonlRequest>,
    ) -> Reply<Self::ExportJsonlStream> {
        let pb::ExportJsonlRequest { run_id } = request.into_inner();
        let run_id = id::<RunId>("run_id", run_id).into_status()?;
        let chunks = self
            .daemon
            .export_jsonl(&run_id, |text| pb::JsonlChunk {
                data: text.into_bytes(),
            })
            .await?;
        Ok(Response::new(ReceiverStream::new(chunks)))
    }

    async fn download_recording(
        &self,
        request: Request<pb::DownloadRecordingRequest>,
    ) -> Reply<Self::DownloadRecordingStream> {
        let pb::DownloadRecordingRequest { run_id } = request.into_inner();
        let run_id = id::<RunId>("run_id", run_id).into_status()?;
        let file = self
            .daemon
            .recording_file(&run_id, |piece| pb::FileChunk {
                offset: piece.offset,
                data: piece.data,
                total_bytes: piece.total_bytes,
            })
            .await?;
        Ok(Response::new(ReceiverStream::new(file)))
    }
}
