//! The C rig against ckcmd (in-process through ckcm-testkit) as a rig-clocked remote rig
//! `[rigs.lab]`: the handshake (the link CONNECTED), a 5 s REALTIME run that completes
//! with its link statistics matching the rig's own counters, and rigs speaking another
//! protocol version, which the daemon must refuse (the link stays DISCONNECTED).

use std::net::SocketAddr;

use ckcm_proto::v1 as pb;
use ckcm_testkit::{Daemon, Setup, grpc};
use tonic::transport::Channel;

use crate::rig::{CRig, fields};

fn lab_toml(address: SocketAddr) -> String {
    format!(
        "[rigs.lab]\nkind = \"remote\"\n[rigs.lab.remote]\naddress = \"{address}\"\nmode = \"rig_clocked\"\nmax_missed_in_row = 20\n"
    )
}

async fn daemon(name: &str, rig: &CRig) -> (Daemon, Channel) {
    let daemon = Setup::new(name).toml(&lab_toml(rig.addr)).start().await;
    let channel = daemon.channel().await;
    (daemon, channel)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn ckcmd_connects_to_the_c_rig_and_a_5_s_realtime_run_completes() {
    let mut rig = CRig::start("daemon-run", &[]);
    let (_daemon, ch) = daemon("crig-run", &rig).await;
    let l = grpc::link_until(&ch, "lab", "became CONNECTED with a STATE read", |l| {
        l.state() == pb::LinkState::Connected && !l.rig_time_s.is_nan()
    })
    .await;
    assert_eq!(l.mode(), pb::LinkMode::RigClocked);
    assert_eq!(l.q_m.len(), 2, "the idle rig is watched live: {l:?}");
    assert!(l.sessions >= 1);
    let session = fields(&rig.expect_line("ckcm_rig session "));
    assert_eq!(session["mode"], "rig_clocked");
    assert_eq!(session["max_missed"], "20");

    let controller =
        grpc::create_preset(&ch, "lab", grpc::law(ckcm_control::LawKind::SynTdeNftsmc)).await;
    let run = grpc::start_run(
        &ch,
        grpc::paper_run(&controller.id, 5.0, pb::Clock::Realtime, 60.0),
    )
    .await
    .expect("the run starts on the C rig");
    let end = grpc::wait_run(&ch, &run.id).await;
    assert_eq!(end.end_reason(), pb::EndReason::Completed, "{}", end.fault);
    rig.expect_line("ckcm_rig start ");
    let stats = end.link.expect("link statistics");
    println!(
        "ckcmd + C rig, 5 s REALTIME rig-clocked 1 kHz on loopback: rtt p50 {:.1} µs p99 {:.1} µs max {:.1} µs, \
         missing states {}, rig missed {} late {} malformed {}, success rate {:.3}",
        stats.rtt_p50_s * 1e6,
        stats.rtt_p99_s * 1e6,
        stats.rtt_max_s * 1e6,
        stats.missing_states,
        stats.rig_missed_total,
        stats.rig_late_total,
        stats.rig_malformed_total,
        stats.success_rate
    );
    assert_eq!(stats.mode(), pb::LinkMode::RigClocked);
    assert!(stats.rtt_samples > 4_500, "{stats:?}");
    assert!(
        stats.rtt_p50_s > 0.0
            && stats.rtt_p50_s <= stats.rtt_p99_s
            && stats.rtt_p99_s <= stats.rtt_max_s
    );
    assert!(
        stats.rig_missed_total <= 250,
        "more than 5 % missed: {stats:?}"
    );
    assert_eq!(
        stats.rig_malformed_total, 0,
        "ckcmd's datagrams pass the C rig's checks"
    );
    let l = grpc::link_until(&ch, "lab", "went back to CONNECTED", |l| {
        l.state() == pb::LinkState::Connected
    })
    .await;
    assert_eq!(l.latch_reason, 0);

    // The rig's own count over its life is this run's; the daemon's figure is the count in
    // the last STATE it used, and the rig may end one more period without a command before
    // the daemon's STOP reaches it.
    let counters = rig.terminate();
    let rig_missed: u64 = counters["missed"].parse().unwrap();
    assert!(
        rig_missed == stats.rig_missed_total || rig_missed == stats.rig_missed_total + 1,
        "the C rig counted {rig_missed} misses, GetRun says {}",
        stats.rig_missed_total
    );
    assert_eq!(counters["malformed"], "0");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_c_rig_of_another_protocol_version_is_refused() {
    // A version-2 rig refuses the daemon's version-1 HELLO, saying which version it speaks.
    let mut rig = CRig::start("daemon-v2", &["--speak-version", "2"]);
    let (_daemon, ch) = daemon("crig-v2", &rig).await;
    let l = grpc::link_until(&ch, "lab", "reported an error", |l| {
        !l.last_error.is_empty()
    })
    .await;
    assert_eq!(l.state(), pb::LinkState::Disconnected, "{l:?}");
    assert!(l.last_error.contains("version"), "{}", l.last_error);
    assert!(
        l.last_error.contains("version 2"),
        "the rig's version is named: {}",
        l.last_error
    );
    rig.expect_line("ckcm_rig refused reason=1 ");
    let controller =
        grpc::create_preset(&ch, "lab", grpc::law(ckcm_control::LawKind::Linear)).await;
    let refused = grpc::start_run(
        &ch,
        grpc::paper_run(&controller.id, 1.0, pb::Clock::Realtime, 60.0),
    )
    .await
    .expect_err("no run on a rig that is not connected");
    assert_eq!(
        refused.code(),
        tonic::Code::FailedPrecondition,
        "{refused:?}"
    );
    assert_eq!(rig.terminate()["sessions"], "0");

    // A rig whose WELCOME and STATEs carry version 2: the daemon drops them (check 3).
    let mut rig = CRig::start("daemon-welcome-v2", &["--welcome-version", "2"]);
    let (_daemon, ch) = daemon("crig-welcome-v2", &rig).await;
    rig.expect_line("ckcm_rig session ");
    let l = grpc::link_until(&ch, "lab", "reported an error", |l| {
        !l.last_error.is_empty()
    })
    .await;
    assert_eq!(l.state(), pb::LinkState::Disconnected, "{l:?}");
    assert!(l.last_error.contains("no WELCOME"), "{}", l.last_error);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_c_rig_of_another_number_of_joints_is_refused_as_such() {
    // The C rig's REFUSE carries its own n in the header, as docs/rig-protocol.md §2
    // says: the daemon takes it and names both numbers (it said "no WELCOME" before).
    for dof in ["3", "1"] {
        let mut rig = CRig::start("daemon-dof", &["--dof", dof]);
        let (_daemon, ch) = daemon("crig-dof", &rig).await;
        let l = grpc::link_until(&ch, "lab", "reported an error", |l| {
            !l.last_error.is_empty()
        })
        .await;
        assert_eq!(l.state(), pb::LinkState::Disconnected, "{l:?}");
        assert_eq!(
            l.last_error,
            format!(
                "the rig refused the HELLO: number of joints differs: the rig has n = {dof}, the daemon drives n = 2 (reason 2, rig protocol version 1)"
            )
        );
        rig.expect_line("ckcm_rig refused reason=2 ");
        assert_eq!(rig.terminate()["sessions"], "0");
    }
}
