//! ckcm's run recordings (the `ckcm-recording` crate): one MCAP file per run (`runs/RUN.mcap`) — protobuf `ckcm.v1.Sample`
//! messages on `/samples`, JSON events (the start manifest, every accepted controller
//! update, a halt, the end record) on `/events`, the manifest also as `ckcm.manifest`
//! metadata — plus reading them back, CSV export and the replay of a simulated run
//! ([`replay`]). docs/recordings.md describes the layout for readers outside ckcm.
//!
//! Samples are protobuf doubles, so a sample read back equals the sample the loop
//! produced, bit for bit, NaN and infinities included. The JSON events write floats in
//! shortest round-trip form; a non-finite metric is `null` and reads back as NaN.

mod csv;
mod jsonl;
pub mod outcome;
mod proto;
mod reader;
pub mod replay;
mod summary;
mod writer;

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use crate::outcome::EndRecord;
use ckcm_engine::{Halt, RunLimits, RunRecipe, Sample, SetupError, SimulatedEngine};

pub use self::csv::{CSV_HEADER, CSV_REMOTE_HEADER, csv_header, csv_line};
pub use self::jsonl::{push_jsonl_event, push_jsonl_item, push_jsonl_sample};
pub use self::proto::{SampleDecodeError, fill_proto, sample_from_proto, sample_to_proto};
pub use self::reader::{RecordedEvent, RecordingItem, RecordingReader, read};
pub use self::summary::{END_METADATA, RecordingSummary, summarize};
pub use self::writer::{DEFAULT_FLUSH_INTERVAL, LAW_MODULE_ATTACHMENT, RecordingWriter, write};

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
/// metadata. It is the run's identity and its [`RunRecipe`] (everything the engine was
/// built from: [`Manifest::engine`] rebuilds it), so a simulated run can be re-simulated
/// from its recording. Both are flattened: the JSON is the one versions 2 to 4 wrote.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// Always [`FORMAT`].
    pub format: String,
    /// Format version ([`FORMAT_VERSION`]).
    pub version: u32,
    /// Software that wrote it.
    pub software: String,
    /// Which run this is: its id, rig, rig kind, controller id, clock and start.
    #[serde(flatten)]
    pub identity: RunIdentity,
    /// A remote rig's terms of the run's session (version 4; `None` on a simulated rig):
    /// what the rig agreed to in its WELCOME and what the run therefore used.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub link: Option<LinkTerms>,
    /// What the run is: controller, plant, trajectory, length, limits, safe state.
    #[serde(flatten)]
    pub recipe: RunRecipe,
    /// Control period, s (the recipe's controller's).
    pub period_s: f64,
    /// Ticks planned (round(duration / period)).
    pub total_ticks: u64,
}

/// Which run a manifest is of, apart from what it ran ([`RunRecipe`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunIdentity {
    /// Run id.
    pub run_id: String,
    /// Rig id.
    pub rig_id: String,
    /// What drives the rig: `simulated` or `remote` (a version-2 file reads as
    /// `simulated`). Only a simulated rig's run can be re-simulated. The daemon takes it
    /// from the plant the run's engine drives, the one place that knows.
    #[serde(default)]
    pub rig_kind: RigKind,
    /// Controller id.
    pub controller_id: String,
    /// `realtime` or `accelerated`.
    pub clock: String,
    /// Wall-clock start, seconds since the Unix epoch.
    pub started_unix_s: f64,
}

/// What drives a rig: the one enum of the rig's kind, from the configuration
/// (`[rigs.ID] kind`) to the manifest (`rig_kind`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RigKind {
    /// The in-process simulated 2-DOF CKCM.
    #[default]
    Simulated,
    /// A rig behind the UDP rig protocol (docs/rig-protocol.md).
    Remote,
}

impl RigKind {
    /// Its name in the configuration and the manifest: `simulated` or `remote`.
    pub fn name(self) -> &'static str {
        match self {
            RigKind::Simulated => RIG_KIND_SIMULATED,
            RigKind::Remote => "remote",
        }
    }
}

impl std::fmt::Display for RigKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The name of the rig kind of a run on the in-process simulated CKCM.
pub const RIG_KIND_SIMULATED: &str = "simulated";

/// What a remote rig's session agreed to, as the run used it (docs/rig-protocol.md §2,
/// WELCOME).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LinkTerms {
    /// `lockstep` or `rig_clocked`.
    pub mode: crate::outcome::LinkMode,
    /// The control period the session runs at, ns.
    pub period_ns: u32,
    /// N: the WELCOME's `max_missed_in_row`, the one both sides applied (the rig latches
    /// after N periods without a command, the daemon ends the run after N missing states).
    pub max_missed_in_row: u16,
    /// The rig's own actuator limit per joint, N (WELCOME). The run's `force_limit_n` is
    /// the smaller of it and the daemon's, per joint.
    #[serde(with = "bounds2")]
    pub rig_force_limit_n: [f64; 2],
    /// Whether the rig measures velocities (WELCOME capability bit 0).
    pub rig_measures_velocity: bool,
    /// Where the laws' joint velocity came from: `measured` (the rig's STATEs) or
    /// `difference` (the backward difference of positions: the rig measures none, or the
    /// controller asked for it).
    pub velocity_source: ckcm_control::params::VelocitySource,
}

