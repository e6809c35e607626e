//! Figures of the Foxglove live view, side by side in one run of the release `ckcmd`:
//!
//! - REALTIME 1 kHz loop period error without and with a Foxglove client attached
//!   (subscribed to the samples, scene and events, reading and decoding everything),
//!   alternated, with a spin loop's gaps as the machine's baseline;
//! - end-to-end latency at the default 250 Hz, tick → decoded at the client: the client
//!   stamps each sample with the wall clock once decoded, and the tick's own time is its
//!   deadline, `started_unix_s + tick · period_s` (GetRun's `started_unix_s` is tick 0's
//!   deadline; the loop computes a tick right after it), the same clock on one host;
//! - the daemon's RSS (VmRSS) at the end of a REALTIME run with no client, with 8
//!   clients reading, and with 8 clients that subscribed and stopped reading (each held
//!   to the SDK's per-client queue, `[foxglove] client_queue_messages`).
//!
//! The clients are tokio-tungstenite ones written here (the protocol test's client is
//! the Python one, tests/foxglove).
//!
//! `cargo bench -p ckcm-server --bench foxglove` (add `-- --quick` for 5 s runs).

use std::collections::HashMap;
use std::net::SocketAddr;
use std::time::{SystemTime, UNIX_EPOCH};

use ckcm_proto::v1 as pb;
use ckcm_testkit::figures::{machine_jitter, print_timing, quantile, rss_mib, us};
use ckcm_testkit::{Ckcmd, Setup, grpc};
use futures_util::{SinkExt, StreamExt};
use prost::Message as _;
use serde_json::{Value, json};
use tokio::net::TcpStream;
use tokio_tungstenite::tungstenite::Message;
use tokio_tungstenite::tungstenite::client::IntoClientRequest;
use tokio_tungstenite::{MaybeTlsStream, WebSocketStream};
use tonic::transport::Channel;

type Socket = WebSocketStream<MaybeTlsStream<TcpStream>>;

/// Runs without and with a client, alternated.
const ROUNDS: usize = 3;

fn unix_now() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .expect("after 1970")
        .as_secs_f64()
}

/// A Foxglove client subscribed to the view rig's samples, scene and events.
struct Viewer {
    socket: Socket,
    /// Ask for an immediate ACK after every read (TCP_QUICKACK), as a diagnosis of the
    /// SDK's sockets, which keep Nagle's algorithm on.
    quickack: bool,
    /// Subscription id → topic.
    topics: HashMap<u32, String>,
}

impl Viewer {
    async fn connect(addr: SocketAddr, quickack: bool) -> Viewer {
        let mut request = format!("ws://{addr}").into_client_request().unwrap();
        request
            .headers_mut()
            .insert("sec-websocket-protocol", "foxglove.sdk.v1".parse().unwrap());
        let (mut socket, _) = tokio_tungstenite::connect_async_with_config(request, None, true)
            .await
            .expect("connect to the live view");
        let wanted = ["/samples", "/scene", "/events"];
        let mut channels: HashMap<String, u64> = HashMap::new();
        while channels.len() < wanted.len() {
            let Some(Ok(Message::Text(text))) = socket.next().await else {
                panic!("the live view closed before advertising");
            };
            let message: Value = serde_json::from_str(&text).unwrap();
            if message["op"] == "advertise" {
                for c in message["channels"].as_array().unwrap() {
                    let topic = c["topic"].as_str().unwrap();
                    if wanted.contains(&topic) {
                        channels.insert(topic.to_owned(), c["id"].as_u64().unwrap());
                    }
                }
            }
        }
        let mut topics = HashMap::new();
        let subscriptions: Vec<Value> = wanted
            .iter()
            .enumerate()
            .map(|(i, topic)| {
                topics.insert(i as u32 + 1, (*topic).to_owned());
                json!({"id": i + 1, "channelId": channels[*topic]})
            })
            .collect();
        let subscribe = json!({"op": "subscribe", "subscriptions": subscriptions});
        socket
            .send(Message::Text(subscribe.to_string().into()))
            .await
            .unwrap();
        Viewer {
            socket,
            quickack,
            topics,
        }
    }

