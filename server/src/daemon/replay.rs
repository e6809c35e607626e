//! The telemetry one subscriber gets, in order: the history it asked for, the live
//! batches, then the run's end with what was delivered and what was lost. Domain items
//! only; the gRPC layer turns each into a message.
//!
//! A `from_start` subscriber catches up from tick 0: ticks still in the hub's ring are
//! copied from it a batch at a time, older ones are read from the recording (followed
//! as it is written); once it reaches the newest tick it is registered for live batches
//! under the hub's lock, so history plus live is every tick exactly once. A file slower
//! than the ring (a loaded machine) is waited for; only ticks the file will never hold
//! (its writer failed, `Hub::recording_failed`) while the ring has moved past them are
//! counted as lost, never repeated.

use std::sync::Arc;
use std::time::Duration;

use tokio::sync::watch;

use super::recordings::Produced;
use super::{Daemon, DaemonError, REPLAY_BATCH, RunView};
use crate::run::EndRecord;
use crate::telemetry::{CatchUp, Hub, LiveBatch, Subscription};

/// Batches a subscriber's live channel holds before it starts losing samples.
const SUBSCRIBER_BATCHES: usize = 64;

/// How long past the flush interval a catching-up subscriber waits on the recording for a
/// tick the ring no longer holds before it looks again whether the recording failed.
const FILE_GRACE: Duration = Duration::from_secs(1);

/// What a subscriber asks for.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ReplayRequest {
    /// The run.
    pub run_id: String,
    /// Every how many ticks a sample (≥ 1).
    pub decimation: u64,
    /// From tick 0 (else from the next sample on).
    pub from_start: bool,
}

/// One thing a subscriber is sent.
#[derive(Debug)]
pub enum ReplayItem {
    /// Samples (history or live).
    Batch(LiveBatch),
    /// The run ended and every sample owed was offered: the last item (boxed: a run
    /// view is large, and there is one per subscription).
    End(Box<RunEnd>),
}

/// The end of a subscription.
#[derive(Debug)]
pub struct RunEnd {
    /// The ended run.
    pub run: RunView,
    /// Samples owed to this subscriber that it did not get.
    pub lost_total: u64,
    /// Samples it got.
    pub delivered: u64,
}

enum Stage {
    /// History from the ring or the recording, until live.
    CatchUp,
    /// The run's telemetry is over: the rest of the (final) recording.
    FileRest,
    Live(Subscription),
    Ending,
    Done,
}

/// One subscriber's replay; [`Replay::next`] gives its items in order.
pub struct Replay {
    daemon: Arc<Daemon>,
    request: ReplayRequest,
    hub: Arc<Hub>,
    end: watch::Receiver<Option<EndRecord>>,
    /// The first tick owed.
    start_tick: u64,
    /// The next tick not yet offered while catching up.
    cursor: u64,
    /// The recording's samples from the cursor on, once needed.
    file: Option<Produced<LiveBatch>>,
    /// Samples skipped while catching up (the file never reached them): reported with
    /// the next batch, and in every later batch's total.
    lost_pending: u64,
    history_lost: u64,
    delivered: u64,
    stage: Stage,
}

/// Samples a subscription from `start_tick` on is owed by a run whose last tick is
/// `last_tick − 1`: the multiples of `decimation` in [start_tick, last_tick).
fn owed_samples(start_tick: u64, last_tick: u64, decimation: u64) -> u64 {
    if last_tick > start_tick {
        // There may be none: (last_tick − 1) / d + 1 can be below ⌈start_tick / d⌉.
        ((last_tick - 1) / decimation + 1).saturating_sub(start_tick.div_ceil(decimation))
    } else {
        0
    }
}

impl Replay {
    /// Registers a live-only subscriber with the run's hub now, so that no live sample
    /// from here on is missed; a `from_start` one catches up first.
    pub fn open(daemon: Arc<Daemon>, request: ReplayRequest) -> Result<Self, DaemonError> {
        let (hub, end) = daemon.telemetry(&request.run_id)?;
        let (start_tick, stage) = if request.from_start {
            (0, Stage::CatchUp)
        } else {
            let subscription = hub.subscribe(request.decimation, SUBSCRIBER_BATCHES);
            // Live only, and the run is over: nothing is owed.
            let start = if subscription.closed {
                u64::MAX
            } else {
                subscription.live_from_tick
            };
            (start, Stage::Live(subscription))
        };
        Ok(Replay {
            daemon,
            request,
            hub,
            end,
            start_tick,
            cursor: 0,
            file: None,
            lost_pending: 0,
            history_lost: 0,
            delivered: 0,
            stage,
        })
    }

    /// The next item; `None` after the end, or when the run's status is lost (the
    /// daemon is going away). An error (the recording cannot be read) is the last item.
    pub async fn next(&mut self) -> Option<Result<ReplayItem, DaemonError>> {
        loop {
            let step = match &mut self.stage {
                Stage::CatchUp => self.catch_up().await,
                Stage::FileRest => match self.file_batch(None).await {
                    Ok(Some(batch)) => Ok(Some(batch)),
                    Ok(None) => {
                        self.file = None;
                        self.stage = Stage::Ending;
                        Ok(None)
                    }
                    Err(e) => Err(e),
                },
                Stage::Live(subscription) => match subscription.live.recv().await {
                    Some(mut batch) => {
                        batch.lost_total += self.history_lost;
                        Ok(Some(batch))
                    }
                    None => {
                        self.stage = Stage::Ending;
                        Ok(None)
                    }
                },
                Stage::Ending => {
                    self.stage = Stage::Done;
                    return self
                        .end()
                        .await
                        .map(|end| Ok(ReplayItem::End(Box::new(end))));
                }
                Stage::Done => return None,
            };
            match step {
                Ok(Some(batch)) if !batch.samples.is_empty() => {
                    return Some(Ok(self.deliver(batch)));
                }
                Ok(_) => {}
                Err(e) => {
                    self.stage = Stage::Done;
                    self.file = None;
                    return Some(Err(e));
                }
            }
        }
    }

