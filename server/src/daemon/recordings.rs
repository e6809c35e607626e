//! A run's recording as the services hand it out, read from the file as the client
//! consumes: sample batches (ReadRecording, and a subscriber's history), CSV and JSON
//! Lines text, and the file itself. Each stream's producer runs on a blocking thread,
//! pulling from an incremental [`RecordingReader`] and waiting to put each message into a
//! channel of [`STREAM_CAPACITY`]: HTTP/2 flow control is the back-pressure, so an
//! unread stream holds that many messages and one chunk, whatever the file's size, and a
//! producer whose client went away stops at its next send.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

use ckcm_engine::Sample;
use tokio::sync::mpsc;

use super::{Daemon, DaemonError};
use crate::recorder::{
    RecordingItem, RecordingReader, csv_header, csv_line, push_jsonl_event, push_jsonl_item,
};
use crate::telemetry::{Hub, LiveBatch};

/// Samples per batch when replaying history or a recording (≈ 220 KiB of samples, a
/// little more as protobuf).
pub const REPLAY_BATCH: usize = 1024;

/// Samples per message of a stream read from a recording file (≈ 65 KiB as protobuf),
/// small so that an unread stream holds little.
pub const FILE_BATCH: usize = 256;

/// Messages a stream's producer may have ready before the client takes them.
pub const STREAM_CAPACITY: usize = 2;

/// CSV and JSON Lines text is handed out in chunks of at least this many bytes (the
/// last one excepted), whole lines each.
const TEXT_CHUNK: usize = 1 << 16;

/// A recording file is handed out in pieces of this many bytes (the last one excepted).
pub const FILE_PIECE: usize = 1 << 18;

/// How often a producer following a recording that is still being written looks for
/// its next chunk.
const FOLLOW_POLL: Duration = Duration::from_millis(10);

/// The messages of one stream, as its producer thread makes them (converted there by
/// the caller's function, so the gRPC layer can hand the channel to tonic as it is); an
/// error is the last.
pub type Produced<M, E = DaemonError> = mpsc::Receiver<Result<M, E>>;

/// Why a producer stopped early.
enum Stop {
    /// The client went away (the receiver was dropped).
    Gone,
    /// Reading failed: the stream's last message.
    Failed(DaemonError),
}

impl From<DaemonError> for Stop {
    fn from(e: DaemonError) -> Self {
        Stop::Failed(e)
    }
}

fn internal(e: impl std::fmt::Display) -> DaemonError {
    DaemonError::Internal(e.to_string())
}

/// Runs `work` on a blocking thread, its items converted by `convert` and put into a
/// channel of [`STREAM_CAPACITY`].
fn produce<T, M, E>(
    convert: fn(T) -> M,
    work: impl FnOnce(&mut dyn FnMut(T) -> Result<(), Stop>) -> Result<(), Stop> + Send + 'static,
) -> Produced<M, E>
where
    T: 'static,
    M: Send + 'static,
    E: From<DaemonError> + Send + 'static,
{
    let (tx, rx) = mpsc::channel(STREAM_CAPACITY);
    PRODUCERS.fetch_add(1, Ordering::AcqRel);
    let runtime = tokio::runtime::Handle::current();
    tokio::task::spawn_blocking(move || {
        let mut send = |item| tx.blocking_send(Ok(convert(item))).map_err(|_| Stop::Gone);
        if let Err(Stop::Failed(e)) = work(&mut send) {
            let _ = tx.blocking_send(Err(E::from(e)));
        }
        drop(tx);
        // The last stream is done: its chunks and batches were freed into this thread's
        // arena, which glibc would otherwise keep. The connection's buffers go a moment
        // later (when the client closes it), so trim again then.
        if PRODUCERS.fetch_sub(1, Ordering::AcqRel) == 1 {
            crate::memory::release_free_memory();
            runtime.spawn(async {
                for _ in 0..2 {
                    tokio::time::sleep(TRIM_AGAIN_AFTER).await;
                    if PRODUCERS.load(Ordering::Acquire) == 0 {
                        crate::memory::release_free_memory();
                    }
                }
            });
        }
    });
    rx
}

/// How long after the last stream ended the heap is trimmed again (twice).
const TRIM_AGAIN_AFTER: Duration = Duration::from_millis(300);

/// Stream producers going, daemon-wide.
static PRODUCERS: AtomicUsize = AtomicUsize::new(0);

impl Daemon {
    /// The recording file of a run, ended or not.
    fn recording_path_of(&self, run_id: &str) -> Result<PathBuf, DaemonError> {
        Ok(self.get_run(run_id)?.recording_path)
    }

    /// Opens a recording off the async workers (up to its manifest).
    async fn open_reader(path: PathBuf) -> Result<RecordingReader, DaemonError> {
        tokio::task::spawn_blocking(move || RecordingReader::open(&path))
            .await
            .map_err(|e| internal(format!("recording reader failed: {e}")))?
            .map_err(super::catalog::read_error)
    }

