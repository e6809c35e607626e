//! An ended run's recording as the services hand it out: its samples in replay batches
//! (ReadRecording, and Subscribe once a run's samples are released) and as CSV text.
//! The file is read off the async workers.

use ckcm_engine::Sample;

use super::{Daemon, DaemonError};
use crate::recorder::{self, CSV_HEADER, Recording, csv_line};
use crate::telemetry::LiveBatch;

/// Samples per batch when replaying history or a recording.
pub const REPLAY_BATCH: usize = 1024;

/// CSV text is handed out in chunks of at least this many bytes (the last one excepted).
const CSV_CHUNK: usize = 1 << 16;

/// A recording file is handed out in pieces of this many bytes (the last one excepted).
pub const FILE_PIECE: usize = 1 << 18;

impl Daemon {
    /// The whole recording of an ended run.
    pub async fn read_recording(&self, run_id: &str) -> Result<Recording, DaemonError> {
        let path = self.recording_path(run_id)?;
        tokio::task::spawn_blocking(move || recorder::read(&path))
            .await
            .map_err(|e| DaemonError::Internal(format!("recording reader failed: {e}")))?
            .map_err(|e| DaemonError::Internal(e.to_string()))
    }

    /// Every recorded sample of an ended run, in batches of [`REPLAY_BATCH`].
    pub async fn recorded_batches(&self, run_id: &str) -> Result<Batches, DaemonError> {
        Ok(Batches::new(self.read_recording(run_id).await?.samples, 1))
    }

    /// An ended run's recording as CSV: a header, then one line per sample.
    pub async fn export_csv(&self, run_id: &str) -> Result<CsvChunks, DaemonError> {
        Ok(CsvChunks {
            samples: self.read_recording(run_id).await?.samples.into_iter(),
            pending: Some(String::from(CSV_HEADER)),
        })
    }
}

impl Daemon {
    /// The recording file of an ended run, opened, to hand out byte for byte.
    pub fn recording_file(&self, run_id: &str) -> Result<FilePieces, DaemonError> {
        let path = self.recording_path(run_id)?;
        let file = std::fs::File::open(&path).map_err(|e| {
            DaemonError::Internal(format!(
                "cannot open the recording of run `{run_id}` ({}): {e}",
                path.display()
            ))
        })?;
        let total_bytes = file
            .metadata()
            .map_err(|e| DaemonError::Internal(format!("recording {}: {e}", path.display())))?
            .len();
        Ok(FilePieces {
            file,
            offset: 0,
            total_bytes,
        })
    }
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

/// A recording file read [`FILE_PIECE`] bytes at a time, as the consumer asks: memory
/// held is one piece, whatever the file's size. Stops at the size the file had when it
/// was opened (an ended run's file no longer grows).
pub struct FilePieces {
    file: std::fs::File,
    offset: u64,
    total_bytes: u64,
}

impl Iterator for FilePieces {
    type Item = FilePiece;

    fn next(&mut self) -> Option<FilePiece> {
        use std::io::Read as _;
        let left = self.total_bytes.saturating_sub(self.offset);
        if left == 0 {
            return None;
        }
        let mut data = vec![0; left.min(FILE_PIECE as u64) as usize];
        // A read error or a file that shrank ends the stream; the client sees fewer
        // bytes than `total_bytes` and reports it.
        self.file.read_exact(&mut data).ok()?;
        let piece = FilePiece {
            offset: self.offset,
            data,
            total_bytes: self.total_bytes,
        };
        self.offset += piece.data.len() as u64;
        Some(piece)
    }
}

/// Samples in batches of [`REPLAY_BATCH`], numbered as a subscription of every
/// `decimation`-th tick numbers them, with nothing lost.
pub struct Batches {
    rest: std::vec::IntoIter<Sample<2>>,
    decimation: u64,
}

impl Batches {
    /// `samples` (already decimated) in batches.
    pub fn new(samples: Vec<Sample<2>>, decimation: u64) -> Self {
        Batches {
            rest: samples.into_iter(),
            decimation: decimation.max(1),
        }
    }
}

impl Iterator for Batches {
    type Item = LiveBatch;

    fn next(&mut self) -> Option<LiveBatch> {
        let samples: Vec<Sample<2>> = self.rest.by_ref().take(REPLAY_BATCH).collect();
        Some(LiveBatch {
            first_sequence: samples.first()?.tick / self.decimation,
            samples,
            lost_before: 0,
            lost_total: 0,
        })
    }
}

/// CSV text in chunks of about [`CSV_CHUNK`] bytes, whole lines each.
pub struct CsvChunks {
    samples: std::vec::IntoIter<Sample<2>>,
    /// The text not handed out yet; `None` once everything was.
    pending: Option<String>,
}

impl Iterator for CsvChunks {
    type Item = String;

    fn next(&mut self) -> Option<String> {
        let mut text = self.pending.take()?;
        for s in self.samples.by_ref() {
            text.push_str(&csv_line(&s));
            if text.len() >= CSV_CHUNK {
                self.pending = Some(String::new());
                return Some(text);
            }
        }
        (!text.is_empty()).then_some(text)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ckcm_control::LawKind;
    use ckcm_engine::reproduction::{PaperOptions, paper_engine};

    fn samples(n: usize) -> Vec<Sample<2>> {
        let mut engine = paper_engine(
            LawKind::Linear,
            &PaperOptions {
                duration_s: 10.0,
                ..Default::default()
            },
        )
        .unwrap();
        (0..n).map(|_| engine.step().unwrap()).collect()
    }

    #[test]
    fn batches_are_full_but_the_last_and_numbered_by_decimation() {
        let all = samples(3 * REPLAY_BATCH + 5);
        let every_third: Vec<_> = all
            .iter()
            .filter(|s| s.tick.is_multiple_of(3))
            .copied()
            .collect();
        let batches: Vec<_> = Batches::new(every_third.clone(), 3).collect();
        assert_eq!(
            batches.iter().map(|b| b.samples.len()).collect::<Vec<_>>(),
            [REPLAY_BATCH, every_third.len() - REPLAY_BATCH]
        );
        assert_eq!(
            batches[1].first_sequence,
            every_third[REPLAY_BATCH].tick / 3
        );
        assert_eq!(Batches::new(Vec::new(), 1).count(), 0);
    }

    #[test]
    fn csv_chunks_hold_whole_lines_and_join_to_the_whole_text() {
        let all = samples(3000);
        let chunks: Vec<String> = CsvChunks {
            samples: all.clone().into_iter(),
            pending: Some(CSV_HEADER.into()),
        }
        .collect();
        assert!(chunks.len() > 1, "{} chunks", chunks.len());
        assert!(
            chunks[..chunks.len() - 1]
                .iter()
                .all(|c| c.len() >= CSV_CHUNK)
        );
        assert!(chunks.iter().all(|c| c.ends_with('\n')));
        let whole: String = std::iter::once(CSV_HEADER.to_owned())
            .chain(all.iter().map(csv_line))
            .collect();
        assert_eq!(chunks.concat(), whole);
        let empty: Vec<String> = CsvChunks {
            samples: Vec::new().into_iter(),
            pending: Some(CSV_HEADER.into()),
        }
        .collect();
        assert_eq!(empty, [CSV_HEADER]);
    }
}
