//! The checks of docs §3 and the handshake of §4 against a running rig over loopback:
//! 10,000+ bad datagrams each counted and changing nothing; WELCOME's fields; every
//! refusal reason.

mod common;

use ckcm_plant_sim::rig::{DEFAULT_FORCE_LIMIT_N, ModesSupported, RigOptions, RigServer};
use ckcm_plant_sim::rng::SplitMix64;
use ckcm_rig_protocol::{
    Command, CommandMode, MAX_DATAGRAM, Message, Mode, RefuseReason, State, Status, crc32, encode,
};
use common::{Client, arr, hello, paper_q0};

fn serve(options: RigOptions) -> (ckcm_plant_sim::rig::RigHandle, std::net::SocketAddr) {
    let server = RigServer::bind("127.0.0.1:0".parse().unwrap(), options).unwrap();
    let addr = server.local_addr();
    (server.spawn(), addr)
}

fn refusal(message: Message) -> RefuseReason {
    match message {
        Message::Refuse(r) => r.reason,
        other => panic!("expected REFUSE, got {other:?}"),
    }
}

/// A datagram with its CRC recomputed after `edit`.
fn resealed(message: &Message, session: u32, edit: impl Fn(&mut Vec<u8>)) -> Vec<u8> {
    let mut buf = [0u8; MAX_DATAGRAM];
    let len = encode(message, session, 2, &mut buf);
    let mut v = buf[..len].to_vec();
    edit(&mut v);
    let n = v.len();
    if n >= 4 {
        let crc = crc32(&v[..n - 4]);
        v[n - 4..].copy_from_slice(&crc.to_le_bytes());
    }
    v
}

/// The i-th bad datagram: every kind of §3 failure in turn, seeded. Returns whether the rig
/// answers it (a wrong-version HELLO gets REFUSE version).
fn bad_datagram(i: u64, rng: &mut SplitMix64, session: u32) -> (Vec<u8>, bool) {
    let command = Message::Command(Command {
        state_sequence: 1,
        stamp: 5,
        mode: CommandMode::Force,
        force: arr(&[1.0, 2.0]),
    });
    let mut buf = [0u8; MAX_DATAGRAM];
    let len = encode(&command, session, 2, &mut buf);
    let valid = buf[..len].to_vec();
    let r = rng.next_u64();
    match i % 12 {
        0 => (valid[..(r as usize) % valid.len()].to_vec(), false),
        1 => (
            (0..513 + r % 1000).map(|_| rng.next_u64() as u8).collect(),
            false,
        ),
        2 => {
            let mut v = valid.clone();
            let at = (r as usize) % v.len();
            v[at] ^= 1 << ((r >> 32) % 8);
            (v, false)
        }
        3 => (
            resealed(&command, session, |v| v[4] = 2 + (r % 100) as u8),
            false,
        ),
        4 => (
            resealed(&hello(Mode::Lockstep, 20, 1_000_000, 3), session, |v| {
                v[4] = 9
            }),
            true,
        ),
        5 => (
            resealed(&command, session, |v| {
                v[12] = v[12].wrapping_add(1 + (r % 50) as u8)
            }),
            false,
        ),
        6 => (
            resealed(&command, session, |v| v[6] = 9 + (r % 7) as u8),
            false,
        ),
        7 => (
            resealed(&command, session, |v| v[14] = [0, 9, 200][(r % 3) as usize]),
            false,
        ),
        8 => (
            resealed(
                &command,
                session.wrapping_add(1 + (r % 1000) as u32),
                |_| {},
            ),
            false,
        ),
        9 => (
            resealed(&command, session, |v| v[32] = 3 + (r % 200) as u8),
            false,
        ),
        10 => (
            resealed(&command, session, |v| {
                v[40..48].copy_from_slice(&f64::NAN.to_le_bytes())
            }),
            false,
        ),
        _ => {
            let state = Message::State(State {
                sequence: 0,
                rig_time_ns: 0,
                answered_sequence: 0,
                echo: 0,
                echo_hold_ns: 0,
                status: Status(0),
                misses_in_row: 0,
                missed_total: 0,
                late_total: 0,
                malformed_total: 0,
                latch_reason: ckcm_rig_protocol::LatchReason::None,
                q: arr(&[0.6, 0.6]),
                q_dot: arr(&[0.0, 0.0]),
                force: arr(&[0.0, 0.0]),
            });
            (resealed(&state, session, |_| {}), false)
        }
    }
}