    /// Every recorded sample of an ended run, in batches of [`FILE_BATCH`].
    pub async fn recorded_batches<M, E>(
        &self,
        run_id: &str,
        convert: fn(LiveBatch) -> M,
    ) -> Result<Produced<M, E>, DaemonError>
    where
        M: Send + 'static,
        E: From<DaemonError> + Send + 'static,
    {
        let reader = Self::open_reader(self.recording_path(run_id)?).await?;
        Ok(produce(convert, move |send| {
            send_batches(reader, 0, 1, None, send)
        }))
    }

    /// The decimated samples of a run's recording from `from_tick` on, in batches; with
    /// `follow` (the live run's hub) the producer follows the file as it is written
    /// until the hub closes (the file is then final).
    pub(super) async fn batches_from(
        &self,
        run_id: &str,
        from_tick: u64,
        decimation: u64,
        follow: Option<Arc<Hub>>,
    ) -> Result<Produced<LiveBatch>, DaemonError> {
        let reader = Self::open_reader(self.recording_path_of(run_id)?).await?;
        Ok(produce(std::convert::identity, move |send| {
            send_batches(reader, from_tick, decimation, follow.as_deref(), send)
        }))
    }

    /// An ended run's recording as CSV: a header, then one line per sample.
    pub async fn export_csv<M, E>(
        &self,
        run_id: &str,
        convert: fn(String) -> M,
    ) -> Result<Produced<M, E>, DaemonError>
    where
        M: Send + 'static,
        E: From<DaemonError> + Send + 'static,
    {
        let reader = Self::open_reader(self.recording_path(run_id)?).await?;
        let header = csv_header(reader.manifest().identity.rig_kind);
        Ok(produce(convert, move |send| {
            send_text(reader, header.into(), send, |text, item| {
                if let RecordingItem::Sample(s) = item {
                    text.push_str(&csv_line(s));
                }
            })
        }))
    }

    /// An ended run's recording as JSON Lines: the manifest, then every sample and
    /// event in file order (docs/recordings.md).
    pub async fn export_jsonl<M, E>(
        &self,
        run_id: &str,
        convert: fn(String) -> M,
    ) -> Result<Produced<M, E>, DaemonError>
    where
        M: Send + 'static,
        E: From<DaemonError> + Send + 'static,
    {
        let reader = Self::open_reader(self.recording_path(run_id)?).await?;
        let mut first = String::new();
        push_jsonl_event(&mut first, reader.manifest_event());
        Ok(produce(convert, move |send| {
            send_text(reader, first, send, push_jsonl_item)
        }))
    }

    /// The recording file of an ended run, byte for byte, in pieces of [`FILE_PIECE`].
    pub async fn recording_file<M, E>(
        &self,
        run_id: &str,
        convert: fn(FilePiece) -> M,
    ) -> Result<Produced<M, E>, DaemonError>
    where
        M: Send + 'static,
        E: From<DaemonError> + Send + 'static,
    {
        let path = self.recording_path(run_id)?;
        let shown = path.display().to_string();
        let run = crate::daemon::error::echo(run_id);
        let file = open_sized(path).await?.map_err(|e| {
            DaemonError::Internal(format!(
                "cannot open the recording of run `{run}` ({shown}): {e}"
            ))
        })?;
        Ok(produce(convert, move |send| send_pieces(file, send)))
    }
}

impl Daemon {
    /// The file at `path` as it is now, byte for byte, in pieces of [`FILE_PIECE`] (a
    /// sweep's results).
    pub async fn file_pieces<M, E>(
        &self,
        path: PathBuf,
        convert: fn(FilePiece) -> M,
    ) -> Result<Produced<M, E>, DaemonError>
    where
        M: Send + 'static,
        E: From<DaemonError> + Send + 'static,
    {
        let shown = path.display().to_string();
        let file = open_sized(path)
            .await?
            .map_err(|e| DaemonError::Internal(format!("cannot open {shown}: {e}")))?;
        Ok(produce(convert, move |send| send_pieces(file, send)))
    }
}

/// Opens `path` off the async workers, with its size as it is now.
async fn open_sized(path: PathBuf) -> Result<std::io::Result<(std::fs::File, u64)>, DaemonError> {
    tokio::task::spawn_blocking(move || {
        let file = std::fs::File::open(&path)?;
        let total_bytes = file.metadata()?.len();
        Ok((file, total_bytes))
    })
    .await
    .map_err(internal)
}

/// One piece of a recording file.
#[derive(Debug)]
pub struct FilePiece {
    /// Where it goes in the file, bytes from its start.
    pub offset: u64,
    /// Its bytes.
    pub data: Vec<u8>,
    /// The file's size when it was opened.
    pub total_bytes: u64,
}

