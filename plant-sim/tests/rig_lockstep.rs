//! Lockstep over loopback: the rig's plant is the in-process computation bit for bit,
//! a repeated COMMAND gets the kept STATE again, and the period's f64 is the daemon's.

mod common;

use std::net::SocketAddr;

use ckcm_plant_interface::Plant;
use ckcm_plant_sim::rig::{RigOptions, RigServer};
use ckcm_plant_sim::{SimConfig, SimulatedCkcm, Vec2};
use ckcm_rig_protocol::{Message, Mode, State, Status};
use common::{Client, paper_q0};

const PAPER_PERIOD_S: f64 = 0.0009999;

fn rig() -> (ckcm_plant_sim::rig::RigHandle, SocketAddr) {
    let server = RigServer::bind("127.0.0.1:0".parse().unwrap(), RigOptions::default()).unwrap();
    let addr = server.local_addr();
    (server.spawn(), addr)
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn the_daemons_period_in_ns_divides_back_to_the_same_f64() {
    let period_ns = (PAPER_PERIOD_S * 1e9).round() as u32;
    assert_eq!(period_ns, 999_900);
    assert_eq!(
        (f64::from(period_ns) / 1e9).to_bits(),
        PAPER_PERIOD_S.to_bits()
    );
    // The multiplication by 1e-9 (itself rounded) happens to agree here; the division is
    // the one that is correctly rounded for every ns count, so the rig uses it.
    assert_eq!(f64::from(period_ns) * 1e-9, PAPER_PERIOD_S);
    for period_s in [0.001, 0.0005, 0.002, 0.0001] {
        let ns = (period_s * 1e9_f64).round() as u32;
        assert_eq!(f64::from(ns) / 1e9, period_s);
    }
}

#[test]
fn a_thousand_lockstep_ticks_equal_the_in_process_plant_bit_for_bit() {
    let (handle, addr) = rig();
    let client = Client::new(addr, 0x5151);
    let Message::Welcome(welcome) = client.hello(Mode::Lockstep, 20, 999_900) else {
        panic!("no WELCOME")
    };
    assert_eq!(welcome.period_ns, 999_900);
    let idle = client.next_state();
    assert!(!idle.status.has(Status::ACTIVE));

    let q0 = paper_q0();
    let mut sim = SimulatedCkcm::new(SimConfig::default()).unwrap();
    sim.start_at_rest(&q0).unwrap();
    client.start(&q0);
    let mut state: State = client.next_state();
    assert_eq!(state.sequence, 0);
    assert!(state.status.has(Status::ACTIVE | Status::VELOCITY_VALID));
    for k in 0..1000u64 {
        let m = sim.measure();
        assert_eq!(bits(&state.q[..2]), bits(m.q.as_slice()), "q at {k}");
        assert_eq!(
            bits(&state.q_dot[..2]),
            bits(m.q_dot.unwrap().as_slice()),
            "q_dot at {k}"
        );
        // Gravity hold plus a PD pull to q0 plus a wobble: forces with every bit in use.
        let q = Vec2::new(state.q[0], state.q[1]);
        let v = Vec2::new(state.q_dot[0], state.q_dot[1]);
        let wobble = (k as f64 * 0.013).sin() * 3.7;
        let f =
            sim.true_model().gravity(&q) + (q0 - q) * 400.0 - v * 20.0 + Vec2::new(wobble, -wobble);
        client.command(k, 1000 + k, f.as_slice());
        sim.apply_force(&f);
        sim.advance(PAPER_PERIOD_S).unwrap();
        state = client.next_state();
        assert_eq!(state.sequence, k + 1);
        assert_eq!(state.answered_sequence, k);
        assert_eq!(state.echo, 1000 + k);
        assert_eq!(bits(&state.force[..2]), bits(f.as_slice()));
    }
    let m = sim.measure();
    assert_eq!(bits(&state.q[..2]), bits(m.q.as_slice()));
    let counters = handle.stop();
    assert_eq!(counters.commands_applied, 1000);
    assert_eq!(counters.states_sent, 1002);
    assert_eq!(counters.state, "active");
}

#[test]
fn a_repeated_command_gets_the_kept_state_again_and_nothing_advances() {
    let (handle, addr) = rig();
    let client = Client::new(addr, 9);
    client.hello(Mode::Lockstep, 20, 1_000_000);
    client.next_state();
    client.start(&paper_q0());
    client.next_state();
    client.command(0, 1, &[5.0, 5.0]);
    let s1 = client.next_state();
    // The daemon lost STATE 1 and resends COMMAND 0, twice.
    client.command(0, 2, &[5.0, 5.0]);
    let again = client.next_state();
    client.command(0, 3, &[5.0, 5.0]);
    let again2 = client.next_state();
    assert_eq!(s1, again);
    assert_eq!(s1, again2);
    // An older or a future command is late: no reply; the next proper one advances.
    client.command(7, 4, &[5.0, 5.0]);
    client.command(1, 5, &[5.0, 5.0]);
    let s2 = client.next_state();
    assert_eq!((s2.sequence, s2.answered_sequence), (2, 1));
    let c = handle.stop();
    assert_eq!((c.duplicates, c.late_total, c.commands_applied), (2, 1, 2));
}

#[test]
fn no_command_for_the_liveness_time_latches_and_reset_clears_it() {
    let server = RigServer::bind(
        "127.0.0.1:0".parse().unwrap(),
        RigOptions {
            lockstep_liveness: std::time::Duration::from_millis(200),
            ..RigOptions::default()
        },
    )
    .unwrap();
    let addr = server.local_addr();
    let handle = server.spawn();
    let client = Client::new(addr, 3);
    client.hello(Mode::Lockstep, 20, 1_000_000);
    client.next_state();
    client.start(&paper_q0());
    client.next_state();
    let latched = client.next_state();
    assert!(latched.status.has(Status::LATCHED));
    assert!(!latched.status.has(Status::ACTIVE));
    assert_eq!(latched.latch_reason as u8, 1);
    let c = handle.counters();
    assert!(
        c.latched && c.state == "latched" && c.latch_time_s >= 0.2,
        "{c:?}"
    );
    // START while latched is not obeyed; RESET clears.
    client.start(&paper_q0());
    assert!(client.next_state().status.has(Status::LATCHED));
    client.send(&Message::Reset(9));
    let cleared = client.next_state();
    assert!(!cleared.status.has(Status::LATCHED));
    assert_eq!(handle.stop().state, "idle");
}
