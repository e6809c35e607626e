//! ckcm's run recordings (the `ckcm-recording` crate): one MCAP file per run (`runs/RUN.mcap`) — protobuf `ckcm.v1.Sample`
//! messages on `/samples`, JSON events (the start manifest, the end record) on
//! `/events`, the manifest also as `ckcm.manifest` metadata — plus reading them back and
//! CSV export. docs/recordings.md describes the layout for readers outside ckcm.
//!
//! Samples are protobuf doubles, so a sample read back equals the sample the loop
//! produced, bit for bit, NaN and infinities included. The JSON events write floats in
//! shortest round-trip form; a non-finite metric is `null` and reads back as NaN.

mod csv;
mod jsonl;
pub mod outcome;
mod proto;
mod reader;
mod summary;
mod writer;

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use crate::outcome::EndRecord;
use ckcm_engine::Sample;

pub use self::csv::{CSV_HEADER, csv_line};
pub use self::jsonl::{push_jsonl_event, push_jsonl_item, push_jsonl_sample};
pub use self::proto::{SampleDecodeError, fill_proto, sample_from_proto, sample_to_proto};
pub use self::reader::{RecordedEvent, RecordingItem, RecordingReader, read};
pub use self::summary::{END_METADATA, RecordingSummary, summarize};
pub use self::writer::{DEFAULT_FLUSH_INTERVAL, RecordingWriter};

/// The file name extension of a recording.
pub const FILE_EXTENSION: &str = "mcap";
/// The channel of the samples.
pub const SAMPLES_TOPIC: &str = "/samples";
/// The channel of the events.
pub const EVENTS_TOPIC: &str = "/events";
/// The schema (and protobuf message) name of the samples.
pub const SAMPLE_SCHEMA: &str = "ckcm.v1.Sample";
/// The schema name of the events.
pub const EVENT_SCHEMA: &str = "ckcm.v1.RecordingEvent";
/// The name of the metadata record that holds the manifest.
pub const MANIFEST_METADATA: &str = "ckcm.manifest";

/// What a run was started with: the first event of a recording and its `ckcm.manifest`
/// metadata.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// Always [`FORMAT`].
    pub format: String,
    /// Format version ([`FORMAT_VERSION`]).
    pub version: u32,
    /// Software that wrote it.
    pub software: String,
    /// Run id.
    pub run_id: String,
    /// Rig id.
    pub rig_id: String,
    /// Controller id.
    pub controller_id: String,
    /// Law, gains and options.
    pub controller: ckcm_control::ControllerConfig,
    /// Plant model and simulation options.
    pub plant: ckcm_plant_sim::SimConfig,
    /// Desired path.
    pub trajectory: ckcm_plant_sim::TrajectorySpec,
    /// `realtime` or `accelerated`.
    pub clock: String,
    /// Requested run length, s.
    pub duration_s: f64,
    /// Control period, s.
    pub period_s: f64,
    /// Ticks planned.
    pub total_ticks: u64,
    /// Force limit per joint, N (null: none).
    pub force_limit_n: Option<[f64; 2]>,
    /// Wall-clock start, seconds since the Unix epoch.
    pub started_unix_s: f64,
}

/// The format name every manifest carries.
pub const FORMAT: &str = "ckcm-recording";
/// The format version this build writes.
pub const FORMAT_VERSION: u32 = 2;

impl Manifest {
    /// The manifest of one run in this build's format and version, naming this build as
    /// the software that wrote it.
    // One argument per field of the manifest: a parameter struct would be a
    // second copy of `Manifest`, and the format fields are what this constructor owns.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        run_id: &str,
        rig_id: &str,
        controller_id: &str,
        controller: ckcm_control::ControllerConfig,
        plant: ckcm_plant_sim::SimConfig,
        trajectory: ckcm_plant_sim::TrajectorySpec,
        clock: &str,
        duration_s: f64,
        period_s: f64,
        total_ticks: u64,
        force_limit_n: Option<[f64; 2]>,
        started_unix_s: f64,
    ) -> Self {
        Manifest {
            format: FORMAT.into(),
            version: FORMAT_VERSION,
            software: format!("ckcmd {}", env!("CARGO_PKG_VERSION")),
            run_id: run_id.to_owned(),
            rig_id: rig_id.to_owned(),
            controller_id: controller_id.to_owned(),
            controller,
            plant,
            trajectory,
            clock: clock.to_owned(),
            duration_s,
            period_s,
            total_ticks,
            force_limit_n,
            started_unix_s,
        }
    }
}

/// One message of the `/events` channel, as JSON: `{"kind": "manifest", "tick": 0,
/// "manifest": {…}}`, `{"kind": "end", "tick": N, "end": {…}}`. Built and dropped one at
/// a time, so variant sizes don't matter.
#[allow(clippy::large_enum_variant)]
#[derive(Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
enum Event {
    /// What the run was started with.
    Manifest {
        /// Always 0.
        tick: u64,
        /// The manifest.
        manifest: Box<Manifest>,
    },
    /// How the run ended.
    End {
        /// Ticks run.
        tick: u64,
        /// The end record.
        end: Box<EndRecord>,
    },
    /// A kind this build does not know (written by a later one): skipped when reading.
    #[serde(other)]
    Other,
}

/// The JSON Schema of [`Event`], the `/events` channel's schema data.
const EVENT_JSON_SCHEMA: &str = r#"{"$schema":"https://json-schema.org/draft/2020-12/schema","title":"ckcm.v1.RecordingEvent","type":"object","properties":{"kind":{"type":"string","description":"manifest | end (later builds add more)"},"tick":{"type":"integer","description":"the tick the event takes effect at"},"manifest":{"type":"object","description":"kind manifest: what the run was started with"},"end":{"type":"object","description":"kind end: reason, fault, ticks, metrics, timing, halt"}},"required":["kind","tick"]}"#;

/// Recording I/O failed.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    /// The file could not be written or read.
    #[error("recording {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The file is not a ckcm recording, or a record in it is malformed.
    #[error("recording {path}: {message}")]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

impl RecordingError {
    /// An MCAP library error on `path`: an I/O error stays one (a full disk names
    /// itself), anything else is a format error.
    fn mcap(path: &std::path::Path, error: mcap::McapError) -> Self {
        match error {
            mcap::McapError::Io(source) => RecordingError::Io {
                path: path.to_path_buf(),
                source,
            },
            other => RecordingError::Format {
                path: path.to_path_buf(),
                message: other.to_string(),
            },
        }
    }
}

/// A recording read back.
#[derive(Clone, Debug, PartialEq)]
pub struct Recording {
    /// The manifest.
    pub manifest: Manifest,
    /// Every sample, in tick order.
    pub samples: Vec<Sample<2>>,
    /// The end event; `None` if the writer never finished (the daemon was killed).
    pub end: Option<EndRecord>,
}

#[cfg(test)]
mod tests;
