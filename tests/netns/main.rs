//! ckcmd and ckcm-plant in two network namespaces across a real kernel link (veth pairs,
//! impaired by the test kit's relay, or by `tc netem` where the kernel has it): a
//! rig-clocked 1 kHz run of 20 s with 0.2 ms ± 0.05 ms delay and 5 % loss both ways
//! completes with the misses the rig saw; a stalled rig ends the run PLANT_LINK_LOST
//! within N + 1 ticks and latches; ckcmd killed mid-run, the rig latches within N + 1
//! of its periods. Skipped, saying why, only where namespaces cannot be made.

use ckcm_control::LawKind;
use ckcm_proto::v1 as pb;
use ckcm_testkit::grpc;
use tonic::transport::Channel;

mod lab;

use lab::{Lab, LinkImpairment};

const N: u64 = 20;

/// N of the 20 s impaired run. This machine is a VM whose vCPUs the hypervisor
/// deschedules now and then (steal time in /proc/stat: 15.7 s in 50 minutes of builds and
/// tests; round trips of 8-12 ms seen in runs that completed): with N = 20 one run in 4
/// latched the rig on such a pause (an N of 50 asked of the daemon did not help: the
/// rig's own cap, 20 by default, was not raised with it). 200 periods ride out a pause;
/// the stall and kill tests keep the default 20.
const N_IMPAIRED: u64 = 200;

async fn realtime_run(ch: &Channel, duration_s: f64) -> pb::Run {
    let controller = grpc::create_preset(ch, "lab", grpc::law(LawKind::SynTdeNftsmc)).await;
    grpc::start_run(
        ch,
        grpc::paper_run(&controller.id, duration_s, pb::Clock::Realtime, 60.0),
    )
    .await
    .expect("the run starts on the remote rig")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_impaired_link_at_1_khz_for_20_s_completes_with_the_misses_the_rig_saw() {
    let impairment = LinkImpairment {
        delay_us: 200,
        jitter_us: 50,
        loss: 0.05,
    };
    let Some(mut lab) = Lab::start("netns-run", impairment, &[], N_IMPAIRED as u16).await else {
        return;
    };
    grpc::wait_link(&lab.channel, "lab", pb::LinkState::Connected).await;
    let run = realtime_run(&lab.channel, 20.0).await;
    let end = grpc::wait_run(&lab.channel, &run.id).await;
    // What a failure needs explained: the recording's last ticks and the rig's view.
    if end.end_reason() != pb::EndReason::Completed {
        let samples = grpc::recording(&lab.channel, &run.id).await;
        let n = samples.len();
        for s in &samples[n.saturating_sub(45)..] {
            eprintln!(
                "tick {} rtt {:?} missing {} rig time {:?}",
                s.tick, s.rtt_s, s.state_missing, s.rig_time_s
            );
        }
        let c = lab.plant.terminate();
        eprintln!("the rig's counters {c}; its log {:?}", lab.plant.log);
    }
    assert_eq!(
        end.end_reason(),
        pb::EndReason::Completed,
        "{}; run {end:?}; rig's log {:?}",
        end.fault,
        lab.plant.log
    );
    let stats = end.link.expect("link statistics");
    let counters = lab.plant.terminate();
    let rig_missed = counters["missed_total"]
        .as_u64()
        .expect("the rig's missed_total");
    let relay = lab.relay.take().map(|r| r.stop());
    println!(
        "netns link ({}), 20 s rig-clocked 1 kHz, 0.2 ms ± 0.05 ms, 5 % loss both ways: rtt p50 {:.1} µs p99 {:.1} µs \
         max {:.1} µs; missing states {}, lost {}, rig missed {} (its own final count {rig_missed}), rig late {}, \
         success rate {:.3}; relay {relay:?}",
        if lab.netem {
            "netem"
        } else {
            "userspace relay"
        },
        stats.rtt_p50_s * 1e6,
        stats.rtt_p99_s * 1e6,
        stats.rtt_max_s * 1e6,
        stats.missing_states,
        stats.lost,
        stats.rig_missed_total,
        stats.rig_late_total,
        stats.success_rate,
    );
    assert!(
        stats.missing_states > 0,
        "5 % of the STATEs are lost: {stats:?}"
    );
    assert!(
        stats.rig_missed_total > 0,
        "5 % of the COMMANDs are lost: {stats:?}"
    );
    // The daemon's figure is the rig's count in the last STATE it got; the rig goes on
    // counting until STOP reaches it (at most N more periods: then it latches).
    assert!(
        rig_missed >= stats.rig_missed_total && rig_missed - stats.rig_missed_total <= N_IMPAIRED,
        "the rig counted {rig_missed} misses, the daemon reports {}",
        stats.rig_missed_total
    );
    assert!(
        stats.rtt_p50_s >= 400e-6,
        "two 0.2 ms delays in each round trip: {stats:?}"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_stalled_rig_ends_the_run_plant_link_lost_within_n_plus_one_ticks_and_latches() {
    let args = ["--stall-after-s", "2", "--stall-for-s", "2"];
    let Some(mut lab) = Lab::start("netns-stall", LinkImpairment::default(), &args, N as u16).await
    else {
        return;
    };
    grpc::wait_link(&lab.channel, "lab", pb::LinkState::Connected).await;
    let run = realtime_run(&lab.channel, 10.0).await;
    let end = grpc::wait_run(&lab.channel, &run.id).await;
    assert_eq!(
        end.end_reason(),
        pb::EndReason::PlantLinkLost,
        "{}",
        end.fault
    );
    let samples = grpc::recording(&lab.channel, &run.id).await;
    let last_received = samples
        .iter()
        .rposition(|s| !s.state_missing)
        .expect("a STATE") as u64;
    let halted_at = end.ticks_done;
    println!(
        "netns stall: PLANT_LINK_LOST at tick {halted_at}, {} ticks after the last STATE",
        halted_at - last_received
    );
    assert!(
        halted_at - last_received <= N + 1,
        "halted {} ticks after the last STATE",
        halted_at - last_received
    );
    let latched = lab.plant.expect_event("latched");
    assert_eq!(latched["reason"], "missed_commands", "{latched}");
    grpc::wait_link(&lab.channel, "lab", pb::LinkState::Faulted).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn ckcmd_killed_mid_run_the_rig_latches_within_n_plus_one_periods() {
    let Some(mut lab) = Lab::start("netns-kill", LinkImpairment::default(), &[], N as u16).await
    else {
        return;
    };
    grpc::wait_link(&lab.channel, "lab", pb::LinkState::Connected).await;
    let run = realtime_run(&lab.channel, 30.0).await;
    grpc::follow_until_tick(&lab.channel, &run.id, 500).await;
    let status = tokio::task::block_in_place(|| lab.ckcmd.kill());
    assert!(!status.success(), "SIGKILL: {status:?}");
    let latched = lab.plant.expect_event("latched");
    let after = latched["after_periods"].as_u64().expect("after_periods");
    println!(
        "netns kill -9: the rig latched after {after} periods ({} s)",
        latched["latch_time_s"]
    );
    assert_eq!(latched["reason"], "missed_commands", "{latched}");
    assert!(
        (N..=N + 1).contains(&after),
        "latched after {after} periods"
    );
}
