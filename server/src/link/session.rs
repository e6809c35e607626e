//! One session with a rig over its UDP socket: the handshake (HELLO / WELCOME or
//! REFUSE), stamps on the daemon's monotonic clock, sending, and the checked receive of
//! docs/rig-protocol.md §3 with every dropped datagram counted by kind. Fixed buffers:
//! nothing here allocates once the session is open.

use std::io::ErrorKind;
use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

use crate::outcome::MalformedCounts;
use ckcm_rig_protocol::{
    Hello, MAX_DATAGRAM, MAX_DOF, Message, Mode, RefuseReason, State, Welcome, decode, encode,
};

use super::stats::count_malformed;

/// Joints of the rigs the daemon drives.
pub const DOF: usize = 2;
/// Socket buffer sizes asked for, bytes: a few hundred datagrams, so a burst after a
/// stall is drained, not dropped by the kernel.
const SOCKET_BUFFER_BYTES: usize = 256 * 1024;

/// A fresh session id: the process's start time mixed with a counter, never 0.
fn next_session_id() -> u32 {
    static NEXT: AtomicU32 = AtomicU32::new(0);
    let seed = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.subsec_nanos() ^ d.as_secs() as u32);
    let n = NEXT.fetch_add(1, Ordering::Relaxed);
    (seed ^ n.wrapping_mul(0x9E37_79B9)).max(1)
}

/// The daemon's end of a rig link.
pub struct Session {
    socket: UdpSocket,
    pub(super) peer: SocketAddr,
    pub(super) id: u32,
    pub(super) mode: Mode,
    pub(super) period_ns: u32,
    pub(super) max_missed: u16,
    force_limit: [f64; MAX_DOF],
    /// The rig's WELCOME of this session (`None`: not connected).
    pub(super) welcome: Option<Welcome>,
    origin: Instant,
    tx: [u8; MAX_DATAGRAM],
    rx: [u8; MAX_DATAGRAM + 1],
    /// Datagrams dropped since the session's socket was opened.
    pub(super) malformed: MalformedCounts,
    /// When the last valid datagram of the session arrived.
    pub(super) last_heard: Option<Instant>,
    /// The header's n of the last REFUSE (the rig's own n, docs/rig-protocol.md §2).
    refuse_dof: u8,
    /// The reason of the last handshake's REFUSE, if it was refused.
    last_refusal: Option<RefuseReason>,
}

/// What the session's WELCOME agreed, with the daemon's side: the terms a run uses.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Terms {
    /// The period, ns (the HELLO's, which the WELCOME repeats).
    pub period_ns: u32,
    /// N: the smaller of the daemon's and the WELCOME's (the rig may only lower it).
    pub max_missed_in_row: u16,
    /// The rig's own actuator limit per joint, N (WELCOME).
    pub rig_force_limit_n: [f64; DOF],
    /// Whether the rig measures velocities (WELCOME capability bit 0).
    pub measures_velocity: bool,
}

impl Terms {
    /// The limit a run applies per joint: the smaller of the daemon's and the rig's.
    pub fn force_limit_n(&self, daemon: [f64; DOF]) -> [f64; DOF] {
        [0, 1].map(|i| daemon[i].min(self.rig_force_limit_n[i]))
    }
}

impl Session {
    /// A socket for a rig at `peer`, not yet connected: bound to an ephemeral port of the
    /// local address the route toward `peer` leaves from (loopback for a rig on
    /// loopback), never to every interface. Only `peer` is answered to and heard from.
    pub fn open(
        peer: SocketAddr,
        mode: Mode,
        max_missed: u16,
        force_limit_n: [f64; DOF],
    ) -> std::io::Result<Self> {
        use socket2::{Domain, Protocol, Socket, Type};
        let domain = Domain::for_address(peer);
        let socket = Socket::new(domain, Type::DGRAM, Some(Protocol::UDP))?;
        // Best effort: a kernel cap (net.core.rmem_max) makes them smaller, not an error.
        let _ = socket.set_recv_buffer_size(SOCKET_BUFFER_BYTES);
        let _ = socket.set_send_buffer_size(SOCKET_BUFFER_BYTES);
        socket.bind(&route_toward(peer)?.into())?;
        // Every read is non-blocking; waits are poll(2)'s (see `recv_until`).
        socket.set_nonblocking(true)?;
        let mut force_limit = [0.0; MAX_DOF];
        force_limit[..DOF].copy_from_slice(&force_limit_n);
        Ok(Session {
            socket: socket.into(),
            peer,
            id: next_session_id(),
            mode,
            period_ns: 1_000_000,
            max_missed,
            force_limit,
            welcome: None,
            origin: Instant::now(),
            tx: [0; MAX_DATAGRAM],
            rx: [0; MAX_DATAGRAM + 1],
            malformed: MalformedCounts::default(),
            last_heard: None,
            refuse_dof: 0,
            last_refusal: None,
        })
    }

