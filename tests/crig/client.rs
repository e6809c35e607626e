//! A daemon-side protocol client for the tests, written with the codec crate
//! `ckcm-rig-protocol`: one UDP socket on loopback, stamps from its own monotonic clock.

use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

use ckcm_rig_protocol::{
    Command, CommandMode, Header, MAX_DATAGRAM, MAX_DOF, Message, Mode, Start, State, crc32,
    decode, encode,
};

/// How long a reply may take (a bound on failure, never a pacing sleep).
pub const REPLY_TIMEOUT: Duration = Duration::from_secs(2);

/// The test's side of one session.
pub struct Client {
    sock: UdpSocket,
    /// The session id of its HELLOs.
    pub session: u32,
    /// The joints it declares.
    pub dof: usize,
    epoch: Instant,
}

impl Client {
    /// A socket on 127.0.0.1, connected to the rig.
    pub fn new(rig: SocketAddr, session: u32) -> Client {
        let sock = UdpSocket::bind("127.0.0.1:0").expect("bind a loopback UDP socket");
        sock.connect(rig).expect("connect to the rig");
        Client {
            sock,
            session,
            dof: 2,
            epoch: Instant::now(),
        }
    }

    /// Now on this side's clock, ns (never 0).
    pub fn stamp(&self) -> u64 {
        self.epoch.elapsed().as_nanos() as u64 + 1
    }

    /// The bytes of `message` for this session and dof.
    pub fn bytes(&self, message: &Message) -> Vec<u8> {
        let mut buf = [0u8; MAX_DATAGRAM];
        let len = encode(message, self.session, self.dof, &mut buf);
        buf[..len].to_vec()
    }

    /// Sends `message`.
    pub fn send(&self, message: &Message) {
        self.send_raw(&self.bytes(message));
    }

    /// Sends raw bytes.
    pub fn send_raw(&self, bytes: &[u8]) {
        self.sock.send(bytes).expect("send to the rig");
    }

    /// The next decodable datagram within `timeout` (undecodable ones fail the test).
    pub fn recv(&self, timeout: Duration) -> Option<(Header, Message)> {
        let mut buf = [0u8; 2048];
        self.sock
            .set_read_timeout(Some(timeout.max(Duration::from_micros(1))))
            .unwrap();
        match self.sock.recv(&mut buf) {
            Ok(n) => Some(decode(&buf[..n]).unwrap_or_else(|e| {
                panic!(
                    "the rig sent an undecodable datagram ({e}): {:02x?}",
                    &buf[..n]
                )
            })),
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                None
            }
            Err(e) => panic!("recv from the rig: {e}"),
        }
    }

    /// The next datagram; panics if none comes within [`REPLY_TIMEOUT`].
    pub fn expect(&self) -> (Header, Message) {
        self.recv(REPLY_TIMEOUT)
            .expect("the rig answered within the timeout")
    }

    /// The next STATE, skipping nothing else (anything else fails the test).
    pub fn expect_state(&self) -> State {
        match self.expect() {
            (_, Message::State(state)) => state,
            (_, other) => panic!("expected a STATE, got {other:?}"),
        }
    }

    /// Reads STATEs until one satisfies `pred` (at most `limit` of them).
    pub fn state_until(&self, limit: usize, pred: impl Fn(&State) -> bool) -> State {
        for _ in 0..limit {
            let state = self.expect_state();
            if pred(&state) {
                return state;
            }
        }
        panic!("no STATE in {limit} met the condition");
    }

    /// A HELLO of this client.
    pub fn hello(&self, mode: Mode, max_missed: u16, period_ns: u32, limit: f64) -> Message {
        Message::Hello(ckcm_rig_protocol::Hello {
            mode,
            max_missed_in_row: max_missed,
            period_ns,
            stamp: self.stamp(),
            force_limit_n: [limit; MAX_DOF],
        })
    }

    /// A START at `q0`.
    pub fn start(&self, q0: &[f64]) -> Message {
        let mut q = [0.0; MAX_DOF];
        q[..q0.len()].copy_from_slice(q0);
        Message::Start(Start {
            stamp: self.stamp(),
            q0: q,
        })
    }

    /// A force COMMAND answering STATE `sequence`.
    pub fn command(&self, sequence: u64, force: &[f64]) -> Message {
        let mut f = [0.0; MAX_DOF];
        f[..force.len()].copy_from_slice(force);
        Message::Command(Command {
            state_sequence: sequence,
            stamp: self.stamp(),
            mode: CommandMode::Force,
            force: f,
        })
    }
}

/// Rewrites the version field of a datagram and its CRC (so only the version is wrong).
pub fn with_version(mut bytes: Vec<u8>, version: u16) -> Vec<u8> {
    bytes[4..6].copy_from_slice(&version.to_le_bytes());
    reseal(&mut bytes);
    bytes
}

/// Recomputes the CRC trailer after an edit.
pub fn reseal(bytes: &mut [u8]) {
    let n = bytes.len();
    let crc = crc32(&bytes[..n - 4]);
    bytes[n - 4..].copy_from_slice(&crc.to_le_bytes());
}
