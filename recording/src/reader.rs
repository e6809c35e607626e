//! Reads a recording back incrementally: [`RecordingReader`] walks the file front to
//! back, one record at a time, so neither the summary nor the footer is needed, and
//! holds at most one chunk (its compressed bytes and its decompressed records, each
//! ≤ about 1 MiB) whatever the file's size. A file cut short (a killed daemon, a full
//! disk) yields every item of every complete chunk; a chunk is checked against its CRC
//! before any of its messages is handed out. A file that is still being written can be
//! followed with [`RecordingReader::resume`]. [`read`] loads a whole recording.

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::{BufReader, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use mcap::records::{Record, op};
use prost::Message as _;
use serde::Deserialize;

use super::sample_from_proto;
use super::{EVENTS_TOPIC, Event, Manifest, Recording, RecordingError, SAMPLES_TOPIC};
use ckcm_engine::Sample;
use ckcm_proto::v1 as pb;

/// The largest record (or decompressed chunk) the reader accepts: far above what the
/// writer makes (its chunks end at 1 MiB), so a corrupt length cannot make it allocate
/// gigabytes.
const RECORD_LIMIT: u64 = 16 << 20;

/// An MCAP record's opcode and length: 1 + 8 bytes.
const RECORD_HEADER: usize = 9;

/// What a channel of the file carries.
#[derive(Clone, Copy)]
enum Topic {
    Samples,
    Events,
}

/// One event of the `/events` channel as the file has it: its kind and tick, and the
/// JSON object itself, so kinds this build does not know pass through unchanged.
#[derive(Clone, Debug, PartialEq)]
pub struct RecordedEvent {
    /// `manifest`, `update`, `halt`, `end`, or a later kind.
    pub kind: String,
    /// The tick it takes effect at.
    pub tick: u64,
    /// The whole event, compact JSON on one line, as written.
    pub json: String,
}

/// The part of an event the reader looks at.
#[derive(Deserialize)]
struct EventHead {
    kind: String,
    tick: u64,
}

/// One item of a recording, in file (and tick) order.
#[derive(Clone, Debug, PartialEq)]
pub enum RecordingItem {
    /// One tick's sample.
    Sample(Sample<2>),
    /// An event after the manifest (updates, halts, the end, later kinds).
    Event(RecordedEvent),
}

/// Where the reader stands in the file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Position {
    /// Records follow.
    Reading,
    /// The file ends inside a record (or between records, before the summary): cut
    /// short, or still being written ([`RecordingReader::resume`] reads on).
    Cut,
    /// The data section ended: the writer finished the file.
    Finished,
    /// An error was returned; nothing more is read.
    Failed,
}

/// Reads a recording one item at a time (see the module docs); an `Iterator` of
/// [`RecordingItem`]s after the manifest.
pub struct RecordingReader {
    walker: Walker,
    manifest: Manifest,
    manifest_event: RecordedEvent,
}

/// The custom-law modules read so far, by SHA-256 (each checked against its digest).
type LawModules = BTreeMap<String, Vec<u8>>;

/// The file walked record by record, chunk by chunk.
struct Walker {
    path: PathBuf,
    file: BufReader<File>,
    /// Bytes from the file's start to the end of the last whole record consumed.
    offset: u64,
    /// One record's body as read from the file (a chunk: its compressed bytes).
    record: Vec<u8>,
    /// The current chunk's records, decompressed, and where the next one starts.
    chunk: Vec<u8>,
    chunk_pos: usize,
    decompressor: zstd::bulk::Decompressor<'static>,
    topics: HashMap<u16, Topic>,
    position: Position,
    /// The custom-law modules of the attachments read so far.
    law_modules: LawModules,
}

