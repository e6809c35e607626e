//! One rig's feed: the hub reader of the live view. It learns of each run on its rig
//! from the daemon's run notices, reads the run's telemetry like any subscriber (a
//! [`Replay`] from tick 0 at the view's decimation: the hub's ring, the recording for
//! what the ring no longer holds, then live batches; never a lock the loop takes), and
//! sends on the rig's channels the samples, a scene every [`Cadence::scene_every`]
//! ticks, the run's events and, for a remote rig, its link statistics.
//!
//! Nothing is encoded for a channel nobody subscribed to, and a run nobody is subscribed
//! for is not read at all: the feed follows it from the moment a client subscribes
//! (within [`WATCH_EVERY`]), its manifest first. What the hub subscription
//! loses (it fell behind) is counted in [`FoxgloveCounters`] and in the run's `delivery`
//! event; what a slow client's SDK queue drops is the SDK's (see `super`).

use std::sync::Arc;
use std::time::{Duration, Instant};

use prost::Message as _;
use tokio::sync::broadcast::error::RecvError;
use tokio::sync::mpsc;

use super::channels::RigChannels;
use super::decimation::Cadence;
use super::events::{self, Delivery, log_time_ns};
use super::link::{LINK_EVERY, LiveLink};
use super::scene::{CkcmGeometry, SceneBuilder, desired_path};
use super::stats::FoxgloveCounters;
use crate::daemon::{Daemon, DaemonError, Replay, ReplayItem, ReplayRequest, RunEnd, RunNotice};
use crate::recorder::{Manifest, RecordingReader, fill_proto};
use crate::telemetry::LiveBatch;
use ckcm_engine::Sample;

/// How often the desired path is sent again (wall-clock), so a client that subscribes
/// mid-run draws it within this long.
const PATH_EVERY: Duration = Duration::from_secs(1);

/// Replay items the feed's reader task may have ready.
const ITEMS_AHEAD: usize = 4;

/// How often a feed whose rig runs unwatched looks for a subscriber (a client that
/// subscribes mid-run gets the run from then on, within this long).
const WATCH_EVERY: Duration = Duration::from_millis(100);

/// The feed of one rig.
pub(super) struct RigFeed {
    pub(super) daemon: Arc<Daemon>,
    pub(super) rig_id: String,
    pub(super) channels: RigChannels,
    pub(super) sample_rate_hz: f64,
    pub(super) counters: Arc<FoxgloveCounters>,
}

/// A run the feed follows.
struct Followed {
    run_id: String,
    started_unix_s: f64,
    period_s: f64,
    cadence: Cadence,
    scene: SceneBuilder,
    items: mpsc::Receiver<Result<ReplayItem, DaemonError>>,
    /// The task reading the replay; aborted with the run.
    reader: tokio::task::JoinHandle<()>,
    /// The one message every sample is encoded through, and its bytes.
    message: ckcm_proto::v1::Sample,
    buffer: Vec<u8>,
    path_sent: Option<Instant>,
    last: Option<Sample<2>>,
    last_scene_tick: Option<u64>,
    sent: u64,
    lost: u64,
    unwatched: u64,
}

impl Drop for Followed {
    fn drop(&mut self) {
        self.reader.abort();
    }
}

/// What one wait of the feed brought.
enum Step {
    Item(Option<Result<ReplayItem, DaemonError>>),
    Notice(Result<RunNotice, RecvError>),
    Link,
    Watch,
}

/// Which run the feed is on.
#[derive(Default)]
struct State {
    /// The run it follows.
    current: Option<Followed>,
    /// A run going that nobody was subscribed for: not read until someone is.
    unwatched: Option<(String, Arc<Manifest>)>,
    /// A start noticed while the last run's telemetry was still being read.
    pending: Option<(String, Arc<Manifest>)>,
}

