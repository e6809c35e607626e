//! The lab of the network-link tests: ckcmd (the real binary) in namespace D, ckcm-plant
//! in namespace R, each joined to the root namespace by a veth pair, and in the root
//! namespace the test's userspace impairment relay between them (this kernel has no
//! `netem`); where `tc netem` works, one veth pair joins D and R directly, impaired by
//! netem on both ends instead. Nothing is sent outside these links.

use std::net::SocketAddr;
use std::process::{Child, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};

use ckcm_testkit::netns::{Link, NetNs, ckcm_plant_next_to};
use ckcm_testkit::relay::{Impairment, Relay};
use ckcm_testkit::{Ckcmd, Connector, Setup};
use tonic::transport::Channel;

/// The rig's port inside R.
const RIG_PORT: u16 = 7700;
/// How long a process may take to print an expected line (a bound on failure).
const LINE_TIMEOUT: Duration = Duration::from_secs(30);

/// The link's impairment, each direction.
#[derive(Clone, Copy, Debug, Default)]
pub struct LinkImpairment {
    /// One-way delay, µs.
    pub delay_us: u32,
    /// ± jitter, µs.
    pub jitter_us: u32,
    /// Loss, 0-1.
    pub loss: f64,
}

/// ckcm-plant as a child in R, its JSON event lines read as they come.
pub struct Plant {
    child: Child,
    lines: Receiver<String>,
    /// Every line so far.
    pub log: Vec<String>,
}

impl Plant {
    /// Reads lines until a JSON event named `event`; returns it.
    pub fn expect_event(&mut self, event: &str) -> serde_json::Value {
        let matches = |line: &str| {
            serde_json::from_str::<serde_json::Value>(line)
                .ok()
                .filter(|v| v["event"] == event)
        };
        if let Some(v) = self.log.iter().find_map(|l| matches(l)) {
            return v;
        }
        let deadline = Instant::now() + LINE_TIMEOUT;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.lines.recv_timeout(left) {
                Ok(line) => {
                    self.log.push(line.clone());
                    if let Some(v) = matches(&line) {
                        return v;
                    }
                }
                Err(RecvTimeoutError::Timeout) => {
                    panic!(
                        "ckcm-plant printed no {event:?} event; so far: {:#?}",
                        self.log
                    )
                }
                Err(RecvTimeoutError::Disconnected) => {
                    panic!(
                        "ckcm-plant ended without a {event:?} event; so far: {:#?}",
                        self.log
                    )
                }
            }
        }
    }

    /// SIGTERM; its final counters (the `exit` event).
    pub fn terminate(&mut self) -> serde_json::Value {
        let _ = std::process::Command::new("kill")
            .args(["-TERM", &self.child.id().to_string()])
            .status();
        let exit = self.expect_event("exit");
        let _ = self.child.wait();
        exit["counters"].clone()
    }
}

impl Drop for Plant {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The two namespaces, their links, the relay, ckcm-plant and ckcmd.
pub struct Lab {
    /// ckcmd in D.
    pub ckcmd: Ckcmd,
    /// A channel to it, from the root namespace.
    pub channel: Channel,
    /// ckcm-plant in R.
    pub plant: Plant,
    /// The relay (None where netem impairs the link).
    pub relay: Option<Relay>,
    /// Whether the link is impaired by the kernel's netem.
    pub netem: bool,
    _links: Vec<Link>,
    _namespaces: (NetNs, NetNs),
    /// Last: released after everything above is gone.
    _one_lab_at_a_time: tokio::sync::MutexGuard<'static, ()>,
}

/// One lab at a time: a 1 kHz lab (rig, relay and run thread each spinning the last
/// 200 µs of their waits) takes most of a core, and three at once on a 2-core machine
/// starve each other into real link losses.
async fn one_lab_at_a_time() -> tokio::sync::MutexGuard<'static, ()> {
    static LAB: tokio::sync::Mutex<()> = tokio::sync::Mutex::const_new(());
    LAB.lock().await
}

