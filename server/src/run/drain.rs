//! The drain thread of a run: moves samples from the loop's lock-free queue to the
//! recording (every sample) and the telemetry hub, and the updates the loop took from
//! its event queue to the recording, each just before the sample of its effective tick
//! (a streamed run's accepted setpoints, from its `SetpointLog`, likewise: `/setpoints`);
//! then, once the loop has finished, writes the halt (if any) and the end event, closes
//! the hub and publishes the run's end record.
//!
//! It wires the recorder and the telemetry hub together, so neither knows the other (nor
//! the run threads). It takes the hub's lock once per chunk and never the registry's.
//!
//! A sample that cannot be written is a fault: the drain asks the loop, through the
//! run's halt cell, to apply the safe state at its next tick and end RECORDING_FAILED,
//! and keeps feeding the hub. The error's text joins the run's fault at the end (the
//! loop never sees a string).

use std::collections::VecDeque;
use std::sync::mpsc::Receiver;
use std::time::Duration;

use crossbeam_queue::ArrayQueue;

use super::status::RunStatus;
use super::{EventQueue, ModuleQueue};
use crate::outcome::{EndReason, EndRecord};
use crate::recorder::{RecordingWriter, UpdateEvent};
use crate::telemetry::Hub;
use ckcm_control::ControllerConfig;
use ckcm_engine::{Halt, HaltRule, Sample, SetpointEvent, SetpointLog};

/// Samples the drain thread moves per cycle at most.
const DRAIN_CHUNK: usize = 4096;

/// Where the drain thread writes a run's samples: the recording, or in tests a sink
/// that fails on purpose. Errors come as text: they end up in the run's fault.
pub trait SampleSink: Send + 'static {
    /// Appends one sample.
    fn sample(&mut self, sample: &Sample<2>) -> Result<(), String>;
    /// Appends a controller update the loop took (before its tick's sample).
    fn update(&mut self, update: &UpdateEvent) -> Result<(), String>;
    /// Appends a streamed run's accepted setpoint, or its stream's close (before its
    /// tick's sample).
    fn setpoint(&mut self, event: &SetpointEvent) -> Result<(), String>;
    /// Attaches a custom law's module an update brings in (before that update).
    fn law_module(&mut self, tick: u64, sha256: &str, bytes: &[u8]) -> Result<(), String>;
    /// Appends the run's halt (after its last sample, before the end).
    fn halt(&mut self, halt: &Halt) -> Result<(), String>;
    /// Writes the end record and closes the sink (flushed and synced).
    fn finish(self, end: &EndRecord) -> Result<(), String>;
}

impl SampleSink for RecordingWriter {
    fn sample(&mut self, sample: &Sample<2>) -> Result<(), String> {
        RecordingWriter::sample(self, sample).map_err(|e| e.to_string())
    }

    fn update(&mut self, update: &UpdateEvent) -> Result<(), String> {
        self.event_update(update).map_err(|e| e.to_string())
    }

    fn setpoint(&mut self, event: &SetpointEvent) -> Result<(), String> {
        RecordingWriter::setpoint(self, event).map_err(|e| e.to_string())
    }

    fn law_module(&mut self, tick: u64, sha256: &str, bytes: &[u8]) -> Result<(), String> {
        RecordingWriter::law_module(self, tick, sha256, bytes).map_err(|e| e.to_string())
    }

    fn halt(&mut self, halt: &Halt) -> Result<(), String> {
        self.event_halt(halt).map_err(|e| e.to_string())
    }

    fn finish(self, end: &EndRecord) -> Result<(), String> {
        RecordingWriter::finish(self, end)
            .map(drop)
            .map_err(|e| e.to_string())
    }
}

