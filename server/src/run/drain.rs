//! The drain thread of a run: moves samples from the loop's lock-free queue to the
//! recording (every sample) and the telemetry hub, then, once the loop has finished,
//! writes the recording's end line, closes the hub and publishes the final report.
//!
//! It wires the recorder and the telemetry hub together, so neither knows the other (nor
//! the run threads). It takes the hub's lock once per chunk and never the registry's.

use std::sync::mpsc::Receiver;
use std::time::Duration;

use crossbeam_queue::ArrayQueue;

use super::pacing::Outcome;
use super::status::{FinalReport, RunStatus};
use crate::outcome::{EndReason, EndRecord};
use crate::recorder::RecordingWriter;
use crate::telemetry::Hub;
use ckcm_engine::Sample;

/// Samples the drain thread moves per cycle at most.
const DRAIN_CHUNK: usize = 4096;

/// The drain thread's whole life: drain until the loop is done, then end the run with
/// the loop's outcome (a loop thread that died without one ends it as a fault).
pub(super) fn drain_and_finish(
    queue: &ArrayQueue<Sample<2>>,
    status: &RunStatus,
    hub: &Hub,
    writer: RecordingWriter,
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
    let live = status.live();
    let end = EndRecord {
        reason,
        fault: fault.clone(),
        ticks: status.ticks_done(),
        metrics: live.metrics.summary(),
        timing: live.timing,
        halt,
        saturated_ticks: live.saturated_ticks,
    };
    if let Some(w) = writer
        && let Err(e) = w.finish(&end)
    {
        tracing::error!(error = %e, "recording could not be closed");
        recording_error = Some(e.to_string());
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

/// Moves samples from the loop's queue to the recording and the hub until the loop has
/// finished and the queue is empty; returns the writer (for its end line) and the first
/// recording error, if any (the hub still gets every sample).
fn drain(
    queue: &ArrayQueue<Sample<2>>,
    status: &RunStatus,
    hub: &Hub,
    mut writer: Option<RecordingWriter>,
) -> (Option<RecordingWriter>, Option<String>) {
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
        if let Some(w) = writer.as_mut() {
            for s in &chunk {
                if let Err(e) = w.sample(s) {
                    tracing::error!(error = %e, "recording failed; telemetry continues");
                    recording_error = Some(e.to_string());
                    writer = None;
                    break;
                }
            }
        }
        hub.publish(&chunk);
        chunk.clear();
    }
    (writer, recording_error)
}
