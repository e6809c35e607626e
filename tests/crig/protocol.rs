//! The C rig against a protocol client written with the codec crate: the handshake and
//! its refusals, a 5 s rig-clocked run at 1 kHz against the double integrator's closed
//! form, the miss rule and the latch, RESET, lockstep, and 10,000 malformed datagrams.

use ckcm_rig_protocol::{
    LatchReason, Message, Mode, NO_SEQUENCE, RefuseReason, State, Status, VERSION,
};

use crate::client::{Client, reseal, with_version};
use crate::rig::CRig;

const PERIOD_NS: u32 = 1_000_000;

fn welcome_stamp(message: &Message) -> u64 {
    match message {
        Message::Hello(h) => h.stamp,
        other => panic!("not a HELLO: {other:?}"),
    }
}

/// Sends `hello` and returns the WELCOME (STATEs of an older session may come first).
fn open(client: &Client, hello: &Message) -> ckcm_rig_protocol::Welcome {
    client.send(hello);
    for _ in 0..100 {
        match client.expect() {
            (_, Message::Welcome(w)) => return w,
            (_, Message::State(_)) => continue,
            (_, other) => panic!("expected WELCOME, got {other:?}"),
        }
    }
    panic!("no WELCOME");
}

fn refusal(
    client: &Client,
    bytes: &[u8],
) -> (ckcm_rig_protocol::Header, ckcm_rig_protocol::Refusal) {
    client.send_raw(bytes);
    match client.expect() {
        (h, Message::Refuse(r)) => (h, r),
        (_, other) => panic!("expected REFUSE, got {other:?}"),
    }
}

#[test]
fn hello_is_welcomed_with_the_rigs_fields_and_idle_states_stream() {
    let mut rig = CRig::start("welcome", &["--max-missed", "12", "--force-limit", "80"]);
    let client = Client::new(rig.addr, 0x2a);
    let hello = client.hello(Mode::RigClocked, 20, PERIOD_NS, 50.0);
    client.send(&hello);
    let (header, message) = client.expect();
    let Message::Welcome(w) = message else {
        panic!("expected WELCOME, got {message:?}")
    };
    assert_eq!(
        (header.version, header.session, header.dof),
        (VERSION, 0x2a, 2)
    );
    assert_eq!(w.modes, 0b11, "both modes");
    assert_eq!(w.capabilities & 1, 1, "velocities measured");
    assert_eq!(w.max_missed_in_row, 12, "min(HELLO's 20, the rig's cap 12)");
    assert_eq!(w.period_ns, PERIOD_NS);
    assert_eq!(w.echo, welcome_stamp(&hello));
    assert_eq!(&w.force_limit_n[..2], &[80.0, 80.0]);

    let first = client.expect_state();
    assert_eq!(first.sequence, 0, "idle STATEs count from 0 after WELCOME");
    let mut last = first;
    for _ in 0..20 {
        let s = client.expect_state();
        assert_eq!(s.sequence, last.sequence + 1);
        assert!(s.rig_time_ns > last.rig_time_ns);
        assert!(!s.status.has(Status::ACTIVE) && !s.status.has(Status::LATCHED));
        assert!(s.status.has(Status::HOLDING) && s.status.has(Status::VELOCITY_VALID));
        assert_eq!(s.answered_sequence, NO_SEQUENCE);
        assert_eq!(s.echo, w.echo, "the HELLO is the last datagram acted on");
        last = s;
    }
    // A repeated HELLO of the same session is welcomed again, and the count goes on.
    let again = open(&client, &hello);
    assert_eq!(again, w);
    let next = client.expect_state();
    assert!(next.sequence > last.sequence);
    rig.expect_line(
        "ckcm_rig session id=0000002a mode=rig_clocked max_missed=12 period_ns=1000000 state=IDLE",
    );
    let counters = rig.terminate();
    assert_eq!(counters["sessions"], "1");
    assert_eq!(counters["malformed"], "0");
}