impl RecordingReader {
    /// Opens `path` and reads up to its manifest (the first event); the items after it
    /// are read as [`Iterator::next`] asks.
    pub fn open(path: &Path) -> Result<Self, RecordingError> {
        let io = |source| RecordingError::Io {
            path: path.to_path_buf(),
            source,
        };
        let mut file = BufReader::with_capacity(1 << 16, File::open(path).map_err(io)?);
        let mut magic = [0u8; 8];
        // A file cut inside its magic has no chunk either: it has no manifest.
        if file.read_exact(&mut magic).is_ok() && magic != mcap::MAGIC {
            return Err(format_error(path, "not an MCAP file (bad magic)".into()));
        }
        let mut walker = Walker {
            path: path.to_path_buf(),
            file,
            offset: magic.len() as u64,
            record: Vec::new(),
            chunk: Vec::new(),
            chunk_pos: 0,
            decompressor: zstd::bulk::Decompressor::new().map_err(io)?,
            topics: HashMap::new(),
            position: Position::Reading,
            law_modules: LawModules::new(),
        };
        match walker.next_message()? {
            Some(Message::Event(event)) if event.kind == "manifest" => {
                let Event::Manifest { manifest, .. } = serde_json::from_str(&event.json)
                    .map_err(|e| format_error(path, format!("manifest event: {e}")))?
                else {
                    return Err(format_error(path, "malformed manifest event".into()));
                };
                Ok(RecordingReader {
                    walker,
                    manifest: *manifest,
                    manifest_event: event,
                })
            }
            Some(_) => Err(format_error(path, "a message before the manifest".into())),
            None => Err(format_error(
                path,
                "no manifest event (not a ckcm recording, or cut before its first chunk)".into(),
            )),
        }
    }

    /// The run's manifest.
    pub fn manifest(&self) -> &Manifest {
        &self.manifest
    }

    /// The manifest event as the file holds it (the first line of a JSON Lines export).
    pub fn manifest_event(&self) -> &RecordedEvent {
        &self.manifest_event
    }

    /// The custom-law modules read so far (attachments come before the samples that use
    /// them: after the manifest, or before a swap's update event), by SHA-256.
    pub fn law_modules(&self) -> &BTreeMap<String, Vec<u8>> {
        &self.walker.law_modules
    }

    /// Whether the writer finished the file (its data section ended); `false` while
    /// items remain, and at the end of a file cut short or still being written.
    pub fn is_finished(&self) -> bool {
        self.walker.position == Position::Finished
    }

    /// Bytes the reader's buffers hold (allocated capacity): one record and one
    /// decompressed chunk, plus the file buffer; bounded by the largest chunk read,
    /// never by the file's size.
    pub fn buffer_bytes(&self) -> usize {
        let w = &self.walker;
        w.record.capacity() + w.chunk.capacity() + w.file.capacity()
    }

    /// Reads on after the end of a file that is still being written: goes back to the
    /// end of the last whole record, so a record that was cut is read again whole.
    pub fn resume(&mut self) -> Result<(), RecordingError> {
        self.walker.resume()
    }
}

impl Walker {
    fn resume(&mut self) -> Result<(), RecordingError> {
        if self.position == Position::Cut {
            self.file
                .seek(SeekFrom::Start(self.offset))
                .map_err(|source| RecordingError::Io {
                    path: self.path.clone(),
                    source,
                })?;
            self.position = Position::Reading;
        }
        Ok(())
    }

    /// The next sample or event of the file, or `None` at its end (or its cut).
    fn next_message(&mut self) -> Result<Option<Message>, RecordingError> {
        loop {
            if self.chunk_pos < self.chunk.len() {
                let rest = &self.chunk[self.chunk_pos..];
                let Some((opcode, len)) = record_header(rest) else {
                    return Err(self.format("a chunk ends inside a record header".into()));
                };
                let end = RECORD_HEADER + len;
                if rest.len() < end {
                    return Err(self.format("a chunk ends inside a record".into()));
                }
                let (start, stop) = (self.chunk_pos + RECORD_HEADER, self.chunk_pos + end);
                self.chunk_pos += end;
                let body = std::mem::take(&mut self.chunk);
                let message = self.inner_record(opcode, &body[start..stop]);
                self.chunk = body;
                match message? {
                    Some(message) => return Ok(Some(message)),
                    None => continue,
                }
            }
            if self.position != Position::Reading {
                return Ok(None);
            }
            let mut header = [0u8; RECORD_HEADER];
            if self.file.read_exact(&mut header).is_err() {
                self.position = Position::Cut;
                return Ok(None);
            }
            let (opcode, len) = record_header(&header).expect("9 bytes");
            if len as u64 > RECORD_LIMIT {
                return Err(self.format(format!(
                    "a record of {len} bytes (opcode {opcode:#04x}) is larger than any ckcm writes"
                )));
            }
            if opcode == op::DATA_END || opcode == op::FOOTER {
                self.position = Position::Finished;
                return Ok(None);
            }
            self.record.clear();
            self.record.reserve_exact(len);
            let read = (&mut self.file)
                .take(len as u64)
                .read_to_end(&mut self.record)
                .map_err(|source| RecordingError::Io {
                    path: self.path.clone(),
                    source,
                })?;
            if read < len {
                // Cut inside this record: what came before stands.
                self.position = Position::Cut;
                return Ok(None);
            }
            self.offset += (RECORD_HEADER + len) as u64;
            if opcode == op::CHUNK {
                self.load_chunk()?;
                // A reader waiting on its consumer then holds one chunk, not two copies.
                self.record = Vec::new();
            } else {
                let body = std::mem::take(&mut self.record);
                let message = self.inner_record(opcode, &body);
                self.record = body;
                if let Some(message) = message? {
                    return Ok(Some(message));
                }
            }
        }
    }