impl RigFeed {
    /// Follows the rig's runs until the daemon goes (its notices close).
    pub(super) async fn run(self) {
        let mut notices = self.daemon.run_notices();
        let mut link_timer = tokio::time::interval(LINK_EVERY);
        link_timer.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
        let mut watch_timer = tokio::time::interval(WATCH_EVERY);
        watch_timer.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
        let remote = self.channels.link.is_some();
        let mut state = State::default();
        let going = self.going_run(None, None).await;
        self.begin(&mut state, going, true);
        loop {
            let waiting = state.unwatched.is_some();
            let step = match state.current.as_mut() {
                Some(run) => tokio::select! {
                    item = run.items.recv() => Step::Item(item),
                    notice = notices.recv() => Step::Notice(notice),
                    _ = link_timer.tick(), if remote => Step::Link,
                },
                None => tokio::select! {
                    notice = notices.recv() => Step::Notice(notice),
                    _ = link_timer.tick(), if remote => Step::Link,
                    _ = watch_timer.tick(), if waiting => Step::Watch,
                },
            };
            match step {
                Step::Item(item) => {
                    let run = state
                        .current
                        .as_mut()
                        .expect("an item comes from a followed run");
                    match item {
                        Some(Ok(ReplayItem::Batch(batch))) => self.forward(run, batch),
                        Some(Ok(ReplayItem::End(end))) => {
                            self.finish(run, &end);
                            self.next_run(&mut state).await;
                        }
                        Some(Err(e)) => {
                            tracing::warn!(rig = %self.rig_id, run_id = %run.run_id, error = %e, "foxglove: a run's telemetry could not be read to its end");
                            self.next_run(&mut state).await;
                        }
                        // The run's status is gone: the daemon is going away.
                        None => state.current = None,
                    }
                }
                Step::Notice(Ok(notice)) if notice.rig_id() == self.rig_id => match notice {
                    RunNotice::Started {
                        run_id, manifest, ..
                    } => {
                        if state.current.is_some() {
                            state.pending = Some((run_id, manifest));
                        } else {
                            self.begin(&mut state, Some((run_id, manifest)), true);
                        }
                    }
                    RunNotice::Updated { run_id, update, .. } => {
                        if let Some(run) = state.current.as_ref().filter(|r| r.run_id == run_id) {
                            let at =
                                log_time_ns(run.started_unix_s, update.tick as f64 * run.period_s);
                            self.event(&events::update(&update), at);
                        }
                    }
                },
                Step::Notice(Ok(_)) => {}
                Step::Notice(Err(RecvError::Lagged(missed))) => {
                    tracing::warn!(rig = %self.rig_id, missed, "foxglove: the live view fell behind the daemon's run notices; looking the rig up again");
                    if state.current.is_none() {
                        let going = self.going_run(None, state.pending.take()).await;
                        self.begin(&mut state, going, true);
                    }
                }
                Step::Notice(Err(RecvError::Closed)) => return,
                Step::Link => self.send_link(state.current.as_ref()),
                Step::Watch => {
                    // A run nobody watched: follow it from now on once someone does,
                    // while it still goes.
                    if self.wanted() {
                        let going = state.unwatched.take().filter(|(id, _)| {
                            self.daemon.get_run(id).is_ok_and(|r| r.ended.is_none())
                        });
                        self.begin(&mut state, going, false);
                    }
                }
            }
        }
    }

    /// Whether a client is subscribed to any of the rig's run channels.
    fn wanted(&self) -> bool {
        let c = &self.channels;
        c.samples.wanted() || c.scene.wanted() || c.events.wanted()
    }

    /// Takes up `going`: follows it (from tick 0 if `from_start`, else from now) when a
    /// client is subscribed, else notes it as unwatched (nothing is read of it until one
    /// subscribes).
    fn begin(&self, state: &mut State, going: Option<(String, Arc<Manifest>)>, from_start: bool) {
        state.unwatched = None;
        let Some((run_id, manifest)) = going else {
            return;
        };
        if self.wanted() {
            state.current = self.follow(run_id, &manifest, from_start);
        } else {
            state.unwatched = Some((run_id, manifest));
        }
    }