#[test]
fn refusals_name_their_reason_and_change_nothing() {
    let mut rig = CRig::start("refuse", &[]);
    let client = Client::new(rig.addr, 7);
    let hello = client.hello(Mode::RigClocked, 20, PERIOD_NS, 50.0);

    let (h, r) = refusal(&client, &with_version(client.bytes(&hello), 2));
    assert_eq!(
        (r.reason, r.rig_version, r.echo),
        (RefuseReason::Version, 1, 0)
    );
    assert_eq!(
        (h.session, h.dof),
        (7, 2),
        "the HELLO's session, the rig's own n"
    );

    let mut three = Client::new(rig.addr, 8);
    three.dof = 3;
    let hello3 = three.hello(Mode::RigClocked, 20, PERIOD_NS, 50.0);
    let (h, r) = refusal(&three, &three.bytes(&hello3));
    assert_eq!(
        (r.reason, r.echo, h.session, h.dof),
        (RefuseReason::Dof, welcome_stamp(&hello3), 8, 2)
    );

    let fast = client.hello(Mode::RigClocked, 20, 10, 50.0);
    assert_eq!(
        refusal(&client, &client.bytes(&fast)).1.reason,
        RefuseReason::Period
    );
    let zero_limit = client.hello(Mode::RigClocked, 20, PERIOD_NS, 0.0);
    assert_eq!(
        refusal(&client, &client.bytes(&zero_limit)).1.reason,
        RefuseReason::ForceLimit
    );
    let nan_limit = client.hello(Mode::RigClocked, 20, PERIOD_NS, f64::NAN);
    assert_eq!(
        refusal(&client, &client.bytes(&nan_limit)).1.reason,
        RefuseReason::ForceLimit
    );
    let no_misses = client.hello(Mode::RigClocked, 0, PERIOD_NS, 50.0);
    assert_eq!(
        refusal(&client, &client.bytes(&no_misses)).1.reason,
        RefuseReason::Other
    );

    // Still UNCONNECTED: a valid HELLO opens the session with sequence 0.
    open(&client, &hello);
    assert_eq!(client.expect_state().sequence, 0);
    // Busy while ACTIVE: another session is refused and the run goes on.
    client.send(&client.start(&[0.0, 0.0]));
    client.state_until(100, |s| s.status.has(Status::ACTIVE));
    let other = Client::new(rig.addr, 9);
    let hello9 = other.hello(Mode::RigClocked, 20, PERIOD_NS, 50.0);
    let (h, r) = refusal(&other, &other.bytes(&hello9));
    assert_eq!((r.reason, h.session), (RefuseReason::Busy, 9));
    assert!(client.expect_state().status.has(Status::ACTIVE));

    rig.expect_line("ckcm_rig refused reason=5 session=00000009");
    let counters = rig.terminate();
    assert_eq!(counters["refused"], "7");
    assert_eq!(counters["sessions"], "1");
}

/// Positions and velocities of the semi-implicit Euler double integrator after `n`
/// periods of constant force `f` from rest at `q0`: v = a·dt·n, q = q0 + a·dt²·n(n+1)/2.
fn closed_form(q0: f64, f: f64, mass: f64, dt: f64, n: u64) -> (f64, f64) {
    let a = f / mass;
    let n = n as f64;
    (q0 + a * dt * dt * n * (n + 1.0) / 2.0, a * dt * n)
}

