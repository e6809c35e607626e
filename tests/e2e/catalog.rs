//! The run catalog in-process: earlier runs listed after a restart, ids that never come
//! back, ListRuns pages over 20,000 runs, retention, DeleteRun.

use std::path::{Path, PathBuf};

use ckcm_control::LawKind;
use ckcm_proto::v1 as pb;
use ckcm_testkit::{ScratchDir, Setup, grpc};
use pb::run_service_client::RunServiceClient;
use tonic::Code;
use tonic::transport::Channel;

use super::generated::{Layout, generate};
use super::{code_and_message, start, start_preset};

/// `setup` with its data dir pointing at `shared` (a symlink), so daemons one after
/// another share one data dir while each keeps its own scratch.
pub(crate) fn on_data_dir(setup: Setup, shared: &Path) -> Setup {
    std::os::unix::fs::symlink(shared, setup.data_dir()).expect("symlink the data dir");
    setup
}

/// The `runs/` folder of a data dir.
pub(crate) fn runs_dir(data_dir: &Path) -> PathBuf {
    data_dir.join("runs")
}

/// Every file of `dir` and its bytes.
pub(crate) fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut all: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            let name = e.file_name().into_string().unwrap();
            (name, std::fs::read(e.path()).unwrap())
        })
        .collect();
    all.sort();
    all
}

/// One ListRuns page.
async fn page(
    ch: &Channel,
    request: pb::ListRunsRequest,
) -> Result<pb::ListRunsResponse, tonic::Status> {
    Ok(RunServiceClient::new(ch.clone())
        .list_runs(request)
        .await?
        .into_inner())
}

/// Every id `request`'s filter and order list, page by page; checks each page's
/// `total_size`.
async fn all_pages(ch: &Channel, mut request: pb::ListRunsRequest) -> Vec<pb::Run> {
    let mut runs = Vec::new();
    let mut total = None;
    loop {
        let reply = page(ch, request.clone()).await.expect("ListRuns");
        assert!(reply.runs.len() <= request.page_size.max(1) as usize);
        assert_eq!(*total.get_or_insert(reply.total_size), reply.total_size);
        runs.extend(reply.runs);
        if reply.next_page_token.is_empty() {
            assert_eq!(runs.len() as u64, reply.total_size);
            return runs;
        }
        request.page_token = reply.next_page_token;
    }
}

async fn delete(ch: &Channel, run_id: &str) -> Result<u64, tonic::Status> {
    let request = pb::DeleteRunRequest {
        run_id: run_id.into(),
    };
    Ok(RunServiceClient::new(ch.clone())
        .delete_run(request)
        .await?
        .into_inner()
        .bytes_freed)
}

