//! A rig-clocked REALTIME run (LINEAR: on 2 shared cores the run thread misses
//! states, and a TDE law's estimate from a reused state can trip its surface limit), a stalled rig (PLANT_LINK_LOST within N + 1 ticks, the
//! rig latched, ResetRig), the rig's e-stop (RIG_ESTOP), and malformed datagrams at the
//! daemon's link socket during a lockstep run (counted, run unchanged).

use super::*;
use ckcm_rig_protocol::{MAX_DATAGRAM, MAX_DOF, Message, State, Status, encode};
use tonic::Code;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_rig_clocked_realtime_run_completes_with_its_link_statistics() {
    let _realtime = exclusive().await;
    let rig = rig();
    let (_daemon, ch) = daemon(
        "rig-clocked-run",
        &lab_toml(rig.local_addr(), "rig_clocked", ""),
    )
    .await;
    grpc::wait_link(&ch, "lab", pb::LinkState::Connected).await;
    let run = paper(&ch, "lab", pb::Law::Linear, 2.0, pb::Clock::Realtime)
        .await
        .unwrap();
    let end = grpc::wait_run(&ch, &run.id).await;
    assert_eq!(end.end_reason(), pb::EndReason::Completed, "{}", end.fault);
    let link = end.link.expect("link statistics");
    assert_eq!(link.mode(), pb::LinkMode::RigClocked);
    assert!(
        link.rtt_p50_s > 0.0
            && link.rtt_p50_s <= link.rtt_p99_s
            && link.rtt_p99_s <= link.rtt_max_s,
        "{link:?}"
    );
    // A round trip is measured from each new echo: a STATE closing a period whose
    // command came late echoes an older one.
    assert!(
        link.rtt_samples > 0 && link.rtt_samples <= link.states_received,
        "{link:?}"
    );
    // The success rate is the machine's: on 2 shared cores a run thread descheduled
    // past 1.5 periods misses commands. It is a share, and its misses are the rig's.
    assert!(
        link.success_rate > 0.0 && link.success_rate <= 1.0,
        "{link:?}"
    );
    assert!(link.rig_missed_total >= link.missing_states, "{link:?}");
    let timing = end.timing.unwrap();
    // Each tick either used a new STATE (an inter-arrival, its period error) or had none.
    assert!(
        timing.samples + timing.missed_ticks >= 1_995,
        "the rig's inter-arrivals are the period errors: {timing:?}"
    );
    // Every sample carries both clocks; the rig's advances by about a period a tick.
    let samples = grpc::recording(&ch, &run.id).await;
    assert_eq!(samples.len(), 2_000);
    assert!(samples.iter().all(|s| s.rig_time_s.is_some()));
    let span = samples[1_999].rig_time_s.unwrap() - samples[0].rig_time_s.unwrap();
    // A tick without a new STATE waited 1.5 periods, so the rig's clock may run ahead.
    assert!((span / 1.999 - 1.0).abs() < 0.1, "rig time span {span} s");
    let missing = samples.iter().filter(|s| s.state_missing).count() as u64;
    assert_eq!(
        missing, link.missing_states,
        "each missing state is flagged in its sample"
    );
    rig.stop();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_stalled_rig_ends_the_run_plant_link_lost_within_n_plus_one_ticks() {
    let _realtime = exclusive().await;
    const N: u64 = 20;
    let rig = rig();
    let (_daemon, ch) = daemon(
        "rig-stall",
        &lab_toml(
            rig.local_addr(),
            "rig_clocked",
            "max_missed_in_row = 20\nlockstep_timeout_ms = 200",
        ),
    )
    .await;
    grpc::wait_link(&ch, "lab", pb::LinkState::Connected).await;
    let run = paper(&ch, "lab", pb::Law::Linear, 10.0, pb::Clock::Realtime)
        .await
        .unwrap();
    grpc::follow_until_tick(&ch, &run.id, 300).await;
    rig.stall_for(Duration::from_millis(1_500));
    let end = grpc::wait_run(&ch, &run.id).await;
    assert_eq!(
        end.end_reason(),
        pb::EndReason::PlantLinkLost,
        "{}",
        end.fault
    );
    assert!(
        end.fault.contains("20 states in a row missing"),
        "{}",
        end.fault
    );
    let samples = grpc::recording(&ch, &run.id).await;
    let last_received = samples.iter().rposition(|s| !s.state_missing).unwrap() as u64;
    let halted_at = end.ticks_done;
    assert!(
        halted_at - last_received <= N + 1,
        "halted at tick {halted_at}, {} ticks after the last state (tick {last_received})",
        halted_at - last_received
    );
    // The N in a row at the end (and any the machine's load caused before).
    assert!(end.link.unwrap().missing_states >= N);
    // FAULTED until ResetRig; a start says so.
    let l = grpc::wait_link(&ch, "lab", pb::LinkState::Faulted).await;
    let refused = paper(&ch, "lab", pb::Law::Linear, 1.0, pb::Clock::Realtime)
        .await
        .unwrap_err();
    assert_eq!(refused.code(), Code::FailedPrecondition);
    assert!(
        refused.message().contains("FAULTED"),
        "{}",
        refused.message()
    );
    // The rig, back from its stall, found no commands: it latched its safe state.
    let give_up = Instant::now() + Duration::from_secs(10);
    while !rig.counters().latched {
        assert!(
            Instant::now() < give_up,
            "the rig never latched: {:?} ({l:?})",
            rig.counters()
        );
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    let reset = grpc::reset_rig(&ch, "lab", "test").await.unwrap();
    assert_eq!(
        reset.link.unwrap().status_bits & 0x10,
        0,
        "the rig's latch is cleared"
    );
    assert_eq!(
        grpc::wait_link(&ch, "lab", pb::LinkState::Connected)
            .await
            .latch_reason,
        0
    );
    assert!(!rig.counters().latched);
    rig.stop();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_rigs_e_stop_ends_the_run_rig_estop_and_holds_until_released() {
    let _realtime = exclusive().await;
    let rig = rig();
    let (_daemon, ch) = daemon("rig-estop", &lab_toml(rig.local_addr(), "rig_clocked", "")).await;
    grpc::wait_link(&ch, "lab", pb::LinkState::Connected).await;
    let run = paper(&ch, "lab", pb::Law::Linear, 10.0, pb::Clock::Realtime)
        .await
        .unwrap();
    grpc::follow_until_tick(&ch, &run.id, 100).await;
    rig.press_estop();
    let end = grpc::wait_run(&ch, &run.id).await;
    assert_eq!(end.end_reason(), pb::EndReason::RigEstop, "{}", end.fault);
    let l = grpc::wait_link(&ch, "lab", pb::LinkState::Faulted).await;
    assert_eq!(
        grpc::get_rig(&ch, "lab").await.unwrap().state(),
        pb::RigState::Faulted
    );
    // Still pressed: the reset is refused and the rig stays FAULTED.
    let refused = grpc::reset_rig(&ch, "lab", "test").await.unwrap_err();
    assert_eq!(refused.code(), Code::FailedPrecondition);
    assert!(
        refused.message().contains("still latched") && refused.message().contains("e-stop pressed"),
        "{} ({l:?})",
        refused.message()
    );
    assert_eq!(
        grpc::rig_link(&ch, "lab").await.state(),
        pb::LinkState::Faulted
    );
    rig.release_estop();
    grpc::reset_rig(&ch, "lab", "test").await.unwrap();
    grpc::wait_link(&ch, "lab", pb::LinkState::Connected).await;
    rig.stop();
}

/// Malformed datagrams of every kind, `count` of them, cycling through the kinds.
fn malformed(count: usize) -> Vec<Vec<u8>> {
    let state = State {
        sequence: 5,
        rig_time_ns: 1,
        answered_sequence: 4,
        echo: 1,
        echo_hold_ns: 1,
        status: Status(Status::ACTIVE),
        misses_in_row: 0,
        missed_total: 0,
        late_total: 0,
        malformed_total: 0,
        latch_reason: ckcm_rig_protocol::LatchReason::None,
        q: [0.5; MAX_DOF],
        q_dot: [0.0; MAX_DOF],
        force: [0.0; MAX_DOF],
    };
    let mut buf = [0u8; MAX_DATAGRAM];
    let n = encode(&Message::State(state), 0xDEAD_BEEF, 2, &mut buf);
    let valid = buf[..n].to_vec();
    (0..count)
        .map(|i| match i % 6 {
            0 => valid[..(i % 19) + 1].to_vec(),             // too short
            1 => vec![0xAB; 600],                            // too long
            2 => [b"XXXX".as_slice(), &valid[4..]].concat(), // bad magic
            3 => {
                let mut v = valid.clone(); // wrong version
                v[4] = 9;
                v
            }
            4 => {
                let mut v = valid.clone(); // bad CRC
                v[40] ^= 0xFF;
                v
            }
            _ => valid.clone(), // valid, of another session
        })
        .collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn datagrams_of_another_sender_at_the_link_socket_are_counted_and_change_nothing() {
    const COUNT: usize = 12_000;
    let rig = rig();
    let (_daemon, ch) = daemon("rig-malformed", &lab_toml(rig.local_addr(), "lockstep", "")).await;
    let port = grpc::wait_link(&ch, "lab", pb::LinkState::Connected)
        .await
        .local_address
        .rsplit(':')
        .next()
        .unwrap()
        .parse::<u16>()
        .unwrap();
    let target: SocketAddr = ([127, 0, 0, 1], port).into();
    let clean = paper(
        &ch,
        "lab",
        pb::Law::SynTdeNftsmc,
        60.0,
        pb::Clock::Accelerated,
    )
    .await
    .unwrap();
    let clean = grpc::wait_run(&ch, &clean.id).await;
    let run = paper(
        &ch,
        "lab",
        pb::Law::SynTdeNftsmc,
        60.0,
        pb::Clock::Accelerated,
    )
    .await
    .unwrap();
    let flood = std::thread::spawn(move || {
        let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
        for (i, datagram) in malformed(COUNT).iter().enumerate() {
            socket.send_to(datagram, target).unwrap();
            // Paced, so the daemon's receive buffer never overflows (the kernel would
            // drop what the daemon never saw).
            if i % 50 == 49 {
                std::thread::sleep(Duration::from_millis(1));
            }
        }
    });
    flood.join().unwrap();
    let going = grpc::get_run(&ch, &run.id).await.unwrap();
    assert_eq!(
        going.state(),
        pb::RunState::Running,
        "the flood must land within the run: make it longer"
    );
    let end = grpc::wait_run(&ch, &run.id).await;
    assert_eq!(end.end_reason(), pb::EndReason::Completed, "{}", end.fault);
    assert_eq!(
        end.metrics, clean.metrics,
        "the run is unchanged by the flood"
    );
    // Sent from another port than the rig's: each is dropped unread as foreign (the
    // checks by kind, from the rig's own address: tests/rig/scripted.rs).
    let l = end.link.unwrap();
    let kinds = [
        l.malformed_size,
        l.malformed_magic,
        l.malformed_version,
        l.malformed_crc,
        l.malformed_layout,
        l.stale,
    ];
    assert_eq!(kinds, [0; 6], "{l:?}");
    assert_eq!(l.foreign, COUNT as u64, "every datagram counted: {l:?}");
    rig.stop();
}