#[test]
fn rig_clocked_run_follows_the_double_integrator_then_latches_after_exactly_n_misses() {
    const N: u16 = 20;
    const STATES: u64 = 5000;
    let mass = 2.0;
    let mut rig = CRig::start("run", &["--mass", "2"]);
    let client = Client::new(rig.addr, 0x51);
    open(
        &client,
        &client.hello(Mode::RigClocked, N, PERIOD_NS, 100.0),
    );
    let q0 = [0.1, -0.2];
    let force = [1.0, -0.5];
    client.send(&client.start(&q0));
    let s0 = client.state_until(100, |s| s.status.has(Status::ACTIVE));
    assert_eq!(s0.sequence, 0, "STATE 0 is the first after START");
    assert_eq!(
        (s0.q[0], s0.q[1], s0.q_dot[0]),
        (q0[0], q0[1], 0.0),
        "at rest at q0"
    );
    assert_eq!(s0.answered_sequence, NO_SEQUENCE);

    // 5 s at 1 kHz, every STATE answered at once.
    let mut states: Vec<State> = vec![s0];
    client.send(&client.command(0, &force));
    while (states.len() as u64) <= STATES {
        let s = client.expect_state();
        assert_eq!(
            s.sequence,
            states.last().unwrap().sequence + 1,
            "no STATE lost on loopback"
        );
        states.push(s);
        if (states.len() as u64) <= STATES {
            client.send(&client.command(s.sequence, &force));
        }
    }

    let dt = PERIOD_NS as f64 * 1e-9;
    let mut misses = 0u32;
    let mut first_forced = None;
    let (mut q, mut v) = ([q0[0], q0[1]], [0.0f64; 2]);
    for pair in states.windows(2) {
        let (prev, s) = (&pair[0], &pair[1]);
        if s.answered_sequence == NO_SEQUENCE {
            misses += 1;
            assert_eq!(
                &s.force[..2],
                &prev.force[..2],
                "a miss reuses the last force (STATE {})",
                s.sequence
            );
        } else {
            assert_eq!(
                s.answered_sequence, prev.sequence,
                "it answers the previous STATE"
            );
            assert_eq!(&s.force[..2], &force, "the commanded force applied");
            first_forced.get_or_insert(s.sequence);
        }
        assert_eq!(
            s.missed_total, misses,
            "the rig's count of misses (STATE {})",
            s.sequence
        );
        for j in 0..2 {
            v[j] += s.force[j] / mass * dt;
            q[j] += v[j] * dt;
            assert!(
                (s.q[j] - q[j]).abs() <= 1e-12,
                "STATE {} joint {j}: {} vs {}",
                s.sequence,
                s.q[j],
                q[j]
            );
            assert!((s.q_dot[j] - v[j]).abs() <= 1e-12);
        }
    }
    let j0 = first_forced.expect("some command was applied");
    for s in states.iter().filter(|s| s.sequence >= j0) {
        let n = s.sequence - j0 + 1;
        for j in 0..2 {
            let (qc, vc) = closed_form(q0[j], force[j], mass, dt, n);
            assert!(
                (s.q[j] - qc).abs() <= 1e-9 * qc.abs().max(1.0),
                "closed form, STATE {} joint {j}: {} vs {qc}",
                s.sequence,
                s.q[j]
            );
            assert!((s.q_dot[j] - vc).abs() <= 1e-9);
        }
    }
    let last = *states.last().unwrap();
    println!(
        "C rig, 5 s rig-clocked at 1 kHz over loopback: {misses} misses of {STATES} periods, late {}",
        last.late_total
    );
    // A busy shared machine delays the client now and then: the count must match the
    // rig's, and stay small.
    assert!(
        misses <= (STATES / 20) as u32,
        "misses {misses} of {STATES}: more than 5 %"
    );
    assert_eq!(last.malformed_total, 0);

    // Stop answering: misses_in_row climbs 1..N, the N-th STATE is LATCHED.
    let mut after: Vec<State> = Vec::new();
    loop {
        let s = client.expect_state();
        after.push(s);
        if s.status.has(Status::LATCHED) {
            break;
        }
        assert!(after.len() < 1000, "no latch after 1000 unanswered periods");
    }
    let first_miss = after
        .iter()
        .position(|s| s.answered_sequence == NO_SEQUENCE)
        .unwrap();
    let run: Vec<u16> = after[first_miss..]
        .iter()
        .map(|s| s.misses_in_row)
        .collect();
    assert_eq!(
        run,
        (1..=N).collect::<Vec<_>>(),
        "misses_in_row counts every period to N, then latches"
    );
    let latched = after.last().unwrap();
    assert_eq!(latched.latch_reason, LatchReason::MissedCommands);
    assert!(!latched.status.has(Status::ACTIVE));
    let line = rig.expect_line("ckcm_rig latched ");
    assert_eq!(crate::rig::fields(&line)["after_periods"], N.to_string());

    // START is not obeyed while latched; RESET clears.
    let start = client.start(&q0);
    client.send(&start);
    let Message::Start(st) = start else {
        unreachable!()
    };
    let s = client.state_until(100, |s| s.echo == st.stamp);
    assert!(s.status.has(Status::LATCHED) && !s.status.has(Status::ACTIVE));
    let reset_stamp = client.stamp();
    client.send(&Message::Reset(reset_stamp));
    let s = client.state_until(100, |s| s.echo == reset_stamp);
    assert!(!s.status.has(Status::LATCHED) && !s.status.has(Status::ACTIVE));
    assert_eq!((s.latch_reason, s.misses_in_row), (LatchReason::None, 0));
    rig.expect_line("ckcm_rig reset");

    let counters = rig.terminate();
    assert_eq!(counters["missed"], (misses + u32::from(N)).to_string());
    assert_eq!(counters["latches"], "1");
}

#[test]
fn lockstep_advances_only_on_the_command_for_its_last_state() {
    let mut rig = CRig::start("lockstep", &[]);
    let client = Client::new(rig.addr, 0x10);
    open(&client, &client.hello(Mode::Lockstep, 20, PERIOD_NS, 100.0));
    assert_eq!(client.expect_state().sequence, 0, "one STATE after WELCOME");
    client.send(&client.start(&[1.0, 2.0]));
    let s0 = client.expect_state();
    assert!(s0.status.has(Status::ACTIVE));
    assert_eq!((s0.sequence, s0.q[0]), (0, 1.0));
    client.send(&client.command(0, &[4.0, 0.0]));
    let s1 = client.expect_state();
    assert_eq!((s1.sequence, s1.answered_sequence), (1, 0));
    assert_eq!(s1.q_dot[0], 4.0 * 1e-3);
    assert_eq!(s1.q[0], 1.0 + 4.0 * 1e-3 * 1e-3);
    // The command for STATE 0 again: STATE 1 resent unchanged, nothing advances.
    client.send(&client.command(0, &[4.0, 0.0]));
    assert_eq!(client.expect_state(), s1);
    // A command for another sequence is late; the next good one advances and says so.
    client.send(&client.command(7, &[4.0, 0.0]));
    client.send(&client.command(1, &[0.0, 0.0]));
    let s2 = client.expect_state();
    assert_eq!((s2.sequence, s2.late_total), (2, 1));
    assert_eq!(s2.q_dot[0], s1.q_dot[0], "zero force: velocity kept");
    let stop = client.stamp();
    client.send(&Message::Stop(stop));
    let s = client.expect_state();
    assert!(!s.status.has(Status::ACTIVE));
    assert_eq!(s.echo, stop);
    assert_eq!(rig.terminate()["commands_applied"], "2");
}