#[tokio::test]
async fn a_restarted_daemon_lists_earlier_runs_and_never_reuses_their_ids() {
    let shared = ScratchDir::new("catalog-restart");
    let first = on_data_dir(Setup::new("catalog-first"), shared.path())
        .start()
        .await;
    let ch = first.channel().await;
    let completed = start_preset(&ch, LawKind::SynTdeNftsmc, 0.3, pb::Clock::Accelerated).await;
    let completed = grpc::wait_run(&ch, &completed.id).await;
    let controller = super::create_preset(&ch, LawKind::Linear).await;
    let stopped = start(&ch, &controller.id, 30.0, pb::Clock::Realtime)
        .await
        .unwrap();
    drop(grpc::follow_until_tick(&ch, &stopped.id, 50).await);
    grpc::stop_run(&ch, &stopped.id, "").await.unwrap();
    let stopped = grpc::wait_run(&ch, &stopped.id).await;
    assert_eq!(stopped.end_reason(), pb::EndReason::Stopped);
    let recorded = grpc::recording(&ch, &completed.id).await;
    first.stop().await.unwrap();
    // A restore of an older copy could hold a file named in the future: ids go past it.
    let runs = runs_dir(shared.path());
    std::fs::hard_link(
        runs.join(format!("{}.mcap", completed.id)),
        runs.join("run-20991231-235959-999.mcap"),
    )
    .unwrap();
    let before = files(&runs);

    let second = on_data_dir(Setup::new("catalog-second"), shared.path())
        .start()
        .await;
    let ch = second.channel().await;
    let listed = grpc::list_runs(&ch).await;
    let ids: Vec<&str> = listed.iter().map(|r| r.id.as_str()).collect();
    assert_eq!(ids, [&completed.id, &stopped.id, "run-20991231-235959-999"]);
    for (old, new) in [&completed, &stopped].into_iter().zip(&listed) {
        assert_eq!(new.state(), pb::RunState::Ended, "{}", old.id);
        assert_eq!(
            (new.end_reason, &new.metrics, &new.spec, new.ticks_done),
            (old.end_reason, &old.metrics, &old.spec, old.ticks_done),
            "{}",
            old.id
        );
        assert_eq!(
            (&new.rig_id, &new.controller_id),
            (&old.rig_id, &old.controller_id)
        );
        assert_eq!(
            (new.clock, new.period_s, new.total_ticks),
            (old.clock, old.period_s, old.total_ticks)
        );
        // The manifest's start (at launch) is the catalog's; GetRun said tick 0's
        // deadline, moments later.
        assert!((new.started_unix_s - old.started_unix_s).abs() < 1.0);
        let bytes = std::fs::metadata(runs.join(format!("{}.mcap", old.id)))
            .unwrap()
            .len();
        assert_eq!((new.recording_bytes, old.recording_bytes), (bytes, bytes));
    }
    // Reads and exports of an earlier run work as before the restart.
    assert_eq!(grpc::recording(&ch, &completed.id).await, recorded);
    assert_eq!(
        grpc::get_run(&ch, &stopped.id).await.unwrap().id,
        stopped.id
    );
    // Earlier runs never latch a rig, and a new run's id comes after every listed one.
    let again = start_preset(&ch, LawKind::Linear, 0.05, pb::Clock::Accelerated).await;
    assert_eq!(again.id, "run-21000101-000000-000");
    grpc::wait_run(&ch, &again.id).await;
    let after = files(&runs);
    assert!(
        before.iter().all(|f| after.contains(f)),
        "an earlier file changed"
    );
    assert_eq!(after.len(), before.len() + 1);
}

fn list(page_size: u32, rig: &str, states: &[pb::RunState], newest: bool) -> pb::ListRunsRequest {
    pb::ListRunsRequest {
        page_size,
        page_token: String::new(),
        rig_id: rig.into(),
        states: states.iter().map(|s| (*s).into()).collect(),
        order: if newest {
            pb::RunOrder::NewestFirst
        } else {
            pb::RunOrder::OldestFirst
        }
        .into(),
    }
}