/// The drain thread's whole life: drain until the loop is done, then end the run with
/// the loop's end (a loop thread that died without one ends it as a fault), made
/// RECORDING_FAILED by a recording error where the run would otherwise have completed.
pub(super) fn drain_and_finish<W: SampleSink>(
    queues: (
        &ArrayQueue<Sample<2>>,
        &EventQueue,
        Option<&SetpointLog>,
        &ModuleQueue,
    ),
    status: &RunStatus,
    hub: &Hub,
    writer: W,
    outcome: &Receiver<EndRecord>,
) {
    let mut drained = drain(queues, status, hub, Some(writer));
    let mut end = outcome.recv().unwrap_or_else(|_| {
        // The loop's figures as it last published them.
        let live = status.live();
        EndRecord {
            ticks: status.ticks_done(),
            metrics: live.metrics.summary(),
            timing: live.timing,
            saturated_ticks: live.saturated_ticks,
            link: live.link,
            ..EndRecord::new(
                EndReason::Fault,
                Some("run thread ended without an outcome".into()),
                None,
            )
        }
    });
    if let Some(halt) = &end.halt {
        drained.write(halt.tick, status, |w| w.halt(halt));
    }
    let Drained {
        writer,
        mut recording_error,
        updates,
        controller,
    } = drained;
    (end.reason, end.fault) = blame(end.reason, end.fault.take(), recording_error.as_deref());
    end.updates = updates;
    end.controller = controller;
    if let Some(w) = writer
        && let Err(e) = w.finish(&end)
    {
        tracing::error!(error = %e, "recording could not be closed");
        (end.reason, end.fault) = blame(end.reason, end.fault.take(), Some(&e));
        recording_error = Some(e);
    }
    end.recording_error = recording_error;
    hub.close();
    tracing::info!(reason = ?end.reason, ticks = end.ticks, "run ended");
    status.ended.send_replace(Some(end));
    status.ring_end_hook();
}

/// The run's end once its recording failed with `error`: a run halted for it names the
/// error after the halt; a run that would have completed ends RECORDING_FAILED; any
/// other end keeps its reason (its cause came first) and adds the error to its fault.
fn blame(
    reason: EndReason,
    fault: Option<String>,
    error: Option<&str>,
) -> (EndReason, Option<String>) {
    let Some(error) = error else {
        return (reason, fault);
    };
    match (reason, fault) {
        (EndReason::RecordingFailed, Some(halt)) => (reason, Some(format!("{halt}: {error}"))),
        (EndReason::Completed | EndReason::RecordingFailed, _) => (
            EndReason::RecordingFailed,
            Some(format!("recording failed: {error}")),
        ),
        (reason, Some(fault)) => (reason, Some(format!("{fault}; recording failed: {error}"))),
        (reason, None) => (reason, Some(format!("recording failed: {error}"))),
    }
}

/// What the drain leaves for the run's end: the writer (for the halt and end events,
/// `None` once a write failed), the first recording error, and the updates the run took.
struct Drained<W> {
    writer: Option<W>,
    recording_error: Option<String>,
    /// Updates the loop took (each recorded, unless the recording had failed before).
    updates: u64,
    /// The parameters of the last one.
    controller: Option<ControllerConfig>,
}

impl<W: SampleSink> Drained<W> {
    /// Writes one record at `tick` with `write`; on the first failure asks the loop to
    /// halt and drops the writer (the hub still gets every sample).
    fn write(
        &mut self,
        tick: u64,
        status: &RunStatus,
        write: impl FnOnce(&mut W) -> Result<(), String>,
    ) {
        let Some(w) = self.writer.as_mut() else {
            return;
        };
        if let Err(e) = write(w) {
            // The loop reads the cell at the start of its next tick; a cause asked
            // before (a stop, an e-stop) keeps its place.
            let halting = status.request_halt(HaltRule::RecordingFailed);
            tracing::error!(error = %e, tick, halting, "recording failed: the run halts; telemetry continues");
            self.recording_error = Some(e);
            self.writer = None;
        }
    }

    /// Records an update the loop took and counts it; its box is freed here, off the loop.
    fn update(&mut self, update: Box<UpdateEvent>, status: &RunStatus) {
        self.write(update.tick, status, |w| w.update(&update));
        self.updates += 1;
        self.controller = Some(update.controller);
    }
}

