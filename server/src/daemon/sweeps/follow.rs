//! Reads a sweep's rows from its results file while it grows: what is there now (a
//! batch at a time, blocking file reads kept short), then, for a live follower, waits for
//! the sweep's view to say more rows are written. The file is opened once: on Linux an
//! open file stays the same file when the finished sweep renames it. A line not yet
//! ended by its newline is kept and finished on the next read. Memory: one batch and
//! one partial line.

use std::fs::File;
use std::io::{BufRead, BufReader};
use std::path::PathBuf;

use ckcm_sweep::Row;
use ckcm_sweep::results::{Header, MAX_LINE_BYTES};
use tokio::sync::watch;

use super::SweepView;
use crate::daemon::DaemonError;
use crate::daemon::jobs::JobPhase;

/// A reader of one sweep's rows.
pub struct Follow {
    growing: PathBuf,
    finished: PathBuf,
    reader: Option<BufReader<File>>,
    header_read: bool,
    line: String,
    /// Rows read so far, whether delivered or skipped (below `from_index`).
    rows_read: u64,
    from_index: u64,
    view: watch::Receiver<SweepView>,
    live: bool,
}

impl Follow {
    pub(super) fn open(
        growing: PathBuf,
        finished: PathBuf,
        view: watch::Receiver<SweepView>,
        from_index: u64,
        live: bool,
    ) -> Result<Follow, DaemonError> {
        let mut f = Follow {
            growing,
            finished,
            reader: None,
            header_read: false,
            line: String::new(),
            rows_read: 0,
            from_index,
            view,
            live,
        };
        f.try_open();
        Ok(f)
    }

    fn try_open(&mut self) {
        if self.reader.is_none() {
            for path in [&self.finished, &self.growing] {
                if let Ok(file) = File::open(path) {
                    self.reader = Some(BufReader::new(file));
                    break;
                }
            }
        }
    }

    /// The sweep as it is now.
    pub fn view(&self) -> SweepView {
        self.view.borrow().clone()
    }

    /// Up to `max` rows at or after `from_index` that are in the file now (blocking
    /// file reads: call off the async workers).
    pub fn read_available(&mut self, max: usize) -> Result<Vec<Row>, DaemonError> {
        self.try_open();
        let mut rows = Vec::new();
        let Some(reader) = self.reader.as_mut() else {
            return Ok(rows);
        };
        while rows.len() < max {
            let before = self.line.len();
            let n = std::io::Read::take(
                &mut *reader,
                (MAX_LINE_BYTES - before.min(MAX_LINE_BYTES)) as u64 + 1,
            )
            .read_line(&mut self.line)
            .map_err(|e| DaemonError::Internal(format!("reading the sweep's results: {e}")))?;
            if n == 0 {
                break;
            }
            if !self.line.ends_with('\n') {
                if self.line.len() > MAX_LINE_BYTES {
                    return Err(DaemonError::Internal(format!(
                        "the sweep's results file has a line over {MAX_LINE_BYTES} bytes"
                    )));
                }
                // Written only in part so far: the rest comes with a later read.
                break;
            }
            let text = std::mem::take(&mut self.line);
            let text = text.trim_end_matches('\n');
            if !self.header_read {
                serde_json::from_str::<Header>(text).map_err(|e| {
                    DaemonError::Internal(format!("the sweep's results file has no header: {e}"))
                })?;
                self.header_read = true;
                continue;
            }
            let row: Row = serde_json::from_str(text).map_err(|e| {
                DaemonError::Internal(format!("the sweep's results file has a bad row: {e}"))
            })?;
            self.rows_read += 1;
            if row.index >= self.from_index {
                rows.push(row);
            }
        }
        Ok(rows)
    }

    /// Whether nothing more will come: a reader that does not follow has read the file,
    /// a live one has read every row of an ended sweep.
    pub fn exhausted(&self) -> bool {
        let view = self.view.borrow();
        !self.live || (view.status.phase != JobPhase::Running && self.rows_read >= view.done)
    }

    /// Waits until the sweep's view changes (a row written or the end); returns at once
    /// when nothing more is to come from the file as it is.
    pub async fn changed(&mut self) {
        let done = self.view.borrow().done;
        if done > self.rows_read || self.view.borrow().status.phase != JobPhase::Running {
            return;
        }
        let _ = self.view.changed().await;
    }
}
