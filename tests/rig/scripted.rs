//! The protocol's rules a well-behaved rig never tests, against a scripted lockstep rig:
//! a plain UDP socket in a thread that answers as docs/rig-protocol.md says, but for the
//! one thing each test bends (a REFUSE of its own n, a REFUSE every time, a STATE that
//! skips a sequence, a STATE of another n), and logs when each datagram of the daemon
//! arrived. Its plant does not move: runs here go with the tracking limits off. Also
//! datagrams from another sender, and BYE at shutdown.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

use super::*;
use ckcm_plant_sim::rig::RigEvent;
use ckcm_rig_protocol::{
    LatchReason, MAX_DATAGRAM, MAX_DOF, Message, NO_SEQUENCE, Refusal, RefuseReason, State, Status,
    Welcome, decode, encode,
};

/// What the scripted rig bends.
#[derive(Clone, Copy, Default)]
struct Script {
    /// Every HELLO gets this REFUSE, its header carrying this n.
    refuse: Option<(RefuseReason, usize)>,
    /// The STATE that would be this sequence is sent as the next one (a gap of one).
    skip: Option<u64>,
    /// Before the STATE of this sequence, the same STATE with 3 joints.
    wrong_dof: Option<u64>,
    /// Before the STATE of this sequence, one bad datagram of each kind of §3: too
    /// short, too long, bad magic, another version, bad CRC, another session.
    bad_at: Option<u64>,
}

/// The daemon's datagrams the rig got: their type byte, session id and arrival.
type Log = Arc<Mutex<Vec<(u8, u32, Instant)>>>;

