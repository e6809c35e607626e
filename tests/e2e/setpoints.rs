//! Streamed setpoints through the daemon (docs/setpoints.md): a REALTIME figure-eight
//! streamed at 100 Hz through a seeded proxy that delays every client → daemon chunk by
//! 5 ms ± 3 ms tracks without starving, compared with the same path as built-in
//! waypoints; a client that stops sending (stream open) starves the run within
//! `max_gap_s` and one tick; refused points are named in the ack and the run goes on;
//! one stream per run, the owner only, NOT_FOUND for an unknown run; the recording holds
//! every accepted point and replays bit for bit.

use std::time::Duration;

use ckcm_control::LawKind;
use ckcm_proto::v1 as pb;
use ckcm_recording::replay::replay;
use ckcm_recording::{Recording, SetpointEvent};
use ckcm_testkit::delay_proxy::{ChunkDelay, DelayProxy};
use ckcm_testkit::{Daemon, Setup, grpc};
use pb::run_service_client::RunServiceClient;
use pb::safety_service_client::SafetyServiceClient;
use tokio::sync::mpsc;
use tokio_stream::wrappers::ReceiverStream;
use tonic::transport::Channel;
use tonic::{Code, Status, Streaming};

use super::create_preset;

/// Where the figure-eight is centred and the run starts at rest (the centre of the
/// paper's path: well inside sim0's workspace).
const CENTRE: [f64; 2] = [0.3683, -0.4183];
/// Half-width of the eight, m, and the time of one eight, s.
const AMPLITUDE_M: f64 = 0.03;
const EIGHT_PERIOD_S: f64 = 5.0;
/// The control period of the preset controllers, s.
const PERIOD_S: f64 = 0.001;

/// A lemniscate of Gerono through the centre at t = 0.
fn figure_eight(t: f64) -> [f64; 2] {
    let w = 2.0 * std::f64::consts::PI / EIGHT_PERIOD_S;
    [
        CENTRE[0] + AMPLITUDE_M * (w * t).sin(),
        CENTRE[1] + 0.5 * AMPLITUDE_M * (2.0 * w * t).sin(),
    ]
}

fn point(t_s: f64, p: [f64; 2]) -> pb::Setpoint {
    pb::Setpoint {
        t_s,
        position_m: p.to_vec(),
        velocity_m_s: vec![],
        acceleration_m_s2: vec![],
    }
}

/// Points of the figure-eight at `rate_hz` for `k` in `ks` (t = k / rate).
fn eight_points(ks: std::ops::RangeInclusive<u32>, rate_hz: f64) -> Vec<pb::Setpoint> {
    ks.map(|k| {
        let t = f64::from(k) / rate_hz;
        point(t, figure_eight(t))
    })
    .collect()
}

fn streamed(lookahead_s: f64, max_gap_s: f64) -> pb::Trajectory {
    pb::Trajectory {
        kind: Some(pb::trajectory::Kind::Streamed(pb::trajectory::Streamed {
            lookahead_s,
            max_gap_s,
            interpolation: pb::trajectory::Interpolation::Cubic.into(),
            start: Some(pb::Point {
                x_m: CENTRE[0],
                y_m: CENTRE[1],
            }),
            first_point_timeout_s: None,
        })),
    }
}

async fn start_run(
    ch: &Channel,
    controller_id: &str,
    trajectory: pb::Trajectory,
    duration_s: f64,
    clock: pb::Clock,
    lease_id: &str,
) -> Result<pb::Run, Status> {
    grpc::start_run(
        ch,
        pb::StartRunRequest {
            controller_id: controller_id.into(),
            trajectory: Some(trajectory),
            duration_s,
            clock: clock.into(),
            simulation: None,
            // These tests send no heartbeats: the longest window.
            heartbeat_window_s: 60.0,
            lease_id: lease_id.into(),
        },
    )
    .await
}

/// An open StreamSetpoints call: its outbound messages and the acks.
struct Feed {
    tx: mpsc::Sender<pb::SetpointMessage>,
    acks: Streaming<pb::SetpointAck>,
}

