//! TelemetryService: a run's samples to one subscriber, as [`crate::replay`] orders
//! them; this file only turns each item into a message.

use std::sync::Arc;

use ckcm_proto::v1 as pb;
use tokio::sync::mpsc;
use tokio_stream::wrappers::ReceiverStream;
use tonic::{Request, Response, Status};

use super::convert::{FieldMask, IntoStatus, SubscribeArgs};
use super::{Api, Reply};
use crate::daemon::{Replay, ReplayItem, RunEnd};

fn message(item: ReplayItem, mask: FieldMask) -> pb::TelemetryMessage {
    use pb::telemetry_message::Message;
    let message = match item {
        ReplayItem::Batch(batch) => Message::Batch(mask.batch(&batch)),
        ReplayItem::End(end) => {
            let RunEnd {
                run,
                lost_total,
                delivered,
            } = *end;
            Message::End(pb::RunEnd {
                run: Some((&run).into()),
                lost_total,
                delivered,
            })
        }
    };
    pb::TelemetryMessage {
        message: Some(message),
    }
}

#[tonic::async_trait]
impl pb::telemetry_service_server::TelemetryService for Api {
    type SubscribeStream = ReceiverStream<Result<pb::TelemetryMessage, Status>>;

    async fn subscribe(
        &self,
        request: Request<pb::SubscribeRequest>,
    ) -> Reply<Self::SubscribeStream> {
        let SubscribeArgs { replay, mask } = request.into_inner().try_into().into_status()?;
        let mut replay = Replay::open(Arc::clone(&self.daemon), replay)?;
        let (tx, rx) = mpsc::channel(crate::daemon::STREAM_CAPACITY);
        tokio::spawn(async move {
            while let Some(item) = replay.next().await {
                let item = item.map(|i| message(i, mask)).map_err(Status::from);
                if tx.send(item).await.is_err() {
                    return;
                }
            }
        });
        Ok(Response::new(ReceiverStream::new(rx)))
    }
}