    /// After a followed run's end: the run going now, if another one started meanwhile.
    async fn next_run(&self, state: &mut State) {
        let ended = state.current.take().map(|r| r.run_id.clone());
        let going = self.going_run(ended.as_deref(), state.pending.take()).await;
        self.begin(state, going, true);
    }

    /// The run going on the rig now, unless it is `ended` (just followed to its end),
    /// with its manifest from `pending` or else from its recording.
    async fn going_run(
        &self,
        ended: Option<&str>,
        pending: Option<(String, Arc<Manifest>)>,
    ) -> Option<(String, Arc<Manifest>)> {
        let run_id = self.daemon.get_rig(&self.rig_id).ok()?.active_run?;
        if Some(run_id.as_str()) == ended {
            return None;
        }
        if let Some((id, manifest)) = pending
            && id == run_id
        {
            return Some((run_id, manifest));
        }
        let path = self.daemon.get_run(&run_id).ok()?.recording_path;
        let read = tokio::task::spawn_blocking(move || {
            RecordingReader::open(&path).map(|r| r.manifest().clone())
        })
        .await;
        match read {
            Ok(Ok(manifest)) => Some((run_id, Arc::new(manifest))),
            _ => {
                tracing::warn!(rig = %self.rig_id, %run_id, "foxglove: cannot read the manifest of a going run; not following it");
                None
            }
        }
    }

    /// Starts following run `run_id`: its `manifest` event, then its telemetry from tick 0
    /// (`from_start`) or from the next tick on.
    fn follow(&self, run_id: String, manifest: &Manifest, from_start: bool) -> Option<Followed> {
        let cadence = Cadence::new(manifest.period_s, self.sample_rate_hz);
        let replay = Replay::open(
            Arc::clone(&self.daemon),
            ReplayRequest {
                run_id: run_id.clone(),
                decimation: cadence.decimation,
                from_start,
            },
        );
        let mut replay = match replay {
            Ok(replay) => replay,
            Err(e) => {
                tracing::warn!(rig = %self.rig_id, %run_id, error = %e, "foxglove: cannot follow a run");
                return None;
            }
        };
        let (tx, items) = mpsc::channel(ITEMS_AHEAD);
        let reader = tokio::spawn(async move {
            while let Some(item) = replay.next().await {
                if tx.send(item).await.is_err() {
                    return;
                }
            }
        });
        let started_unix_s = manifest.identity.started_unix_s;
        self.event(
            &events::manifest(manifest),
            log_time_ns(started_unix_s, 0.0),
        );
        tracing::debug!(rig = %self.rig_id, %run_id, decimation = cadence.decimation, "foxglove: following a run");
        Some(Followed {
            run_id,
            started_unix_s,
            period_s: manifest.period_s,
            cadence,
            scene: SceneBuilder::new(
                CkcmGeometry::of_plant(&manifest.recipe.plant),
                desired_path(&manifest.recipe.trajectory, manifest.recipe.duration_s),
            ),
            items,
            reader,
            message: ckcm_proto::v1::Sample::default(),
            buffer: Vec::with_capacity(512),
            path_sent: None,
            last: None,
            last_scene_tick: None,
            sent: 0,
            lost: 0,
            unwatched: 0,
        })
    }

    /// Sends one batch: each sample, and a scene on the scene ticks.
    fn forward(&self, run: &mut Followed, batch: LiveBatch) {
        if batch.lost_before > 0 {
            run.lost += batch.lost_before;
            self.counters.add_samples_dropped(batch.lost_before);
        }
        let samples_wanted = self.channels.samples.wanted();
        let mut sent = 0;
        for sample in &batch.samples {
            let at = log_time_ns(run.started_unix_s, sample.t_s);
            if samples_wanted {
                fill_proto(sample, &mut run.message);
                run.buffer.clear();
                run.message
                    .encode(&mut run.buffer)
                    .expect("a Vec grows to fit");
                if self.channels.samples.log(&run.buffer, at) {
                    sent += 1;
                } else {
                    run.unwatched += 1;
                }
            } else {
                run.unwatched += 1;
            }
            if run.cadence.scene_at(sample.tick) {
                self.scene(run, sample, at);
            }
        }
        if let Some(last) = batch.samples.last() {
            run.last = Some(*last);
        }
        run.sent += sent;
        self.counters.add_samples_sent(sent);
    }

