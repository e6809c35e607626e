//! RecordingService: an ended run's recording, as sample batches or as CSV.

use ckcm_proto::v1 as pb;
use tokio::sync::mpsc;
use tokio_stream::wrappers::ReceiverStream;
use tonic::{Request, Response, Status};

use super::convert::{FieldMask, id};
use super::{Api, Reply};

/// Sends every item of `items`, converted, until the client goes away.
fn stream<I, M>(
    items: I,
    convert: impl Fn(I::Item) -> M + Send + 'static,
) -> ReceiverStream<Result<M, Status>>
where
    I: Iterator + Send + 'static,
    I::Item: Send,
    M: Send + 'static,
{
    let (tx, rx) = mpsc::channel(4);
    tokio::spawn(async move {
        for item in items {
            if tx.send(Ok(convert(item))).await.is_err() {
                return;
            }
        }
    });
    ReceiverStream::new(rx)
}

#[tonic::async_trait]
impl pb::recording_service_server::RecordingService for Api {
    type ReadRecordingStream = ReceiverStream<Result<pb::SampleBatch, Status>>;
    type ExportCsvStream = ReceiverStream<Result<pb::CsvChunk, Status>>;
    type ExportJsonlStream = ReceiverStream<Result<pb::JsonlChunk, Status>>;
    type DownloadRecordingStream = ReceiverStream<Result<pb::FileChunk, Status>>;

    async fn read_recording(
        &self,
        request: Request<pb::ReadRecordingRequest>,
    ) -> Reply<Self::ReadRecordingStream> {
        let pb::ReadRecordingRequest { run_id } = request.into_inner();
        let run_id = id("run_id", run_id)?;
        let batches = self.daemon.recorded_batches(&run_id).await?;
        Ok(Response::new(stream(batches, |b| FieldMask::ALL.batch(&b))))
    }

    async fn export_csv(
        &self,
        request: Request<pb::ExportCsvRequest>,
    ) -> Reply<Self::ExportCsvStream> {
        let pb::ExportCsvRequest { run_id } = request.into_inner();
        let run_id = id("run_id", run_id)?;
        let chunks = self.daemon.export_csv(&run_id).await?;
        Ok(Response::new(stream(chunks, |text| pb::CsvChunk {
            data: text.into_bytes(),
        })))
    }

    async fn export_jsonl(
        &self,
        _request: Request<pb::ExportJsonlRequest>,
    ) -> Reply<Self::ExportJsonlStream> {
        // PLACEHOLDER (issue 10, exports).
        Err(Status::unimplemented("ExportJsonl is not built yet"))
    }

    async fn download_recording(
        &self,
        request: Request<pb::DownloadRecordingRequest>,
    ) -> Reply<Self::DownloadRecordingStream> {
        let pb::DownloadRecordingRequest { run_id } = request.into_inner();
        let run_id = id("run_id", run_id)?;
        let file = self.daemon.recording_file(&run_id)?;
        Ok(Response::new(stream(file, |piece| pb::FileChunk {
            offset: piece.offset,
            data: piece.data,
            total_bytes: piece.total_bytes,
        })))
    }
}