/// Moves samples from the loop's queue to the recording and the hub, and the updates
/// from the event queue to the recording (each before the first sample at or after its
/// tick), until the loop has finished and both queues are empty.
fn drain<W: SampleSink>(
    (queue, events, setpoints, modules): (
        &ArrayQueue<Sample<2>>,
        &EventQueue,
        Option<&SetpointLog>,
        &ModuleQueue,
    ),
    status: &RunStatus,
    hub: &Hub,
    writer: Option<W>,
) -> Drained<W> {
    let mut chunk = Vec::with_capacity(DRAIN_CHUNK);
    // Updates popped whose tick's sample has not been popped yet.
    let mut pending: VecDeque<Box<UpdateEvent>> = VecDeque::new();
    // Setpoint events likewise (the loop logs a point before its tick's sample).
    let mut pending_setpoints: VecDeque<SetpointEvent> = VecDeque::new();
    // The tick of the last sample popped (a module's attachment is dated near it).
    let mut last_tick = 0;
    let mut drained = Drained {
        writer,
        recording_error: None,
        updates: 0,
        controller: None,
    };
    loop {
        // Read the flag before popping: if it was set, every push happened before, so
        // empty queues after it mean the run's samples and updates are all out.
        let finished = status.loop_finished();
        while chunk.len() < DRAIN_CHUNK {
            match queue.pop() {
                Some(s) => chunk.push(s),
                None => break,
            }
        }
        // After the samples: the loop queues an update before its tick's sample, so every
        // update due up to the last sample popped is in the event queue by now.
        while let Some(update) = events.pop() {
            pending.push_back(update);
        }
        // After the updates: a module is queued before its update reaches the loop, so
        // every module an update popped above brings in is here, and is attached first.
        let tick = chunk.first().map_or(last_tick, |s| s.tick);
        while let Some(module) = modules.pop() {
            drained.write(tick, status, |w| {
                w.law_module(tick, module.sha256(), module.bytes())
            });
        }
        if let Some(s) = chunk.last() {
            last_tick = s.tick;
        }
        if let Some(log) = setpoints {
            while let Some(event) = log.pop() {
                pending_setpoints.push_back(event);
            }
        }
        if chunk.is_empty() {
            if finished {
                break;
            }
            std::thread::sleep(Duration::from_micros(500));
            continue;
        }
        for sample in &chunk {
            while let Some(update) = pending.pop_front() {
                if update.tick > sample.tick {
                    pending.push_front(update);
                    break;
                }
                drained.update(update, status);
            }
            while pending_setpoints
                .front()
                .is_some_and(|e| e.tick() <= sample.tick)
            {
                let event = pending_setpoints.pop_front().expect("looked at");
                drained.write(event.tick(), status, |w| w.setpoint(&event));
            }
            drained.write(sample.tick, status, |w| w.sample(sample));
        }
        if drained.writer.is_none() {
            hub.mark_recording_failed();
        }
        hub.publish(&chunk);
        chunk.clear();
    }
    // Taken at a tick whose sample never came (the run ended right there).
    for update in pending {
        drained.update(update, status);
    }
    for event in pending_setpoints {
        drained.write(event.tick(), status, |w| w.setpoint(&event));
    }
    drained
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_recording_error_fails_only_what_would_have_completed() {
        let e = Some("recording run-7.mcap: No space left on device (os error 28)");
        assert_eq!(
            blame(EndReason::Completed, None, e),
            (
                EndReason::RecordingFailed,
                Some(
                    "recording failed: recording run-7.mcap: No space left on device (os error 28)"
                        .into()
                )
            )
        );
        assert_eq!(
            blame(
                EndReason::RecordingFailed,
                Some("halted at tick 7".into()),
                e
            ),
            (
                EndReason::RecordingFailed,
                Some(
                    "halted at tick 7: recording run-7.mcap: No space left on device (os error 28)"
                        .into()
                )
            )
        );
        assert_eq!(
            blame(EndReason::Stopped, None, e).0,
            EndReason::Stopped,
            "a stop asked first keeps its reason"
        );
        assert_eq!(
            blame(EndReason::LimitTrip, Some("trip".into()), Some("disk")),
            (
                EndReason::LimitTrip,
                Some("trip; recording failed: disk".into())
            )
        );
        assert_eq!(
            blame(EndReason::Completed, None, None),
            (EndReason::Completed, None)
        );
    }
}
