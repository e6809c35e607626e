//! A seeded delaying TCP proxy for the gRPC tests: a client connects to the proxy, the
//! proxy connects to the daemon, and every chunk of client → daemon bytes is held back by
//! a delay drawn from `mean ± jitter` (uniform, from a seeded generator) before it is
//! written on, in order (a chunk never overtakes the one before it, so its release is
//! the later of its own due time and the previous chunk's). Daemon → client bytes pass
//! straight through. Used to test streamed setpoints arriving late, where the kernel has
//! no `netem` to do it.
//!
//! Memory is bounded: at most [`MAX_CHUNKS_IN_FLIGHT`] chunks of at most [`CHUNK_BYTES`]
//! each wait per connection (the reader stops reading when they are all waiting, which
//! the client sees as TCP back-pressure).

use std::io;
use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream};
use tokio::task::JoinHandle;
use tokio::time::Instant;

/// Largest chunk read at once, bytes.
pub const CHUNK_BYTES: usize = 16 * 1024;
/// Chunks waiting for their release, per connection.
pub const MAX_CHUNKS_IN_FLIGHT: usize = 1024;

/// The delay of each client → daemon chunk: uniform in `mean ± jitter`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChunkDelay {
    /// Mean delay.
    pub mean: Duration,
    /// Half-width of the uniform spread (must not exceed `mean`).
    pub jitter: Duration,
}

/// What the proxy did, summed over its connections.
#[derive(Debug, Default)]
pub struct ProxyCounters {
    /// Client → daemon chunks delayed.
    pub chunks: AtomicU64,
    /// Client → daemon bytes delayed.
    pub bytes: AtomicU64,
    /// Sum of the delays drawn, ns (the order rule may add to them).
    pub drawn_delay_ns: AtomicU64,
    /// Connections accepted.
    pub connections: AtomicU64,
}

impl ProxyCounters {
    /// The mean delay drawn per chunk, s (NaN before the first chunk).
    pub fn mean_delay_s(&self) -> f64 {
        let n = self.chunks.load(Ordering::Relaxed);
        self.drawn_delay_ns.load(Ordering::Relaxed) as f64 / n as f64 * 1e-9
    }
}

/// SplitMix64: a small, seeded, reproducible generator (the delays of a seed are the
/// same on every run).
#[derive(Clone, Debug)]
struct SplitMix64(u64);

impl SplitMix64 {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}

impl ChunkDelay {
    fn draw(&self, rng: &mut SplitMix64) -> Duration {
        let mean = self.mean.as_secs_f64();
        let jitter = self.jitter.as_secs_f64();
        Duration::from_secs_f64((mean + jitter * (2.0 * rng.unit() - 1.0)).max(0.0))
    }
}

/// A running proxy; stops accepting (and drops its connections) when dropped.
pub struct DelayProxy {
    local_addr: SocketAddr,
    counters: Arc<ProxyCounters>,
    accept: JoinHandle<()>,
}

impl DelayProxy {
    /// Listens on 127.0.0.1 (an ephemeral port) and forwards to `upstream`; connection
    /// `i` draws its delays from `seed + i`.
    pub async fn start(upstream: SocketAddr, delay: ChunkDelay, seed: u64) -> io::Result<Self> {
        assert!(delay.jitter <= delay.mean, "jitter above the mean delay");
        let listener = TcpListener::bind("127.0.0.1:0").await?;
        let local_addr = listener.local_addr()?;
        let counters = Arc::new(ProxyCounters::default());
        let shared = Arc::clone(&counters);
        let accept = tokio::spawn(async move {
            let mut connection = 0u64;
            while let Ok((client, _)) = listener.accept().await {
                let Ok(server) = TcpStream::connect(upstream).await else {
                    continue;
                };
                shared.connections.fetch_add(1, Ordering::Relaxed);
                let rng = SplitMix64(seed.wrapping_add(connection));
                connection += 1;
                tokio::spawn(relay(client, server, delay, rng, Arc::clone(&shared)));
            }
        });
        Ok(DelayProxy {
            local_addr,
            counters,
            accept,
        })
    }

    /// Where clients connect.
    pub fn addr(&self) -> SocketAddr {
        self.local_addr
    }

    /// `http://` URL of the proxy, for a tonic endpoint.
    pub fn url(&self) -> String {
        format!("http://{}", self.local_addr)
    }

    /// What it did so far.
    pub fn counters(&self) -> &ProxyCounters {
        &self.counters
    }
}

