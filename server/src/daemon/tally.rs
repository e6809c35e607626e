//! What the daemon counts over its life, per rig, for observers (the metrics sampler):
//! runs started, runs ended by reason, e-stops and latches, and the loop, telemetry,
//! recording and link counts of every ended run, folded in once when the run is reaped
//! to the catalog; and [`Daemon::observe`], which adds each going run's counts, read
//! from its lock-free side counters, to its rig's.
//!
//! Every total only grows: a going run's counts only grow, and its final counts, folded
//! in at its reap, are at least what was last read of it. Totals start at zero with the
//! daemon (runs of earlier lives in the catalog are not counted).

use super::Daemon;
use super::registry::{RunEntry, file_bytes};
use super::views::{RigState, RigView};
use crate::link::LinkState;
use crate::outcome::{LinkCounters, LinkSummary};
use crate::run::{ClockMode, EndReason, EndRecord, PeriodErrorCounts, SideSnapshot};

/// One rig's totals over the daemon's life.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RigTotals {
    /// Runs started.
    pub runs_started: u64,
    /// Runs ended, by [`EndReason::index`].
    pub runs_ended: [u64; EndReason::ALL.len()],
    /// E-stops that latched the rig (a press while one is latched is not counted again).
    pub estops: u64,
    /// Runs whose end latched the rig until a reset ([`EndReason::latches`]).
    pub latches: u64,
    /// Period errors of REALTIME ticks, by bucket.
    pub period_error: PeriodErrorCounts,
    /// Ticks that ended after the next deadline.
    pub overruns: u64,
    /// Ticks that started a whole period or more late.
    pub missed_ticks: u64,
    /// Samples lost by slow telemetry subscribers.
    pub telemetry_dropped: u64,
    /// Bytes of recording files written.
    pub recording_bytes: u64,
    /// Runs whose recording could not be written completely.
    pub recording_failures: u64,
    /// Link counts (remote rigs).
    pub link: LinkCounters,
    /// Streamed setpoints that entered a run's buffer.
    pub setpoints_accepted: u64,
    /// Streamed setpoints refused (a rule of the gate, a full buffer, a malformed point).
    pub setpoints_refused: u64,
}

impl RigTotals {
    /// Ended runs of `reason`.
    pub fn ended(&self, reason: EndReason) -> u64 {
        self.runs_ended[reason.index()]
    }

    /// Adds a streamed run's accepted and refused points (none for another run).
    pub(super) fn add_setpoints(&mut self, run: &RunEntry) {
        if let Some(slot) = &run.setpoints {
            let (accepted, refused) = slot.counts();
            self.setpoints_accepted += accepted;
            self.setpoints_refused += refused;
        }
    }

    /// Adds a run's loop, telemetry and recording counts.
    fn add_run(&mut self, side: &SideSnapshot, telemetry_dropped: u64, recording_bytes: u64) {
        self.period_error.add(&side.period_error);
        self.overruns += side.overruns;
        self.missed_ticks += side.missed_ticks;
        self.telemetry_dropped += telemetry_dropped;
        self.recording_bytes += recording_bytes;
        if let Some(link) = &side.link {
            self.link += link.counters;
        }
    }

    /// Folds in an ended run: its counts and its end.
    pub(super) fn fold_ended(
        &mut self,
        side: &SideSnapshot,
        end: &EndRecord,
        telemetry_dropped: u64,
        recording_bytes: u64,
    ) {
        self.add_run(side, telemetry_dropped, recording_bytes);
        self.runs_ended[end.reason.index()] += 1;
        if end.reason.latches() {
            self.latches += 1;
        }
        if end.recording_error.is_some() {
            self.recording_failures += 1;
        }
    }
}

/// A going run as observers see it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GoingRun {
    /// Its pacing.
    pub clock: ClockMode,
    /// Ticks done.
    pub ticks_done: u64,
    /// Ticks planned.
    pub total_ticks: u64,
    /// Live telemetry subscribers now.
    pub subscribers: usize,
    /// A streamed run's buffer depth at its last tick (points ahead of playback).
    pub setpoint_depth: Option<u32>,
}

/// One rig, observed.
#[derive(Clone, Debug, PartialEq)]
pub struct RigObservation {
    /// Rig id.
    pub rig_id: String,
    /// Its state.
    pub state: RigState,
    /// Its e-stop is latched.
    pub estop_latched: bool,
    /// Its last run's end is latched.
    pub fault_latched: bool,
    /// Its link's state (remote rigs).
    pub link_state: Option<LinkState>,
    /// WELCOMEs its link has had (remote rigs).
    pub link_sessions: u64,
    /// Totals over the daemon's life, the going run's counts so far included.
    pub totals: RigTotals,
    /// The going run.
    pub going: Option<GoingRun>,
    /// The link statistics of the going run, or else of the last run that had one.
    pub last_link: Option<LinkSummary>,
}

/// Every rig, observed at one instant.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Observation {
    /// By rig id.
    pub rigs: Vec<RigObservation>,
}

impl RunEntry {
    /// Its loop's side counters, subscriber losses and file size now.
    fn counts(&self) -> (SideSnapshot, u64, u64) {
        (
            self.handle.status.side(),
            self.handle.hub.dropped(),
            file_bytes(&self.recording_path),
        )
    }
}

impl Daemon {
    /// Every rig's state and totals now. Takes the registry lock (never taken by a run
    /// thread) and, per going run, reads atomics, counts its hub's subscribers (a lock
    /// the drain thread takes once per chunk, the loop never) and stats its file.
    pub fn observe(&self) -> Observation {
        let reg = self.registry();
        let rigs = reg
            .rigs
            .iter()
            .map(|(id, rig)| {
                let view: RigView = reg.rig_view(id).expect("a listed rig");
                let mut totals = rig.totals;
                totals.estops = rig.safety.estops();
                let mut last_link = rig.last_link;
                // Every run not yet reaped counts here, ended or not: a run is either
                // in `runs` or folded into `totals`, so no count is ever missed or
                // counted twice, and none goes down when a run is reaped.
                let mut going = None;
                for run in reg.runs.values().filter(|r| r.rig_id == *id) {
                    let (side, dropped, bytes) = run.counts();
                    totals.add_run(&side, dropped, bytes);
                    totals.add_setpoints(run);
                    last_link = side.link.or(last_link);
                    if run.running() {
                        going = Some(GoingRun {
                            clock: run.clock,
                            ticks_done: run.handle.status.ticks_done(),
                            total_ticks: run.total_ticks,
                            subscribers: run.handle.hub.subscribers(),
                            setpoint_depth: run.setpoints.as_ref().map(|s| s.depth()),
                        });
                    }
                }
                RigObservation {
                    rig_id: id.to_string(),
                    state: view.state(),
                    estop_latched: view.estop.is_some(),
                    fault_latched: view.latch.is_some(),
                    link_state: view.link.as_ref().map(|l| l.state),
                    link_sessions: view.link.as_ref().map_or(0, |l| l.sessions),
                    totals,
                    going,
                    last_link,
                }
            })
            .collect();
        Observation { rigs }
    }
}
