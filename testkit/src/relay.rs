//! A userspace UDP impairment relay for rig links, where the kernel has no `netem`: a
//! client (the daemon) sends to the relay, the relay forwards to the upstream (the rig)
//! and back, each direction through a seeded [`DelayLine`] of ckcm-plant-sim (the code
//! ckcm-plant's own fault injection uses): loss, delay with jitter, duplication,
//! reordering, with bounded queues. The client is the first address that sends to it.

use std::io;
use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, OnceLock};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use ckcm_plant_sim::rig::{DelayLine, SLOT_BYTES, Waiter};
pub use ckcm_plant_sim::rig::{ImpairCounters, Impairment};

/// What each direction of the relay did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RelayCounters {
    /// Client → upstream.
    pub toward_upstream: ImpairCounters,
    /// Upstream → client.
    pub toward_client: ImpairCounters,
}

#[derive(Default)]
struct Shared {
    stop: AtomicBool,
    client: OnceLock<SocketAddr>,
    toward_upstream: Mutex<ImpairCounters>,
    toward_client: Mutex<ImpairCounters>,
}

/// A running relay; stops when dropped.
pub struct Relay {
    local_addr: SocketAddr,
    shared: Arc<Shared>,
    threads: Vec<JoinHandle<()>>,
}

/// Longest wait without a release due, so a stop is seen promptly.
const MAX_WAIT: Duration = Duration::from_millis(10);

impl Relay {
    /// Listens on `listen` and relays to `upstream`, impairing each direction with its
    /// own draws from `seed`.
    pub fn start(
        listen: SocketAddr,
        upstream: SocketAddr,
        toward_upstream: Impairment,
        toward_client: Impairment,
        seed: u64,
    ) -> io::Result<Relay> {
        Self::start_at_priority(listen, upstream, toward_upstream, toward_client, seed, 0)
    }

    /// As [`Relay::start`], each direction's thread at SCHED_FIFO `priority` (0: normal
    /// scheduling; a refusal is logged and the relay runs on): a relay that is not
    /// scheduled for a few ms delays the link by as much, which a 1 kHz test must not
    /// blame on the daemon or the rig.
    pub fn start_at_priority(
        listen: SocketAddr,
        upstream: SocketAddr,
        toward_upstream: Impairment,
        toward_client: Impairment,
        seed: u64,
        priority: u8,
    ) -> io::Result<Relay> {
        for (name, imp) in [
            ("toward_upstream", toward_upstream),
            ("toward_client", toward_client),
        ] {
            if let Some((field, rule)) = imp.validate().into_iter().next() {
                return Err(io::Error::new(
                    io::ErrorKind::InvalidInput,
                    format!("{name}.{field}: {rule}"),
                ));
            }
        }
        let front = UdpSocket::bind(listen)?;
        let back_addr: SocketAddr = if upstream.is_ipv4() {
            "0.0.0.0:0".parse().expect("an address")
        } else {
            "[::]:0".parse().expect("an address")
        };
        let back = UdpSocket::bind(back_addr)?;
        let local_addr = front.local_addr()?;
        let shared = Arc::new(Shared::default());
        let up = Direction {
            from: front.try_clone()?,
            to: back.try_clone()?,
            line: DelayLine::new(toward_upstream, seed ^ 0x5555_5555_5555_5555),
            target: Target::Fixed(upstream),
        };
        let down = Direction {
            from: back,
            to: front,
            line: DelayLine::new(toward_client, seed ^ 0xAAAA_AAAA_AAAA_AAAA),
            target: Target::Client(upstream),
        };
        let mut threads = Vec::new();
        for (name, direction) in [("ckcm-relay-up", up), ("ckcm-relay-down", down)] {
            let shared = shared.clone();
            threads.push(
                std::thread::Builder::new()
                    .name(name.into())
                    .spawn(move || {
                        if priority > 0
                            && let Err(e) = ckcm_plant_sim::rig::elevate_current_thread(priority)
                        {
                            eprintln!("relay thread at normal priority (SCHED_FIFO {priority} refused: {e})");
                        }
                        direction.run(&shared)
                    })?,
            );
        }
        Ok(Relay {
            local_addr,
            shared,
            threads,
        })
    }

    /// Where clients send.
    pub fn local_addr(&self) -> SocketAddr {
        self.local_addr
    }

    /// What each direction did so far.
    pub fn counters(&self) -> RelayCounters {
        let read = |m: &Mutex<ImpairCounters>| *m.lock().unwrap_or_else(|p| p.into_inner());
        RelayCounters {
            toward_upstream: read(&self.shared.toward_upstream),
            toward_client: read(&self.shared.toward_client),
        }
    }

    /// Stops both directions; the final counters.
    pub fn stop(mut self) -> RelayCounters {
        self.halt();
        self.counters()
    }

    fn halt(&mut self) {
        self.shared.stop.store(true, Ordering::SeqCst);
        for thread in self.threads.drain(..) {
            let _ = thread.join();
        }
    }
}

impl Drop for Relay {
    fn drop(&mut self) {
        self.halt();
    }
}

/// Where a direction forwards: to the upstream, or (from the upstream only) to the client.
enum Target {
    Fixed(SocketAddr),
    Client(SocketAddr),
}

struct Direction {
    from: UdpSocket,
    to: UdpSocket,
    line: DelayLine,
    target: Target,
}