#[tokio::test]
async fn list_runs_pages_20000_runs_in_both_orders_with_filters_and_stays_stable() {
    let setup = Setup::new("catalog-20000").toml("[recording]\nmin_free_bytes = 0\n");
    let ids = generate(&runs_dir(&setup.data_dir()), 20_000, Layout::Linked);
    let daemon = setup.start().await;
    let ch = daemon.channel().await;
    let oldest = all_pages(&ch, list(1000, "", &[], false)).await;
    assert_eq!(oldest.len(), 20_000);
    assert_eq!(
        oldest.iter().map(|r| &r.id).collect::<Vec<_>>(),
        ids.iter().collect::<Vec<_>>()
    );
    let newest = all_pages(&ch, list(777, "", &[], true)).await;
    assert!(newest.iter().map(|r| &r.id).eq(ids.iter().rev()));
    let default = page(&ch, pb::ListRunsRequest::default()).await.unwrap();
    assert_eq!((default.runs.len(), default.total_size), (100, 20_000));
    // Filters: by rig, by state, both; an unknown rig is an empty page.
    let lab1 = all_pages(&ch, list(1000, "lab1", &[], false)).await;
    assert!(lab1.len() == 10_000 && lab1.iter().all(|r| r.rig_id == "lab1"));
    let interrupted = all_pages(&ch, list(1000, "", &[pb::RunState::Interrupted], true)).await;
    assert_eq!(interrupted.len(), 10_000);
    for r in &interrupted {
        assert_eq!(
            (r.state(), r.end_reason(), r.ticks_done),
            (pb::RunState::Interrupted, pb::EndReason::Unspecified, 5)
        );
        assert_eq!(r.metrics.as_ref().unwrap().ticks, 5);
    }
    let sim0_ended = all_pages(&ch, list(1000, "sim0", &[pb::RunState::Ended], false)).await;
    assert!(
        sim0_ended.len() == 5_000 && sim0_ended.iter().all(|r| r.state() == pb::RunState::Ended)
    );
    let both = all_pages(
        &ch,
        list(
            1000,
            "",
            &[pb::RunState::Ended, pb::RunState::Interrupted],
            false,
        ),
    )
    .await;
    assert_eq!(both.len(), 20_000);
    let none = page(&ch, list(10, "no-such-rig", &[], false))
        .await
        .unwrap();
    assert_eq!(
        (
            none.runs.len(),
            none.total_size,
            none.next_page_token.as_str()
        ),
        (0, 0, "")
    );
    assert!(
        page(&ch, list(10, "", &[pb::RunState::Running], false))
            .await
            .unwrap()
            .runs
            .is_empty()
    );
    // Bad page sizes and tokens name their field.
    let (code, message) = code_and_message(page(&ch, list(1001, "", &[], false)).await);
    assert_eq!(code, Code::InvalidArgument);
    assert!(
        message.starts_with("page_size: must be 1-1000"),
        "{message}"
    );
    let mut forged = list(10, "", &[], false);
    forged.page_token = "0123456789abcdef".repeat(3);
    let (code, message) = code_and_message(page(&ch, forged).await);
    assert_eq!(code, Code::InvalidArgument);
    assert!(
        message.starts_with("page_token: not a token this daemon issued"),
        "{message}"
    );
    let first = page(&ch, list(100, "", &[], false)).await.unwrap();
    let mut other_filter = list(100, "lab1", &[], false);
    other_filter.page_token = first.next_page_token.clone();
    let (code, message) = code_and_message(page(&ch, other_filter).await);
    assert_eq!(code, Code::InvalidArgument);
    assert!(
        message.starts_with("page_token: was issued for another filter"),
        "{message}"
    );
    // Deleting runs on this page and a later one, or adding one, shifts nothing.
    delete(&ch, &ids[5]).await.unwrap();
    delete(&ch, &ids[150]).await.unwrap();
    let added = start_preset(&ch, LawKind::Linear, 0.05, pb::Clock::Accelerated).await;
    let mut next = list(100, "", &[], false);
    next.page_token = first.next_page_token;
    let second = page(&ch, next).await.unwrap();
    let expected: Vec<&String> = ids[100..201].iter().filter(|id| **id != ids[150]).collect();
    assert_eq!(
        second.runs.iter().map(|r| &r.id).collect::<Vec<_>>(),
        expected
    );
    assert_eq!(second.total_size, 20_000 - 2 + 1);
    assert!(added.id > ids[19_999]);
}

#[tokio::test]
async fn retention_removes_the_oldest_runs_file_and_entry_together() {
    let by_count =
        Setup::new("retention-runs").toml("[recording]\nmax_runs = 3\nmin_free_bytes = 0\n");
    let ids = generate(&runs_dir(&by_count.data_dir()), 5, Layout::Linked);
    let runs = runs_dir(&by_count.data_dir());
    let daemon = by_count.start().await;
    let ch = daemon.channel().await;
    // At start: the two oldest go.
    let listed: Vec<String> = grpc::list_runs(&ch)
        .await
        .into_iter()
        .map(|r| r.id)
        .collect();
    assert_eq!(listed, ids[2..]);
    for id in &ids[..2] {
        assert!(!runs.join(format!("{id}.mcap")).exists(), "{id}");
        assert_eq!(
            grpc::get_run(&ch, id).await.unwrap_err().code(),
            Code::NotFound
        );
    }
    // A run that ends pushes the next oldest out; the going run itself is never counted out.
    let run = start_preset(&ch, LawKind::Linear, 0.05, pb::Clock::Accelerated).await;
    grpc::wait_run(&ch, &run.id).await;
    let listed: Vec<String> = grpc::list_runs(&ch)
        .await
        .into_iter()
        .map(|r| r.id)
        .collect();
    assert_eq!(listed, [ids[3].clone(), ids[4].clone(), run.id.clone()]);
    assert!(!runs.join(format!("{}.mcap", ids[2])).exists());
    assert_eq!(std::fs::read_dir(&runs).unwrap().count(), 3);
    drop(daemon);

    // By bytes: room for the two newest and half another (distinct files of about one size).
    let by_bytes = Setup::new("retention-bytes");
    let ids = generate(&runs_dir(&by_bytes.data_dir()), 4, Layout::Distinct);
    let runs = runs_dir(&by_bytes.data_dir());
    let sizes: Vec<u64> = ids
        .iter()
        .map(|id| {
            std::fs::metadata(runs.join(format!("{id}.mcap")))
                .unwrap()
                .len()
        })
        .collect();
    let limit = sizes[2] + sizes[3] + sizes[3] / 2;
    let daemon = by_bytes
        .toml(&format!(
            "[recording]\nmax_bytes = {limit}\nmin_free_bytes = 0\n"
        ))
        .start()
        .await;
    let ch = daemon.channel().await;
    let listed = grpc::list_runs(&ch).await;
    assert_eq!(
        listed.iter().map(|r| &r.id).collect::<Vec<_>>(),
        [&ids[2], &ids[3]]
    );
    assert!(listed.iter().map(|r| r.recording_bytes).sum::<u64>() <= limit);
    let left: Vec<String> = files(&runs).into_iter().map(|(name, _)| name).collect();
    assert_eq!(
        left,
        [format!("{}.mcap", ids[2]), format!("{}.mcap", ids[3])]
    );
}

