//! SweepService through the daemon in-process: a grid's rows equal separate runs
//! through the API bit for bit, a diverging point is recorded halted while the sweep
//! completes, bad specs are refused naming the field, and the life of a sweep (watch,
//! cancel, download, a restart).

use ckcm_proto::v1 as pb;
use futures_util::StreamExt;
use pb::sweep_service_client::SweepServiceClient;
use tonic::transport::Channel;

mod api;
mod bounds;
mod life;
mod stored;
mod tuning;

fn number(x: f64) -> pb::SweepValue {
    pb::SweepValue {
        value: Some(pb::sweep_value::Value::Number(x)),
    }
}

fn list(target: &str, values: &[f64]) -> pb::SweepAxis {
    pb::SweepAxis {
        target: target.into(),
        values: Some(pb::sweep_axis::Values::List(pb::SweepValueList {
            values: values.iter().copied().map(number).collect(),
        })),
    }
}

fn spec(controller_id: &str, duration_s: f64, axes: Vec<pb::SweepAxis>) -> pb::SweepSpec {
    pb::SweepSpec {
        controller_id: controller_id.into(),
        trajectory: Some(pb::Trajectory {
            kind: Some(pb::trajectory::Kind::Paper(pb::trajectory::Paper {})),
        }),
        duration_s,
        axes,
        ..Default::default()
    }
}

async fn start(ch: &Channel, spec: pb::SweepSpec) -> Result<pb::Sweep, tonic::Status> {
    SweepServiceClient::new(ch.clone())
        .start_sweep(pb::StartSweepRequest {
            spec: Some(spec),
            workers: 0,
            record_points: false,
        })
        .await
        .map(|r| r.into_inner())
}

/// Watches sweep `id` to its end: every update in order.
async fn watch(ch: &Channel, id: &str, from_index: u64) -> Vec<pb::SweepUpdate> {
    let mut stream = SweepServiceClient::new(ch.clone())
        .watch_sweep(pb::WatchSweepRequest {
            sweep_id: id.into(),
            from_index,
        })
        .await
        .unwrap()
        .into_inner();
    let mut updates = Vec::new();
    while let Some(update) = stream.next().await {
        updates.push(update.unwrap());
    }
    updates
}

async fn read_rows(ch: &Channel, id: &str) -> Vec<pb::SweepRow> {
    let mut stream = SweepServiceClient::new(ch.clone())
        .read_sweep_results(pb::ReadSweepResultsRequest {
            sweep_id: id.into(),
        })
        .await
        .unwrap()
        .into_inner();
    let mut rows = Vec::new();
    while let Some(batch) = stream.next().await {
        rows.extend(batch.unwrap().rows);
    }
    rows
}
