//! The feed against a real in-process daemon: one batch out, the end, nothing for nobody,
//! and a run followed from the moment someone subscribes.

use std::sync::Mutex;

use foxglove::{Context, Metadata, RawChannel, Sink, SinkId};

use super::super::stats::FoxgloveStats;
use super::*;
use crate::config::{DaemonConfig, Overrides};
use crate::daemon::{SimulationOverrides, StartRun};
use crate::run::ClockMode;
use ckcm_control::{ControllerConfig, LawKind};
use ckcm_plant_sim::TrajectorySpec;

/// A sink subscribed to every channel, keeping what is logged: (topic, log time, bytes).
struct Collect {
    id: SinkId,
    got: Mutex<Vec<(String, u64, Vec<u8>)>>,
}

impl Sink for Collect {
    fn id(&self) -> SinkId {
        self.id
    }

    fn log(
        &self,
        channel: &RawChannel,
        msg: &[u8],
        metadata: &Metadata,
    ) -> Result<(), foxglove::FoxgloveError> {
        self.got.lock().unwrap().push((
            channel.topic().to_owned(),
            metadata.log_time,
            msg.to_vec(),
        ));
        Ok(())
    }
}

fn daemon(name: &str) -> Arc<Daemon> {
    let dir = std::env::temp_dir().join(format!("ckcm-feed-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let overrides = Overrides {
        data_dir: Some(dir),
        ..Overrides::default()
    };
    Daemon::new(DaemonConfig::load(None, std::iter::empty(), &overrides).unwrap())
}

/// A feed of rig `sim0` on a fresh context, and the sink that sees everything it logs.
fn feed(daemon: Arc<Daemon>, subscribed: bool) -> (RigFeed, Arc<Collect>, Arc<Context>) {
    let context = Context::new();
    let channels = RigChannels::advertise(&context, "sim0", true, false).unwrap();
    let sink = Arc::new(Collect {
        id: SinkId::next(),
        got: Mutex::new(Vec::new()),
    });
    if subscribed {
        context.add_sink(sink.clone());
    }
    let feed = RigFeed {
        daemon,
        rig_id: "sim0".into(),
        channels,
        sample_rate_hz: 250.0,
        counters: Arc::new(FoxgloveCounters::default()),
    };
    (feed, sink, context)
}

fn run_of(manifest: &Manifest, feed: &RigFeed) -> Followed {
    let (_, items) = mpsc::channel(1);
    Followed {
        run_id: manifest.run_id.clone(),
        started_unix_s: manifest.started_unix_s,
        period_s: manifest.period_s,
        cadence: Cadence::new(manifest.period_s, feed.sample_rate_hz),
        scene: SceneBuilder::new(
            CkcmGeometry::of_plant(&manifest.plant),
            desired_path(&manifest.trajectory, manifest.duration_s),
        ),
        items,
        reader: tokio::spawn(async {}),
        message: ckcm_proto::v1::Sample::default(),
        buffer: Vec::new(),
        path_sent: None,
        last: None,
        last_scene_tick: None,
        sent: 0,
        lost: 0,
        unwatched: 0,
    }
}

/// A real run of 0.1 s on the daemon, ended: its manifest and its samples.
async fn ended_run(daemon: &Arc<Daemon>) -> (Manifest, RunEnd, Vec<Sample<2>>) {
    let controller = daemon
        .create_controller("sim0", ControllerConfig::paper(LawKind::SynTdeNftsmc, 2))
        .unwrap();
    let mut notices = daemon.run_notices();
    let run = daemon
        .start_run(StartRun {
            controller_id: controller.id,
            trajectory: TrajectorySpec::Paper,
            duration_s: 0.1,
            clock: ClockMode::Accelerated,
            simulation: SimulationOverrides::default(),
            heartbeat_window_s: None,
            lease_id: None,
        })
        .unwrap();
    let Ok(RunNotice::Started {
        manifest, run_id, ..
    }) = notices.recv().await
    else {
        panic!("a start notice");
    };
    assert_eq!(run_id, run.id);
    let view = daemon.wait_run(&run.id).await.unwrap();
    let samples = crate::recorder::read(&view.recording_path).unwrap().samples;
    let end = RunEnd {
        run: view,
        lost_total: 7,
        delivered: 0,
    };
    ((*manifest).clone(), end, samples)
}

#[tokio::test]
async fn a_batch_goes_out_with_its_scenes_and_its_losses_and_the_deliverys_counts() {
    let daemon = daemon("sent");
    let (manifest, end, samples) = ended_run(&daemon).await;
    let (feed, sink, _context) = feed(Arc::clone(&daemon), true);
    let mut run = run_of(&manifest, &feed);
    // Ticks 0, 4, …, 60 arrive, with 3 samples lost before them.
    let batch: Vec<Sample<2>> = samples.iter().step_by(4).take(16).copied().collect();
    feed.forward(
        &mut run,
        LiveBatch {
            first_sequence: 0,
            samples: batch,
            lost_before: 3,
            lost_total: 3,
        },
    );
    let stats = feed.counters.snapshot();
    assert_eq!(
        (stats.samples_sent, stats.samples_dropped, stats.scenes_sent),
        (16, 3, 2)
    );
    assert_eq!((run.sent, run.lost, run.unwatched), (16, 3, 0));
    let got = sink.got.lock().unwrap().clone();
    let on = |topic: &str| got.iter().filter(|(t, ..)| t == topic).collect::<Vec<_>>();
    let live = on("/samples");
    assert_eq!(live.len(), 16);
    assert_eq!(
        on("/rigs/sim0/samples").len(),
        16,
        "the rig's own topic too"
    );
    for (i, (_, at, bytes)) in live.iter().enumerate() {
        let s = ckcm_proto::v1::Sample::decode(bytes.as_slice()).unwrap();
        assert_eq!(s, crate::recorder::sample_to_proto(&samples[i * 4]));
        assert_eq!(
            *at,
            log_time_ns(manifest.started_unix_s, samples[i * 4].t_s)
        );
    }
    // Scenes at ticks 0 and 32 (every 32nd at 250 Hz of 1 kHz), the path with the first.
    let scenes = on("/scene");
    assert_eq!(scenes.len(), 2);
    assert_eq!(
        scenes[1].1,
        log_time_ns(manifest.started_unix_s, samples[32].t_s)
    );
    let first = foxglove::messages::SceneUpdate::decode(scenes[0].2.as_slice()).unwrap();
    assert!(
        first
            .entities
            .iter()
            .any(|e| e.id == super::super::scene::entity::PATH)
    );

    // The end: the last pose again (tick 60 was no scene tick), the end event, and
    // a delivery counting the replay's 7 lost (4 more than the batches said).
    feed.finish(&mut run, &end);
    assert_eq!(feed.counters.snapshot().samples_dropped, 7);
    let got = sink.got.lock().unwrap().clone();
    let events: Vec<serde_json::Value> = got
        .iter()
        .filter(|(t, ..)| t == "/events")
        .map(|(_, _, b)| serde_json::from_slice(b).unwrap())
        .collect();
    assert_eq!(events.len(), 2);
    assert_eq!(events[0]["kind"], "end");
    assert_eq!(events[0]["end"]["reason"], "completed");
    assert_eq!(events[1]["kind"], "delivery");
    assert_eq!(
        (
            &events[1]["samples_sent"],
            &events[1]["samples_lost"],
            &events[1]["decimation"]
        ),
        (
            &serde_json::json!(16),
            &serde_json::json!(7),
            &serde_json::json!(4)
        )
    );
    assert_eq!(got.iter().filter(|(t, ..)| t == "/scene").count(), 3);
}

#[tokio::test]
async fn nothing_is_encoded_for_nobody_and_the_samples_count_as_unwatched() {
    let daemon = daemon("unwatched");
    let (manifest, _, samples) = ended_run(&daemon).await;
    let (feed, sink, _context) = feed(daemon, false);
    let mut run = run_of(&manifest, &feed);
    feed.forward(
        &mut run,
        LiveBatch {
            first_sequence: 0,
            samples: samples.iter().step_by(4).take(10).copied().collect(),
            lost_before: 0,
            lost_total: 0,
        },
    );
    assert_eq!((run.sent, run.unwatched), (0, 10));
    assert_eq!(feed.counters.snapshot(), FoxgloveStats::default());
    assert!(sink.got.lock().unwrap().is_empty());
}

/// Polls `done` every 10 ms until it holds, for at most `within`.
async fn until(within: Duration, what: &str, mut done: impl FnMut() -> bool) {
    let deadline = Instant::now() + within;
    while !done() {
        assert!(Instant::now() < deadline, "{what}: not within {within:?}");
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_run_nobody_watched_is_followed_from_the_moment_someone_subscribes() {
    let daemon = daemon("late");
    let (feed, sink, context) = feed(Arc::clone(&daemon), false);
    let feed_task = tokio::spawn(feed.run());
    let controller = daemon
        .create_controller("sim0", ControllerConfig::paper(LawKind::SynTdeNftsmc, 2))
        .unwrap();
    // Slowed (2000 substeps a tick) so that it is still going when the client comes.
    let run = daemon
        .start_run(StartRun {
            controller_id: controller.id,
            trajectory: TrajectorySpec::Paper,
            duration_s: 30.0,
            clock: ClockMode::Accelerated,
            simulation: SimulationOverrides {
                substeps: Some(2000),
                ..SimulationOverrides::default()
            },
            heartbeat_window_s: None,
            lease_id: None,
        })
        .unwrap();
    let ticks = || daemon.get_run(&run.id).unwrap().ticks_done;
    until(Duration::from_secs(30), "200 ticks", || ticks() >= 200).await;
    assert!(
        sink.got.lock().unwrap().is_empty(),
        "nothing is sent unwatched"
    );
    context.add_sink(sink.clone());
    let samples = |sink: &Collect| {
        let got = sink.got.lock().unwrap();
        got.iter()
            .filter(|(t, ..)| t == "/samples")
            .map(|(_, _, b)| ckcm_proto::v1::Sample::decode(b.as_slice()).unwrap().tick)
            .collect::<Vec<u64>>()
    };
    until(Duration::from_secs(30), "10 samples", || {
        samples(&sink).len() >= 10
    })
    .await;
    daemon.stop_run(&run.id, None).unwrap();
    let delivered = || {
        sink.got
            .lock()
            .unwrap()
            .iter()
            .filter(|(t, ..)| t == "/events")
            .map(|(_, _, b)| serde_json::from_slice::<serde_json::Value>(b).unwrap())
            .find(|e| e["kind"] == "delivery")
    };
    until(Duration::from_secs(30), "the delivery event", || {
        delivered().is_some()
    })
    .await;
    feed_task.abort();

    let got = samples(&sink);
    assert!(
        got[0] >= 200,
        "from the moment of the subscription, not tick 0: {}",
        got[0]
    );
    assert!(got.iter().all(|t| t % 4 == 0));
    assert!(got.windows(2).all(|w| w[1] > w[0]));
    let events: Vec<serde_json::Value> = sink
        .got
        .lock()
        .unwrap()
        .iter()
        .filter(|(t, ..)| t == "/events")
        .map(|(_, _, b)| serde_json::from_slice(b).unwrap())
        .collect();
    let kinds: Vec<&str> = events.iter().map(|e| e["kind"].as_str().unwrap()).collect();
    assert_eq!(kinds, ["manifest", "halt", "end", "delivery"]);
    let delivery = &events[3];
    assert_eq!(delivery["samples_sent"].as_u64(), Some(got.len() as u64));
    assert_eq!(delivery["samples_lost"], 0);
    // Every tick from the first one sent to the end is there.
    let last_tick = events[2]["tick"].as_u64().unwrap() - 1;
    assert_eq!(got.len() as u64, last_tick / 4 - got[0] / 4 + 1);
}
