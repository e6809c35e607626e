//! Writes one run's MCAP file: created new (never over an existing file), the schemas,
//! channels, manifest event and metadata first and flushed, then zstd chunks of samples,
//! each chunk ended and written whole at least every flush interval, so a killed daemon
//! leaves a file whose every complete chunk reads back, with the update and halt events
//! between them; then the end event, the summary and a sync.

use std::collections::BTreeMap;
use std::fs::{File, OpenOptions};
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use mcap::Attachment;
use mcap::records::{MessageHeader, Metadata};
use prost::Message as _;

use super::{
    EVENT_JSON_SCHEMA, EVENT_SCHEMA, EVENTS_TOPIC, Event, MANIFEST_METADATA, Manifest, Recording,
    RecordingError, SAMPLE_SCHEMA, SAMPLES_TOPIC, UpdateEvent, fill_proto,
};
use crate::outcome::EndRecord;
use crate::summary::{END_KEY, END_METADATA};
use ckcm_engine::{Halt, Sample};

/// The name of a custom law's module attachment: this prefix, then its SHA-256.
pub const LAW_MODULE_ATTACHMENT: &str = "ckcm.law_module/";

/// How long samples may wait in memory before their chunk is written, unless the
/// daemon's `recording.flush_interval_ms` says otherwise.
pub const DEFAULT_FLUSH_INTERVAL: Duration = Duration::from_millis(100);

/// Largest uncompressed chunk: a chunk also ends when it reaches this size (an
/// accelerated run fills one in a few milliseconds).
const CHUNK_BYTES: u64 = 1 << 20;

/// Writes one run's recording.
pub struct RecordingWriter {
    path: PathBuf,
    out: mcap::Writer<BufWriter<File>>,
    samples_channel: u16,
    events_channel: u16,
    /// The first tick's log time, ns since the Unix epoch.
    start_ns: u64,
    /// The control period, s: an event's time is its tick's.
    period_s: f64,
    flush_interval: Duration,
    last_flush: Instant,
    /// The last sample's run time, s: the end event's time.
    last_t_s: f64,
    /// Reused for every sample's encoding: the message and its bytes.
    message: ckcm_proto::v1::Sample,
    buffer: Vec<u8>,
    written: u64,
}

impl RecordingWriter {
    /// Creates `path` (refusing one that exists) with the manifest, flushing a chunk at
    /// least every [`DEFAULT_FLUSH_INTERVAL`].
    pub fn create(path: &Path, manifest: &Manifest) -> Result<Self, RecordingError> {
        Self::create_with_flush_interval(path, manifest, DEFAULT_FLUSH_INTERVAL)
    }