    /// Decompresses the chunk in `record` into `chunk` and checks its CRC.
    fn load_chunk(&mut self) -> Result<(), RecordingError> {
        let Record::Chunk { header, data } = mcap::parse_record(op::CHUNK, &self.record)
            .map_err(|e| self.format(format!("chunk at byte {}: {e}", self.offset)))?
        else {
            return Err(self.format("a chunk record that is not a chunk".into()));
        };
        if header.uncompressed_size > RECORD_LIMIT {
            return Err(self.format(format!(
                "a chunk of {} bytes is larger than any ckcm writes",
                header.uncompressed_size
            )));
        }
        self.chunk.clear();
        self.chunk_pos = 0;
        self.chunk.reserve_exact(header.uncompressed_size as usize);
        match header.compression.as_str() {
            "" => self.chunk.extend_from_slice(&data),
            "zstd" => {
                self.decompressor
                    .decompress_to_buffer(&data, &mut self.chunk)
                    .map_err(|e| RecordingError::Format {
                        path: self.path.clone(),
                        message: format!("chunk at byte {}: zstd: {e}", self.offset),
                    })?;
            }
            other => {
                return Err(self.format(format!("chunk compression `{other}` is not supported")));
            }
        }
        let calculated = crc32fast::hash(&self.chunk);
        if self.chunk.len() as u64 != header.uncompressed_size
            || (header.uncompressed_crc != 0 && calculated != header.uncompressed_crc)
        {
            self.chunk.clear();
            return Err(self.format(format!(
                "chunk ending at byte {} fails its size or CRC check",
                self.offset
            )));
        }
        Ok(())
    }

    /// A custom law's module attachment is kept, checked against its digest and the
    /// store's cap; other attachments are skipped.
    fn law_module(&mut self, body: &[u8]) -> Result<(), RecordingError> {
        let Record::Attachment { header, data, .. } = mcap::parse_record(op::ATTACHMENT, body)
            .map_err(|e| self.format(format!("attachment: {e}")))?
        else {
            return Ok(());
        };
        let Some(sha256) = header.name.strip_prefix(crate::LAW_MODULE_ATTACHMENT) else {
            return Ok(());
        };
        let actual = ckcm_custom_law::sha256_hex(&data);
        if actual != sha256 {
            return Err(self.format(format!(
                "law module attachment `{}`: its bytes' SHA-256 is {actual}",
                header.name
            )));
        }
        if !self.law_modules.contains_key(sha256)
            && self.law_modules.len() >= ckcm_custom_law::MAX_STORED_MODULES
        {
            return Err(self.format(format!(
                "more than {} law modules",
                ckcm_custom_law::MAX_STORED_MODULES
            )));
        }
        self.law_modules
            .insert(sha256.to_owned(), data.into_owned());
        Ok(())
    }