    /// The socket's local address.
    pub fn local_addr(&self) -> Option<SocketAddr> {
        self.socket.local_addr().ok()
    }

    /// Now on the daemon's clock, ns since the session's socket was opened.
    #[inline]
    pub fn stamp(&self) -> u64 {
        self.stamp_of(Instant::now())
    }

    /// `at` on the daemon's clock, ns.
    #[inline]
    pub fn stamp_of(&self, at: Instant) -> u64 {
        at.saturating_duration_since(self.origin).as_nanos() as u64
    }

    /// Sends `message` to the rig; a send error is a lost datagram (UDP), which the
    /// protocol's rules already handle.
    #[inline]
    pub fn send(&mut self, message: &Message) {
        let n = encode(message, self.id, DOF, &mut self.tx);
        let _ = self.socket.send_to(&self.tx[..n], self.peer);
    }

    /// The next valid datagram of this session, waiting until `deadline` at most; every
    /// datagram dropped on the way is counted. Returns it with its arrival.
    ///
    /// The wait is `poll(2)` with a nanosecond timeout (a high-resolution timer, woken at
    /// once by a datagram), not a socket read timeout: the kernel counts those in
    /// scheduler ticks (4 ms at HZ = 250), which would make the rig-clocked 1.5-period
    /// deadline up to 4 ms late.
    pub fn recv_until(&mut self, deadline: Instant) -> Option<(Message, Instant)> {
        loop {
            match self.receive_one() {
                Received::Message(m, at) => return Some((m, at)),
                Received::Dropped => continue,
                Received::Nothing => {}
            }
            let now = Instant::now();
            if now >= deadline {
                return None;
            }
            let wait = deadline - now;
            let timeout = rustix::event::Timespec {
                tv_sec: wait.as_secs() as i64,
                tv_nsec: i64::from(wait.subsec_nanos()),
            };
            let mut fds = [rustix::event::PollFd::new(
                &self.socket,
                rustix::event::PollFlags::IN,
            )];
            match rustix::event::poll(&mut fds, Some(&timeout)) {
                Ok(0) => return None,
                // Readable, or interrupted by a signal: read again (and wait the rest).
                Ok(_) | Err(rustix::io::Errno::INTR) => continue,
                Err(_) => return None,
            }
        }
    }

    /// The next valid datagram already queued, without waiting.
    pub fn try_recv(&mut self) -> Option<(Message, Instant)> {
        loop {
            match self.receive_one() {
                Received::Message(m, at) => return Some((m, at)),
                Received::Dropped => continue,
                Received::Nothing => return None,
            }
        }
    }

    fn receive_one(&mut self) -> Received {
        let (n, from) = match self.socket.recv_from(&mut self.rx) {
            Ok(got) => got,
            Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {
                return Received::Nothing;
            }
            // An ICMP error of an earlier send, or an interrupted call: nothing arrived.
            Err(_) => return Received::Dropped,
        };
        let at = Instant::now();
        // Only the rig's address and port are heard: a datagram from anywhere else is
        // dropped unread, whatever session id it carries.
        if from != self.peer {
            self.malformed.foreign += 1;
            return Received::Dropped;
        }
        match decode(&self.rx[..n]) {
            Err(e) => {
                count_malformed(&mut self.malformed, &e);
                Received::Dropped
            }
            Ok((header, message)) => {
                let from_rig = matches!(
                    message,
                    Message::State(_) | Message::Welcome(_) | Message::Refuse(_)
                );
                if header.session != self.id || !from_rig {
                    self.malformed.stale += 1;
                    return Received::Dropped;
                }
                // A REFUSE carries the rig's own n (§2): a dof refusal has another one.
                if let Message::Refuse(_) = message {
                    self.refuse_dof = header.dof;
                } else if usize::from(header.dof) != DOF {
                    // Check 7: the session's n. A layout error, not another session's.
                    self.malformed.layout += 1;
                    return Received::Dropped;
                }
                self.last_heard = Some(at);
                Received::Message(message, at)
            }
        }
    }

    /// The session's terms, once a WELCOME opened it.
    pub fn terms(&self) -> Option<Terms> {
        let w = self.welcome?;
        let mut rig_force_limit_n = [0.0; DOF];
        rig_force_limit_n.copy_from_slice(&w.force_limit_n[..DOF]);
        Some(Terms {
            period_ns: self.period_ns,
            max_missed_in_row: w.max_missed_in_row.min(self.max_missed),
            rig_force_limit_n,
            measures_velocity: w.capabilities & 1 != 0,
        })
    }

