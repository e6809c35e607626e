//! What a run catalog needs of a recording without reading its samples: the manifest,
//! the end record and the number of samples. A finished file is answered from a few
//! small reads at its end (footer → summary offsets → metadata index → the
//! `ckcm.manifest` and `ckcm.end` metadata records); a file without them (cut by a
//! kill, or written before `ckcm.end` existed) is read front to back by [`read`], and
//! its complete samples are counted and their metrics summed.

use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::Path;

use mcap::records::{Record, op};

use super::{MANIFEST_METADATA, Manifest, RecordingError, read};
use crate::outcome::EndRecord;
use ckcm_engine::MetricsAccumulator;

/// The name of the metadata record that holds the end record (key `end_json`), written
/// after the last chunk when a run ends.
pub const END_METADATA: &str = "ckcm.end";

/// The key of the manifest's JSON in the `ckcm.manifest` metadata.
pub(crate) const MANIFEST_KEY: &str = "manifest_json";
/// The key of the end record's JSON in the `ckcm.end` metadata.
pub(crate) const END_KEY: &str = "end_json";

/// Footer record (opcode, length, two offsets and a CRC) plus the closing magic.
const FOOTER_BYTES: u64 = 1 + 8 + 8 + 8 + 4 + 8;
/// Largest record the summary reader accepts (a manifest is a few KiB).
const MAX_RECORD_BYTES: u64 = 1 << 24;

/// A recording's manifest and end, and how many samples it holds.
#[derive(Clone, Debug, PartialEq)]
pub struct RecordingSummary {
    /// What the run was started with.
    pub manifest: Manifest,
    /// How it ended; `None`: the writer never finished (an interrupted run).
    pub end: Option<EndRecord>,
    /// Samples in the file: the end's ticks, or without an end those of every complete
    /// chunk.
    pub samples: u64,
    /// Without an end: the metrics of the complete samples (with one, the end's).
    pub recovered_metrics: Option<MetricsAccumulator<2>>,
}

/// The summary of the recording at `path`: from its end records when it has them,
/// else by reading it whole (a cut file yields its complete samples).
pub fn summarize(path: &Path) -> Result<RecordingSummary, RecordingError> {
    if let Some(summary) = from_metadata(path)? {
        return Ok(summary);
    }
    let recording = read(path)?;
    let (samples, recovered_metrics) = match &recording.end {
        Some(end) => (end.ticks, None),
        None => {
            let mut metrics = MetricsAccumulator::new();
            recording.samples.iter().for_each(|s| metrics.add(s));
            (recording.samples.len() as u64, Some(metrics))
        }
    };
    Ok(RecordingSummary {
        manifest: recording.manifest,
        end: recording.end,
        samples,
        recovered_metrics,
    })
}