impl Lab {
    /// Builds the lab; `None` (after printing `SKIP: …`) where namespaces cannot be made.
    pub async fn start(
        name: &str,
        impairment: LinkImpairment,
        plant_args: &[&str],
        max_missed: u16,
    ) -> Option<Lab> {
        let exclusive = one_lab_at_a_time().await;
        let d = match NetNs::new("d") {
            Ok(ns) => ns,
            Err(e) => {
                println!("SKIP: {e}");
                return None;
            }
        };
        let r = NetNs::new("r").expect("a second namespace, since the first one was made");
        let netem = d.has_netem();
        let mut links = Vec::new();
        let (rig_ip, daemon_ip, relay_at) = if netem {
            let link = Link::new(Some(&d), Some(&r)).expect("veth D ⟷ R");
            for a in [true, false] {
                link.netem(
                    a,
                    impairment.delay_us,
                    impairment.jitter_us,
                    impairment.loss * 100.0,
                )
                .expect("netem on the veth");
            }
            let ips = (link.b_ip, link.a_ip, None);
            links.push(link);
            ips
        } else {
            let to_d = Link::new(None, Some(&d)).expect("veth root ⟷ D");
            let to_r = Link::new(None, Some(&r)).expect("veth root ⟷ R");
            let ips = (to_r.b_ip, to_d.b_ip, Some(to_d.a_ip));
            links.push(to_d);
            links.push(to_r);
            ips
        };

        let ckcmd_bin = env!("CARGO_BIN_EXE_ckcmd");
        let plant_bin = ckcm_plant_next_to(ckcmd_bin);
        let listen = format!("{rig_ip}:{RIG_PORT}");
        // The rig and the relay SCHED_FIFO below ckcmd's run thread (80), as on a lab PC:
        // a relay thread not scheduled for 20 ms (measured: round trips of 12 ms on 2
        // cores) loses N commands in a row and latches the rig.
        // The rig's cap on N (its default 20) must admit the daemon's N.
        let cap = max_missed.to_string();
        let mut args = vec![
            "--listen",
            listen.as_str(),
            "--realtime-priority",
            "70",
            "--max-missed-in-row",
            cap.as_str(),
        ];
        args.extend_from_slice(plant_args);
        let mut child = r
            .exec(&plant_bin, &args)
            .env("RUST_LOG", "warn")
            .stdout(Stdio::piped())
            .stdin(Stdio::null())
            .spawn()
            .expect("ckcm-plant starts in R");
        let stdout = child.stdout.take().expect("piped");
        let lines = ckcm_testkit::child_lines::lines_of(stdout);
        let mut plant = Plant {
            child,
            lines,
            log: Vec::new(),
        };
        let ready = plant_line(&mut plant, "ckcm-plant listening on ");
        assert!(ready.contains(&listen), "{ready}");

        let rig_addr: SocketAddr = listen.parse().unwrap();
        let (relay, rig_for_daemon) = match relay_at {
            Some(ip) => {
                let imp = Impairment {
                    loss: impairment.loss,
                    delay: Duration::from_micros(impairment.delay_us.into()),
                    jitter: Duration::from_micros(impairment.jitter_us.into()),
                    ..Impairment::default()
                };
                let relay = Relay::start_at_priority(
                    SocketAddr::new(ip.into(), 0),
                    rig_addr,
                    imp,
                    imp,
                    0x1ab,
                    70,
                )
                .expect("the relay starts");
                let at = relay.local_addr();
                (Some(relay), at)
            }
            None => (None, rig_addr),
        };

        // cpu_wakeup_latency_us = 0: idle vCPUs of this VM took ~100 µs to wake for each
        // datagram (4 wakeups a round trip through the relay); held, the round trip p50
        // went from 0.74 ms to 0.56 ms (0.50 ms with the rig and the relay SCHED_FIFO), of
        // which 0.4 ms is the injected delay.
        let setup = Setup::new(name).toml(&format!(
            "[server]\ncpu_wakeup_latency_us = 0\n[rigs.lab]\nkind = \"remote\"\n[rigs.lab.remote]\naddress = \"{rig_for_daemon}\"\nmode = \"rig_clocked\"\nmax_missed_in_row = {max_missed}\n"
        ));
        let mut command = setup.command(ckcmd_bin);
        command.args([
            "--listen",
            &format!("{daemon_ip}:0"),
            "--allow-unauthenticated-remote",
        ]);
        let command = d.wrap(&command);
        let ckcmd = tokio::task::spawn_blocking(move || Ckcmd::spawn(command, setup))
            .await
            .expect("the launcher does not panic");
        Connector::default().wait_serving(ckcmd.addr()).await;
        let channel = ckcmd.channel().await;
        Some(Lab {
            ckcmd,
            channel,
            plant,
            relay,
            netem,
            _links: links,
            _namespaces: (d, r),
            _one_lab_at_a_time: exclusive,
        })
    }
}

fn plant_line(plant: &mut Plant, prefix: &str) -> String {
    match plant.lines.recv_timeout(LINE_TIMEOUT) {
        Ok(line) if line.starts_with(prefix) => line,
        other => panic!("ckcm-plant's first line is not {prefix:?}: {other:?}"),
    }
}