    /// Sends the scene at `sample` (with the path when it is due).
    fn scene(&self, run: &mut Followed, sample: &Sample<2>, at: u64) {
        run.last_scene_tick = Some(sample.tick);
        if !self.channels.scene.wanted() {
            return;
        }
        let with_path = run.path_sent.is_none_or(|t| t.elapsed() >= PATH_EVERY);
        let update = run.scene.update(sample, at, with_path);
        run.buffer.clear();
        update.encode(&mut run.buffer).expect("a Vec grows to fit");
        if self.channels.scene.log(&run.buffer, at) {
            self.counters.add_scene();
            if with_path {
                run.path_sent = Some(Instant::now());
            }
        }
    }

    /// The end of a followed run: the last pose, the `halt` and `end` events, and what
    /// was delivered.
    fn finish(&self, run: &mut Followed, end: &RunEnd) {
        if let Some(last) = run.last
            && run.last_scene_tick != Some(last.tick)
        {
            let at = log_time_ns(run.started_unix_s, last.t_s);
            self.scene(run, &last, at);
        }
        let ended = end.run.ended.as_ref();
        let ticks = ended.map_or(end.run.ticks_done, |e| e.ticks);
        let last_t_s = ticks.saturating_sub(1) as f64 * run.period_s;
        if let Some(halt) = ended.and_then(|e| e.halt) {
            let at = log_time_ns(run.started_unix_s, halt.tick as f64 * run.period_s);
            self.event(&events::halt(&halt), at);
        }
        let at = log_time_ns(run.started_unix_s, last_t_s);
        if let Some(bytes) = events::end(&end.run) {
            self.event(&bytes, at);
        }
        // The replay's own count of what it owed and did not deliver: beyond the batches'
        // `lost_before`, history the recording did not reach in time.
        if end.lost_total > run.lost {
            self.counters.add_samples_dropped(end.lost_total - run.lost);
            run.lost = end.lost_total;
        }
        let delivery = Delivery {
            kind: "delivery",
            tick: ticks,
            run_id: &run.run_id,
            decimation: run.cadence.decimation,
            scene_every: run.cadence.scene_every,
            samples_sent: run.sent,
            samples_lost: run.lost,
            samples_unwatched: run.unwatched,
        };
        self.event(&delivery.to_json(), at);
        tracing::debug!(rig = %self.rig_id, run_id = %run.run_id, sent = run.sent, lost = run.lost, "foxglove: a run's telemetry was sent");
    }

    /// Sends one event (JSON) at `at`.
    fn event(&self, bytes: &[u8], at: u64) {
        if self.channels.events.log(bytes, at) {
            self.counters.add_event();
        }
    }

    /// Sends the rig's link statistics, with the followed run's.
    fn send_link(&self, run: Option<&Followed>) {
        let Some(outlet) = self.channels.link.as_ref().filter(|o| o.wanted()) else {
            return;
        };
        let Some(link) = self.daemon.get_rig(&self.rig_id).ok().and_then(|r| r.link) else {
            return;
        };
        let run_view = run.and_then(|r| self.daemon.get_run(&r.run_id).ok());
        let run_link = run_view.as_ref().and_then(|v| v.live.link);
        let message = LiveLink::new(
            &self.rig_id,
            &link,
            run.map(|r| r.run_id.as_str()),
            run_link.as_ref(),
        );
        if outlet.log(
            &message.to_json(),
            log_time_ns(crate::wall_clock::unix_now(), 0.0),
        ) {
            self.counters.add_event();
        }
    }
}

#[cfg(test)]
mod tests;
