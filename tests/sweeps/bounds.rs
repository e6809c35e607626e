//! Bounds, hangs and the disk through the API: every size a tuning sets has its cap (a
//! population of 2^32 − 1, a budget smaller than its scenarios), an INTEGER range
//! without an integer is refused and the next sweep runs, a sweep's axes are held to the
//! caps of a run (substeps, ticks), a point of the heaviest substeps a run may have is
//! cancelled and shut down promptly, a huge target is refused in a short message, and
//! the free-space floor refuses a sweep and a tuning (not a controller's small file);
//! SIGTERM stops the real daemon with such a point going.

use std::time::Instant;

use ckcm_proto::v1 as pb;
use ckcm_testkit::{ScratchDir, Setup, grpc};
use futures_util::StreamExt;
use pb::controller_service_client::ControllerServiceClient;
use pb::sweep_service_client::SweepServiceClient;
use pb::tuning_service_client::TuningServiceClient;
use tonic::Code;

use crate::{list, spec, start, watch};

fn tuning(controller_id: &str, preset: &str, budget: u64) -> pb::StartTuningRequest {
    pb::StartTuningRequest {
        controller_id: controller_id.into(),
        trajectory: Some(pb::Trajectory {
            kind: Some(pb::trajectory::Kind::Paper(pb::trajectory::Paper {})),
        }),
        duration_s: 0.05,
        params: vec![pb::TuneParam {
            target: "gains.kp".into(),
            low: 1000.0,
            high: 100_000.0,
            log: true,
            kind: pb::TuneKind::Real.into(),
        }],
        budget,
        seed: 2,
        preset_name: preset.into(),
        ..Default::default()
    }
}

