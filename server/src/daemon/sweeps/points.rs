//! Recordings of a sweep's points, when StartSweep asks for them: one MCAP recording per
//! point (the format of every run's, docs/recordings.md) in `DATA_DIR/sweeps/ID/`,
//! named `point-NNNNNN.mcap` by the point's index, with a manifest that names it
//! `ID-point-NNNNNN` and an end record built from its row. `ckcmctl replay --file`
//! re-simulates one bit for bit, and Foxglove opens it in the shipped layout.

use std::path::{Path, PathBuf};

use ckcm_engine::Sample;
use ckcm_sweep::results::{PointRecording, RecordPoints};
use ckcm_sweep::{Outcome, PointSetup, Row};

use crate::config::RecordingConfig;
use crate::daemon::free_space::check_free_space;
use crate::recorder::outcome::{EndReason, EndRecord, end_reason};
use crate::recorder::{Manifest, RecordingWriter, RigKind, RunIdentity};
use crate::wall_clock::unix_now;

/// The recordings of one sweep's points.
pub(super) struct PointRecorder {
    pub dir: PathBuf,
    pub sweep_id: String,
    pub rig_id: String,
    pub controller_id: String,
    /// The free-space floor, checked before each point's file and as it grows.
    pub floor: RecordingConfig,
}

/// Samples between two looks at the free space while a point is recorded (a sample is
/// about 200 bytes: some 800 KiB).
const FLOOR_CHECK_SAMPLES: u64 = 4096;

/// The file of point `index` in `dir`.
pub(super) fn point_file(dir: &Path, index: u64) -> PathBuf {
    dir.join(format!("point-{index:06}.mcap"))
}

struct PointWriter {
    writer: RecordingWriter,
    dir: PathBuf,
    floor: RecordingConfig,
    samples: u64,
}

impl RecordPoints for PointRecorder {
    fn start(&self, index: u64, setup: &PointSetup) -> Result<Box<dyn PointRecording>, String> {
        check_free_space(&self.dir, &self.floor).map_err(|e| e.to_string())?;
        let identity = RunIdentity {
            run_id: format!("{}-point-{index:06}", self.sweep_id),
            rig_id: self.rig_id.clone(),
            // A point runs on the rig's simulation twin, whatever drives the rig.
            rig_kind: RigKind::Simulated,
            controller_id: self.controller_id.clone(),
            clock: "accelerated".into(),
            started_unix_s: unix_now(),
        };
        let manifest = Manifest::new(identity, setup.clone());
        let path = point_file(&self.dir, index);
        RecordingWriter::create(&path, &manifest)
            .map(|writer| {
                Box::new(PointWriter {
                    writer,
                    dir: self.dir.clone(),
                    floor: self.floor.clone(),
                    samples: 0,
                }) as Box<dyn PointRecording>
            })
            .map_err(|e| e.to_string())
    }
}

impl PointRecording for PointWriter {
    fn sample(&mut self, sample: &Sample<2>) -> Result<(), String> {
        self.samples += 1;
        if self.samples.is_multiple_of(FLOOR_CHECK_SAMPLES) {
            check_free_space(&self.dir, &self.floor).map_err(|e| e.to_string())?;
        }
        self.writer.sample(sample).map_err(|e| e.to_string())
    }

    fn finish(self: Box<Self>, row: &Row) -> Result<(), String> {
        let (reason, fault, halt) = match &row.outcome {
            Outcome::Completed => (EndReason::Completed, None, None),
            Outcome::Halted { rule, .. } => (end_reason(*rule), None, row.outcome.halt()),
            Outcome::Faulted { error, .. } => (EndReason::Fault, Some(error.clone()), None),
            Outcome::Invalid { error } => {
                return Err(format!("an invalid point has no recording: {error}"));
            }
        };
        let end = EndRecord {
            reason,
            fault,
            ticks: row.ticks,
            metrics: row
                .metrics
                .clone()
                .ok_or("a point that ran has metrics")?
                .into(),
            timing: Default::default(),
            halt,
            saturated_ticks: row.saturated_ticks,
            updates: 0,
            controller: None,
            link: None,
            recording_error: None,
        };
        self.writer
            .finish(&end)
            .map(|_| ())
            .map_err(|e| e.to_string())
    }
}