#[tokio::test]
async fn delete_run_removes_an_ended_run_and_refuses_a_going_or_unknown_one() {
    let daemon = Setup::new("delete-run").start().await;
    let ch = daemon.channel().await;
    let controller = super::create_preset(&ch, LawKind::Linear).await;
    let going = start(&ch, &controller.id, 30.0, pb::Clock::Realtime)
        .await
        .unwrap();
    let (code, message) = code_and_message(delete(&ch, &going.id).await);
    assert_eq!(code, Code::FailedPrecondition);
    assert!(
        message.contains(&going.id) && message.contains("is going"),
        "{message}"
    );
    grpc::stop_run(&ch, &going.id, "").await.unwrap();
    let ended = grpc::wait_run(&ch, &going.id).await;
    let path = PathBuf::from(&ended.recording_path);
    assert_eq!(
        std::fs::metadata(&path).unwrap().len(),
        ended.recording_bytes
    );
    assert_eq!(delete(&ch, &ended.id).await.unwrap(), ended.recording_bytes);
    assert!(!path.exists());
    assert_eq!(
        grpc::get_run(&ch, &ended.id).await.unwrap_err().code(),
        Code::NotFound
    );
    assert_eq!(
        delete(&ch, &ended.id).await.unwrap_err().code(),
        Code::NotFound
    );
    assert!(grpc::list_runs(&ch).await.is_empty());
    // The run whose end latches its rig stays until ResetRig acknowledges it.
    let latching = start(&ch, &controller.id, 30.0, pb::Clock::Realtime)
        .await
        .unwrap();
    drop(grpc::follow_until_tick(&ch, &latching.id, 10).await);
    grpc::e_stop(&ch, "sim0", "tester").await.unwrap();
    let latching = grpc::wait_run(&ch, &latching.id).await;
    assert_eq!(latching.end_reason(), pb::EndReason::Estop);
    let (code, message) = code_and_message(delete(&ch, &latching.id).await);
    assert_eq!(code, Code::FailedPrecondition);
    assert!(message.contains("latches rig `sim0`"), "{message}");
    grpc::reset_rig(&ch, "sim0", "tester").await.unwrap();
    assert_eq!(
        delete(&ch, &latching.id).await.unwrap(),
        latching.recording_bytes
    );
    let (code, message) = code_and_message(delete(&ch, "run-20250101-000000-000").await);
    assert_eq!(
        (code, message.as_str()),
        (Code::NotFound, "run `run-20250101-000000-000` not found")
    );

    // DeleteRun is an operator's: a viewer is refused before anything is looked up.
    let viewer_token = "viewer-token-0123456789abcdef";
    let guarded = Setup::new("delete-run-viewer")
        .toml(&format!(
            "[[auth.tokens]]\nname = \"dash\"\nrole = \"viewer\"\ntoken = \"{viewer_token}\"\n"
        ))
        .start()
        .await;
    let mut request = tonic::Request::new(pb::DeleteRunRequest {
        run_id: "run-20250101-000000-000".into(),
    });
    request.metadata_mut().insert(
        "authorization",
        format!("Bearer {viewer_token}").parse().unwrap(),
    );
    let refused = RunServiceClient::new(guarded.channel().await)
        .delete_run(request)
        .await
        .unwrap_err();
    assert_eq!(refused.code(), Code::PermissionDenied, "{refused:?}");
}
