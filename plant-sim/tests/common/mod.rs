//! A tiny daemon-side client of the rig protocol for the tests: one UDP socket on
//! loopback, the codec crate for every datagram.
#![allow(dead_code)]

use std::net::{SocketAddr, UdpSocket};
use std::time::Duration;

use ckcm_plant_sim::Vec2;
use ckcm_plant_sim::kinematics::{Kinematics, LegLimits};
use ckcm_rig_protocol::{
    Command, CommandMode, Hello, MAX_DATAGRAM, MAX_DOF, Message, Mode, Start, decode, encode,
};

/// The paper's trajectory centre as leg lengths.
pub fn paper_q0() -> Vec2 {
    Kinematics::new(0.74, LegLimits::default()).inverse(&Vec2::new(0.3683, -0.4183))
}

pub fn arr(v: &[f64]) -> [f64; MAX_DOF] {
    let mut a = [0.0; MAX_DOF];
    a[..v.len()].copy_from_slice(v);
    a
}

pub struct Client {
    pub sock: UdpSocket,
    pub rig: SocketAddr,
    pub session: u32,
}

impl Client {
    pub fn new(rig: SocketAddr, session: u32) -> Client {
        let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
        sock.set_read_timeout(Some(Duration::from_secs(3))).unwrap();
        Client { sock, rig, session }
    }

    pub fn send(&self, message: &Message) {
        self.send_dof(message, 2);
    }

    pub fn send_dof(&self, message: &Message, dof: usize) {
        let mut buf = [0u8; MAX_DATAGRAM];
        let len = encode(message, self.session, dof, &mut buf);
        self.sock.send_to(&buf[..len], self.rig).unwrap();
    }

    pub fn send_raw(&self, bytes: &[u8]) {
        self.sock.send_to(bytes, self.rig).unwrap();
    }

    /// The next datagram, decoded (panics after 3 s).
    pub fn recv(&self) -> Message {
        self.try_recv().expect("a datagram from the rig within 3 s")
    }

    pub fn try_recv(&self) -> Option<Message> {
        let mut buf = [0u8; 2048];
        let (len, _) = self.sock.recv_from(&mut buf).ok()?;
        Some(
            decode(&buf[..len])
                .expect("the rig sends valid datagrams")
                .1,
        )
    }

    /// The next STATE, skipping anything else.
    pub fn next_state(&self) -> ckcm_rig_protocol::State {
        loop {
            if let Message::State(s) = self.recv() {
                return s;
            }
        }
    }

    /// Waits for a STATE, then drains the socket and keeps the newest (as libfranka does).
    pub fn newest_state(&self) -> ckcm_rig_protocol::State {
        let mut newest = self.next_state();
        self.sock.set_nonblocking(true).unwrap();
        let mut buf = [0u8; 2048];
        while let Ok((len, _)) = self.sock.recv_from(&mut buf) {
            if let Ok((_, Message::State(s))) = decode(&buf[..len])
                && s.sequence > newest.sequence
            {
                newest = s;
            }
        }
        self.sock.set_nonblocking(false).unwrap();
        newest
    }

    /// HELLO, and the rig's answer to it: its WELCOME or REFUSE. STATEs on the way are
    /// skipped (a rig-clocked rig of an open session sends one every period, so a second
    /// HELLO's answer may queue behind idle STATEs).
    pub fn hello(&self, mode: Mode, max_missed: u16, period_ns: u32) -> Message {
        self.send(&hello(mode, max_missed, period_ns, 7));
        self.handshake_answer()
    }

    /// The next WELCOME or REFUSE, skipping STATEs (panics after 3 s without a datagram).
    pub fn handshake_answer(&self) -> Message {
        loop {
            match self.recv() {
                Message::State(_) => continue,
                answer => return answer,
            }
        }
    }

    pub fn start(&self, q0: &Vec2) {
        self.send(&Message::Start(Start {
            stamp: 11,
            q0: arr(&[q0.x, q0.y]),
        }));
    }

    pub fn command(&self, seq: u64, stamp: u64, force: &[f64]) {
        self.send(&Message::Command(Command {
            state_sequence: seq,
            stamp,
            mode: CommandMode::Force,
            force: arr(force),
        }));
    }
}

pub fn hello(mode: Mode, max_missed: u16, period_ns: u32, stamp: u64) -> Message {
    Message::Hello(Hello {
        mode,
        max_missed_in_row: max_missed,
        period_ns,
        stamp,
        force_limit_n: arr(&[100.0, 100.0]),
    })
}