    /// HELLO (a new session id when `new_id`) and its answer within `timeout`. On
    /// WELCOME the session is connected; STATEs that arrive meanwhile are handed to
    /// `on_state`.
    pub fn handshake(
        &mut self,
        period_ns: u32,
        timeout: Duration,
        new_id: bool,
        mut on_state: impl FnMut(&State),
    ) -> Result<Welcome, String> {
        if new_id {
            self.id = next_session_id();
            self.welcome = None;
        }
        self.period_ns = period_ns;
        self.last_refusal = None;
        let stamp = self.stamp();
        self.send(&Message::Hello(Hello {
            mode: self.mode,
            max_missed_in_row: self.max_missed,
            period_ns,
            stamp,
            force_limit_n: self.force_limit,
        }));
        let deadline = Instant::now() + timeout;
        while let Some((message, _)) = self.recv_until(deadline) {
            match message {
                Message::Welcome(w) if w.modes & self.mode.bit() == 0 => {
                    self.welcome = None;
                    return Err("the rig's WELCOME does not offer the configured mode".into());
                }
                Message::Welcome(w) => {
                    if let Err(rule) = check_welcome(&w, period_ns, self.max_missed) {
                        self.welcome = None;
                        return Err(format!("the rig's WELCOME is refused: {rule}"));
                    }
                    self.welcome = Some(w);
                    return Ok(w);
                }
                Message::Refuse(r) => {
                    self.welcome = None;
                    self.last_refusal = Some(r.reason);
                    let joints = match r.reason {
                        RefuseReason::Dof => format!(
                            ": the rig has n = {}, the daemon drives n = {DOF}",
                            self.refuse_dof
                        ),
                        RefuseReason::Period => {
                            format!(": the HELLO asked for {period_ns} ns")
                        }
                        _ => String::new(),
                    };
                    return Err(format!(
                        "the rig refused the HELLO: {}{joints} (reason {}, rig protocol version {})",
                        r.reason.describe(),
                        r.reason as u16,
                        r.rig_version
                    ));
                }
                Message::State(s) => on_state(&s),
                _ => {}
            }
        }
        self.welcome = None;
        Err(format!(
            "no WELCOME within {} ms (connect_timeout_ms)",
            timeout.as_millis()
        ))
    }

    /// Whether the last handshake was refused for its period (REFUSE reason 4).
    pub fn refused_period(&self) -> bool {
        self.last_refusal == Some(RefuseReason::Period)
    }

    /// Whether the rig measures velocities (WELCOME capability bit 0).
    pub fn rig_measures_velocity(&self) -> bool {
        self.welcome.is_some_and(|w| w.capabilities & 1 != 0)
    }

    /// BYE to a connected rig (the daemon is going away): the rig goes UNCONNECTED with
    /// zero force at once instead of after its session timeout.
    pub fn bye(&mut self) {
        if self.welcome.take().is_some() {
            let stamp = self.stamp();
            self.send(&Message::Bye(stamp));
        }
    }
}

/// What a WELCOME must hold for the daemon to run on it (docs/rig-protocol.md §2): the
/// HELLO's period, an N of at least 1 and at most the HELLO's, and a force limit per
/// joint that is finite and > 0.
fn check_welcome(w: &Welcome, period_ns: u32, max_missed: u16) -> Result<(), String> {
    if w.period_ns != period_ns {
        return Err(format!(
            "period_ns must be the HELLO's {period_ns}, got {}",
            w.period_ns
        ));
    }
    if w.max_missed_in_row == 0 || w.max_missed_in_row > max_missed {
        return Err(format!(
            "max_missed_in_row must be between 1 and the HELLO's {max_missed}, got {}",
            w.max_missed_in_row
        ));
    }
    if let Some((i, v)) = w.force_limit_n[..DOF]
        .iter()
        .enumerate()
        .find(|(_, v)| !(v.is_finite() && **v > 0.0))
    {
        return Err(format!(
            "force_limit_n[{i}] must be finite and > 0, got {v}"
        ));
    }
    Ok(())
}

/// The local address (port 0) the route toward `peer` leaves from: a UDP socket
/// "connected" to it (no datagram is sent) is given that address by the kernel.
fn route_toward(peer: SocketAddr) -> std::io::Result<SocketAddr> {
    let unspecified: SocketAddr = match peer {
        SocketAddr::V4(_) => (std::net::Ipv4Addr::UNSPECIFIED, 0).into(),
        SocketAddr::V6(_) => (std::net::Ipv6Addr::UNSPECIFIED, 0).into(),
    };
    let probe = UdpSocket::bind(unspecified)?;
    probe.connect(peer)?;
    let mut local = probe.local_addr()?;
    local.set_port(0);
    Ok(local)
}

// On the stack for one receive, never stored: boxing would allocate per datagram.
#[allow(clippy::large_enum_variant)]
enum Received {
    Message(Message, Instant),
    Dropped,
    Nothing,
}