#[test]
fn twelve_thousand_bad_datagrams_are_each_counted_and_change_nothing() {
    let (handle, addr) = serve(RigOptions::default());
    let client = Client::new(addr, 0xC0FFEE);
    client.hello(Mode::Lockstep, 20, 1_000_000);
    client.next_state();
    client.start(&paper_q0());
    client.next_state();
    client.command(0, 1, &[3.0, 3.0]);
    let kept = client.next_state();
    let before = handle.counters();
    let mut rng = SplitMix64::new(2024);
    let (mut sent, mut answered, mut refusals) = (0u64, 0u64, 0u64);
    for batch in 0..120u64 {
        for j in 0..100u64 {
            let (bytes, answers) = bad_datagram(batch * 100 + j, &mut rng, client.session);
            client.send_raw(&bytes);
            sent += 1;
            answered += u64::from(answers);
        }
        // Sync: COMMAND 0 again gets the kept STATE 1 back, unchanged, after every bad one
        // of the batch was read (one socket, in order).
        client.command(0, 2, &[3.0, 3.0]);
        loop {
            match client.recv() {
                Message::Refuse(r) => {
                    assert_eq!(
                        (r.reason, r.rig_version, r.echo),
                        (RefuseReason::Version, 1, 0)
                    );
                    refusals += 1;
                }
                Message::State(s) => {
                    assert_eq!(s, kept, "the kept STATE changed");
                    break;
                }
                other => panic!("{other:?}"),
            }
        }
    }
    assert_eq!(refusals, answered);
    let after = handle.stop();
    assert_eq!(sent, 12_000);
    assert_eq!(after.malformed_total - before.malformed_total, sent);
    assert_eq!(after.refused - before.refused, answered);
    assert_eq!(after.commands_applied, before.commands_applied);
    assert_eq!(after.duplicates - before.duplicates, 120);
    assert_eq!(after.state, "active");
}

#[test]
fn welcome_carries_the_rigs_terms() {
    let (handle, addr) = serve(RigOptions {
        max_missed_in_row_cap: 5,
        force_limit_n: [40.0, 50.0],
        ..RigOptions::default()
    });
    let client = Client::new(addr, 1);
    let Message::Welcome(w) = client.hello(Mode::RigClocked, 20, 500_000) else {
        panic!("no WELCOME")
    };
    assert_eq!(
        (
            w.modes,
            w.capabilities,
            w.max_missed_in_row,
            w.period_ns,
            w.echo
        ),
        (3, 1, 5, 500_000, 7)
    );
    assert_eq!(&w.force_limit_n[..2], &[40.0, 50.0]);
    // A repeated HELLO of the same session: WELCOME again, one session.
    let Message::Welcome(again) = client.hello(Mode::RigClocked, 3, 500_000) else {
        panic!("no second WELCOME")
    };
    assert_eq!(again.max_missed_in_row, 5);
    let c = handle.stop();
    assert_eq!((c.sessions, c.refused), (1, 0));
    assert_eq!(DEFAULT_FORCE_LIMIT_N, 1.0e6);
}

#[test]
fn hellos_are_refused_with_their_reason_and_nothing_changes() {
    let (handle, addr) = serve(RigOptions {
        modes: ModesSupported {
            rig_clocked: false,
            lockstep: true,
        },
        ..RigOptions::default()
    });
    let client = Client::new(addr, 10);
    client.send_dof(&hello(Mode::Lockstep, 20, 1_000_000, 1), 3);
    assert_eq!(refusal(client.recv()), RefuseReason::Dof);
    assert_eq!(
        refusal(client.hello(Mode::RigClocked, 20, 1_000_000)),
        RefuseReason::Mode
    );
    assert_eq!(
        refusal(client.hello(Mode::Lockstep, 20, 1)),
        RefuseReason::Period
    );
    client.send(&Message::Hello(ckcm_rig_protocol::Hello {
        mode: Mode::Lockstep,
        max_missed_in_row: 20,
        period_ns: 1_000_000,
        stamp: 1,
        force_limit_n: arr(&[f64::NAN, 1.0]),
    }));
    assert_eq!(refusal(client.recv()), RefuseReason::ForceLimit);
    assert_eq!(handle.counters().state, "unconnected");
    // Busy: another session while this one is ACTIVE.
    client.hello(Mode::Lockstep, 20, 1_000_000);
    client.next_state();
    client.start(&paper_q0());
    client.next_state();
    let other = Client::new(addr, 11);
    assert_eq!(
        refusal(other.hello(Mode::Lockstep, 20, 1_000_000)),
        RefuseReason::Busy
    );
    let c = handle.stop();
    assert_eq!((c.refused, c.sessions, c.state), (5, 1, "active"));
}

#[test]
fn a_period_outside_the_rigs_range_is_refused() {
    let (handle, addr) = serve(RigOptions {
        period_range_ns: [2_000_000, 10_000_000],
        ..RigOptions::default()
    });
    let client = Client::new(addr, 21);
    assert_eq!(
        refusal(client.hello(Mode::Lockstep, 20, 1_000_000)),
        RefuseReason::Period
    );
    assert_eq!(
        refusal(client.hello(Mode::Lockstep, 20, 10_000_001)),
        RefuseReason::Period
    );
    let Message::Welcome(w) = client.hello(Mode::Lockstep, 20, 2_000_000) else {
        panic!("no WELCOME at 2 ms")
    };
    assert_eq!(w.period_ns, 2_000_000);
    let c = handle.stop();
    assert_eq!((c.sessions, c.refused), (1, 2));
    let bad = RigOptions {
        period_range_ns: [5, 10],
        ..RigOptions::default()
    };
    assert_eq!(
        bad.validate().to_string(),
        "period_range_ns: must be [shortest, longest] within 10000..=1000000000 ns, got [5, 10]"
    );
}