/// A pair of floats that reads back exactly, ±∞ and NaN included (each as
/// `ckcm_engine::json_float::bound` writes it).
mod bounds2 {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    #[derive(Serialize, Deserialize)]
    struct Bound(#[serde(with = "ckcm_engine::json_float::bound")] f64);

    pub fn serialize<S: Serializer>(v: &[f64; 2], s: S) -> Result<S::Ok, S::Error> {
        v.map(Bound).serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<[f64; 2], D::Error> {
        Ok(<[Bound; 2]>::deserialize(d)?.map(|b| b.0))
    }
}

/// The format name every manifest carries.
pub const FORMAT: &str = "ckcm-recording";
/// The format version this build writes: 3 added the safety limits and the safe state
/// to the manifest, and the `update` and `halt` events; 4 the rig kind `remote` and a
/// remote rig's `link` terms (versions 2 and 3 are read too).
pub const FORMAT_VERSION: u32 = 4;

impl Manifest {
    /// The manifest of run `identity` made from `recipe`, in this build's format and
    /// version, naming this build as the software that wrote it. The period and the
    /// tick count are the recipe's, as its engine counts them; no link terms (see
    /// [`Manifest::with_link_terms`]).
    pub fn new(identity: RunIdentity, recipe: RunRecipe) -> Self {
        Manifest {
            format: FORMAT.into(),
            version: FORMAT_VERSION,
            software: format!("ckcmd {}", env!("CARGO_PKG_VERSION")),
            identity,
            link: None,
            period_s: recipe.period_s(),
            total_ticks: recipe.total_ticks(),
            recipe,
        }
    }

    /// This manifest with a remote rig's session `terms` recorded, and the plant's
    /// velocity sensor as the rig's. The rig kind is the identity's, never inferred
    /// from the terms.
    pub fn with_link_terms(mut self, terms: Option<LinkTerms>) -> Self {
        if let Some(terms) = terms {
            self.recipe.plant.sensor.measures_velocity = terms.rig_measures_velocity;
            self.link = Some(terms);
        }
        self
    }

    /// The run's limits: its duration, force limit, safety limits and safe state.
    pub fn limits(&self) -> RunLimits<2> {
        self.recipe.limits()
    }

    /// A fresh engine of the run, built the way the daemon built it (same plant,
    /// controller, trajectory and limits, through [`RunRecipe::engine`]).
    pub fn engine(&self) -> Result<SimulatedEngine, SetupError> {
        self.recipe.engine()
    }

    /// [`Manifest::engine`], a custom law's module instantiated by `laws`.
    pub fn engine_with(
        &self,
        laws: &dyn ckcm_control::ExternalLawSource,
    ) -> Result<SimulatedEngine, SetupError> {
        self.recipe
            .engine_on_with(self.recipe.simulated_plant()?, laws)
    }
}

/// An accepted mid-run controller update, as the `/events` channel records it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct UpdateEvent {
    /// The first tick computed with the new parameters.
    pub tick: u64,
    /// Who asked: the token's name, or `anonymous`.
    pub caller: String,
    /// The whole new law, gains and options.
    pub controller: ckcm_control::ControllerConfig,
    /// 1 for the run's first update, 2 for the next, …
    pub sequence: u64,
}

/// One message of the `/events` channel, as JSON: `{"kind": "manifest", "tick": 0,
/// "manifest": {…}}`, `{"kind": "update", "tick": T, "caller": …, "controller": {…},
/// "sequence": n}`, `{"kind": "halt", "tick": T, "halt": {…}}`, `{"kind": "end", "tick":
/// N, "end": {…}}`. Built and dropped one at a time, so variant sizes don't matter.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Event {
    /// What the run was started with.
    Manifest {
        /// Always 0.
        tick: u64,
        /// The manifest.
        manifest: Box<Manifest>,
    },
    /// A controller update the loop took at `tick`.
    Update(UpdateEvent),
    /// The safe state was applied at `tick` (a limit trip, or a cause from outside: a
    /// stop, an e-stop, a lapsed heartbeat…); written before the end event.
    Halt {
        /// The halt tick (= `halt.tick`).
        tick: u64,
        /// The halt record.
        halt: Halt,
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

/// The JSON Schema of [`Event`], the `/events` channel's schema data (the live view's
/// events channels carry it too).
pub const EVENT_JSON_SCHEMA: &str = r#"{"$schema":"https://json-schema.org/draft/2020-12/schema","title":"ckcm.v1.RecordingEvent","type":"object","properties":{"kind":{"type":"string","description":"manifest | update | halt | end (later builds add more)"},"tick":{"type":"integer","description":"the tick the event takes effect at"},"manifest":{"type":"object","description":"kind manifest: what the run was started with"},"caller":{"type":"string","description":"kind update: who asked (token name or anonymous)"},"controller":{"type":"object","description":"kind update: the whole new law, gains and options"},"sequence":{"type":"integer","description":"kind update: 1, 2, … in the run"},"halt":{"type":"object","description":"kind halt: rule, tick, trigger_tick, joint, value, bound"},"end":{"type":"object","description":"kind end: reason, fault, ticks, metrics, timing, halt"}},"required":["kind","tick"]}"#;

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
    /// The `update` and `halt` events, in file order (the manifest and the end have
    /// their own fields).
    pub events: Vec<Event>,
    /// The end event; `None` if the writer never finished (the daemon was killed).
    pub end: Option<EndRecord>,
    /// The custom-law modules the run used (at its start or swapped in), by SHA-256:
    /// what a replay runs (at most [`ckcm_custom_law::MAX_STORED_MODULES`]).
    pub law_modules: std::collections::BTreeMap<String, Vec<u8>>,
}

impl Recording {
    /// The controller updates the run took, in file order.
    pub fn updates(&self) -> impl Iterator<Item = &UpdateEvent> {
        self.events.iter().filter_map(|e| match e {
            Event::Update(u) => Some(u),
            _ => None,
        })
    }

    /// The halt event, if the run had one.
    pub fn halt(&self) -> Option<Halt> {
        self.events.iter().find_map(|e| match e {
            Event::Halt { halt, .. } => Some(*halt),
            _ => None,
        })
    }
}

#[cfg(test)]
mod tests;