    /// One step of catching up: a batch from the ring or the file, or a change of stage.
    async fn catch_up(&mut self) -> Result<Option<LiveBatch>, DaemonError> {
        let d = self.request.decimation.max(1);
        match self
            .hub
            .catch_up(self.cursor, d, REPLAY_BATCH, SUBSCRIBER_BATCHES)
        {
            CatchUp::Live(subscription) => {
                self.file = None;
                self.stage = Stage::Live(subscription);
                Ok(None)
            }
            CatchUp::Samples { samples, next_tick } => {
                self.cursor = next_tick;
                let first_sequence = samples.first().map(|first| first.tick / d);
                Ok(first_sequence.map(|first_sequence| LiveBatch {
                    first_sequence,
                    samples,
                    lost_before: 0,
                    lost_total: 0,
                }))
            }
            CatchUp::Closed => {
                self.stage = Stage::FileRest;
                Ok(None)
            }
            CatchUp::Older { ring_first } => {
                let grace = self.daemon.config.recording.flush_interval() * 2 + FILE_GRACE;
                match self.file_batch(Some(grace)).await {
                    Ok(Some(batch)) => Ok(Some(batch)),
                    // The producer ended: the run is over and the file read to its end.
                    Ok(None) if self.file.is_none() => {
                        self.stage = Stage::Ending;
                        Ok(None)
                    }
                    // Nothing came in time, but the recording still takes every sample:
                    // the file is slow (a loaded machine), not short. Wait on.
                    Ok(None) if !self.hub.recording_failed() => Ok(None),
                    // The recording failed, so the file will never reach the ring: skip
                    // to the ring and count the gap as lost.
                    Ok(None) => {
                        self.file = None;
                        let lost = owed_samples(self.cursor, ring_first, d);
                        tracing::warn!(run_id = %crate::daemon::error::echo(&self.request.run_id), from = self.cursor, to = ring_first, lost, "a subscriber's history is missing from the recording");
                        self.lost_pending += lost;
                        self.history_lost += lost;
                        self.cursor = ring_first;
                        Ok(None)
                    }
                    Err(e) => Err(e),
                }
            }
        }
    }

    /// The next batch of the recording from the cursor on (opening it if needed),
    /// within `wait` if given. `Ok(None)` with `self.file` gone: the file has no more;
    /// with it kept: nothing came in time.
    async fn file_batch(
        &mut self,
        wait: Option<Duration>,
    ) -> Result<Option<LiveBatch>, DaemonError> {
        let d = self.request.decimation.max(1);
        if self.file.is_none() {
            let follow = Some(Arc::clone(&self.hub));
            let file = self
                .daemon
                .batches_from(&self.request.run_id, self.cursor, d, follow)
                .await?;
            self.file = Some(file);
        }
        let file = self.file.as_mut().expect("opened above");
        let received = match wait {
            Some(wait) => match tokio::time::timeout(wait, file.recv()).await {
                Ok(received) => received,
                Err(_) => return Ok(None),
            },
            None => file.recv().await,
        };
        match received {
            Some(Ok(mut batch)) => {
                // A producer kept across a stretch read from the ring may be behind.
                batch.samples.retain(|s| s.tick >= self.cursor);
                if let Some(last) = batch.samples.last() {
                    self.cursor = last.tick + 1;
                    batch.first_sequence = batch.samples[0].tick / d;
                }
                Ok(Some(batch))
            }
            Some(Err(e)) => Err(e),
            None => {
                self.file = None;
                Ok(None)
            }
        }
    }

    fn deliver(&mut self, mut batch: LiveBatch) -> ReplayItem {
        if !matches!(self.stage, Stage::Live(_)) {
            batch.lost_total = self.history_lost;
        }
        batch.lost_before += std::mem::take(&mut self.lost_pending);
        self.delivered += batch.samples.len() as u64;
        ReplayItem::Batch(batch)
    }

    /// Waits for the run's end; `None` if its status is lost.
    async fn end(&mut self) -> Option<RunEnd> {
        self.end.wait_for(Option::is_some).await.ok()?;
        let run = self.daemon.get_run(&self.request.run_id).ok()?;
        let last_tick = run.ended.as_ref().map_or(run.ticks_done, |e| e.ticks);
        let owed = owed_samples(self.start_tick, last_tick, self.request.decimation);
        Some(RunEnd {
            run,
            lost_total: owed.saturating_sub(self.delivered),
            delivered: self.delivered,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::owed_samples;

    #[test]
    fn owed_samples_counts_the_decimated_ticks_and_never_underflows() {
        // Ticks 0..10 every 3rd: 0, 3, 6, 9.
        assert_eq!(owed_samples(0, 10, 3), 4);
        assert_eq!(owed_samples(4, 10, 3), 2);
        assert_eq!(owed_samples(0, 10, 1), 10);
        // Live from tick 5, run ended after tick 5, every 4th: nothing is owed (this
        // used to subtract 2 from 1 and panic in the subscription task).
        assert_eq!(owed_samples(5, 6, 4), 0);
        assert_eq!(owed_samples(1, 2, u64::from(u32::MAX)), 0);
        assert_eq!(owed_samples(u64::MAX, 10, 3), 0);
    }
}