    /// Creates `path` (refusing one that exists: a recording is never overwritten) and
    /// writes the schemas, the channels, the manifest event and metadata, flushed to the
    /// file before any sample; samples then reach the file at least every
    /// `flush_interval`.
    pub fn create_with_flush_interval(
        path: &Path,
        manifest: &Manifest,
        flush_interval: Duration,
    ) -> Result<Self, RecordingError> {
        let io = |source| RecordingError::Io {
            path: path.to_path_buf(),
            source,
        };
        let mcap_error = |e| RecordingError::mcap(path, e);
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(io)?;
        }
        let file = OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(path)
            .map_err(io)?;
        let options = mcap::WriteOptions::new()
            .profile("")
            .library(format!("ckcmd {}", env!("CARGO_PKG_VERSION")))
            .compression(Some(mcap::Compression::Zstd))
            .compression_level(COMPRESSION_LEVEL)
            // One thread: the drain thread's own; compression must not take the run's cores.
            .compression_threads(0)
            .chunk_size(Some(CHUNK_BYTES))
            // Chunks built in memory and written whole: a kill leaves no half chunk.
            .disable_seeking(true);
        let mut out = options
            .create(BufWriter::with_capacity(1 << 16, file))
            .map_err(mcap_error)?;
        let sample_schema = out
            .add_schema(SAMPLE_SCHEMA, "protobuf", ckcm_proto::FILE_DESCRIPTOR_SET)
            .map_err(mcap_error)?;
        let event_schema = out
            .add_schema(EVENT_SCHEMA, "jsonschema", EVENT_JSON_SCHEMA.as_bytes())
            .map_err(mcap_error)?;
        let samples_channel = out
            .add_channel(sample_schema, SAMPLES_TOPIC, "protobuf", &BTreeMap::new())
            .map_err(mcap_error)?;
        let events_channel = out
            .add_channel(event_schema, EVENTS_TOPIC, "json", &BTreeMap::new())
            .map_err(mcap_error)?;
        let manifest_json = serde_json::to_string(manifest).map_err(|e| io(e.into()))?;
        out.write_metadata(&Metadata {
            name: MANIFEST_METADATA.into(),
            metadata: BTreeMap::from([
                ("run_id".into(), manifest.identity.run_id.clone()),
                ("rig_id".into(), manifest.identity.rig_id.clone()),
                (
                    "controller_id".into(),
                    manifest.identity.controller_id.clone(),
                ),
                ("clock".into(), manifest.identity.clock.clone()),
                ("software".into(), manifest.software.clone()),
                ("format".into(), manifest.format.clone()),
                ("version".into(), manifest.version.to_string()),
                ("manifest_json".into(), manifest_json),
            ]),
        })
        .map_err(mcap_error)?;
        let mut writer = RecordingWriter {
            path: path.to_path_buf(),
            out,
            samples_channel,
            events_channel,
            start_ns: seconds_to_ns(manifest.identity.started_unix_s),
            period_s: manifest.period_s,
            flush_interval,
            last_flush: Instant::now(),
            last_t_s: 0.0,
            message: ckcm_proto::v1::Sample::default(),
            buffer: Vec::with_capacity(256),
            written: 0,
        };
        writer.event(
            0,
            0.0,
            &Event::Manifest {
                tick: 0,
                manifest: Box::new(manifest.clone()),
            },
        )?;
        writer.flush()?;
        Ok(writer)
    }

    /// Log time of run time `t_s`: the run's wall-clock start plus `t_s` (simulated time
    /// for an accelerated run, so its timeline reads in run seconds too).
    fn log_time(&self, t_s: f64) -> u64 {
        self.start_ns.saturating_add(seconds_to_ns(t_s))
    }

    fn event(&mut self, tick: u64, t_s: f64, event: &Event) -> Result<(), RecordingError> {
        let json = serde_json::to_vec(event).map_err(|e| RecordingError::Io {
            path: self.path.clone(),
            source: e.into(),
        })?;
        let time = self.log_time(t_s);
        self.out
            .write_to_known_channel(
                &MessageHeader {
                    channel_id: self.events_channel,
                    // The sequence is a u32 in MCAP: ticks wrap after 49 days at 1 kHz.
                    sequence: tick as u32,
                    log_time: time,
                    publish_time: time,
                },
                &json,
            )
            .map_err(|e| RecordingError::mcap(&self.path, e))
    }

    /// The run time of `tick`, s, computed as the engine computes a sample's `t_s`, so
    /// an event's log time equals its tick's sample's.
    fn tick_time(&self, tick: u64) -> f64 {
        tick as f64 * self.period_s
    }

    /// Records a controller update the loop took; the drain writes it before its tick's
    /// sample.
    pub fn event_update(&mut self, update: &UpdateEvent) -> Result<(), RecordingError> {
        self.event(
            update.tick,
            self.tick_time(update.tick),
            &Event::Update(update.clone()),
        )
    }

    /// Records a custom law's module (its bytes, named by their SHA-256) as an MCAP
    /// attachment, so that a replay runs the same module: the daemon writes each module
    /// of the run's controller right after [`RecordingWriter::create`], and a module a
    /// swap brings in before the update event of `tick`. Ends the current chunk.
    pub fn law_module(
        &mut self,
        tick: u64,
        sha256: &str,
        bytes: &[u8],
    ) -> Result<(), RecordingError> {
        let time = self.log_time(self.tick_time(tick));
        self.out
            .attach(&Attachment {
                log_time: time,
                create_time: time,
                name: format!("{LAW_MODULE_ATTACHMENT}{sha256}"),
                media_type: "application/wasm".into(),
                data: std::borrow::Cow::Borrowed(bytes),
            })
            .map_err(|e| RecordingError::mcap(&self.path, e))
    }

    /// Records a halt (the safe state applied at `halt.tick`); written before the end.
    pub fn event_halt(&mut self, halt: &Halt) -> Result<(), RecordingError> {
        self.event(
            halt.tick,
            self.tick_time(halt.tick),
            &Event::Halt {
                tick: halt.tick,
                halt: *halt,
            },
        )
    }

    /// Ends the current chunk and hands it to the file.
    fn flush(&mut self) -> Result<(), RecordingError> {
        self.last_flush = Instant::now();
        self.out
            .flush()
            .map_err(|e| RecordingError::mcap(&self.path, e))
    }

    /// Appends one sample; ends the chunk when the flush interval has passed since the
    /// last one was written (the drain thread calls this for every sample it moves).
    pub fn sample(&mut self, sample: &Sample<2>) -> Result<(), RecordingError> {
        fill_proto(sample, &mut self.message);
        self.buffer.clear();
        self.message
            .encode(&mut self.buffer)
            .expect("a Vec grows to fit");
        let time = self.log_time(sample.t_s);
        self.out
            .write_to_known_channel(
                &MessageHeader {
                    channel_id: self.samples_channel,
                    sequence: sample.tick as u32,
                    log_time: time,
                    publish_time: time,
                },
                &self.buffer,
            )
            .map_err(|e| RecordingError::mcap(&self.path, e))?;
        self.written += 1;
        self.last_t_s = sample.t_s;
        if self.last_flush.elapsed() >= self.flush_interval {
            self.flush()?;
        }
        Ok(())
    }

    /// Samples written so far.
    pub fn written(&self) -> u64 {
        self.written
    }

    /// Writes the end event, the end as `ckcm.end` metadata, and the summary, then syncs
    /// the file to disk.
    pub fn finish(mut self, end: &EndRecord) -> Result<PathBuf, RecordingError> {
        self.event(
            end.ticks,
            self.last_t_s,
            &Event::End {
                tick: end.ticks,
                end: Box::new(end.clone()),
            },
        )?;
        // The end again as metadata after the last chunk: the summary's metadata index
        // points at it, so a catalog finds it with a few small reads at the file's end.
        let end_json = serde_json::to_string(end).map_err(|e| RecordingError::Io {
            path: self.path.clone(),
            source: e.into(),
        })?;
        self.out
            .write_metadata(&Metadata {
                name: END_METADATA.into(),
                metadata: BTreeMap::from([(END_KEY.into(), end_json)]),
            })
            .map_err(|e| RecordingError::mcap(&self.path, e))?;
        self.out
            .finish()
            .map_err(|e| RecordingError::mcap(&self.path, e))?;
        let io = |source| RecordingError::Io {
            path: self.path.clone(),
            source,
        };
        let file = self
            .out
            .into_inner()
            .into_inner()
            .map_err(|e| io(e.into_error()))?;
        file.sync_all().map_err(io)?;
        Ok(self.path)
    }
}