    /// A channel is noted; a message of a known channel becomes a [`Message`].
    fn inner_record(&mut self, opcode: u8, body: &[u8]) -> Result<Option<Message>, RecordingError> {
        if opcode == op::ATTACHMENT {
            self.law_module(body)?;
            return Ok(None);
        }
        if opcode != op::CHANNEL && opcode != op::MESSAGE {
            return Ok(None);
        }
        match mcap::parse_record(opcode, body).map_err(|e| self.format(e.to_string()))? {
            Record::Channel(channel) => {
                let topic = match channel.topic.as_str() {
                    SAMPLES_TOPIC => Topic::Samples,
                    EVENTS_TOPIC => Topic::Events,
                    _ => return Ok(None),
                };
                self.topics.insert(channel.id, topic);
                Ok(None)
            }
            Record::Message { header, data } => match self.topics.get(&header.channel_id) {
                Some(Topic::Samples) => {
                    let sample = pb::Sample::decode(data.as_ref())
                        .map_err(|e| e.to_string())
                        .and_then(|m| sample_from_proto(&m).map_err(|e| e.to_string()))
                        .map_err(|e| self.format(format!("sample {}: {e}", header.sequence)))?;
                    Ok(Some(Message::Sample(sample)))
                }
                Some(Topic::Events) => {
                    let json = String::from_utf8(data.into_owned())
                        .map_err(|e| self.format(format!("event: {e}")))?;
                    let head: EventHead = serde_json::from_str(&json)
                        .map_err(|e| self.format(format!("event: {e}")))?;
                    Ok(Some(Message::Event(RecordedEvent {
                        kind: head.kind,
                        tick: head.tick,
                        json,
                    })))
                }
                None => Ok(None),
            },
            _ => Ok(None),
        }
    }

    fn format(&self, message: String) -> RecordingError {
        format_error(&self.path, message)
    }
}

/// A sample or an event, before the manifest is known.
enum Message {
    Sample(Sample<2>),
    Event(RecordedEvent),
}

impl Iterator for RecordingReader {
    type Item = Result<RecordingItem, RecordingError>;

    fn next(&mut self) -> Option<Self::Item> {
        let w = &mut self.walker;
        if w.position == Position::Failed {
            return None;
        }
        let item = match w.next_message() {
            Ok(None) => return None,
            Ok(Some(Message::Sample(s))) => Ok(RecordingItem::Sample(s)),
            Ok(Some(Message::Event(e))) if e.kind == "manifest" => {
                Err(w.format("a second manifest".into()))
            }
            Ok(Some(Message::Event(e))) => Ok(RecordingItem::Event(e)),
            Err(e) => Err(e),
        };
        if item.is_err() {
            w.position = Position::Failed;
            w.chunk = Vec::new();
            w.chunk_pos = 0;
        }
        Some(item)
    }
}

/// The opcode and body length at the start of `bytes`, if it holds a record header.
fn record_header(bytes: &[u8]) -> Option<(u8, usize)> {
    let header = bytes.get(..RECORD_HEADER)?;
    let len = u64::from_le_bytes(header[1..].try_into().ok()?);
    Some((header[0], usize::try_from(len).unwrap_or(usize::MAX)))
}

fn format_error(path: &Path, message: String) -> RecordingError {
    RecordingError::Format {
        path: path.to_path_buf(),
        message,
    }
}

/// Reads a whole recording: its manifest, every sample of every complete chunk in file
/// order, and the end record if the writer finished. (It holds every sample: for long
/// recordings iterate a [`RecordingReader`] instead.)
pub fn read(path: &Path) -> Result<Recording, RecordingError> {
    let mut reader = RecordingReader::open(path)?;
    let mut samples = Vec::new();
    let mut events = Vec::new();
    let mut end = None;
    for item in reader.by_ref() {
        match item? {
            RecordingItem::Sample(s) => samples.push(s),
            RecordingItem::Event(e) => match serde_json::from_str(&e.json)
                .map_err(|err| format_error(path, format!("{} event: {err}", e.kind)))?
            {
                Event::End { end: e, .. } => end = Some(*e),
                Event::Manifest { .. } => {
                    return Err(format_error(path, "a second manifest".into()));
                }
                Event::Other => {}
                event => events.push(event),
            },
        }
    }
    Ok(Recording {
        manifest: reader.manifest,
        samples,
        events,
        end,
        law_modules: reader.walker.law_modules,
    })
}

#[cfg(test)]
#[path = "reader_tests.rs"]
mod tests;