impl Feed {
    /// Opens a stream into `run_id` and waits for the first ack (so a refusal of the
    /// stream itself is this call's error).
    async fn open(
        ch: &Channel,
        run_id: &str,
        lease_id: &str,
    ) -> Result<(Feed, pb::SetpointAck), Status> {
        let (tx, rx) = mpsc::channel(64);
        tx.send(pb::SetpointMessage {
            run_id: run_id.into(),
            lease_id: lease_id.into(),
            points: vec![],
            end: false,
        })
        .await
        .unwrap();
        let mut acks = RunServiceClient::new(ch.clone())
            .stream_setpoints(ReceiverStream::new(rx))
            .await?
            .into_inner();
        let first = acks.message().await?.expect("the first message's ack");
        Ok((Feed { tx, acks }, first))
    }

    /// Sends one batch and waits for its ack.
    async fn send(&mut self, points: Vec<pb::Setpoint>) -> pb::SetpointAck {
        self.tx
            .send(pb::SetpointMessage {
                run_id: String::new(),
                lease_id: String::new(),
                points,
                end: false,
            })
            .await
            .unwrap();
        self.acks.message().await.unwrap().expect("an ack")
    }

    /// Closes cleanly: a last message marked `end`, its ack, then the daemon ends the
    /// acks.
    async fn close(mut self) {
        self.tx
            .send(pb::SetpointMessage {
                end: true,
                ..pb::SetpointMessage::default()
            })
            .await
            .unwrap();
        assert!(
            self.acks.message().await.unwrap().is_some(),
            "the end's ack"
        );
        drop(self.tx);
        assert!(self.acks.message().await.unwrap().is_none());
    }
}

async fn wait(ch: &Channel, run_id: &str) -> pb::Run {
    grpc::wait_run(ch, run_id).await
}

fn end_reason(run: &pb::Run) -> pb::EndReason {
    pb::EndReason::try_from(run.end_reason).unwrap()
}