    /// Closes the connection (a close frame, as a viewer leaving does).
    async fn close(mut self) {
        let _ = self.socket.close(None).await;
    }

    /// Reads until the `delivery` event of run `run_id`: each sample's tick and the wall
    /// clock once it was decoded; and the messages read in all.
    async fn read_run(&mut self, run_id: &str) -> (Vec<(u64, f64)>, u64) {
        let mut samples = Vec::new();
        let mut messages = 0;
        while let Some(frame) = self.socket.next().await {
            if self.quickack
                && let MaybeTlsStream::Plain(tcp) = self.socket.get_ref()
            {
                tcp.set_quickack(true).expect("TCP_QUICKACK");
            }
            let Ok(Message::Binary(frame)) = frame else {
                continue;
            };
            messages += 1;
            let sub = u32::from_le_bytes(frame[1..5].try_into().unwrap());
            let payload = &frame[13..];
            match self.topics[&sub].as_str() {
                "/samples" => {
                    let sample = pb::Sample::decode(payload).expect("a Sample");
                    samples.push((sample.tick, unix_now()));
                }
                "/events" => {
                    let event: Value = serde_json::from_slice(payload).unwrap();
                    if event["kind"] == "delivery" && event["run_id"] == run_id {
                        return (samples, messages);
                    }
                }
                _ => {}
            }
        }
        panic!("the live view closed during run {run_id}");
    }
}

async fn realtime(ch: &Channel, duration_s: f64) -> pb::Run {
    let controller = grpc::create_preset(ch, "sim0", pb::Law::SynTdeNftsmc).await;
    // No heartbeats: the longest deadman window.
    let request = grpc::paper_run(&controller.id, duration_s, pb::Clock::Realtime, 60.0);
    grpc::start_run(ch, request).await.unwrap()
}

/// A REALTIME run with no client, ended.
async fn unwatched(ch: &Channel, duration_s: f64) -> pb::Run {
    let run = realtime(ch, duration_s).await;
    grpc::wait_run(ch, &run.id).await
}

/// A REALTIME run watched by one client: the run, and each sample's latency, s.
async fn watched(
    ch: &Channel,
    addr: SocketAddr,
    duration_s: f64,
    quickack: bool,
) -> (pb::Run, Vec<f64>) {
    let mut viewer = Viewer::connect(addr, quickack).await;
    let run = realtime(ch, duration_s).await;
    let (samples, _) = viewer.read_run(&run.id).await;
    viewer.close().await;
    let run = grpc::wait_run(ch, &run.id).await;
    let owed = run.ticks_done.div_ceil(4);
    if samples.len() as u64 != owed {
        println!("  (received {} of the {owed} samples owed)", samples.len());
    }
    let latencies = samples
        .iter()
        .map(|&(tick, at)| at - (run.started_unix_s + tick as f64 * run.period_s))
        .collect();
    (run, latencies)
}

/// RSS at the end of a REALTIME run watched by `readers` reading clients and `stalled`
/// ones that subscribed and never read.
async fn rss_with(
    daemon: &Ckcmd,
    ch: &Channel,
    readers: usize,
    stalled: usize,
    duration_s: f64,
) -> f64 {
    let addr = daemon.foxglove_addr().unwrap();
    let mut held = Vec::new();
    for _ in 0..stalled {
        held.push(Viewer::connect(addr, false).await);
    }
    let mut reading = Vec::new();
    for _ in 0..readers {
        reading.push(Viewer::connect(addr, false).await);
    }
    let run = realtime(ch, duration_s).await;
    let tasks: Vec<_> = reading
        .into_iter()
        .map(|mut v| {
            let id = run.id.clone();
            tokio::spawn(async move {
                let read = v.read_run(&id).await.1;
                v.close().await;
                read
            })
        })
        .collect();
    let ended = grpc::wait_run(ch, &run.id).await;
    let rss = rss_mib(daemon.pid());
    let mut read = Vec::new();
    for t in tasks {
        read.push(t.await.unwrap());
    }
    println!(
        "  {readers} reading, {stalled} stalled: RSS {rss:.1} MiB at the end of a {duration_s} s run ({:?}; messages read per reading client {read:?})",
        ended.end_reason()
    );
    for v in held {
        v.close().await;
    }
    rss
}