fn seeds(n: usize) -> Vec<pb::SweepPoint> {
    (0..n)
        .map(|i| pb::SweepPoint {
            values: vec![crate::number(i as f64)],
        })
        .collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_size_a_tuning_sets_is_bounded_and_a_range_without_an_integer_is_refused() {
    let daemon = Setup::new("bounds-tuning").start().await;
    let ch = daemon.channel().await;
    let base = grpc::create_preset(&ch, "sim0", pb::Law::TdeLinear).await;
    let mut tunings = TuningServiceClient::new(ch.clone());
    let mut cases = Vec::new();
    let mut r = tuning(&base.id, "p", 100);
    r.population = u32::MAX;
    cases.push((
        r,
        "population: must be 0 (the default) to 1024, got 4294967295",
    ));
    let mut r = tuning(&base.id, "p", 10);
    r.scenario_targets = vec!["seed".into()];
    r.scenarios = seeds(50);
    cases.push((
        r,
        "budget: must be at least the scenarios' count (50): each candidate, the base first, costs one run per scenario; got 10",
    ));
    let mut r = tuning(&base.id, "p", 100);
    r.params[0] = pb::TuneParam {
        target: "substeps".into(),
        low: 1.2,
        high: 1.8,
        log: false,
        kind: pb::TuneKind::Integer.into(),
    };
    cases.push((r, "params[0].high: no integer in [1.2, 1.8]"));
    let mut r = tuning(&base.id, "p", 100);
    r.params[0] = pb::TuneParam {
        target: "substeps".into(),
        low: 1.0,
        high: 1e9,
        log: true,
        kind: pb::TuneKind::Integer.into(),
    };
    cases.push((
        r,
        "params[0].high: plant.substeps: must be ≤ 10000 (the cap of a run), got 1000000000",
    ));
    let mut r = tuning(&base.id, "p", 100);
    r.params[0].target = "x".repeat(1 << 20);
    cases.push((
        r,
        "params[0].target: must be at most 256 characters, got 1048576",
    ));
    for (r, message) in cases {
        let e = tunings.start_tuning(r).await.unwrap_err();
        assert_eq!(e.code(), Code::InvalidArgument, "{}", e.message());
        assert_eq!(e.message(), message);
    }
    // Nothing was left going: a sweep starts and completes.
    let sweep = start(
        &ch,
        spec(&base.id, 0.05, vec![list("gains.kd", &[150.0, 200.0])]),
    )
    .await
    .unwrap();
    let last = watch(&ch, &sweep.sweep_id, 0).await;
    let end = last.last().unwrap().sweep.clone().unwrap();
    assert_eq!((end.state(), end.done), (pb::SweepState::Completed, 2));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_sweeps_axes_are_held_to_the_caps_of_a_run() {
    let daemon = Setup::new("bounds-sweep").start().await;
    let ch = daemon.channel().await;
    let base = grpc::create_preset(&ch, "sim0", pb::Law::Linear).await;
    let e = start(
        &ch,
        spec(&base.id, 0.1, vec![list("substeps", &[10.0, 1e9])]),
    )
    .await
    .unwrap_err();
    assert_eq!(e.code(), Code::InvalidArgument);
    assert_eq!(
        e.message(),
        "spec.axes[0] (their product's worst point): plant.substeps: must be ≤ 10000 (the cap of a run), got 1000000000"
    );
    // 3,600 s at 1e-5 s is 3.6e8 ticks, past server.max_ticks (3.6e7).
    let e = start(
        &ch,
        spec(
            &base.id,
            0.1,
            vec![
                list("duration_s", &[0.1, 3600.0]),
                list("period_s", &[1e-3, 1e-5]),
            ],
        ),
    )
    .await
    .unwrap_err();
    assert_eq!(e.code(), Code::InvalidArgument);
    assert!(
        e.message().starts_with("spec.axes[0], axes[1] (their product's worst point): duration_s: 3600 s at the period 0.00001 s is 360000000 ticks, more than 36000000")
            || e.message().contains("more than 36000000 (the cap of a run)"),
        "{}",
        e.message()
    );
    // A 4 MiB target is refused in a message that does not grow with it.
    let e = start(
        &ch,
        spec(&base.id, 0.1, vec![list(&"g".repeat(1 << 20), &[1.0])]),
    )
    .await
    .unwrap_err();
    assert_eq!(e.code(), Code::InvalidArgument);
    assert_eq!(
        e.message(),
        "spec.axes[0].target: must be at most 256 characters, got 1048576"
    );
    let listed = SweepServiceClient::new(ch.clone())
        .list_sweeps(pb::ListSweepsRequest {})
        .await
        .unwrap()
        .into_inner();
    assert!(listed.sweeps.is_empty(), "nothing started");
}

/// A sweep of 60 s points: the first at 10 substeps a period (a fraction of a second),
/// the others at 10,000 (the most a run may have: minutes of work each).
fn heavy(controller_id: &str) -> pb::SweepSpec {
    spec(
        controller_id,
        60.0,
        vec![list("substeps", &[10.0, 10_000.0, 10_000.0])],
    )
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_sweep_of_the_heaviest_points_is_cancelled_and_shut_down_promptly() {
    let daemon = Setup::new("bounds-cancel").start().await;
    let ch = daemon.channel().await;
    let base = grpc::create_preset(&ch, "sim0", pb::Law::Linear).await;
    let sweep = start(&ch, heavy(&base.id)).await.unwrap();
    let mut stream = SweepServiceClient::new(ch.clone())
        .watch_sweep(pb::WatchSweepRequest {
            sweep_id: sweep.sweep_id.clone(),
            from_index: 0,
        })
        .await
        .unwrap()
        .into_inner();
    // The first row: a worker has taken a heavy point by now.
    while stream.next().await.unwrap().unwrap().rows.is_empty() {}
    let asked = Instant::now();
    SweepServiceClient::new(ch.clone())
        .cancel_sweep(pb::CancelSweepRequest {
            sweep_id: sweep.sweep_id.clone(),
        })
        .await
        .unwrap();
    let mut last = None;
    while let Some(u) = stream.next().await {
        last = u.unwrap().sweep.or(last);
    }
    let end = last.unwrap();
    println!(
        "figure: a point of 10,000 substeps a period stopped {:.1} ms after CancelSweep",
        asked.elapsed().as_secs_f64() * 1e3
    );
    assert_eq!((end.state(), end.done), (pb::SweepState::Cancelled, 1));
    // Shutdown with one going: the daemon stops (a hang fails the test by its timeout).
    let again = start(&ch, heavy(&base.id)).await.unwrap();
    let mut stream = SweepServiceClient::new(ch.clone())
        .watch_sweep(pb::WatchSweepRequest {
            sweep_id: again.sweep_id.clone(),
            from_index: 0,
        })
        .await
        .unwrap()
        .into_inner();
    while stream.next().await.unwrap().unwrap().rows.is_empty() {}
    let asked = Instant::now();
    daemon.stop().await.unwrap();
    println!(
        "figure: shutdown with a point of 10,000 substeps a period going took {:.1} ms",
        asked.elapsed().as_secs_f64() * 1e3
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_free_space_floor_refuses_a_sweep_and_a_tuning() {
    let shared = ScratchDir::new("bounds-floor-shared");
    let on_shared = |name, floor: u64| {
        let setup = Setup::new(name).toml(&format!("[recording]\nmin_free_bytes = {floor}\n"));
        std::os::unix::fs::symlink(shared.path(), setup.data_dir()).unwrap();
        setup
    };
    let first = on_shared("bounds-floor-1", 0).start().await;
    let ch = first.channel().await;
    let base = grpc::create_preset(&ch, "sim0", pb::Law::TdeLinear).await;
    let spec_of = base.spec.clone().unwrap();
    first.stop().await.unwrap();
    // A floor no disk meets.
    let second = on_shared("bounds-floor-2", i64::MAX as u64).start().await;
    let ch = second.channel().await;
    // A controller's file (under 2 KiB) is not held to the floor.
    ControllerServiceClient::new(ch.clone())
        .create_controller(pb::CreateControllerRequest {
            rig_id: "sim0".into(),
            source: Some(pb::create_controller_request::Source::Spec(spec_of)),
            preset_switching: None,
        })
        .await
        .unwrap();
    let e = start(&ch, spec(&base.id, 0.05, vec![list("gains.kd", &[150.0])]))
        .await
        .unwrap_err();
    assert_eq!(e.code(), Code::ResourceExhausted, "{}", e.message());
    assert!(
        e.message().contains("recording.min_free_bytes"),
        "{}",
        e.message()
    );
    let e = TuningServiceClient::new(ch.clone())
        .start_tuning(tuning(&base.id, "p", 10))
        .await
        .unwrap_err();
    assert_eq!(e.code(), Code::ResourceExhausted, "{}", e.message());
    assert!(
        e.message().contains("recording.min_free_bytes"),
        "{}",
        e.message()
    );
    let listed = ControllerServiceClient::new(ch.clone())
        .list_controllers(pb::ListControllersRequest::default())
        .await
        .unwrap()
        .into_inner();
    assert_eq!(listed.controllers.len(), 2);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sigterm_stops_the_real_daemon_with_a_heavy_sweep_going() {
    let mut daemon = Setup::new("bounds-sigterm")
        .start_binary(env!("CARGO_BIN_EXE_ckcmd"))
        .await;
    let ch = daemon.channel().await;
    let base = grpc::create_preset(&ch, "sim0", pb::Law::Linear).await;
    let sweep = start(&ch, heavy(&base.id)).await.unwrap();
    let mut stream = SweepServiceClient::new(ch.clone())
        .watch_sweep(pb::WatchSweepRequest {
            sweep_id: sweep.sweep_id.clone(),
            from_index: 0,
        })
        .await
        .unwrap()
        .into_inner();
    // The first row: a heavy point is going now.
    while stream.next().await.unwrap().unwrap().rows.is_empty() {}
    let asked = Instant::now();
    let status = tokio::task::spawn_blocking(move || daemon.terminate())
        .await
        .unwrap();
    println!(
        "figure: ckcmd exited {:.1} ms after SIGTERM with a point of 10,000 substeps a period going",
        asked.elapsed().as_secs_f64() * 1e3
    );
    assert!(status.success(), "exit 0 on SIGTERM: {status}");
}
