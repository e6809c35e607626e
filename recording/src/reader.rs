//! Reads a recording back: the file is read front to back with MCAP's linear reader, so
//! neither the summary nor the footer is needed, and a file cut short (a killed daemon,
//! a full disk) yields every sample of every complete chunk and no end record.

use std::collections::HashMap;
use std::fs::File;
use std::io::Read;
use std::path::Path;

use mcap::McapError;
use mcap::records::Record;
use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};
use prost::Message as _;

use super::{EVENTS_TOPIC, Event, Recording, RecordingError, SAMPLES_TOPIC, sample_from_proto};
use ckcm_proto::v1 as pb;

/// What a channel of the file carries.
#[derive(Clone, Copy)]
enum Topic {
    Samples,
    Events,
}

/// Reads a whole recording: its manifest, every sample of every complete chunk in file
/// order, and the end record if the writer finished.
pub fn read(path: &Path) -> Result<Recording, RecordingError> {
    let io = |source| RecordingError::Io {
        path: path.to_path_buf(),
        source,
    };
    let format = |message: String| RecordingError::Format {
        path: path.to_path_buf(),
        message,
    };
    let mut file = File::open(path).map_err(io)?;
    // A chunk's CRC is checked before any of its messages is handed out: a chunk the
    // writer never finished is not read at all, rather than read in part.
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default().with_prevalidate_chunk_crcs(true),
    );
    let mut topics = HashMap::new();
    let mut manifest = None;
    let mut samples = Vec::new();
    let mut end = None;
    let mut events = Vec::new();
    while let Some(event) = reader.next_event() {
        let (opcode, data) = match event {
            Ok(LinearReadEvent::ReadRequest(need)) => {
                let read = file.read(reader.insert(need)).map_err(io)?;
                reader.notify_read(read);
                continue;
            }
            Ok(LinearReadEvent::Record { opcode, data }) => (opcode, data),
            // The file ends inside a record: it was cut short; what came before stands.
            Err(McapError::UnexpectedEof) => break,
            Err(McapError::Io(e)) => return Err(io(e)),
            Err(e) => return Err(format(e.to_string())),
        };
        match mcap::parse_record(opcode, data).map_err(|e| format(e.to_string()))? {
            Record::Channel(channel) => {
                let topic = match channel.topic.as_str() {
                    SAMPLES_TOPIC => Topic::Samples,
                    EVENTS_TOPIC => Topic::Events,
                    _ => continue,
                };
                topics.insert(channel.id, topic);
            }
            Record::Message { header, data } => match topics.get(&header.channel_id) {
                Some(Topic::Samples) => {
                    let message = pb::Sample::decode(data.as_ref())
                        .map_err(|e| format(format!("sample {}: {e}", samples.len())))?;
                    let sample = sample_from_proto(&message)
                        .map_err(|e| format(format!("sample {}: {e}", samples.len())))?;
                    samples.push(sample);
                }
                Some(Topic::Events) => {
                    match serde_json::from_slice::<Event>(&data)
                        .map_err(|e| format(format!("event: {e}")))?
                    {
                        Event::Manifest { manifest: m, .. } if manifest.is_none() => {
                            manifest = Some(*m);
                        }
                        Event::Manifest { .. } => return Err(format("a second manifest".into())),
                        Event::End { end: e, .. } => end = Some(*e),
                        Event::Other => {}
                        event => events.push(event),
                    }
                }
                None => {}
            },
            _ => {}
        }
    }
    let manifest = manifest.ok_or_else(|| {
        format("no manifest event (not a ckcm recording, or cut before its first chunk)".into())
    })?;
    Ok(Recording {
        manifest,
        samples,
        events,
        end,
    })
}
