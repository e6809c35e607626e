//! The life of a sweep: a watcher from a later index, cancel, the second sweep past
//! `sweep.max_active`, the plan a shard runs, the download, and a restart.

use ckcm_proto::v1 as pb;
use ckcm_testkit::{ScratchDir, Setup, grpc};
use futures_util::StreamExt;
use pb::sweep_service_client::SweepServiceClient;
use tonic::Code;

use crate::{list, read_rows, spec, start, watch};

fn long_axis() -> pb::SweepAxis {
    pb::SweepAxis {
        target: "gains.kd".into(),
        values: Some(pb::sweep_axis::Values::Linear(pb::SweepRange {
            first: 150.0,
            last: 250.0,
            count: 400,
        })),
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_cancelled_sweep_keeps_its_rows_and_a_second_one_waits_for_max_active() {
    let daemon = Setup::new("sweep-cancel").start().await;
    let ch = daemon.channel().await;
    let base = grpc::create_preset(&ch, "sim0", pb::Law::Linear).await;
    let sweep = start(&ch, spec(&base.id, 2.0, vec![long_axis()]))
        .await
        .unwrap();
    let second = start(&ch, spec(&base.id, 0.1, vec![list("gains.kd", &[200.0])]))
        .await
        .unwrap_err();
    assert_eq!(second.code(), Code::ResourceExhausted);
    assert!(
        second.message().contains("sweep.max_active"),
        "{}",
        second.message()
    );
    // Wait on the stream for some rows, then cancel.
    let mut stream = SweepServiceClient::new(ch.clone())
        .watch_sweep(pb::WatchSweepRequest {
            sweep_id: sweep.sweep_id.clone(),
            from_index: 0,
        })
        .await
        .unwrap()
        .into_inner();
    let mut seen = 0;
    while seen < 3 {
        seen += stream.next().await.unwrap().unwrap().rows.len();
    }
    let cancelled = SweepServiceClient::new(ch.clone())
        .cancel_sweep(pb::CancelSweepRequest {
            sweep_id: sweep.sweep_id.clone(),
        })
        .await
        .unwrap()
        .into_inner();
    assert_eq!(cancelled.sweep_id, sweep.sweep_id);
    let mut last = None;
    while let Some(u) = stream.next().await {
        last = u.unwrap().sweep;
    }
    let last = last.unwrap();
    assert_eq!(last.state(), pb::SweepState::Cancelled);
    assert_eq!(last.error, "cancelled by CancelSweep");
    assert!(last.done >= 3 && last.done < 400, "{}", last.done);
    let rows = read_rows(&ch, &sweep.sweep_id).await;
    assert_eq!(rows.len() as u64, last.done);
    assert!(rows.iter().enumerate().all(|(i, r)| r.index == i as u64));
    // With the first ended, a second starts.
    assert!(
        start(&ch, spec(&base.id, 0.1, vec![list("gains.kd", &[200.0])]))
            .await
            .is_ok()
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn rows_survive_a_restart_and_a_watch_from_an_index_gets_the_rest() {
    let shared = ScratchDir::new("sweep-restart");
    let on_shared = |name| {
        let setup = Setup::new(name);
        std::os::unix::fs::symlink(shared.path(), setup.data_dir()).unwrap();
        setup
    };
    let first = on_shared("sweep-restart-1").start().await;
    let ch = first.channel().await;
    let base = grpc::create_preset(&ch, "sim0", pb::Law::TdeLinear).await;
    let sweep = start(
        &ch,
        spec(
            &base.id,
            0.2,
            vec![list("gains.kp", &[3000.0, 5000.0, 7704.0, 9000.0, 12000.0])],
        ),
    )
    .await
    .unwrap();
    let all = watch(&ch, &sweep.sweep_id, 0).await;
    let rows: Vec<_> = all.into_iter().flat_map(|u| u.rows).collect();
    let later: Vec<_> = watch(&ch, &sweep.sweep_id, 3)
        .await
        .into_iter()
        .flat_map(|u| u.rows)
        .collect();
    assert_eq!(later, rows[3..].to_vec());
    let plan = SweepServiceClient::new(ch.clone())
        .plan_sweep(pb::PlanSweepRequest {
            spec: Some(spec(
                &base.id,
                0.2,
                vec![list("gains.kp", &[3000.0, 5000.0, 7704.0, 9000.0, 12000.0])],
            )),
            shards: 2,
        })
        .await
        .unwrap()
        .into_inner();
    let got = SweepServiceClient::new(ch.clone())
        .get_sweep(pb::GetSweepRequest {
            sweep_id: sweep.sweep_id.clone(),
        })
        .await
        .unwrap()
        .into_inner();
    assert_eq!((plan.points, plan.shards), (5, 2));
    assert_eq!(
        plan.digest, got.digest,
        "the plan of the same spec is the sweep's"
    );
    let mut download = SweepServiceClient::new(ch.clone())
        .download_sweep_results(pb::DownloadSweepResultsRequest {
            sweep_id: sweep.sweep_id.clone(),
        })
        .await
        .unwrap()
        .into_inner();
    let mut bytes = Vec::new();
    while let Some(chunk) = download.next().await {
        bytes.extend(chunk.unwrap().data);
    }
    let file = shared
        .path()
        .join("sweeps")
        .join(format!("{}.jsonl", sweep.sweep_id));
    assert_eq!(bytes, std::fs::read(&file).unwrap());
    first.stop().await.unwrap();

    let second = on_shared("sweep-restart-2").start().await;
    let ch = second.channel().await;
    let again = SweepServiceClient::new(ch.clone())
        .get_sweep(pb::GetSweepRequest {
            sweep_id: sweep.sweep_id.clone(),
        })
        .await
        .unwrap()
        .into_inner();
    assert_eq!(again.state(), pb::SweepState::Completed);
    assert_eq!(
        (again.done, again.completed, again.digest.as_str()),
        (5, 5, got.digest.as_str())
    );
    assert_eq!(read_rows(&ch, &sweep.sweep_id).await, rows);
    // Ids are never reused.
    let base = grpc::create_preset(&ch, "sim0", pb::Law::TdeLinear).await;
    let next = start(&ch, spec(&base.id, 0.1, vec![list("gains.kp", &[3000.0])]))
        .await
        .unwrap();
    assert!(
        next.sweep_id > sweep.sweep_id,
        "{} after {}",
        next.sweep_id,
        sweep.sweep_id
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn recorded_points_replay_bit_for_bit_and_end_with_their_rows() {
    let daemon = Setup::new("sweep-record").start().await;
    let ch = daemon.channel().await;
    let base = grpc::create_preset(&ch, "sim0", pb::Law::SynTdeNftsmc).await;
    let sweep = SweepServiceClient::new(ch.clone())
        .start_sweep(pb::StartSweepRequest {
            spec: Some(spec(
                &base.id,
                0.4,
                vec![list("gains.mbar", &[0.1, 40.0, 0.2])],
            )),
            workers: 0,
            record_points: true,
        })
        .await
        .unwrap()
        .into_inner();
    assert!(sweep.recorded);
    let rows: Vec<_> = watch(&ch, &sweep.sweep_id, 0)
        .await
        .into_iter()
        .flat_map(|u| u.rows)
        .collect();
    assert_eq!(rows.len(), 3);
    let dir = daemon.data_dir().join("sweeps").join(&sweep.sweep_id);
    for row in &rows {
        let path = dir.join(format!("point-{:06}.mcap", row.index));
        let recording = ckcm_server::recorder::read(&path).unwrap();
        assert_eq!(
            recording.samples.len() as u64,
            row.ticks,
            "point {}",
            row.index
        );
        assert_eq!(
            recording.manifest.identity.run_id,
            format!("{}-point-{:06}", sweep.sweep_id, row.index)
        );
        let end = recording.end.clone().expect("an end record");
        let m = row.metrics.clone().unwrap();
        assert_eq!(end.metrics.aate_mm, m.aate_mm, "point {}", row.index);
        assert_eq!(end.ticks, row.ticks);
        let report = ckcm_server::recorder::replay::replay(&recording).unwrap();
        assert!(
            report.mismatch.is_none(),
            "point {}: {:?}",
            row.index,
            report.mismatch
        );
        assert_eq!(report.compared, row.ticks);
    }
    assert_eq!(rows[1].outcome(), pb::SweepOutcome::Halted);
    let halted = ckcm_server::recorder::read(&dir.join("point-000001.mcap")).unwrap();
    assert_eq!(
        halted.end.unwrap().reason,
        ckcm_server::recorder::outcome::EndReason::LimitTrip
    );
}