/// The summary from the file's metadata records; `None` when the file has no footer,
/// no summary or no `ckcm.end` (the caller then reads the file). An I/O error is one.
fn from_metadata(path: &Path) -> Result<Option<RecordingSummary>, RecordingError> {
    let io = |source| RecordingError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut file = File::open(path).map_err(io)?;
    let len = file.metadata().map_err(io)?.len();
    if len < FOOTER_BYTES {
        return Ok(None);
    }
    let tail = read_at(&mut file, len - FOOTER_BYTES, FOOTER_BYTES).map_err(io)?;
    let (footer, magic) = tail.split_at(tail.len() - mcap::MAGIC.len());
    let Some(Record::Footer(footer)) = parse_records(footer).next() else {
        return Ok(None);
    };
    if magic != mcap::MAGIC || footer.summary_start == 0 {
        return Ok(None);
    }
    let summary_end = len - FOOTER_BYTES;
    // The metadata index group, found through the summary offsets when there are any.
    let (start, end) = match footer.summary_offset_start {
        0 => (footer.summary_start, summary_end),
        offsets_at if offsets_at < summary_end => {
            let offsets = read_span(&mut file, offsets_at, summary_end).map_err(io)?;
            let group = parse_records(&offsets).find_map(|r| match r {
                Record::SummaryOffset(o) if o.group_opcode == op::METADATA_INDEX => Some(o),
                _ => None,
            });
            match group {
                Some(g) => (g.group_start, g.group_start.saturating_add(g.group_length)),
                None => return Ok(None),
            }
        }
        _ => return Ok(None),
    };
    if !(start < end && end <= summary_end) {
        return Ok(None);
    }
    let group = read_span(&mut file, start, end).map_err(io)?;
    let mut manifest_at = None;
    let mut end_at = None;
    for record in parse_records(&group) {
        if let Record::MetadataIndex(index) = record {
            match index.name.as_str() {
                MANIFEST_METADATA => manifest_at = Some((index.offset, index.length)),
                END_METADATA => end_at = Some((index.offset, index.length)),
                _ => {}
            }
        }
    }
    let (Some(manifest_at), Some(end_at)) = (manifest_at, end_at) else {
        return Ok(None);
    };
    let format = |message: String| RecordingError::Format {
        path: path.to_path_buf(),
        message,
    };
    let mut json_of = |(offset, length): (u64, u64), key: &str| -> Result<String, RecordingError> {
        if length > MAX_RECORD_BYTES || offset.saturating_add(length) > summary_end {
            return Err(format(format!(
                "metadata index points outside the file ({key})"
            )));
        }
        let bytes = read_at(&mut file, offset, length).map_err(io)?;
        match parse_records(&bytes).next() {
            Some(Record::Metadata(mut m)) => m
                .metadata
                .remove(key)
                .ok_or_else(|| format(format!("metadata `{}` has no `{key}`", m.name))),
            _ => Err(format(format!(
                "the metadata index's record at {offset} is not a metadata record"
            ))),
        }
    };
    let manifest: Manifest = serde_json::from_str(&json_of(manifest_at, MANIFEST_KEY)?)
        .map_err(|e| format(format!("manifest: {e}")))?;
    let end: EndRecord = serde_json::from_str(&json_of(end_at, END_KEY)?)
        .map_err(|e| format(format!("end record: {e}")))?;
    Ok(Some(RecordingSummary {
        manifest,
        samples: end.ticks,
        end: Some(end),
        recovered_metrics: None,
    }))
}

/// `length` bytes of `file` from `offset`.
fn read_at(file: &mut File, offset: u64, length: u64) -> std::io::Result<Vec<u8>> {
    file.seek(SeekFrom::Start(offset))?;
    let mut bytes = Vec::with_capacity(length as usize);
    file.take(length).read_to_end(&mut bytes)?;
    Ok(bytes)
}

/// The bytes of `file` in [start, end), if the span is of a sane size.
fn read_span(file: &mut File, start: u64, end: u64) -> std::io::Result<Vec<u8>> {
    let length = end.saturating_sub(start).min(MAX_RECORD_BYTES);
    read_at(file, start, length)
}

