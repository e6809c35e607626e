//! Rig-clocked at 1 kHz over loopback: a client answering every STATE, then silent
//! (latched after exactly N periods, zero force after), RESET, and the e-stop latch.

mod common;

use std::time::Duration;

use ckcm_plant_sim::rig::{RigOptions, RigServer};
use ckcm_plant_sim::{SimConfig, SimulatedCkcm};
use ckcm_rig_protocol::{Message, Mode, NO_SEQUENCE, Status};
use common::{Client, paper_q0};

#[test]
fn answered_states_are_applied_and_silence_latches_after_exactly_n_periods() {
    let server = RigServer::bind("127.0.0.1:0".parse().unwrap(), RigOptions::default()).unwrap();
    let addr = server.local_addr();
    let handle = server.spawn();
    let client = Client::new(addr, 77);
    let Message::Welcome(w) = client.hello(Mode::RigClocked, 20, 1_000_000) else {
        panic!("no WELCOME")
    };
    assert_eq!(w.max_missed_in_row, 20);
    // Idle STATEs stream every period, sequence from 0.
    let idle: Vec<_> = (0..5).map(|_| client.next_state()).collect();
    assert!(
        idle.iter()
            .all(|s| s.status.has(Status::HOLDING) && !s.status.has(Status::ACTIVE))
    );
    assert_eq!(
        idle.iter().map(|s| s.sequence).collect::<Vec<_>>(),
        [0, 1, 2, 3, 4]
    );

    client.start(&paper_q0());
    let mut state = client.next_state();
    while !state.status.has(Status::ACTIVE) || state.sequence != 0 {
        state = client.next_state();
    }
    // The force that balances gravity at q0 keeps the plant at rest for the whole test.
    let g = SimulatedCkcm::new(SimConfig::default())
        .unwrap()
        .true_model()
        .gravity(&paper_q0());
    let hold = [g.x, g.y];
    for _ in 0..2000 {
        client.command(state.sequence, state.sequence + 100, &hold);
        state = client.newest_state();
    }
    let answered = handle.counters();
    println!("2000 answered periods: {answered:?}");
    // On an idle machine every period is answered; a loaded 2-core box (a parallel build)
    // misses some, which is what the figures in the report are about, not this test.
    assert!(answered.commands_applied >= 1500, "{answered:?}");
    assert!(answered.missed_total <= 500, "{answered:?}");
    assert!(!answered.latched);

    // Silence: the last force is reused for N - 1 periods, then the latch, zero force.
    let mut last_applied = state.sequence;
    let mut after = Vec::new();
    loop {
        let s = client.next_state();
        if s.answered_sequence != NO_SEQUENCE {
            last_applied = s.sequence;
        }
        if s.status.has(Status::LATCHED) {
            after.push(s);
            break;
        }
        if s.answered_sequence == NO_SEQUENCE {
            assert_eq!(
                &s.force[..2],
                &hold,
                "the last force is applied again on a miss"
            );
        }
    }
    let latched_at = after[0];
    assert_eq!(latched_at.sequence - last_applied, 20);
    assert_eq!(latched_at.misses_in_row, 20);
    assert_eq!(latched_at.latch_reason as u8, 1);
    for _ in 0..10 {
        after.push(client.next_state());
    }
    for s in &after {
        assert!(s.status.has(Status::LATCHED) && !s.status.has(Status::ACTIVE));
        assert_eq!(&s.force[..2], &[0.0, 0.0]);
    }
    let c = handle.counters();
    assert_eq!(
        (c.latched, c.latch_reason, c.latch_after_periods),
        (true, 1, 20)
    );
    assert_eq!(c.state, "latched");
    println!(
        "rig-side latch time {:.6} s after the last applied command",
        c.latch_time_s
    );
    assert!(c.latch_time_s > 0.015 && c.latch_time_s < 0.2, "{c:?}");

    // A command now is late; RESET clears the latch.
    client.command(after.last().unwrap().sequence, 1, &hold);
    client.send(&Message::Reset(5));
    let mut s = client.next_state();
    while s.status.has(Status::LATCHED) {
        s = client.next_state();
    }
    assert_eq!(s.latch_reason as u8, 0);
    assert!(handle.counters().late_total >= 1);
    assert_eq!(handle.stop().state, "idle");
}

#[test]
fn the_estop_latches_and_reset_is_refused_until_it_is_released() {
    let server = RigServer::bind("127.0.0.1:0".parse().unwrap(), RigOptions::default()).unwrap();
    let addr = server.local_addr();
    let handle = server.spawn();
    let client = Client::new(addr, 78);
    client.hello(Mode::RigClocked, 20, 1_000_000);
    client.start(&paper_q0());
    let mut state = client.next_state();
    while !state.status.has(Status::ACTIVE) {
        state = client.next_state();
    }
    handle.press_estop();
    while !state.status.has(Status::LATCHED) {
        client.command(state.sequence, 1, &[1.0, 1.0]);
        state = client.next_state();
    }
    assert!(state.status.has(Status::ESTOP));
    assert_eq!(state.latch_reason as u8, 2);
    client.send(&Message::Reset(6));
    for _ in 0..30 {
        let s = client.next_state();
        assert!(
            s.status.has(Status::LATCHED | Status::ESTOP),
            "RESET cleared a pressed e-stop"
        );
    }
    handle.release_estop();
    client.send(&Message::Reset(7));
    let mut s = client.next_state();
    for _ in 0..50 {
        if !s.status.has(Status::LATCHED) {
            break;
        }
        s = client.next_state();
    }
    assert!(!s.status.has(Status::LATCHED) && !s.status.has(Status::ESTOP));
    let c = handle.stop();
    assert_eq!((c.latched, c.state), (false, "idle"));
}

#[test]
fn a_stalled_rig_latches_and_a_silent_session_closes() {
    let server = RigServer::bind("127.0.0.1:0".parse().unwrap(), RigOptions::default()).unwrap();
    let addr = server.local_addr();
    let handle = server.spawn();
    let client = Client::new(addr, 79);
    client.hello(Mode::RigClocked, 20, 1_000_000);
    client.start(&paper_q0());
    let mut state = client.next_state();
    while !state.status.has(Status::ACTIVE) {
        state = client.next_state();
    }
    client.command(state.sequence, 1, &[1.0, 1.0]);
    handle.stall_for(Duration::from_millis(100));
    let mut s = client.next_state();
    while !s.status.has(Status::LATCHED) {
        s = client.next_state();
    }
    assert_eq!(s.latch_reason as u8, 1);
    assert!(s.misses_in_row >= 20);
    // Without KEEPALIVE the session closes after 1 s: the STATEs stop.
    std::thread::sleep(Duration::from_millis(1300));
    while client
        .sock
        .set_read_timeout(Some(Duration::from_millis(50)))
        .is_ok()
        && client.try_recv().is_some()
    {}
    let c = handle.stop();
    assert_eq!(c.state, "unconnected");
    assert!(c.latched, "a latch is remembered across the session's end");
}