/// Sends a file [`FILE_PIECE`] bytes at a time, up to the size it had when opened (an
/// ended run's file no longer grows). A read error or a file that shrank (deleted by
/// retention mid-download, say) ends the stream with an INTERNAL status naming the
/// offset, so the client never takes a short file for a whole one.
fn send_pieces(
    (mut file, total_bytes): (std::fs::File, u64),
    send: &mut dyn FnMut(FilePiece) -> Result<(), Stop>,
) -> Result<(), Stop> {
    use std::io::Read as _;
    let mut offset = 0;
    while offset < total_bytes {
        let mut data = vec![0; (total_bytes - offset).min(FILE_PIECE as u64) as usize];
        if let Err(e) = file.read_exact(&mut data) {
            return Err(Stop::Failed(DaemonError::Internal(format!(
                "the recording could not be read at byte {offset} of {total_bytes}: {e}"
            ))));
        }
        let len = data.len() as u64;
        send(FilePiece {
            offset,
            data,
            total_bytes,
        })?;
        offset += len;
    }
    Ok(())
}

/// Sends `first`, then the text `line` makes of each item, in chunks of about
/// [`TEXT_CHUNK`] bytes of whole lines.
fn send_text(
    reader: RecordingReader,
    first: String,
    send: &mut dyn FnMut(String) -> Result<(), Stop>,
    line: impl Fn(&mut String, &RecordingItem),
) -> Result<(), Stop> {
    let mut text = first;
    for item in reader {
        line(&mut text, &item.map_err(super::catalog::read_error)?);
        if text.len() >= TEXT_CHUNK {
            send(std::mem::replace(
                &mut text,
                String::with_capacity(TEXT_CHUNK + 512),
            ))?;
        }
    }
    if !text.is_empty() {
        send(text)?;
    }
    Ok(())
}

/// Sends the samples of ticks ≥ `from_tick` that are multiples of `decimation`, in
/// batches of up to [`FILE_BATCH`], numbered as a subscription of every
/// `decimation`-th tick numbers them. With `follow`, the end of the file is waited on
/// (it is still being written) until the hub is closed; a partial batch is sent before
/// waiting.
fn send_batches(
    mut reader: RecordingReader,
    from_tick: u64,
    decimation: u64,
    follow: Option<&Hub>,
    send: &mut dyn FnMut(LiveBatch) -> Result<(), Stop>,
) -> Result<(), Stop> {
    let d = decimation.max(1);
    let batch = |samples: Vec<Sample<2>>| LiveBatch {
        first_sequence: samples[0].tick / d,
        samples,
        lost_before: 0,
        lost_total: 0,
    };
    let mut samples = Vec::with_capacity(FILE_BATCH);
    let mut closed_seen = false;
    loop {
        for item in reader.by_ref() {
            let RecordingItem::Sample(s) = item.map_err(super::catalog::read_error)? else {
                continue;
            };
            if s.tick >= from_tick && s.tick.is_multiple_of(d) {
                samples.push(s);
                if samples.len() == FILE_BATCH {
                    send(batch(std::mem::replace(
                        &mut samples,
                        Vec::with_capacity(FILE_BATCH),
                    )))?;
                }
            }
        }
        if !samples.is_empty() {
            send(batch(std::mem::take(&mut samples)))?;
        }
        let Some(hub) = follow else {
            return Ok(());
        };
        // Once the hub is closed the file is final: one more pass reads the rest.
        if reader.is_finished() || closed_seen {
            return Ok(());
        }
        closed_seen = hub.is_closed();
        if !closed_seen {
            std::thread::sleep(FOLLOW_POLL);
        }
        reader.resume().map_err(super::catalog::read_error)?;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_shorter_than_announced_ends_the_download_with_an_error_naming_the_offset() {
        let path = std::env::temp_dir().join(format!("ckcm-pieces-{}", std::process::id()));
        std::fs::write(&path, vec![7u8; FILE_PIECE + 10]).unwrap();
        let file = std::fs::File::open(&path).unwrap();
        let mut got = Vec::new();
        // Announce one piece more than the file holds, as if it shrank after opening.
        let total = (FILE_PIECE * 2 + 10) as u64;
        let result = send_pieces((file, total), &mut |piece| {
            got.push((piece.offset, piece.data.len()));
            Ok(())
        });
        std::fs::remove_file(&path).ok();
        assert_eq!(got, [(0, FILE_PIECE)]);
        match result {
            Err(Stop::Failed(DaemonError::Internal(m))) => {
                assert!(m.contains(&format!("byte {FILE_PIECE} of {total}")), "{m}")
            }
            Err(Stop::Failed(e)) => panic!("expected INTERNAL, got {e:?}"),
            Err(Stop::Gone) => panic!("expected an error, got Gone"),
            Ok(()) => panic!("a short file must not end as a whole one"),
        }
    }
}
