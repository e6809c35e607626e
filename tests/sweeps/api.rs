//! What a sweep computes, checked against the runs the API makes one by one.

use ckcm_control::LawKind;
use ckcm_proto::v1 as pb;
use ckcm_testkit::Daemon;
use ckcm_testkit::grpc::{self, preset_spec, wait_run};
use pb::controller_service_client::ControllerServiceClient;
use pb::sweep_service_client::SweepServiceClient;
use tonic::Code;

use crate::{list, read_rows, spec, start, watch};

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_3x3_grid_gives_9_rows_equal_to_9_separate_runs_through_the_api_bit_for_bit() {
    let daemon = Daemon::in_process("sweep-grid").await;
    let ch = daemon.channel().await;
    let base = grpc::create_preset(&ch, "sim0", pb::Law::SynTdeNftsmc).await;
    let ksw = [5.0, 15.0, 30.0];
    let mass = [0.75, 1.0, 1.25];
    let sweep = start(
        &ch,
        spec(
            &base.id,
            1.0,
            vec![list("gains.ksw", &ksw), list("mass_scale", &mass)],
        ),
    )
    .await
    .unwrap();
    assert_eq!((sweep.points, sweep.rig_id.as_str()), (9, "sim0"));
    assert_eq!(sweep.axes, ["gains.ksw", "mass_scale"]);
    let updates = watch(&ch, &sweep.sweep_id, 0).await;
    let last = updates.last().unwrap().sweep.clone().unwrap();
    assert_eq!(last.state(), pb::SweepState::Completed);
    assert_eq!((last.done, last.completed, last.ticks), (9, 9, 9 * 1000));
    let watched: Vec<pb::SweepRow> = updates.into_iter().flat_map(|u| u.rows).collect();
    assert_eq!(
        watched.iter().map(|r| r.index).collect::<Vec<_>>(),
        (0..9).collect::<Vec<_>>()
    );
    let rows = read_rows(&ch, &sweep.sweep_id).await;
    assert_eq!(rows, watched, "the stored rows are the watched ones");

    let gains_spec = preset_spec(&ch, "sim0", pb::Law::SynTdeNftsmc).await;
    for row in &rows {
        let (k, m) = (ksw[row.index as usize / 3], mass[row.index as usize % 3]);
        let mut spec = gains_spec.clone();
        let Some(pb::law_gains::Gains::SynTdeNftsmc(g)) =
            spec.gains.as_mut().and_then(|g| g.gains.as_mut())
        else {
            unreachable!()
        };
        g.ksw = vec![k, k];
        let controller = ControllerServiceClient::new(ch.clone())
            .create_controller(pb::CreateControllerRequest {
                rig_id: "sim0".into(),
                source: Some(pb::create_controller_request::Source::Spec(spec)),
                preset_switching: None,
            })
            .await
            .unwrap()
            .into_inner();
        let mut request = grpc::paper_run(&controller.id, 1.0, pb::Clock::Accelerated, 60.0);
        request.simulation = Some(pb::SimulationOptions {
            mass_scale: m,
            ..Default::default()
        });
        let run = grpc::start_run(&ch, request).await.unwrap();
        let run = wait_run(&ch, &run.id).await;
        assert_eq!(run.end_reason(), pb::EndReason::Completed);
        assert_eq!(row.outcome(), pb::SweepOutcome::Completed);
        assert_eq!(row.values, vec![crate::number(k), crate::number(m)]);
        let (a, b) = (row.metrics.clone().unwrap(), run.metrics.unwrap());
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&a.aate_mm), bits(&b.aate_mm), "point {}", row.index);
        assert_eq!(a, b, "point {}: every metric", row.index);
        assert_eq!(
            row.saturated_ticks, run.saturated_ticks,
            "point {}",
            row.index
        );
    }
    // Nine different points: a sweep that ignored an axis would repeat rows.
    let mut aate: Vec<u64> = rows
        .iter()
        .map(|r| r.metrics.as_ref().unwrap().aate_mm[0].to_bits())
        .collect();
    aate.sort_unstable();
    aate.dedup();
    assert_eq!(aate.len(), 9);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_diverging_point_is_recorded_halted_and_the_sweep_completes() {
    let daemon = Daemon::in_process("sweep-halt").await;
    let ch = daemon.channel().await;
    let base = grpc::create_preset(&ch, "sim0", grpc::law(LawKind::SynTdeNftsmc)).await;
    // M̄ far above the true inertia makes the TDE loop unstable; the rig's limits halt it.
    let sweep = start(
        &ch,
        spec(&base.id, 1.0, vec![list("gains.mbar", &[0.1, 40.0, 0.2])]),
    )
    .await
    .unwrap();
    let updates = watch(&ch, &sweep.sweep_id, 0).await;
    let last = updates.last().unwrap().sweep.clone().unwrap();
    assert_eq!(last.state(), pb::SweepState::Completed);
    assert_eq!(
        (last.completed, last.halted, last.faulted, last.invalid),
        (2, 1, 0, 0)
    );
    let rows = read_rows(&ch, &sweep.sweep_id).await;
    assert_eq!(rows[1].outcome(), pb::SweepOutcome::Halted);
    let halt = rows[1].halt.clone().unwrap();
    assert!(
        matches!(
            halt.rule(),
            pb::HaltRule::SurfaceDivergence
                | pb::HaltRule::TrackingDivergence
                | pb::HaltRule::Velocity
        ),
        "{halt:?}"
    );
    assert!(halt.value.abs() > halt.bound.abs(), "{halt:?}");
    assert_eq!(rows[1].ticks, halt.tick + 1);
    assert!(rows[1].ticks < 1000);
    // The rig was never taken: a run starts on it at once.
    let run = grpc::start_run(
        &ch,
        grpc::paper_run(&base.id, 0.1, pb::Clock::Accelerated, 60.0),
    )
    .await
    .unwrap();
    assert_eq!(
        wait_run(&ch, &run.id).await.end_reason(),
        pb::EndReason::Completed
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_bad_spec_is_refused_naming_the_field_and_starts_nothing() {
    let daemon = ckcm_testkit::Setup::new("sweep-bad")
        .toml("[sweep]\nmax_points = 50")
        .start()
        .await;
    let ch = daemon.channel().await;
    let base = grpc::create_preset(&ch, "sim0", pb::Law::Linear).await;
    let range = |first, last, count| pb::SweepAxis {
        target: "gains.kp".into(),
        values: Some(pb::sweep_axis::Values::Linear(pb::SweepRange {
            first,
            last,
            count,
        })),
    };
    let cases = [
        (
            spec(&base.id, 1.0, vec![list("gainz.kp", &[1.0])]),
            Code::InvalidArgument,
            "spec.axes[0].target: `gainz.kp`: `gainz` is not part of a point's setup",
        ),
        (
            spec(&base.id, 1.0, vec![range(1.0, 2.0, 0)]),
            Code::InvalidArgument,
            "spec.axes[0].values.count: must be between 1 and 1000000, got 0",
        ),
        (
            spec(&base.id, -1.0, vec![list("gains.kp", &[1.0])]),
            Code::InvalidArgument,
            "spec.duration_s: must be finite, > 0",
        ),
        (
            spec(&base.id, 1.0, vec![]),
            Code::InvalidArgument,
            "spec.axes: must name at least one axis",
        ),
        (
            spec("ctl-none", 1.0, vec![list("gains.kp", &[1.0])]),
            Code::NotFound,
            "ctl-none",
        ),
        (
            spec(
                &base.id,
                1.0,
                vec![
                    range(1.0, 2.0, 8),
                    list("mass_scale", &[0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1]),
                ],
            ),
            Code::ResourceExhausted,
            "56 points, more than sweep.max_points (50)",
        ),
    ];
    for (spec, code, message) in cases {
        let e = start(&ch, spec).await.unwrap_err();
        assert_eq!(e.code(), code, "{}", e.message());
        assert!(e.message().contains(message), "{}", e.message());
    }
    let e = start(
        &ch,
        pb::SweepSpec {
            axes: vec![list("gains.kp", &[1.0])],
            ..spec(&base.id, 1.0, vec![])
        },
    )
    .await;
    assert!(e.is_ok());
    let listed = SweepServiceClient::new(ch.clone())
        .list_sweeps(pb::ListSweepsRequest {})
        .await
        .unwrap()
        .into_inner();
    assert_eq!(
        listed.sweeps.len(),
        1,
        "only the valid spec started a sweep"
    );
    let e = SweepServiceClient::new(ch.clone())
        .get_sweep(pb::GetSweepRequest {
            sweep_id: "sweep-999999".into(),
        })
        .await
        .unwrap_err();
    assert_eq!(e.code(), Code::NotFound);
}