/// The records of `bytes` (opcode, u64 length, body each), up to the first one cut or
/// malformed.
fn parse_records(bytes: &[u8]) -> impl Iterator<Item = Record<'_>> {
    let mut rest = bytes;
    std::iter::from_fn(move || {
        let (&opcode, after) = rest.split_first()?;
        let length = u64::from_le_bytes(after.get(..8)?.try_into().ok()?);
        let body = after.get(8..)?.get(..usize::try_from(length).ok()?)?;
        rest = &after[8 + body.len()..];
        mcap::parse_record(opcode, body).ok()
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::RecordingWriter;
    use crate::outcome::{EndReason, TimingStats};
    use ckcm_control::LawKind;
    use ckcm_engine::reproduction::{PaperOptions, paper_controller, paper_engine};
    use ckcm_plant_sim::{SimConfig, TrajectorySpec};

    #[test]
    fn a_finished_file_is_summarized_from_its_metadata_and_a_cut_one_by_its_chunks() {
        let (law, duration_s) = (LawKind::TdeLinear, 0.5);
        let options = PaperOptions {
            duration_s,
            ..PaperOptions::default()
        };
        let mut engine = paper_engine(law, &options).unwrap();
        let (plant, path_spec) = (SimConfig::default(), TrajectorySpec::Paper);
        let limit = Some([50.0; 2]);
        let ids = ("run-20260101-000000-000", "lab1", "ctl-7");
        let gains = paper_controller(law, &options);
        let manifest = Manifest::new(
            crate::RunIdentity {
                run_id: String::from(ids.0),
                rig_id: String::from(ids.1),
                rig_kind: crate::RigKind::Simulated,
                controller_id: String::from(ids.2),
                clock: String::from("realtime"),
                started_unix_s: 1.8e9,
            },
            ckcm_engine::RunRecipe {
                controller: gains,
                plant,
                trajectory: path_spec,
                duration_s,
                force_limit_n: limit,
                safety: ckcm_engine::SafetyLimits::unlimited(),
                safe_state: ckcm_engine::SafeState::ZeroForce,
            },
        );
        // The recipe's period and tick count are the engine's.
        assert_eq!(
            (manifest.period_s, manifest.total_ticks),
            (options.period_s, engine.total_ticks())
        );
        let dir = std::env::temp_dir().join(format!("ckcm-summary-{}", std::process::id()));
        std::fs::remove_dir_all(&dir).ok();
        let path = dir.join("whole.mcap");
        let mut writer =
            RecordingWriter::create_with_flush_interval(&path, &manifest, Default::default())
                .unwrap();
        let header_len = std::fs::metadata(&path).unwrap().len() as usize;
        engine.run_to_end(|s| writer.sample(s).unwrap());
        // Where the samples end (each its own chunk, handed to the file): the summary
        // section that `finish` adds can be longer than the samples (the schema is the
        // whole descriptor set), so "amid the samples" is measured here, not as a share
        // of the finished file.
        let samples_end = std::fs::metadata(&path).unwrap().len() as usize;
        let end = EndRecord {
            reason: EndReason::Stopped,
            fault: Some("by test".into()),
            ticks: engine.total_ticks(),
            metrics: engine.metrics().summary(),
            timing: TimingStats::default(),
            halt: None,
            saturated_ticks: [1, 2],
            updates: 3,
            controller: None,
            link: None,
            recording_error: None,
        };
        writer.finish(&end).unwrap();
        // The fast path answers: the same as reading the whole file.
        let fast = from_metadata(&path)
            .unwrap()
            .expect("a finished file has ckcm.end");
        assert_eq!((&fast.manifest, fast.end.as_ref()), (&manifest, Some(&end)));
        assert_eq!(fast, summarize(&path).unwrap());
        assert_eq!(fast.samples, engine.total_ticks());
        // Cut amid the samples: no footer, so the chunks are read and counted.
        let whole = std::fs::read(&path).unwrap();
        let cut = dir.join("cut.mcap");
        std::fs::write(&cut, &whole[..(header_len + samples_end) / 2]).unwrap();
        assert_eq!(from_metadata(&cut).unwrap(), None);
        let back = read(&cut).unwrap();
        let summary = summarize(&cut).unwrap();
        assert_eq!(summary.end, None);
        assert_eq!(summary.samples, back.samples.len() as u64);
        assert!(summary.samples > 0 && summary.samples < engine.total_ticks());
        let mut metrics = MetricsAccumulator::new();
        back.samples.iter().for_each(|s| metrics.add(s));
        assert_eq!(
            summary.recovered_metrics.map(|m| m.summary()),
            Some(metrics.summary())
        );
        // Not a recording at all: an error, not a summary.
        let junk = dir.join("junk.mcap");
        std::fs::write(&junk, b"not an mcap file").unwrap();
        assert!(summarize(&junk).is_err());
        std::fs::remove_dir_all(&dir).ok();
    }
}
