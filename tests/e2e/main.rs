//! End-to-end tests of `ckcmd` over gRPC: the daemon in-process through `serve()` on an
//! ephemeral port (ready once its health service says SERVING) for the API's behaviour,
//! and the real binary for what is about the process (SIGTERM, exit codes).

use std::time::Duration;

use ckcm_control::LawKind;
use ckcm_proto::v1 as pb;
use ckcm_testkit::grpc;
use tonic::Code;
use tonic::transport::Channel;

mod catalog;
mod crash;
mod custom_laws;
mod errors;
mod generated;
mod memory;
mod process;
mod realtime;
mod replay;
mod requests;
mod runs;
mod setpoints;

async fn create_preset(channel: &Channel, kind: LawKind) -> pb::Controller {
    grpc::create_preset(channel, "sim0", grpc::law(kind)).await
}

async fn start(
    channel: &Channel,
    controller_id: &str,
    duration_s: f64,
    clock: pb::Clock,
) -> Result<pb::Run, tonic::Status> {
    // These tests send no heartbeats: the longest window keeps REALTIME runs alive.
    grpc::start_run(
        channel,
        grpc::paper_run(controller_id, duration_s, clock, 60.0),
    )
    .await
}

/// A run of a new preset controller of `kind` on sim0, started.
async fn start_preset(
    channel: &Channel,
    kind: LawKind,
    duration_s: f64,
    clock: pb::Clock,
) -> pb::Run {
    let controller = create_preset(channel, kind).await;
    start(channel, &controller.id, duration_s, clock)
        .await
        .unwrap()
}

/// Everything a subscription delivered.
struct Received {
    samples: Vec<pb::Sample>,
    batches: Vec<(u64, usize, u64, u64)>,
    end: pb::RunEnd,
}

async fn follow(
    channel: &Channel,
    run_id: &str,
    from_start: bool,
    pause: Option<Duration>,
) -> Received {
    let mut stream = grpc::subscribe(channel, run_id, from_start).await;
    let mut samples = Vec::new();
    let mut batches = Vec::new();
    while let Some(message) = stream.message().await.unwrap() {
        match message.message.unwrap() {
            pb::telemetry_message::Message::Batch(b) => {
                batches.push((
                    b.first_sequence,
                    b.samples.len(),
                    b.lost_before,
                    b.lost_total,
                ));
                samples.extend(b.samples);
                if let Some(p) = pause {
                    // A deliberately slow reader.
                    tokio::time::sleep(p).await;
                }
            }
            pb::telemetry_message::Message::End(end) => {
                return Received {
                    samples,
                    batches,
                    end,
                };
            }
        }
    }
    panic!("stream ended without RunEnd");
}

fn assert_contiguous(samples: &[pb::Sample], from: u64, to: u64) {
    assert_eq!(
        samples.len() as u64,
        to - from,
        "ticks must run {from}..{to} once each"
    );
    for (k, s) in samples.iter().enumerate() {
        assert_eq!(
            s.tick,
            from + k as u64,
            "ticks must run {from}..{to} once each"
        );
    }
}

/// Equal sample by sample; on a mismatch, names the first differing tick only.
fn assert_same_samples(a: &[pb::Sample], b: &[pb::Sample], what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: lengths differ");
    if let Some((x, y)) = a.iter().zip(b).find(|(x, y)| x != y) {
        panic!("{what}: first difference at tick {}:\n{x:?}\n{y:?}", x.tick);
    }
}
fn code_and_message(result: Result<impl std::fmt::Debug, tonic::Status>) -> (Code, String) {
    let status = result.expect_err("the request must be refused");
    (status.code(), status.message().to_owned())
}
