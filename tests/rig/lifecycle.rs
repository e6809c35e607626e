//! The link's lifecycle through GetRig, and the starts a remote rig refuses.

use super::*;
use tonic::Code;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_remote_rig_goes_disconnected_connected_running_and_back() {
    let _realtime = exclusive().await;
    let address = free_port();
    let (_daemon, ch) = daemon(
        "rig-lifecycle",
        &lab_toml(address, "lockstep", "connect_timeout_ms = 100"),
    )
    .await;
    let rig = grpc::get_rig(&ch, "lab").await.unwrap();
    assert_eq!(rig.kind(), pb::RigKind::Remote);
    let l = rig.link.unwrap();
    assert_eq!(l.state(), pb::LinkState::Disconnected);
    assert_eq!(
        (l.address.as_str(), l.mode()),
        (address.to_string().as_str(), pb::LinkMode::Lockstep)
    );
    // No rig yet: the HELLO goes unanswered, and a start is refused with the state.
    let give_up = Instant::now() + Duration::from_secs(10);
    while grpc::rig_link(&ch, "lab").await.last_error.is_empty() {
        assert!(Instant::now() < give_up, "no HELLO attempt recorded");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    assert!(
        grpc::rig_link(&ch, "lab")
            .await
            .last_error
            .contains("no WELCOME within 100 ms")
    );
    let refused = paper(&ch, "lab", pb::Law::Linear, 1.0, pb::Clock::Accelerated)
        .await
        .unwrap_err();
    assert_eq!(refused.code(), Code::FailedPrecondition, "{refused:?}");
    assert!(
        refused
            .message()
            .contains("rig `lab`: its link is DISCONNECTED"),
        "{}",
        refused.message()
    );
    // The rig comes up on that port: CONNECTED, and its idle state is watched.
    let rig = RigServer::bind(address, RigOptions::default())
        .unwrap()
        .spawn();
    let l = grpc::wait_link(&ch, "lab", pb::LinkState::Connected).await;
    assert!(l.last_error.is_empty() && l.sessions >= 1, "{l:?}");
    assert_eq!(l.status_bits & 0x10, 0, "not latched");
    assert_eq!(
        grpc::get_rig(&ch, "lab").await.unwrap().state(),
        pb::RigState::Idle
    );
    // A REALTIME run holds the link: RUNNING; stopped, CONNECTED again.
    let run = paper(&ch, "lab", pb::Law::SynTdeNftsmc, 30.0, pb::Clock::Realtime)
        .await
        .unwrap();
    let l = grpc::rig_link(&ch, "lab").await;
    assert_eq!(l.state(), pb::LinkState::Running);
    assert_eq!(
        grpc::get_rig(&ch, "lab").await.unwrap().state(),
        pb::RigState::Running
    );
    assert_eq!(
        run.link.as_ref().map(|l| l.mode()),
        Some(pb::LinkMode::Lockstep)
    );
    grpc::follow_until_tick(&ch, &run.id, 200).await;
    let going = grpc::get_run(&ch, &run.id).await.unwrap();
    assert!(!going.link.unwrap().local_address.is_empty());
    grpc::stop_run(&ch, &run.id, "").await.unwrap();
    let end = grpc::wait_run(&ch, &run.id).await;
    assert_eq!(end.end_reason(), pb::EndReason::Stopped);
    let l = grpc::rig_link(&ch, "lab").await;
    assert_eq!(l.state(), pb::LinkState::Connected, "{l:?}");
    assert_eq!(
        l.status_bits & 0x20,
        0,
        "the rig acknowledged STOP: not ACTIVE"
    );
    assert_eq!(rig.counters().state, "idle");
    rig.stop();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn starts_a_remote_rig_cannot_take_are_refused_naming_the_rule() {
    let clocked = rig();
    let lockstep = rig();
    let toml = lab_toml(clocked.local_addr(), "rig_clocked", "")
        + &format!(
            "[rigs.ls]\nkind = \"remote\"\n[rigs.ls.remote]\naddress = \"{}\"\nmode = \"lockstep\"\n",
            lockstep.local_addr()
        );
    let (_daemon, ch) = daemon("rig-refusals", &toml).await;
    grpc::wait_link(&ch, "lab", pb::LinkState::Connected).await;
    let refused = paper(&ch, "lab", pb::Law::Linear, 1.0, pb::Clock::Accelerated)
        .await
        .unwrap_err();
    assert_eq!(refused.code(), Code::FailedPrecondition);
    assert!(
        refused
            .message()
            .contains("rig `lab` is rig-clocked (rigs.lab.remote.mode)")
            && refused
                .message()
                .contains("ACCELERATED needs a lockstep rig"),
        "{}",
        refused.message()
    );
    let controller = grpc::create_preset(&ch, "ls", pb::Law::Linear).await;
    let mut request = grpc::paper_run(&controller.id, 1.0, pb::Clock::Accelerated, 60.0);
    request.simulation = Some(pb::SimulationOptions {
        mass_scale: 1.5,
        ..Default::default()
    });
    let refused = grpc::start_run(&ch, request).await.unwrap_err();
    assert_eq!(refused.code(), Code::InvalidArgument);
    assert!(
        refused
            .message()
            .starts_with("simulation.mass_scale: rig `ls` is a remote rig"),
        "{}",
        refused.message()
    );
    // Nothing changed: both links still CONNECTED, and a plain run goes.
    assert_eq!(
        grpc::rig_link(&ch, "lab").await.state(),
        pb::LinkState::Connected
    );
    let run = paper(&ch, "ls", pb::Law::Linear, 0.5, pb::Clock::Accelerated)
        .await
        .unwrap();
    assert_eq!(
        grpc::wait_run(&ch, &run.id).await.end_reason(),
        pb::EndReason::Completed
    );
    clocked.stop();
    lockstep.stop();
}