fn latency_line(label: &str, mut latencies: Vec<f64>) {
    latencies.sort_by(f64::total_cmp);
    let over = |s: f64| latencies.iter().filter(|&&l| l > s).count();
    println!(
        "{label}: tick → decoded at the client p50 {} p99 {} p99.9 {} max {} ({} samples; over 1 ms {}, over 5 ms {}, over 30 ms {})",
        us(quantile(&latencies, 0.5)),
        us(quantile(&latencies, 0.99)),
        us(quantile(&latencies, 0.999)),
        us(latencies.last().copied().unwrap_or(f64::NAN)),
        latencies.len(),
        over(1e-3),
        over(5e-3),
        over(30e-3),
    );
}

#[tokio::main(flavor = "multi_thread", worker_threads = 2)]
async fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let duration_s = if quick { 5.0 } else { 10.0 };

    let (gaps, total, max) = machine_jitter(duration_s);
    println!(
        "machine: a spin loop alone saw {gaps} gaps > 50 µs in {duration_s} s, {:.1} ms in all, the longest {}",
        total * 1e3,
        us(max)
    );

    let daemon = Setup::new("bench-foxglove")
        .toml("[server]\ncpu_wakeup_latency_us = 0\n")
        .start_binary(env!("CARGO_BIN_EXE_ckcmd"))
        .await;
    let ch = daemon.channel().await;
    let addr = daemon.foxglove_addr().expect("[foxglove] is on by default");

    println!(
        "REALTIME 1 kHz Syn-TDE-NFTSMC, {duration_s} s each, alternated (the live view at 250 Hz):"
    );
    let mut p99 = (Vec::new(), Vec::new());
    let mut latencies = Vec::new();
    for round in 0..ROUNDS {
        let alone = unwatched(&ch, duration_s).await;
        print_timing(
            &format!("  round {round}, no client     "),
            alone.timing.as_ref().unwrap(),
        );
        let (run, lat) = watched(&ch, addr, duration_s, false).await;
        print_timing(
            &format!("  round {round}, 1 Foxglove client"),
            run.timing.as_ref().unwrap(),
        );
        latency_line(&format!("  round {round}, latency"), lat.clone());
        p99.0.push(alone.timing.unwrap().period_error_p99_s);
        p99.1.push(run.timing.unwrap().period_error_p99_s);
        latencies.extend(lat);
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let (without, with) = (mean(&p99.0), mean(&p99.1));
    println!(
        "period error p99, mean of {ROUNDS}: no client {} vs 1 client {} (ratio {:.2})",
        us(without),
        us(with),
        with / without
    );
    latency_line("latency, every round", latencies);
    // The SDK leaves Nagle's algorithm on (no TCP_NODELAY on its sockets): a small frame
    // waits for the ACK of the one before, which a client may delay by up to 40 ms. The
    // same run with a client that acknowledges at once shows how much of the tail is that.
    let (run, lat) = watched(&ch, addr, duration_s, true).await;
    print_timing(
        "  1 client acknowledging at once (TCP_QUICKACK)",
        run.timing.as_ref().unwrap(),
    );
    latency_line("latency, client with TCP_QUICKACK", lat);

    println!("RSS of ckcmd (VmRSS), REALTIME runs of {duration_s} s:");
    let none = rss_with(&daemon, &ch, 0, 0, duration_s).await;
    let eight = rss_with(&daemon, &ch, 8, 0, duration_s).await;
    let stalled = rss_with(&daemon, &ch, 0, 8, duration_s).await;
    println!(
        "RSS: no client {none:.1} MiB, 8 reading {eight:.1} MiB (+{:.1}), 8 stalled {stalled:.1} MiB (+{:.1})",
        eight - none,
        stalled - none
    );
}
