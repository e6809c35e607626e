//! The lockstep round trip over loopback: COMMAND k out, STATE k + 1 back, with the rig's
//! plant step in between; p50/p99/max over 20,000 ticks (a client in the bench). Twice:
//! as the machine comes, then holding a PM QoS request of 0 µs on /dev/cpu_dma_latency
//! (what ckcmd's `server.cpu_wakeup_latency_us` does), where it can be opened: both ends
//! sleep in poll(2) between datagrams, and on an idle VM each wakeup is the cost.

use std::net::UdpSocket;
use std::time::{Duration, Instant};

use ckcm_plant_sim::Vec2;
use ckcm_plant_sim::kinematics::{Kinematics, LegLimits};
use ckcm_plant_sim::rig::{RigOptions, RigServer};
use ckcm_rig_protocol::{
    Command, CommandMode, Hello, MAX_DATAGRAM, MAX_DOF, Message, Mode, Start, decode, encode,
};

fn arr(v: [f64; 2]) -> [f64; MAX_DOF] {
    let mut a = [0.0; MAX_DOF];
    a[..2].copy_from_slice(&v);
    a
}

fn main() {
    round_trips("as the machine comes");
    match std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/cpu_dma_latency")
    {
        Ok(mut qos) => {
            use std::io::Write as _;
            qos.write_all(&0i32.to_ne_bytes())
                .expect("write the PM QoS request");
            round_trips("holding cpu_dma_latency = 0 µs");
            drop(qos);
        }
        Err(e) => println!("SKIP the PM QoS run: /dev/cpu_dma_latency: {e}"),
    }
}

fn round_trips(label: &str) {
    let server = RigServer::bind("127.0.0.1:0".parse().unwrap(), RigOptions::default()).unwrap();
    let rig = server.local_addr();
    let handle = server.spawn();
    let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
    sock.set_read_timeout(Some(Duration::from_secs(2))).unwrap();
    let mut buf = [0u8; MAX_DATAGRAM];
    let mut send = |m: &Message| {
        let len = encode(m, 1, 2, &mut buf);
        sock.send_to(&buf[..len], rig).unwrap();
    };
    send(&Message::Hello(Hello {
        mode: Mode::Lockstep,
        max_missed_in_row: 20,
        period_ns: 1_000_000,
        stamp: 0,
        force_limit_n: arr([100.0, 100.0]),
    }));
    let mut rbuf = [0u8; 2048];
    let mut recv_state = || loop {
        let (len, _) = sock.recv_from(&mut rbuf).expect("a reply");
        if let Ok((_, Message::State(s))) = decode(&rbuf[..len]) {
            return s;
        }
    };
    recv_state();
    let q0 = Kinematics::new(0.74, LegLimits::default()).inverse(&Vec2::new(0.3683, -0.4183));
    send(&Message::Start(Start {
        stamp: 1,
        q0: arr([q0.x, q0.y]),
    }));
    let mut state = recv_state();
    let ticks = 20_000;
    let mut rtts = Vec::with_capacity(ticks);
    for k in 0..ticks as u64 {
        let t = Instant::now();
        // Zero force: the plant falls until friction caps its speed; a latch restarts it.
        send(&Message::Command(Command {
            state_sequence: state.sequence,
            stamp: k,
            mode: CommandMode::Zero,
            force: arr([0.0, 0.0]),
        }));
        state = recv_state();
        rtts.push(t.elapsed());
        if state.latch_reason as u8 != 0 {
            // The unpowered plant fell out of its workspace: start again.
            send(&Message::Reset(k));
            recv_state();
            send(&Message::Start(Start {
                stamp: k,
                q0: arr([q0.x, q0.y]),
            }));
            state = recv_state();
        }
    }
    rtts.sort();
    let at = |p: f64| rtts[((rtts.len() - 1) as f64 * p) as usize];
    println!(
        "lockstep round trip over loopback, {label}, {ticks} ticks: p50 {:?} p99 {:?} max {:?}",
        at(0.5),
        at(0.99),
        rtts[rtts.len() - 1]
    );
    println!("rig counters: {:?}", handle.stop());
}