struct Scripted {
    addr: SocketAddr,
    log: Log,
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Scripted {
    fn start(script: Script) -> Scripted {
        let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
        socket
            .set_read_timeout(Some(Duration::from_millis(20)))
            .unwrap();
        let addr = socket.local_addr().unwrap();
        let log = Log::default();
        let stop = Arc::new(AtomicBool::new(false));
        let (thread_log, thread_stop) = (Arc::clone(&log), Arc::clone(&stop));
        let thread = std::thread::spawn(move || serve(&socket, script, &thread_log, &thread_stop));
        Scripted {
            addr,
            log,
            stop,
            thread: Some(thread),
        }
    }

    /// When each datagram of type `kind` arrived.
    fn arrivals(&self, kind: u8) -> Vec<Instant> {
        self.received(kind).into_iter().map(|(_, t)| t).collect()
    }

    /// The session id and arrival of each datagram of type `kind`.
    fn received(&self, kind: u8) -> Vec<(u32, Instant)> {
        let log = self.log.lock().unwrap();
        log.iter()
            .filter(|(k, _, _)| *k == kind)
            .map(|(_, s, t)| (*s, *t))
            .collect()
    }
}

impl Drop for Scripted {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Release);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn state(sequence: u64, active: bool, q: [f64; MAX_DOF], force: [f64; MAX_DOF]) -> State {
    State {
        sequence,
        rig_time_ns: 1_000_000 * (sequence + 1),
        answered_sequence: sequence
            .checked_sub(1)
            .filter(|_| active)
            .unwrap_or(NO_SEQUENCE),
        echo: 0,
        echo_hold_ns: 0,
        status: Status(if active {
            Status::ACTIVE
        } else {
            Status::HOLDING
        }),
        misses_in_row: 0,
        missed_total: 0,
        late_total: 0,
        malformed_total: 0,
        latch_reason: LatchReason::None,
        q,
        q_dot: [f64::NAN; MAX_DOF],
        force,
    }
}

fn serve(socket: &UdpSocket, script: Script, log: &Log, stop: &AtomicBool) {
    let mut buf = [0u8; 1024];
    let mut out = [0u8; MAX_DATAGRAM];
    let mut q = [0.0; MAX_DOF];
    let mut next = 0u64;
    let mut active = false;
    while !stop.load(Ordering::Acquire) {
        let Ok((n, from)) = socket.recv_from(&mut buf) else {
            continue;
        };
        let Ok((header, message)) = decode(&buf[..n]) else {
            continue;
        };
        log.lock()
            .unwrap()
            .push((header.kind, header.session, Instant::now()));
        let session = header.session;
        let mut send = |m: &Message, dof: usize| {
            let len = encode(m, session, dof, &mut out);
            socket.send_to(&out[..len], from).unwrap();
        };
        match message {
            Message::Hello(h) => {
                if let Some((reason, dof)) = script.refuse {
                    let refusal = Refusal {
                        reason,
                        rig_version: 1,
                        echo: h.stamp,
                    };
                    send(&Message::Refuse(refusal), dof);
                    continue;
                }
                let welcome = Welcome {
                    modes: 3,
                    capabilities: 0,
                    max_missed_in_row: h.max_missed_in_row,
                    period_ns: h.period_ns,
                    echo: h.stamp,
                    force_limit_n: [1e6; MAX_DOF],
                };
                send(&Message::Welcome(welcome), 2);
                send(&Message::State(state(next, false, q, [0.0; MAX_DOF])), 2);
                next += 1;
            }
            Message::Start(s) => {
                q = s.q0;
                active = true;
                send(&Message::State(state(0, true, q, [0.0; MAX_DOF])), 2);
                next = 1;
            }
            Message::Command(c) if active && c.state_sequence + 1 == next => {
                if script.skip == Some(next) {
                    next += 1;
                }
                let s = state(next, true, q, c.force);
                if script.wrong_dof == Some(next) {
                    send(&Message::State(s), 3);
                }
                if script.bad_at == Some(next) {
                    for bad in bad_datagrams(&s, session) {
                        socket.send_to(&bad, from).unwrap();
                    }
                }
                send(&Message::State(s), 2);
                next += 1;
            }
            Message::Stop(_) => {
                active = false;
                send(&Message::State(state(next, false, q, [0.0; MAX_DOF])), 2);
                next += 1;
            }
            _ => {}
        }
    }
}

/// One datagram of each kind the checks of §3 drop, from a valid STATE of `session`.
fn bad_datagrams(s: &State, session: u32) -> Vec<Vec<u8>> {
    let mut buf = [0u8; MAX_DATAGRAM];
    let n = encode(&Message::State(*s), session, 2, &mut buf);
    let valid = buf[..n].to_vec();
    let mut version = valid.clone();
    version[4] = 9;
    let mut crc = valid.clone();
    crc[40] ^= 0xFF;
    let n = encode(&Message::State(*s), session ^ 1, 2, &mut buf);
    vec![
        valid[..11].to_vec(),
        vec![0xAB; 600],
        [b"XXXX".as_slice(), &valid[4..]].concat(),
        version,
        crc,
        buf[..n].to_vec(),
    ]
}

/// `[rigs.lab]` on the scripted rig, lockstep, the tracking limits off (its plant stays
/// where START put it).
fn scripted_toml(rig: &Scripted, extra: &str) -> String {
    lab_toml(rig.addr, "lockstep", extra)
        + "[rigs.lab.limits]\ntracking_error_max_m = inf\nsurface_max = inf\nvelocity_max_m_s = inf\n"
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_dof_refusal_with_the_rigs_own_n_is_reported_as_such() {
    // §2: the REFUSE's header carries the rig's own n. More joints, fewer, and a rig
    // that puts the HELLO's n there: each is the dof refusal, not "no WELCOME".
    for (dof, says) in [
        (3, "the rig has n = 3"),
        (1, "the rig has n = 1"),
        (2, "the rig has n = 2"),
    ] {
        let rig = Scripted::start(Script {
            refuse: Some((RefuseReason::Dof, dof)),
            ..Script::default()
        });
        let (_daemon, ch) = daemon("rig-refuse-dof", &scripted_toml(&rig, "")).await;
        let l = grpc::link_until(&ch, "lab", "reported the refusal", |l| {
            !l.last_error.is_empty()
        })
        .await;
        assert_eq!(l.state(), pb::LinkState::Disconnected);
        assert_eq!(
            l.last_error,
            format!(
                "the rig refused the HELLO: number of joints differs: {says}, the daemon drives n = 2 (reason 2, rig protocol version 1)"
            )
        );
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn after_a_refusal_the_next_hello_waits_connect_timeout() {
    let rig = Scripted::start(Script {
        refuse: Some((RefuseReason::Busy, 2)),
        ..Script::default()
    });
    let (_daemon, _ch) = daemon(
        "rig-refuse-pace",
        &scripted_toml(&rig, "connect_timeout_ms = 600"),
    )
    .await;
    let give_up = Instant::now() + Duration::from_secs(30);
    while rig.arrivals(1).len() < 4 {
        assert!(Instant::now() < give_up, "fewer than 4 HELLOs in 30 s");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let hellos = rig.arrivals(1);
    for pair in hellos.windows(2) {
        let gap = pair[1] - pair[0];
        // Sent every 600 ms; they arrive on loopback with the scheduler's jitter.
        assert!(
            gap >= Duration::from_millis(580),
            "a HELLO {} ms after the refused one (connect_timeout_ms = 600)",
            gap.as_millis()
        );
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_silent_idle_lockstep_rig_is_probed_with_its_own_sessions_hello() {
    // §4: KEEPALIVE is never answered and an idle lockstep rig sends nothing, so once a
    // second the daemon sends the current session's HELLO; the WELCOME keeps the session.
    let rig = Scripted::start(Script::default());
    let (_daemon, ch) = daemon("rig-probe", &scripted_toml(&rig, "")).await;
    grpc::wait_link(&ch, "lab", pb::LinkState::Connected).await;
    let give_up = Instant::now() + Duration::from_secs(30);
    while rig.received(1).len() < 3 {
        assert!(Instant::now() < give_up, "no probe in 30 s");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let hellos = rig.received(1);
    assert!(
        hellos.iter().all(|(s, _)| *s == hellos[0].0),
        "every probe carries the session's id: {hellos:?}"
    );
    // KEEPALIVEs went between them, every 100 ms.
    assert!(rig.arrivals(8).len() >= 5);
    let l = grpc::rig_link(&ch, "lab").await;
    assert_eq!(
        (l.state(), l.sessions),
        (pb::LinkState::Connected, 1),
        "{l:?}"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_lockstep_state_skipping_a_sequence_answers_the_command_and_counts_lost() {
    let rig = Scripted::start(Script {
        skip: Some(50),
        wrong_dof: Some(120),
        bad_at: Some(200),
        ..Script::default()
    });
    let (_daemon, ch) = daemon("rig-skip", &scripted_toml(&rig, "")).await;
    grpc::wait_link(&ch, "lab", pb::LinkState::Connected).await;
    let run = paper(&ch, "lab", pb::Law::Linear, 0.3, pb::Clock::Accelerated)
        .await
        .unwrap();
    let end = grpc::wait_run(&ch, &run.id).await;
    assert_eq!(end.end_reason(), pb::EndReason::Completed, "{}", end.fault);
    let l = end.link.unwrap();
    assert_eq!(
        (l.lost, l.reordered, l.resent_commands),
        (1, 0, 0),
        "the skip is one lost STATE, never a wait: {l:?}"
    );
    // The 3-joint STATE: a layout error (check 7), not another session's; the bad
    // datagrams from the rig's address each under its kind.
    assert_eq!(
        (
            l.malformed_size,
            l.malformed_magic,
            l.malformed_version,
            l.malformed_crc,
            l.malformed_layout,
            l.stale,
            l.foreign
        ),
        (2, 1, 1, 1, 1, 1, 0),
        "{l:?}"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn datagrams_from_another_sender_are_dropped_and_counted() {
    let rig = rig();
    let (_daemon, ch) = daemon("rig-foreign", &lab_toml(rig.local_addr(), "lockstep", "")).await;
    let l = grpc::wait_link(&ch, "lab", pb::LinkState::Connected).await;
    let local: SocketAddr = l.local_address.parse().unwrap();
    assert_eq!(
        local.ip(),
        std::net::IpAddr::from([127, 0, 0, 1]),
        "bound toward the rig's route, not every interface"
    );
    // Ten copies of a valid STATE sent from another port of the rig's host.
    let intruder = UdpSocket::bind("127.0.0.1:0").unwrap();
    let mut out = [0u8; MAX_DATAGRAM];
    let len = encode(
        &Message::State(state(7, true, [0.5; MAX_DOF], [0.0; MAX_DOF])),
        1,
        2,
        &mut out,
    );
    for _ in 0..10 {
        intruder.send_to(&out[..len], local).unwrap();
    }
    let l = grpc::link_until(&ch, "lab", "counted 10 foreign datagrams", |l| {
        l.foreign_datagrams >= 10
    })
    .await;
    assert_eq!(l.foreign_datagrams, 10);
    assert_eq!(l.state(), pb::LinkState::Connected);
    rig.stop();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_daemon_says_bye_when_it_shuts_down() {
    let mut server = RigServer::bind("127.0.0.1:0".parse().unwrap(), RigOptions::default())
        .expect("bind the rig");
    let events = server.subscribe();
    let rig = server.spawn();
    let (daemon, ch) = daemon("rig-bye", &lab_toml(rig.local_addr(), "lockstep", "")).await;
    grpc::wait_link(&ch, "lab", pb::LinkState::Connected).await;
    drop(ch);
    daemon.stop().await.unwrap();
    // The session closes by BYE (a silent daemon would close it after 1 s, bye: false).
    let closed = loop {
        match events.recv_timeout(Duration::from_secs(30)) {
            Ok(RigEvent::Closed { bye }) => break bye,
            Ok(_) => continue,
            Err(e) => panic!("no Closed event from the rig: {e}"),
        }
    };
    assert!(closed, "closed by BYE");
    rig.stop();
}
