//! SIGTERM, through the real `ckcmd`: the safe state applied, the recording closed, and
//! nothing restarted by the next daemon.

use ckcm_proto::v1 as pb;
use ckcm_testkit::grpc::{follow_until_tick, start_run as start};
use ckcm_testkit::{Setup, recording_file};
use pb::run_service_client::RunServiceClient;

use crate::{CONFIG, controller, daemon, realtime};

#[tokio::test]
async fn sigterm_applies_the_safe_state_and_nothing_restarts() {
    let mut d = Setup::new("sigterm")
        .toml(CONFIG)
        .start_binary(env!("CARGO_BIN_EXE_ckcmd"))
        .await;
    let ch = d.channel().await;
    let id = controller(&ch, "sim0").await;
    let run = start(&ch, realtime(&id, 20.0, 60.0)).await.unwrap();
    let _live = follow_until_tick(&ch, &run.id, 200).await;
    assert!(d.terminate().success(), "exit 0 on SIGTERM");
    let path = d.data_dir().join("runs").join(format!("{}.mcap", run.id));
    let rec = recording_file::read(&path).unwrap();
    let end = rec.end.expect("end line written");
    assert_eq!(end.reason, recording_file::EndReason::Shutdown);
    let halt = end.halt.expect("halt recorded");
    assert!(halt.tick - halt.trigger_tick <= 1, "{halt:?}");
    let last = rec.samples.last().unwrap();
    assert_eq!(
        (last.tick, [last.force[0], last.force[1]]),
        (halt.tick, [0.0, 0.0])
    );
    assert_eq!(rec.samples.len() as u64, end.ticks);
    // A restarted daemon resumes nothing.
    let d2 = daemon("sigterm-restart").await;
    let ch2 = d2.channel().await;
    let runs = RunServiceClient::new(ch2)
        .list_runs(pb::ListRunsRequest::default())
        .await
        .unwrap()
        .into_inner();
    assert!(runs.runs.is_empty());
}
