//! The telemetry one subscriber gets, in order: the history it asked for (copied from
//! the run's hub, or read from the recording once the run's samples are released), the
//! live batches, then the run's end with what was delivered and what was lost. Domain
//! items only; the gRPC layer turns each into a message.

use std::sync::Arc;

use tokio::sync::watch;

use super::recordings::Batches;
use super::{Daemon, DaemonError, RunView};
use crate::run::FinalReport;
use crate::telemetry::{LiveBatch, Subscription};

/// Batches a subscriber's live channel holds before it starts losing samples.
const SUBSCRIBER_BATCHES: usize = 64;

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
    /// History not fetched yet.
    Opening,
    History(Batches),
    Live,
    Ending,
    Done,
}

/// One subscriber's replay; [`Replay::next`] gives its items in order.
pub struct Replay {
    daemon: Arc<Daemon>,
    request: ReplayRequest,
    subscription: Subscription,
    end: watch::Receiver<Option<FinalReport>>,
    /// The first tick owed.
    start_tick: u64,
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
    /// Registers the subscriber with the run's hub now, so that no live sample from
    /// here on is missed.
    pub fn open(daemon: Arc<Daemon>, request: ReplayRequest) -> Result<Self, DaemonError> {
        let (hub, end) = daemon.telemetry(&request.run_id)?;
        let subscription =
            hub.subscribe(request.decimation, SUBSCRIBER_BATCHES, request.from_start);
        drop(hub);
        let start_tick = match (request.from_start, subscription.closed) {
            (true, _) => 0,
            (false, false) => subscription.live_from_tick,
            // Live only, and the run is over: nothing is owed.
            (false, true) => u64::MAX,
        };
        Ok(Replay {
            daemon,
            request,
            subscription,
            end,
            start_tick,
            delivered: 0,
            stage: Stage::Opening,
        })
    }

    /// The next item; `None` after the end, or when the run's status is lost (the
    /// daemon is going away). An error (the recording cannot be read) is the last item.
    pub async fn next(&mut self) -> Option<Result<ReplayItem, DaemonError>> {
        loop {
            match &mut self.stage {
                Stage::Opening => match self.history().await {
                    Ok(Some(history)) => self.stage = Stage::History(history),
                    Ok(None) => {
                        self.stage = Stage::Done;
                        return None;
                    }
                    Err(e) => {
                        self.stage = Stage::Done;
                        return Some(Err(e));
                    }
                },
                Stage::History(batches) => match batches.next() {
                    Some(batch) => return Some(Ok(self.deliver(batch))),
                    // Frees the history before the live part.
                    None => self.stage = Stage::Live,
                },
                Stage::Live => match self.subscription.live.recv().await {
                    Some(batch) => return Some(Ok(self.deliver(batch))),
                    None => self.stage = Stage::Ending,
                },
                Stage::Ending => {
                    self.stage = Stage::Done;
                    return self
                        .end()
                        .await
                        .map(|end| Ok(ReplayItem::End(Box::new(end))));
                }
                Stage::Done => return None,
            }
        }
    }

    /// The samples before the live part; `None` if the run's status is lost.
    async fn history(&mut self) -> Result<Option<Batches>, DaemonError> {
        let decimation = self.request.decimation;
        let samples = if self.subscription.closed {
            // The run is over and its samples are released: replay the recording.
            if self.end.wait_for(Option::is_some).await.is_err() {
                return Ok(None);
            }
            if self.request.from_start {
                let recording = self.daemon.read_recording(&self.request.run_id).await?;
                recording
                    .samples
                    .into_iter()
                    .filter(|s| s.tick.is_multiple_of(decimation))
                    .collect()
            } else {
                Vec::new()
            }
        } else {
            std::mem::take(&mut self.subscription.history)
        };
        Ok(Some(Batches::new(samples, decimation)))
    }

    fn deliver(&mut self, batch: LiveBatch) -> ReplayItem {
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