/// xorshift64*: the malformed datagrams are reproducible.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

/// One malformed datagram of kind `i % 10`, made from the valid `samples` (kind 9: a
/// force COMMAND with a NaN, well formed otherwise).
fn malformed(i: usize, rng: &mut Rng, samples: &[Vec<u8>], nan_command: &[u8]) -> Vec<u8> {
    let mut d = samples[rng.below(samples.len())].clone();
    match i % 10 {
        0 => d.truncate(rng.below(d.len())),
        1 => {
            let extra = 513 - d.len() + rng.below(1500);
            d.extend((0..extra).map(|_| rng.next() as u8));
            let len = d.len() as u16;
            d[12..14].copy_from_slice(&len.to_le_bytes());
            reseal(&mut d);
        }
        2 => {
            let at = 4 + rng.below(d.len() - 4);
            d[at] ^= 1 << rng.below(8);
        }
        3 => {
            let version = [0u16, 2, 3, 0x100, u16::MAX][rng.below(5)];
            d = with_version(d, version);
        }
        4 => d[rng.below(4)] ^= 0x20,
        5 => {
            let wrong = d.len() as u16 + 1 + rng.below(40) as u16;
            d[12..14].copy_from_slice(&wrong.to_le_bytes());
            reseal(&mut d);
        }
        6 => {
            d[6] = [0u8, 2, 3, 9, 16, 18, 255][rng.below(7)];
            reseal(&mut d);
        }
        7 => {
            d[8] ^= 1 + rng.below(255) as u8;
            reseal(&mut d);
        }
        8 => {
            d[14] = [0u8, 9, 200][rng.below(3)];
            reseal(&mut d);
        }
        _ => d = nan_command.to_vec(),
    }
    d
}

#[test]
fn ten_thousand_malformed_datagrams_never_crash_the_rig_and_are_counted_exactly() {
    const TOTAL: u32 = 10_000;
    const BATCH: u32 = 100;
    let mut rig = CRig::start("malformed", &[]);
    let client = Client::new(rig.addr, 0x77);
    open(
        &client,
        &client.hello(Mode::RigClocked, 20, PERIOD_NS, 100.0),
    );
    let samples = vec![
        client.bytes(&Message::Keepalive(5)),
        client.bytes(&client.start(&[0.0, 0.0])),
        client.bytes(&client.command(3, &[1.0, 1.0])),
        client.bytes(&Message::Stop(9)),
    ];
    let nan_command = client.bytes(&client.command(3, &[f64::NAN, 1.0]));
    let mut rng = Rng(0x5eed_c0de);
    let mut sent = 0u32;
    let mut last_seq = client.expect_state().sequence;
    while sent < TOTAL {
        for _ in 0..BATCH {
            client.send_raw(&malformed(sent as usize, &mut rng, &samples, &nan_command));
            sent += 1;
        }
        // Keeps the session alive (a valid datagram), then waits for the count.
        client.send(&Message::Keepalive(client.stamp()));
        loop {
            let s = client.expect_state();
            assert_eq!(
                s.sequence,
                last_seq + 1,
                "the STATE stream goes on unchanged"
            );
            last_seq = s.sequence;
            assert!(
                !s.status.has(Status::ACTIVE) && !s.status.has(Status::LATCHED),
                "nothing acted on"
            );
            assert!(
                s.malformed_total <= sent,
                "counted {} of {sent}",
                s.malformed_total
            );
            if s.malformed_total == sent {
                break;
            }
        }
    }
    assert!(rig.is_running());
    let counters = rig.terminate();
    assert_eq!(counters["malformed"], TOTAL.to_string());
    assert_eq!(counters["malformed_session"], TOTAL.to_string());
    println!(
        "C rig drops by check (size, magic, version, crc, length, type, dof, body, field, session, future): {}",
        counters["drops"]
    );
}