/// Writes a whole recording (one read back, or built in memory) to the new file `path`
/// as the daemon would have: the manifest, each update just before the first sample at
/// or after its tick, the halt, and the end event if it has one (without one the file is
/// left as a killed daemon leaves it: every chunk written, no summary).
pub fn write(path: &Path, recording: &Recording) -> Result<(), RecordingError> {
    let mut writer = RecordingWriter::create(path, &recording.manifest)?;
    for (sha256, bytes) in &recording.law_modules {
        writer.law_module(0, sha256, bytes)?;
    }
    let mut updates = recording.updates().peekable();
    for sample in &recording.samples {
        while let Some(update) = updates.next_if(|u| u.tick <= sample.tick) {
            writer.event_update(update)?;
        }
        writer.sample(sample)?;
    }
    for update in updates {
        writer.event_update(update)?;
    }
    if let Some(halt) = recording.halt() {
        writer.event_halt(&halt)?;
    }
    match &recording.end {
        Some(end) => writer.finish(end).map(drop),
        None => writer.flush(),
    }
}

/// zstd level 1. Full-precision doubles barely compress, and the writer is the slow side of
/// an accelerated run (the drain thread's time is the run's): `cargo bench --bench
/// recording`, 20 s paper run, same machine and hour: level 1 213.3 B/sample, writer
/// 28.0 ms, API run 40.9 ms; level 3 205.0 B/sample, writer 33.0 ms, API run 54.3 ms.
/// Level 19 would save 18 B more at 2 s a run (docs/recordings.md, "Size and cost").
const COMPRESSION_LEVEL: u32 = 1;

/// Seconds as whole nanoseconds (0 for a negative or non-finite value).
fn seconds_to_ns(s: f64) -> u64 {
    // `as` saturates: NaN and negatives become 0, huge values u64::MAX.
    (s * 1e9) as u64
}