fn recording_of(daemon: &Daemon, run_id: &str) -> Recording {
    let path = daemon
        .data_dir()
        .join("runs")
        .join(format!("{run_id}.mcap"));
    ckcm_recording::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// SCHED_FIFO priority of this test's threads (the client, the proxy and the in-process
/// daemon's API tasks), below the run loop's: on 2 cores shared with several builds
/// (load 8) threads at normal priority were measured stalling for up to 100 ms, four or
/// five 100 Hz points at once, which no 20 ms lookahead can hide and which a lab's
/// controller PC does not see. Refused (not root): normal priority, said once.
const TEST_PRIORITY: u8 = 10;

fn elevate() {
    if let Err(e) = ckcm_plant_sim::rig::elevate_current_thread(TEST_PRIORITY) {
        eprintln!("test thread at normal priority (SCHED_FIFO {TEST_PRIORITY} refused: {e})");
    }
}

#[test]
fn a_realtime_figure_eight_streamed_through_a_delaying_proxy_tracks_without_starving() {
    elevate();
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .on_thread_start(elevate)
        .build()
        .unwrap()
        .block_on(figure_eight_through_the_proxy());
}

async fn figure_eight_through_the_proxy() {
    let daemon = Daemon::in_process("setpoints-proxy").await;
    let direct = daemon.channel().await;
    // 5 ms ± 3 ms on every client → daemon chunk, seeded, order kept.
    let delay = ChunkDelay {
        mean: Duration::from_millis(5),
        jitter: Duration::from_millis(3),
    };
    let proxy = DelayProxy::start(daemon.addr(), delay, 22).await.unwrap();
    let late = tonic::transport::Endpoint::from_shared(proxy.url())
        .unwrap()
        .tcp_nodelay(true)
        .connect()
        .await
        .unwrap();
    let controller = create_preset(&direct, LawKind::SynTdeNftsmc).await;
    const RATE_HZ: f64 = 100.0;
    const PATH_S: f64 = 20.0;
    let n = (PATH_S * RATE_HZ) as u32;
    // The default lookahead (0 asks for it: 0.02 s) and max gap.
    let run = start_run(
        &late,
        &controller.id,
        streamed(0.0, 0.0),
        PATH_S + 1.0,
        pb::Clock::Realtime,
        "",
    )
    .await
    .unwrap();
    let (feed, first) = Feed::open(&late, &run.id, "").await.unwrap();
    assert_eq!((first.sequence, first.accepted), (0, 0));
    assert_eq!(first.buffer_capacity, 4096);
    // Each point is sent as one message LEAD_S before its time on the run's clock, as a
    // planner ahead of the run would; it arrives 2-8 ms later and is played 20 ms (the
    // lookahead) after its time. The lead covers what this machine adds, not the
    // daemon: on this shared 2-core VM the whole process (the SCHED_FIFO loop too:
    // see the missed ticks printed) stalls for up to ~100 ms every second or two; with a
    // 10 ms lead the points sent in the burst after a stall were refused late, 4-9 at a
    // time, while the loop caught up. The acks are read on their own task, so a slow
    // one never holds a point back; the smallest margin an ack saw is printed.
    const LEAD_S: f64 = 0.15;
    let Feed { tx, mut acks } = feed;
    let reader = tokio::spawn(async move {
        let (mut accepted, mut refused, mut min_margin_s) = (0, Vec::new(), f64::INFINITY);
        // An error (the run ended early) is the assertions' below to explain.
        while let Ok(Some(ack)) = acks.message().await {
            accepted += ack.accepted;
            refused.extend(ack.refused);
            if ack.accepted > 0 && ack.playback_t_s > 0.0 {
                min_margin_s = min_margin_s.min(ack.newest_t_s.unwrap() - ack.playback_t_s);
            }
        }
        (accepted, refused, min_margin_s)
    });
    let tick0 = std::time::SystemTime::UNIX_EPOCH + Duration::from_secs_f64(run.started_unix_s);
    for p in eight_points(1..=n, RATE_HZ) {
        let due = tick0 + Duration::from_secs_f64(p.t_s) - Duration::from_secs_f64(LEAD_S);
        if let Ok(wait) = due.duration_since(std::time::SystemTime::now()) {
            tokio::time::sleep(wait).await;
        }
        let message = pb::SetpointMessage {
            run_id: String::new(),
            lease_id: String::new(),
            points: vec![p],
            end: false,
        };
        if tx.send(message).await.is_err() {
            break;
        }
    }
    // The clean close: a last message marked `end`; the daemon answers every message,
    // then ends the acks.
    let _ = tx
        .send(pb::SetpointMessage {
            end: true,
            ..pb::SetpointMessage::default()
        })
        .await;
    drop(tx);
    let (accepted, refused, min_margin_s) = reader.await.unwrap();
    let ended = wait(&direct, &run.id).await;
    assert!(refused.is_empty(), "{refused:?}");
    assert_eq!(accepted, n, "{:?}", ended.halt);
    assert_eq!(
        end_reason(&ended),
        pb::EndReason::Completed,
        "{:?} {}",
        ended.halt,
        ended.fault
    );
    let counters = proxy.counters();
    let mean_delay_ms = counters.mean_delay_s() * 1e3;
    assert!(
        (4.0..6.0).contains(&mean_delay_ms),
        "the proxy delayed chunks by {mean_delay_ms} ms on average"
    );
    // The run completed at its last point: 20 s + the lookahead (the reference ends a
    // few ticks after its playback reaches the point), well before its 21 s duration.
    let last_tick = ((PATH_S + 0.02) / PERIOD_S).round() as u64;
    assert!(
        (last_tick..last_tick + 10).contains(&ended.ticks_done),
        "{} ticks, expected {last_tick}",
        ended.ticks_done
    );

    // The same path as built-in waypoints (the start, then every point), ACCELERATED.
    let mut waypoints = vec![pb::Waypoint {
        time_s: 0.0,
        position: Some(pb::Point {
            x_m: CENTRE[0],
            y_m: CENTRE[1],
        }),
    }];
    waypoints.extend(
        eight_points(1..=n, RATE_HZ)
            .into_iter()
            .map(|p| pb::Waypoint {
                time_s: p.t_s,
                position: Some(pb::Point {
                    x_m: p.position_m[0],
                    y_m: p.position_m[1],
                }),
            }),
    );
    let built_in = start_run(
        &direct,
        &controller.id,
        pb::Trajectory {
            kind: Some(pb::trajectory::Kind::Waypoints(pb::trajectory::Waypoints {
                points: waypoints,
            })),
        },
        PATH_S,
        pb::Clock::Accelerated,
        "",
    )
    .await
    .unwrap();
    let built_in = wait(&direct, &built_in.id).await;
    assert_eq!(end_reason(&built_in), pb::EndReason::Completed);
    let timing = ended.timing.unwrap_or_default();
    println!(
        "the streamed REALTIME run: {} missed ticks, {} overruns, period error p99 {:.1} µs, max {:.1} ms",
        timing.missed_ticks,
        timing.overruns,
        timing.period_error_p99_s * 1e6,
        timing.period_error_max_s * 1e3
    );
    let streamed_aate = ended.metrics.as_ref().unwrap().aate_mm.clone();
    let built_in_aate = built_in.metrics.as_ref().unwrap().aate_mm.clone();
    println!(
        "AATE (mm): streamed through the 5±3 ms proxy {streamed_aate:?}, built-in waypoints {built_in_aate:?}; proxy mean delay {mean_delay_ms:.2} ms over {} chunks; smallest margin of a point over its playback when acked {:.1} ms",
        counters.chunks.load(std::sync::atomic::Ordering::Relaxed),
        min_margin_s * 1e3
    );
    // The streamed reference is a cubic through the same points (the built-in one
    // stops at each waypoint: minimum-jerk rest to rest), so it tracks at least as
    // well, within half again.
    for (s, b) in streamed_aate.iter().zip(&built_in_aate) {
        assert!(
            *s > 0.0 && *s <= 1.5 * b,
            "streamed {s} mm, built-in {b} mm"
        );
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_client_that_stops_sending_starves_the_run_within_max_gap_and_one_tick() {
    let daemon = Daemon::in_process("setpoints-starve").await;
    let ch = daemon.channel().await;
    let controller = create_preset(&ch, LawKind::SynTdeNftsmc).await;
    let (lookahead_s, max_gap_s) = (0.02, 0.1);
    let run = start_run(
        &ch,
        &controller.id,
        streamed(lookahead_s, max_gap_s),
        5.0,
        pb::Clock::Realtime,
        "",
    )
    .await
    .unwrap();
    let (mut feed, _) = Feed::open(&ch, &run.id, "").await.unwrap();
    // 0.2 s .. 0.5 s at 100 Hz, all at once (ahead of the run), then nothing: the
    // stream stays open.
    let ack = feed.send(eight_points(20..=50, 100.0)).await;
    assert_eq!((ack.accepted, ack.refused.len()), (31, 0));
    assert_eq!(ack.newest_t_s, Some(0.5));
    let ended = wait(&ch, &run.id).await;
    assert_eq!(end_reason(&ended), pb::EndReason::SetpointsStarved);
    let halt = ended.halt.expect("a halt record");
    assert_eq!(
        pb::HaltRule::try_from(halt.rule).unwrap(),
        pb::HaltRule::SetpointsStarved
    );
    // The buffer ran dry when the playback (t − lookahead) passed the last point; the
    // halt came within max_gap_s and one tick of that.
    let dry_at_s = 0.5 + lookahead_s;
    let halt_s = halt.tick as f64 * PERIOD_S;
    println!(
        "starved: halt at tick {} ({halt_s} s), dry from {dry_at_s} s, max_gap_s {max_gap_s}: {}",
        halt.tick, halt.description
    );
    assert!(
        halt_s > dry_at_s + max_gap_s - PERIOD_S - 1e-9
            && halt_s <= dry_at_s + max_gap_s + PERIOD_S + 1e-9,
        "halt at {halt_s} s, dry from {dry_at_s} s"
    );
    assert!((halt.bound - max_gap_s).abs() < 1e-12, "{halt:?}");
    // The stream is still open: a message now is refused with the run's end.
    feed.tx
        .send(pb::SetpointMessage {
            run_id: String::new(),
            lease_id: String::new(),
            points: eight_points(51..=51, 100.0),
            end: false,
        })
        .await
        .unwrap();
    let status = feed.acks.message().await.unwrap_err();
    assert_eq!(status.code(), Code::FailedPrecondition);
    assert!(
        status.message().contains("has ended"),
        "{}",
        status.message()
    );
}

/// sim0 with a workspace box around the figure-eight, so the box rule can be broken.
const BOXED: &str = "[rigs.sim0]\nkind = \"simulated\"\n[rigs.sim0.limits.workspace_m]\nx_min = 0.30\nx_max = 0.44\ny_min = -0.50\ny_max = -0.34\n";

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn refused_points_are_named_in_the_ack_and_the_run_goes_on_to_complete() {
    let daemon = Setup::new("setpoints-refused").toml(BOXED).start().await;
    let ch = daemon.channel().await;
    let controller = create_preset(&ch, LawKind::SynTdeNftsmc).await;
    // ACCELERATED: the stream paces the run.
    let run = start_run(
        &ch,
        &controller.id,
        streamed(0.02, 0.1),
        2.0,
        pb::Clock::Accelerated,
        "",
    )
    .await
    .unwrap();
    let (mut feed, _) = Feed::open(&ch, &run.id, "").await.unwrap();
    let mut batch = eight_points(1..=30, 100.0);
    let last = figure_eight(0.30);
    // [30] outside the box; [31] back in time; [32] 5 cm in 20 ms: too fast for the legs;
    // [33] a point with three coordinates.
    batch.push(point(0.31, [0.60, last[1]]));
    batch.push(point(0.25, figure_eight(0.25)));
    batch.push(point(0.32, [last[0] + 0.05, last[1]]));
    batch.push(pb::Setpoint {
        position_m: vec![last[0], last[1], 0.0],
        ..point(0.32, last)
    });
    batch.extend(eight_points(32..=100, 100.0));
    let ack = feed.send(batch).await;
    let refused: Vec<(u32, &str, &str)> = ack
        .refused
        .iter()
        .map(|r| (r.index, r.field.as_str(), r.rule.as_str()))
        .collect();
    println!("{refused:#?}");
    assert_eq!(refused.len(), 4, "{refused:?}");
    assert_eq!(refused[0].0, 30);
    assert_eq!(refused[0].1, "points[30].position_m[0]");
    assert!(refused[0].2.contains("workspace box"), "{}", refused[0].2);
    assert!(refused[0].2.contains("value 0.6"), "{}", refused[0].2);
    assert_eq!((refused[1].0, refused[1].1), (31, "points[31].t_s"));
    assert!(
        refused[1].2.contains("strictly increase"),
        "{}",
        refused[1].2
    );
    assert_eq!(refused[2].0, 32);
    assert!(refused[2].2.contains("leg speed"), "{}", refused[2].2);
    assert!(refused[2].2.contains("bound 1)"), "{}", refused[2].2);
    assert_eq!((refused[3].0, refused[3].1), (33, "points[33].position_m"));
    assert!(
        refused[3].2.contains("must have 2 values"),
        "{}",
        refused[3].2
    );
    assert_eq!(ack.accepted, 30 + 69);
    assert_eq!(ack.newest_t_s, Some(1.0));
    assert_eq!((ack.accepted_total, ack.refused_total), (99, 4));
    feed.close().await;
    let ended = wait(&ch, &run.id).await;
    assert_eq!(
        end_reason(&ended),
        pb::EndReason::Completed,
        "{:?} {}",
        ended.halt,
        ended.fault
    );
    // Ended at the last point (1 s + the lookahead), before the 2 s duration.
    assert!(
        (1020..1030).contains(&ended.ticks_done),
        "{} ticks",
        ended.ticks_done
    );
    // Only the accepted points are in the recording, each as sent.
    let recording = recording_of(&daemon, &run.id);
    let recorded: Vec<(f64, [f64; 2])> = recording
        .setpoints
        .iter()
        .filter_map(|e| match e {
            SetpointEvent::Accepted(a) => Some((a.point.t_s, a.point.position_m)),
            SetpointEvent::Closed { .. } => None,
        })
        .collect();
    assert_eq!(recorded.len(), 99);
    assert!(recorded.iter().all(|(t, p)| {
        let p_sent = figure_eight(*t);
        p[0].to_bits() == p_sent[0].to_bits() && p[1].to_bits() == p_sent[1].to_bits()
    }));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn one_stream_per_run_for_its_owner_and_clear_codes_for_the_rest() {
    let daemon = Daemon::in_process("setpoints-owner").await;
    let ch = daemon.channel().await;
    let controller = create_preset(&ch, LawKind::SynTdeNftsmc).await;
    // An unknown run.
    let e = Feed::open(&ch, "run-20000101T000000000Z", "")
        .await
        .err()
        .unwrap();
    assert_eq!(e.code(), Code::NotFound, "{}", e.message());
    // A first message without a run.
    let e = Feed::open(&ch, "", "").await.err().unwrap();
    assert_eq!(e.code(), Code::InvalidArgument);
    assert!(e.message().starts_with("run_id: "), "{}", e.message());
    // A run whose path is known ahead.
    let paper = start_run(
        &ch,
        &controller.id,
        pb::Trajectory {
            kind: Some(pb::trajectory::Kind::Paper(pb::trajectory::Paper {})),
        },
        0.2,
        pb::Clock::Accelerated,
        "",
    )
    .await
    .unwrap();
    let paper = wait(&ch, &paper.id).await;
    let e = Feed::open(&ch, &paper.id, "").await.err().unwrap();
    assert_eq!(e.code(), Code::FailedPrecondition);
    assert!(e.message().contains("has ended"), "{}", e.message());

    // The rig leased by alice: a run under her lease.
    let mut safety = SafetyServiceClient::new(ch.clone());
    let lease = safety
        .acquire_lease(pb::AcquireLeaseRequest {
            rig_id: "sim0".into(),
            holder: "alice".into(),
            timeout_s: 60.0,
            take_over: false,
        })
        .await
        .unwrap()
        .into_inner();
    let run = start_run(
        &ch,
        &controller.id,
        streamed(0.02, 5.0),
        30.0,
        pb::Clock::Realtime,
        &lease.lease_id,
    )
    .await
    .unwrap();
    // Someone without the lease.
    let e = Feed::open(&ch, &run.id, "").await.err().unwrap();
    assert_eq!(e.code(), Code::FailedPrecondition);
    assert!(
        e.message().contains("is leased by `alice`"),
        "{}",
        e.message()
    );
    // The owner.
    let (mut feed, _) = Feed::open(&ch, &run.id, &lease.lease_id).await.unwrap();
    let ack = feed.send(eight_points(10..=20, 100.0)).await;
    assert_eq!(ack.accepted, 11);
    // A second stream while the first is open.
    let e = Feed::open(&ch, &run.id, &lease.lease_id)
        .await
        .err()
        .unwrap();
    assert_eq!(e.code(), Code::FailedPrecondition);
    assert!(
        e.message()
            .contains("already fed by another StreamSetpoints stream"),
        "{}",
        e.message()
    );
    // A later message may not name a run.
    feed.tx
        .send(pb::SetpointMessage {
            run_id: run.id.clone(),
            lease_id: String::new(),
            points: vec![],
            end: false,
        })
        .await
        .unwrap();
    let e = feed.acks.message().await.unwrap_err();
    assert_eq!(e.code(), Code::InvalidArgument);
    drop(feed);
    // That stream broke (it was not closed): the owner may take the feed up again, and
    // its gate still knows the last accepted point (t = 0.2 s).
    let (mut again, first) = loop {
        match Feed::open(&ch, &run.id, &lease.lease_id).await {
            Ok(open) => break open,
            // The broken stream's task may not have handed the feed back yet.
            Err(e) if e.message().contains("already fed") => tokio::task::yield_now().await,
            Err(e) => panic!("{e}"),
        }
    };
    assert_eq!(first.newest_t_s, Some(0.2));
    let ack = again.send(eight_points(15..=15, 100.0)).await;
    assert_eq!(ack.refused.len(), 1);
    assert!(ack.refused[0].rule.contains("strictly increase"));
    // A clean close: the run completes at its last point (τ reaches 0.2 s).
    again.close().await;
    let ended = wait(&ch, &run.id).await;
    assert_eq!(
        end_reason(&ended),
        pb::EndReason::Completed,
        "{:?}",
        ended.halt
    );
    let e = Feed::open(&ch, &run.id, &lease.lease_id)
        .await
        .err()
        .unwrap();
    assert_eq!(e.code(), Code::FailedPrecondition);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_streamed_run_records_every_accepted_point_and_replays_bit_for_bit() {
    let daemon = Daemon::in_process("setpoints-replay").await;
    let ch = daemon.channel().await;
    let controller = create_preset(&ch, LawKind::SynTdeNftsmc).await;
    let run = start_run(
        &ch,
        &controller.id,
        streamed(0.05, 0.2),
        3.0,
        pb::Clock::Accelerated,
        "",
    )
    .await
    .unwrap();
    let (mut feed, _) = Feed::open(&ch, &run.id, "").await.unwrap();
    // Several batches, one with a refused point (back in time), then a clean close.
    let mut sent = 0;
    for chunk in 0..4u32 {
        let mut batch = eight_points(chunk * 50 + 1..=chunk * 50 + 50, 100.0);
        if chunk == 2 {
            batch.insert(10, point(0.05, figure_eight(0.05)));
        }
        let ack = feed.send(batch).await;
        assert_eq!(ack.accepted, 50);
        assert_eq!(ack.refused.len(), usize::from(chunk == 2));
        sent += ack.accepted;
    }
    feed.close().await;
    let ended = wait(&ch, &run.id).await;
    assert_eq!(
        end_reason(&ended),
        pb::EndReason::Completed,
        "{:?}",
        ended.halt
    );
    // Telemetry carries the buffer's depth and the newest point's age per tick.
    let samples = super::follow(&ch, &run.id, true, None).await.samples;
    assert_eq!(samples.len() as u64, ended.ticks_done);
    assert!(
        samples
            .iter()
            .all(|s| s.setpoint_depth.is_some() && s.setpoint_newest_age_s.is_some())
    );
    assert!(samples.iter().any(|s| s.setpoint_depth.unwrap() > 0));
    let recording = recording_of(&daemon, &run.id);
    let accepted: Vec<_> = recording
        .setpoints
        .iter()
        .filter(|e| matches!(e, SetpointEvent::Accepted(_)))
        .collect();
    assert_eq!(accepted.len() as u32, sent);
    assert!(matches!(
        recording.setpoints.last(),
        Some(SetpointEvent::Closed { .. })
    ));
    let report = replay(&recording).expect("a streamed simulated run replays");
    assert!(report.matches(), "{:?}", report.mismatch);
    assert_eq!(report.setpoints, u64::from(sent));
    assert_eq!(report.compared, report.recorded);
    assert_eq!(report.recorded, ended.ticks_done);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_cancelled_stream_does_not_close_the_feed_and_the_run_starves() {
    let daemon = Daemon::in_process("setpoints-cancel").await;
    let ch = daemon.channel().await;
    let controller = create_preset(&ch, LawKind::SynTdeNftsmc).await;
    let run = start_run(
        &ch,
        &controller.id,
        streamed(0.02, 0.05),
        5.0,
        pb::Clock::Realtime,
        "",
    )
    .await
    .unwrap();
    let (mut feed, _) = Feed::open(&ch, &run.id, "").await.unwrap();
    let ack = feed.send(eight_points(20..=40, 100.0)).await;
    assert_eq!(ack.accepted, 21);
    // The client goes away: the call is cancelled (its acks dropped with it), which the
    // daemon must not take for "that was all".
    drop(feed);
    let ended = wait(&ch, &run.id).await;
    assert_eq!(
        end_reason(&ended),
        pb::EndReason::SetpointsStarved,
        "{:?}",
        ended.halt
    );
    let halt_s = ended.halt.unwrap().tick as f64 * PERIOD_S;
    assert!((0.46..=0.48).contains(&halt_s), "halt at {halt_s} s");
}