impl Drop for DelayProxy {
    fn drop(&mut self) {
        self.accept.abort();
    }
}

/// One connection: client → server through the delay, server → client straight.
async fn relay(
    client: TcpStream,
    server: TcpStream,
    delay: ChunkDelay,
    mut rng: SplitMix64,
    counters: Arc<ProxyCounters>,
) {
    let _ = client.set_nodelay(true);
    let _ = server.set_nodelay(true);
    let (mut client_read, mut client_write) = client.into_split();
    let (mut server_read, mut server_write) = server.into_split();
    let (tx, mut rx) = tokio::sync::mpsc::channel::<(Instant, Vec<u8>)>(MAX_CHUNKS_IN_FLIGHT);
    let reader = async move {
        let mut last_release = Instant::now();
        loop {
            let mut chunk = vec![0u8; CHUNK_BYTES];
            let n = match client_read.read(&mut chunk).await {
                Ok(0) | Err(_) => break,
                Ok(n) => n,
            };
            chunk.truncate(n);
            let drawn = delay.draw(&mut rng);
            counters.chunks.fetch_add(1, Ordering::Relaxed);
            counters.bytes.fetch_add(n as u64, Ordering::Relaxed);
            counters
                .drawn_delay_ns
                .fetch_add(drawn.as_nanos() as u64, Ordering::Relaxed);
            // Order is kept: a chunk is released no earlier than the one before it.
            let release = (Instant::now() + drawn).max(last_release);
            last_release = release;
            if tx.send((release, chunk)).await.is_err() {
                break;
            }
        }
    };
    let writer = async move {
        while let Some((release, chunk)) = rx.recv().await {
            tokio::time::sleep_until(release).await;
            if server_write.write_all(&chunk).await.is_err() {
                return;
            }
        }
        let _ = server_write.shutdown().await;
    };
    let back = async move {
        let _ = tokio::io::copy(&mut server_read, &mut client_write).await;
        let _ = client_write.shutdown().await;
    };
    tokio::join!(reader, writer, back);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn delays_are_seeded_and_within_their_spread() {
        let delay = ChunkDelay {
            mean: Duration::from_millis(5),
            jitter: Duration::from_millis(3),
        };
        let draws = |seed| {
            let mut rng = SplitMix64(seed);
            (0..10_000)
                .map(|_| delay.draw(&mut rng))
                .collect::<Vec<_>>()
        };
        let a = draws(7);
        assert_eq!(a, draws(7), "the same seed draws the same delays");
        assert_ne!(a, draws(8));
        let lo = Duration::from_millis(2);
        let hi = Duration::from_millis(8);
        assert!(a.iter().all(|d| *d >= lo && *d <= hi));
        let mean = a.iter().map(Duration::as_secs_f64).sum::<f64>() / a.len() as f64;
        assert!((mean - 0.005).abs() < 1e-4, "mean {mean}");
    }

    #[tokio::test]
    async fn bytes_arrive_late_and_in_order() {
        let upstream = TcpListener::bind("127.0.0.1:0").await.unwrap();
        let upstream_addr = upstream.local_addr().unwrap();
        let delay = ChunkDelay {
            mean: Duration::from_millis(20),
            jitter: Duration::from_millis(10),
        };
        let proxy = DelayProxy::start(upstream_addr, delay, 1).await.unwrap();
        let mut client = TcpStream::connect(proxy.addr()).await.unwrap();
        let (mut server, _) = upstream.accept().await.unwrap();
        let sent = Instant::now();
        for i in 0..50u8 {
            client.write_all(&[i]).await.unwrap();
        }
        let mut got = vec![0u8; 50];
        let mut first = None;
        let mut filled = 0;
        while filled < 50 {
            let n = server.read(&mut got[filled..]).await.unwrap();
            first.get_or_insert_with(Instant::now);
            filled += n;
        }
        assert_eq!(got, (0..50).collect::<Vec<u8>>(), "order kept");
        // The first chunk waited its drawn delay (at least mean − jitter).
        assert!(first.unwrap() - sent >= Duration::from_millis(10));
        // The way back is not delayed, and works.
        server.write_all(b"ok").await.unwrap();
        let mut back = [0u8; 2];
        client.read_exact(&mut back).await.unwrap();
        assert_eq!(&back, b"ok");
        assert!(proxy.counters().chunks.load(Ordering::Relaxed) >= 1);
    }
}
