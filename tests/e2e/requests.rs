//! Requests the daemon refuses (each with its code, naming the field, changing nothing),
//! and the cap on accelerated runs (reflection: `errors.rs`).

use ckcm_control::LawKind;
use ckcm_proto::v1 as pb;
use ckcm_testkit::grpc::{self, preset_spec};
use ckcm_testkit::{Daemon, Setup};
use pb::controller_service_client::ControllerServiceClient;
use tonic::Code;

use crate::{code_and_message, create_preset, start};

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_requests_get_the_right_code_and_name_the_field_and_change_nothing() {
    let daemon = Daemon::in_process("bad").await;
    let channel = daemon.channel().await;
    let mut controllers = ControllerServiceClient::new(channel.clone());
    let count = |c: pb::ListControllersResponse| c.controllers.len();
    // Unknown ids.
    let (code, message) = code_and_message(grpc::get_run(&channel, "run-404").await);
    assert_eq!((code, message.contains("run-404")), (Code::NotFound, true));
    let (code, _) = code_and_message(grpc::get_rig(&channel, "nope").await);
    assert_eq!(code, Code::NotFound);
    let (code, _) = code_and_message(
        controllers
            .get_controller(pb::GetControllerRequest {
                controller_id: "ctl-9".into(),
            })
            .await,
    );
    assert_eq!(code, Code::NotFound);
    let (code, _) = code_and_message(start(&channel, "ctl-9", 1.0, pb::Clock::Accelerated).await);
    assert_eq!(code, Code::NotFound);
    // NaN gains and an even exponent, in one request: both named.
    let mut spec = preset_spec(&channel, "sim0", pb::Law::SynTdeNftsmc).await;
    if let Some(pb::LawGains {
        gains: Some(pb::law_gains::Gains::SynTdeNftsmc(g)),
    }) = &mut spec.gains
    {
        g.k1[0] = f64::NAN;
        g.p1 = 18;
    }
    let (code, message) = code_and_message(
        controllers
            .create_controller(pb::CreateControllerRequest {
                rig_id: "sim0".into(),
                source: Some(pb::create_controller_request::Source::Spec(spec)),
                preset_switching: None,
            })
            .await,
    );
    assert_eq!(code, Code::InvalidArgument);
    assert!(
        message.contains("spec.gains.syn_tde_nftsmc.k1[0]: must be finite and > 0"),
        "{message}"
    );
    assert!(
        message.contains("spec.gains.syn_tde_nftsmc.p1: must be a positive odd integer"),
        "{message}"
    );
    assert_eq!(
        count(
            controllers
                .list_controllers(pb::ListControllersRequest::default())
                .await
                .unwrap()
                .into_inner()
        ),
        0
    );
    // A trajectory outside the workspace: refused with where it leaves.
    let controller = create_preset(&channel, LawKind::TdeLinear).await;
    let outside = pb::StartRunRequest {
        controller_id: controller.id.clone(),
        trajectory: Some(pb::Trajectory {
            kind: Some(pb::trajectory::Kind::Line(pb::trajectory::Line {
                start: Some(pb::Point {
                    x_m: 0.37,
                    y_m: -0.4,
                }),
                end: Some(pb::Point {
                    x_m: 0.37,
                    y_m: 0.1,
                }),
                duration_s: 1.0,
            })),
        }),
        duration_s: 2.0,
        clock: pb::Clock::Accelerated.into(),
        simulation: None,
        ..Default::default()
    };
    let (code, message) = code_and_message(grpc::start_run(&channel, outside).await);
    assert_eq!(code, Code::InvalidArgument);
    assert!(
        message.contains("leaves the workspace at t = 0.8"),
        "{message}"
    );
    let (code, message) =
        code_and_message(start(&channel, &controller.id, f64::NAN, pb::Clock::Accelerated).await);
    assert_eq!(
        (code, message.starts_with("duration_s")),
        (Code::InvalidArgument, true),
        "{message}"
    );
    let (code, message) =
        code_and_message(start(&channel, &controller.id, 1.0, pb::Clock::Unspecified).await);
    assert_eq!(
        (code, message.starts_with("clock")),
        (Code::InvalidArgument, true),
        "{message}"
    );
    assert!(
        grpc::list_runs(&channel).await.is_empty(),
        "no run was created"
    );
    // A second run on a busy rig, and deleting a running controller.
    let first = start(&channel, &controller.id, 5.0, pb::Clock::Realtime)
        .await
        .unwrap();
    let other = create_preset(&channel, LawKind::Linear).await;
    let (code, message) =
        code_and_message(start(&channel, &other.id, 1.0, pb::Clock::Accelerated).await);
    assert_eq!(code, Code::FailedPrecondition);
    assert!(
        message.contains("sim0") && message.contains(&first.id),
        "{message}"
    );
    let (code, _) = code_and_message(
        controllers
            .delete_controller(pb::DeleteControllerRequest {
                controller_id: controller.id.clone(),
            })
            .await,
    );
    assert_eq!(code, Code::FailedPrecondition);
    let stopped = grpc::stop_run(&channel, &first.id, "").await.unwrap();
    assert_eq!(stopped.id, first.id);
    let ended = grpc::wait_run(&channel, &first.id).await;
    assert_eq!(ended.end_reason, pb::EndReason::Stopped as i32);
    assert_eq!(grpc::list_runs(&channel).await.len(), 1);
    controllers
        .delete_controller(pb::DeleteControllerRequest {
            controller_id: controller.id.clone(),
        })
        .await
        .unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn accelerated_runs_beyond_the_cap_are_refused_with_resource_exhausted() {
    let daemon = Setup::new("cap")
        .toml("[server]\nmax_accelerated_runs = 1\n[rigs.a]\nkind = \"simulated\"\n[rigs.b]\nkind = \"simulated\"\n")
        .start()
        .await;
    let channel = daemon.channel().await;
    let a = grpc::create_preset(&channel, "a", pb::Law::SynTdeNftsmc).await;
    let b = grpc::create_preset(&channel, "b", pb::Law::SynTdeNftsmc).await;
    // An hour of simulated time keeps rig a busy long enough to ask for a second run.
    let long = start(&channel, &a.id, 3600.0, pb::Clock::Accelerated)
        .await
        .unwrap();
    let (code, message) =
        code_and_message(start(&channel, &b.id, 1.0, pb::Clock::Accelerated).await);
    assert_eq!(code, Code::ResourceExhausted, "{message}");
    assert!(message.contains("max_accelerated_runs"), "{message}");
    // REALTIME runs do not count against the cap.
    let realtime = start(&channel, &b.id, 0.2, pb::Clock::Realtime)
        .await
        .unwrap();
    grpc::stop_run(&channel, &long.id, "").await.unwrap();
    let ended = grpc::wait_run(&channel, &long.id).await;
    assert_eq!(ended.end_reason, pb::EndReason::Stopped as i32);
    assert!(ended.ticks_done < ended.total_ticks);
    grpc::wait_run(&channel, &realtime.id).await;
}
