//! ckcmd against a rig over the rig protocol (docs/rig-protocol.md) on loopback: the rig
//! is `ckcm_plant_sim::rig::RigServer` on its own thread, the daemon is in-process
//! (`ckcm-testkit`). Lockstep equivalence with the in-process rig, a rig-clocked
//! REALTIME run, a stalled and an e-stopped rig, the lifecycle in GetRig, the refused
//! starts, and malformed datagrams at the daemon's link socket.

use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

use ckcm_plant_sim::rig::{RigHandle, RigOptions, RigServer};
use ckcm_proto::v1 as pb;
use ckcm_testkit::{Daemon, Setup, grpc};
use tonic::transport::Channel;

mod equivalence;
mod faults;
mod lifecycle;
mod scripted;
mod terms;

/// One rig-clocked REALTIME run at a time in this binary: each pair of a 1 kHz rig and
/// its run thread spins the last 200 µs of every period, and three such pairs on a
/// 2-core machine starve one another into real PLANT_LINK_LOSTs. Held for a test's life.
async fn exclusive() -> tokio::sync::MutexGuard<'static, ()> {
    static REALTIME: tokio::sync::Mutex<()> = tokio::sync::Mutex::const_new(());
    REALTIME.lock().await
}

/// A rig served on loopback with the default (Table 1) plant, both modes, its thread
/// SCHED_FIFO where permitted (a rig counts the periods it is not scheduled in as misses;
/// the daemon's run thread is SCHED_FIFO too).
fn rig() -> RigHandle {
    rig_with(RigOptions {
        realtime_priority: 70,
        ..RigOptions::default()
    })
}

fn rig_with(options: RigOptions) -> RigHandle {
    RigServer::bind("127.0.0.1:0".parse().unwrap(), options)
        .expect("bind the rig")
        .spawn()
}

/// `[rigs.lab]`: a remote rig at `address` in `mode`, the rest of its link defaulted
/// but the given `extra` lines of `[rigs.lab.remote]`.
fn lab_toml(address: SocketAddr, mode: &str, extra: &str) -> String {
    format!(
        "[rigs.lab]\nkind = \"remote\"\n[rigs.lab.remote]\naddress = \"{address}\"\nmode = \"{mode}\"\n{extra}\n"
    )
}

async fn daemon(name: &str, toml: &str) -> (Daemon, Channel) {
    let daemon = Setup::new(name).toml(toml).start().await;
    let channel = daemon.channel().await;
    (daemon, channel)
}

/// A port on loopback no one listens on now (bound, read, released).
fn free_port() -> SocketAddr {
    UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
}

/// A paper run of a new preset of `law` on `rig`.
async fn paper(
    ch: &Channel,
    rig: &str,
    law: pb::Law,
    duration_s: f64,
    clock: pb::Clock,
) -> Result<pb::Run, tonic::Status> {
    let controller = grpc::create_preset(ch, rig, law).await;
    grpc::start_run(ch, grpc::paper_run(&controller.id, duration_s, clock, 60.0)).await
}