impl Direction {
    fn run(mut self, shared: &Shared) {
        let mut waiter = Waiter::new();
        let mut buf = [0u8; SLOT_BYTES];
        let counters = match self.target {
            Target::Fixed(_) => &shared.toward_upstream,
            Target::Client(_) => &shared.toward_client,
        };
        while !shared.stop.load(Ordering::Relaxed) {
            let now = Instant::now();
            while let Some((len, to)) = self.line.pop_due(now, &mut buf) {
                let _ = self.to.send_to(&buf[..len], to);
            }
            if let Ok(mut c) = counters.try_lock() {
                *c = self.line.counters();
            }
            let next = self.line.next_release();
            let wake = next.map_or(now + MAX_WAIT, |t| t.min(now + MAX_WAIT));
            let Some((len, from)) = waiter.recv(&self.from, wake, next.is_some(), &mut buf) else {
                continue;
            };
            let to = match self.target {
                Target::Fixed(upstream) => {
                    let client = *shared.client.get_or_init(|| from);
                    if client != from {
                        continue;
                    }
                    upstream
                }
                Target::Client(upstream) => match shared.client.get() {
                    Some(client) if from == upstream => *client,
                    _ => continue,
                },
            };
            self.line.offer(Instant::now(), &buf[..len], to);
        }
        if let Ok(mut c) = counters.lock() {
            *c = self.line.counters();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An upstream that echoes every datagram back to its sender.
    fn echo() -> (SocketAddr, Arc<AtomicBool>) {
        let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
        sock.set_read_timeout(Some(Duration::from_millis(10)))
            .unwrap();
        let addr = sock.local_addr().unwrap();
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        std::thread::spawn(move || {
            let mut buf = [0u8; 2048];
            while !flag.load(Ordering::Relaxed) {
                if let Ok((len, from)) = sock.recv_from(&mut buf) {
                    let _ = sock.send_to(&buf[..len], from);
                }
            }
        });
        (addr, stop)
    }

    fn client() -> UdpSocket {
        let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
        sock.set_read_timeout(Some(Duration::from_millis(30)))
            .unwrap();
        sock
    }

    #[test]
    fn five_percent_loss_forwards_about_95_percent_and_every_forwarded_one_arrives() {
        let (upstream, stop) = echo();
        let lossy = Impairment {
            loss: 0.05,
            ..Impairment::default()
        };
        let relay = Relay::start(
            "127.0.0.1:0".parse().unwrap(),
            upstream,
            lossy,
            Impairment::default(),
            42,
        )
        .unwrap();
        let sock = client();
        let n = 4000u64;
        let mut echoed = 0u64;
        let mut buf = [0u8; 64];
        for burst in 0..(n / 50) {
            for i in 0..50u64 {
                sock.send_to(&(burst * 50 + i).to_le_bytes(), relay.local_addr())
                    .unwrap();
            }
            while sock.recv_from(&mut buf).is_ok() {
                echoed += 1;
            }
        }
        let c = relay.stop();
        stop.store(true, Ordering::Relaxed);
        let up = c.toward_upstream;
        assert_eq!(up.offered, n);
        assert_eq!(up.forwarded + up.dropped, n);
        // Binomial: mean 3800, sd 13.8; five sd either way.
        assert!((3731..=3869).contains(&up.forwarded), "{up:?}");
        assert_eq!(c.toward_client.forwarded, up.forwarded);
        assert_eq!(echoed, up.forwarded);
        let again = Relay::start(
            "127.0.0.1:0".parse().unwrap(),
            upstream,
            lossy,
            Impairment::default(),
            42,
        )
        .unwrap();
        drop(again);
    }

    fn median_rtt(sock: &UdpSocket, to: SocketAddr, n: usize) -> Duration {
        let mut buf = [0u8; 64];
        let mut rtts: Vec<Duration> = (0..n)
            .map(|i| {
                let t = Instant::now();
                sock.send_to(&(i as u64).to_le_bytes(), to).unwrap();
                sock.recv_from(&mut buf).expect("an echo");
                t.elapsed()
            })
            .collect();
        rtts.sort();
        rtts[n / 2]
    }

    #[test]
    fn a_delay_with_jitter_holds_each_datagram_by_about_that() {
        let (upstream, stop) = echo();
        let sock = client();
        let direct = median_rtt(&sock, upstream, 300);
        let delayed = Impairment {
            delay: Duration::from_micros(200),
            jitter: Duration::from_micros(50),
            ..Impairment::default()
        };
        let relay = Relay::start(
            "127.0.0.1:0".parse().unwrap(),
            upstream,
            delayed,
            Impairment::default(),
            7,
        )
        .unwrap();
        let plain = Relay::start(
            "127.0.0.1:0".parse().unwrap(),
            upstream,
            Impairment::default(),
            Impairment::default(),
            7,
        )
        .unwrap();
        let through_plain = median_rtt(&sock, plain.local_addr(), 300);
        let through_delay = median_rtt(&sock, relay.local_addr(), 300);
        let added = through_delay.saturating_sub(through_plain);
        println!(
            "median rtt: direct {direct:?}, relay {through_plain:?}, relay + 0.2 ms ± 0.05 ms {through_delay:?}: added {added:?}"
        );
        let c = relay.stop();
        stop.store(true, Ordering::Relaxed);
        assert_eq!(c.toward_upstream.delayed, 300);
        assert_eq!(c.toward_upstream.forwarded, 300);
        assert_eq!(c.toward_client.delayed, 0);
        assert!(
            added >= Duration::from_micros(120) && added <= Duration::from_micros(1500),
            "{added:?}"
        );
    }
}
