//! The drain thread of a run: moves samples from the loop's lock-free queue to the
//! recording (every sample) and the telemetry hub, then, once the loop has finished,
//! writes the recording's end line, closes the hub and publishes the final report.
//!
//! It wires the recorder and the telemetry hub together, so neither knows the other (nor
//! the run threads). It takes the hub's lock once per chunk and never the registry's.
//!
//! A sample that cannot be written is a fault: the drain asks the loop, through the
//! run's halt cell, to apply the safe state at its next tick and end RECORDING_FAILED,
//! and keeps feeding the hub. The error's text joins the run's fault at the end (the
//! loop never sees a string).

use std::sync::mpsc::Receiver;
use std::time::Duration;

use crossbeam_queue::ArrayQueue;

use super::pacing::Outcome;
use super::status::{FinalReport, RunStatus};
use crate::outcome::{EndReason, EndRecord};
use crate::recorder::RecordingWriter;
use crate::telemetry::Hub;
use ckcm_engine::{HaltRule, Sample};

/// Samples the drain thread moves per cycle at most.
const DRAIN_CHUNK: usize = 4096;

/// Where the drain thread writes a run's samples: the recording, or in tests a sink
/// that fails on purpose. Errors come as text: they end up in the run's fault.
pub trait SampleSink: Send + 'static {
    /// Appends one sample.
    fn sample(&mut self, sample: &Sample<2>) -> Result<(), String>;
    /// Writes the end record and closes the sink (flushed and synced).
    fn finish(self, end: &EndRecord) -> Result<(), String>;
}

impl SampleSink for RecordingWriter {
    fn sample(&mut self, sample: &Sample<2>) -> Result<(), String> {
        RecordingWriter::sample(self, sample).map_err(|e| e.to_string())
    }

    fn finish(self, end: &EndRecord) -> Result<(), String> {
        RecordingWriter::finish(self, end)
            .map(drop)
            .map_err(|e| e.to_string())
    }
}

/// The drain thread's whole life: drain until the loop is done, then end the run with
/// the loop's outcome (a loop thread that died without one ends it as a fault), made
/// RECORDING_FAILED by a recording error where the run would otherwise have completed.
pub(super) fn drain_and_finish<W: SampleSink>(
    queue: &ArrayQueue<Sample<2>>,
    status: &RunStatus,
    hub: &Hub,
    writer: W,
    outcome: &Receiver<Outcome>,
) {
    let (writer, mut recording_error) = drain(queue, status, hub, Some(writer));
    let Outcome {
        reason,
        fault,
        halt,
    } = outcome.recv().unwrap_or(Outcome {
        reason: EndReason::Fault,
        fault: Some("run thread ended without an outcome".into()),
        halt: None,
    });
    let (mut reason, mut fault) = blame(reason, fault, recording_error.as_deref());
    let live = status.live();
    let end = EndRecord {
        reason,
        fault: fault.clone(),
        ticks: status.ticks_done(),
        metrics: live.metrics.summary(),
        timing: live.timing,
        halt,
        saturated_ticks: live.saturated_ticks,
        // PLACEHOLDER (issue 10, updates): the drain counts the update events it writes.
        updates: 0,
        controller: None,
    };
    if let Some(w) = writer
        && let Err(e) = w.finish(&end)
    {
        tracing::error!(error = %e, "recording could not be closed");
        (reason, fault) = blame(reason, fault, Some(&e));
        recording_error = Some(e);
    }
    hub.close();
    tracing::info!(reason = ?reason, ticks = end.ticks, "run ended");
    status.ended.send_replace(Some(FinalReport {
        reason,
        fault,
        ticks: end.ticks,
        metrics: end.metrics,
        timing: end.timing,
        recording_error,
        halt,
        saturated_ticks: live.saturated_ticks,
    }));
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

/// Moves samples from the loop's queue to the recording and the hub until the loop has
/// finished and the queue is empty; returns the writer (for its end line) and the first
/// recording error, if any (the hub still gets every sample). On that error it asks the
/// loop to halt and drops the writer.
fn drain<W: SampleSink>(
    queue: &ArrayQueue<Sample<2>>,
    status: &RunStatus,
    hub: &Hub,
    mut writer: Option<W>,
) -> (Option<W>, Option<String>) {
    let mut chunk = Vec::with_capacity(DRAIN_CHUNK);
    let mut recording_error = None;
    loop {
        // Read the flag before popping: if it was set, every push happened before, so
        // an empty queue after it means the run's samples are all out.
        let finished = status.loop_finished();
        while chunk.len() < DRAIN_CHUNK {
            match queue.pop() {
                Some(s) => chunk.push(s),
                None => break,
            }
        }
        if chunk.is_empty() {
            if finished {
                break;
            }
            std::thread::sleep(Duration::from_micros(500));
            continue;
        }
        if let Some(w) = writer.as_mut()
            && let Some((tick, e)) = chunk
                .iter()
                .find_map(|s| w.sample(s).err().map(|e| (s.tick, e)))
        {
            // The loop reads the cell at the start of its next tick; a cause asked
            // before (a stop, an e-stop) keeps its place.
            let halting = status.request_halt(HaltRule::RecordingFailed);
            tracing::error!(error = %e, tick, halting, "recording failed: the run halts; telemetry continues");
            recording_error = Some(e);
            writer = None;
        }
        hub.publish(&chunk);
        chunk.clear();
    }
    (writer, recording_error)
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
