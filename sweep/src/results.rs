//! Results files: JSON Lines, a header line naming the plan (its digest, its points,
//! the range of indices the file holds, the axes) and then one [`Row`] per point in
//! index order. A file is written under a `.partial` name, a row at a time and flushed,
//! and renamed when whole, so a crash leaves every finished row readable and never a
//! file that looks complete. A shard's file is the same with its range; `reduce` joins
//! the shards of a plan into the file a single machine writes, byte for byte.

use std::fs::{self, File, OpenOptions};
use std::io::{BufRead, BufReader, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

use ckcm_engine::Sample;
use serde::{Deserialize, Serialize};

use crate::plan::CheckedPlan;
use crate::row::Row;
use crate::setup::PointSetup;
use ckcm_engine::pool::run_ordered;

/// The format name in every header.
pub const FORMAT: &str = "ckcm-sweep-results";

/// The longest line a reader accepts, bytes: a row is a few hundred bytes, so this only
/// bounds what a damaged or foreign file can make a reader hold.
pub const MAX_LINE_BYTES: usize = 1 << 20;

/// The first line of a results file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Header {
    /// [`FORMAT`].
    pub format: String,
    /// Format version (1).
    pub version: u32,
    /// The plan's digest ([`CheckedPlan::digest`]).
    pub plan: String,
    /// The plan's number of points.
    pub points: u64,
    /// The first index this file holds.
    pub first: u64,
    /// One past the last index this file holds.
    pub end: u64,
    /// The axes' targets.
    pub axes: Vec<String>,
}

impl Header {
    /// The header of a file holding `range` of `plan`.
    pub fn new(plan: &CheckedPlan, range: std::ops::Range<u64>) -> Header {
        Header {
            format: FORMAT.into(),
            version: 1,
            plan: plan.digest(),
            points: plan.len(),
            first: range.start,
            end: range.end,
            axes: plan.targets(),
        }
    }
}

/// A results file could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum ResultsError {
    /// An I/O error, with the file.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What happened.
        source: std::io::Error,
    },
    /// The file is not what it should be.
    #[error("{path}: {why}")]
    Bad {
        /// The file.
        path: PathBuf,
        /// What is wrong, with the line.
        why: String,
    },
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> ResultsError + '_ {
    move |source| ResultsError::Io {
        path: path.to_owned(),
        source,
    }
}

/// The name a file has while it is written.
pub fn partial_path(path: &Path) -> PathBuf {
    let mut name = path.as_os_str().to_owned();
    name.push(".partial");
    PathBuf::from(name)
}

/// Writes one results file: header first, then rows as they come, each flushed.
pub struct ResultsWriter {
    path: PathBuf,
    partial: PathBuf,
    out: BufWriter<File>,
}

impl ResultsWriter {
    /// Creates `path`'s partial file (refusing to replace an existing one) and writes
    /// `header`.
    pub fn create(path: &Path, header: &Header) -> Result<ResultsWriter, ResultsError> {
        let partial = partial_path(path);
        let file = OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&partial)
            .map_err(io(&partial))?;
        let mut w = ResultsWriter {
            path: path.to_owned(),
            partial,
            out: BufWriter::new(file),
        };
        w.line(&serde_json::to_string(header).expect("a header serializes"))?;
        Ok(w)
    }

    fn line(&mut self, text: &str) -> Result<(), ResultsError> {
        let partial = self.partial.clone();
        self.out.write_all(text.as_bytes()).map_err(io(&partial))?;
        self.out.write_all(b"\n").map_err(io(&partial))?;
        self.out.flush().map_err(io(&partial))
    }

    /// Appends one row.
    pub fn row(&mut self, row: &Row) -> Result<(), ResultsError> {
        self.line(&serde_json::to_string(row).expect("a row serializes"))
    }

    /// Appends one row already serialized (by [`ResultsWriter::row`]'s encoding).
    fn raw(&mut self, line: &str) -> Result<(), ResultsError> {
        self.line(line)
    }

    /// Syncs the file and gives it its final name.
    pub fn finish(self) -> Result<PathBuf, ResultsError> {
        let partial = self.partial.clone();
        let file = self
            .out
            .into_inner()
            .map_err(|e| io(&partial)(e.into_error()))?;
        file.sync_all().map_err(io(&partial))?;
        fs::rename(&partial, &self.path).map_err(io(&self.path))?;
        Ok(self.path)
    }
}

/// Reads a results file line by line with bounded memory.
pub struct ResultsReader {
    path: PathBuf,
    lines: BufReader<File>,
    buf: String,
    line_no: u64,
}

impl ResultsReader {
    /// Opens `path` and reads its header.
    pub fn open(path: &Path) -> Result<(Header, ResultsReader), ResultsError> {
        let file = File::open(path).map_err(io(path))?;
        let mut r = ResultsReader {
            path: path.to_owned(),
            lines: BufReader::new(file),
            buf: String::new(),
            line_no: 0,
        };
        let Some(line) = r.next_line()? else {
            return Err(r.bad("empty: no header line".into()));
        };
        let header: Header = serde_json::from_str(&line)
            .map_err(|e| r.bad(format!("line 1: not a results header: {e}")))?;
        if header.format != FORMAT || header.version != 1 {
            return Err(r.bad(format!(
                "line 1: format {} version {}, expected {FORMAT} version 1",
                header.format, header.version
            )));
        }
        Ok((header, r))
    }

    fn bad(&self, why: String) -> ResultsError {
        ResultsError::Bad {
            path: self.path.clone(),
            why,
        }
    }

    fn next_line(&mut self) -> Result<Option<String>, ResultsError> {
        self.buf.clear();
        let n = std::io::Read::take(&mut self.lines, MAX_LINE_BYTES as u64 + 1)
            .read_line(&mut self.buf)
            .map_err(io(&self.path))?;
        if n == 0 {
            return Ok(None);
        }
        self.line_no += 1;
        if !self.buf.ends_with('\n') {
            return Err(self.bad(format!(
                "line {}: longer than {MAX_LINE_BYTES} bytes or cut short",
                self.line_no
            )));
        }
        self.buf.pop();
        Ok(Some(std::mem::take(&mut self.buf)))
    }

    /// The next row's line as written, or `None` at the end.
    pub fn next_raw(&mut self) -> Result<Option<(u64, String)>, ResultsError> {
        let Some(line) = self.next_line()? else {
            return Ok(None);
        };
        #[derive(Deserialize)]
        struct Index {
            index: u64,
        }
        let index = serde_json::from_str::<Index>(&line)
            .map_err(|e| self.bad(format!("line {}: not a row: {e}", self.line_no)))?
            .index;
        Ok(Some((index, line)))
    }

    /// The next row, or `None` at the end.
    pub fn next_row(&mut self) -> Result<Option<Row>, ResultsError> {
        let Some(line) = self.next_line()? else {
            return Ok(None);
        };
        serde_json::from_str(&line)
            .map(Some)
            .map_err(|e| self.bad(format!("line {}: not a row: {e}", self.line_no)))
    }
}

/// Where each point's every tick goes when a sweep is asked to record them (the daemon
/// writes one recording per point; the sweep itself knows no file format but its own).
pub trait RecordPoints: Sync {
    /// A recording of point `index`, built from `setup`.
    fn start(&self, index: u64, setup: &PointSetup) -> Result<Box<dyn PointRecording>, String>;
}

/// One point's recording.
pub trait PointRecording: Send {
    /// Takes one tick's sample.
    fn sample(&mut self, sample: &Sample<2>) -> Result<(), String>;
    /// Closes it with the point's row.
    fn finish(self: Box<Self>, row: &Row) -> Result<(), String>;
}

/// Runs `range` of `plan` on `workers` threads and writes its rows to `path`, handing
/// each row to `each` as it is written. On cancel the partial file keeps the rows done
/// and `None` is returned; otherwise the finished file's path.
pub fn run_to_file(
    plan: &CheckedPlan,
    range: std::ops::Range<u64>,
    workers: usize,
    cancel: &Arc<AtomicBool>,
    path: &Path,
    each: impl FnMut(&Row),
) -> Result<Option<PathBuf>, ResultsError> {
    run_recorded(plan, range, workers, cancel, path, None, each)
}

/// Runs one point, its ticks into `record` when given; a recording that fails is
/// reported in `failure` and ends the sweep.
fn run_one(
    plan: &CheckedPlan,
    i: u64,
    cancel: &Arc<AtomicBool>,
    record: Option<&dyn RecordPoints>,
    failure: &Mutex<Option<String>>,
) -> Option<Row> {
    let point = plan.point(i);
    let setup = plan.setup(&point);
    let (Some(record), Ok(s)) = (record, &setup) else {
        return crate::point::run_point(i, point.values, setup, cancel, |_| {});
    };
    let fail = |e: String| {
        failure
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .get_or_insert(e);
        cancel.store(true, Ordering::Relaxed);
    };
    let mut recording = match record.start(i, s) {
        Ok(r) => r,
        Err(e) => {
            fail(e);
            return None;
        }
    };
    let mut error = None;
    let row = crate::point::run_point(i, point.values, setup, cancel, |sample| {
        if error.is_none()
            && let Err(e) = recording.sample(sample)
        {
            error = Some(e);
        }
    })?;
    if let Some(e) = error.or_else(|| recording.finish(&row).err()) {
        fail(e);
        return None;
    }
    Some(row)
}

/// [`run_to_file`], each point's ticks recorded through `record` when given.
pub fn run_recorded(
    plan: &CheckedPlan,
    range: std::ops::Range<u64>,
    workers: usize,
    cancel: &Arc<AtomicBool>,
    path: &Path,
    record: Option<&dyn RecordPoints>,
    mut each: impl FnMut(&Row),
) -> Result<Option<PathBuf>, ResultsError> {
    let mut writer = ResultsWriter::create(path, &Header::new(plan, range.clone()))?;
    let mut failed = None;
    let record_failure = Mutex::new(None);
    let done = run_ordered(
        range.clone(),
        workers,
        4 * workers.max(1),
        cancel,
        |i| run_one(plan, i, cancel, record, &record_failure),
        |_, row| {
            if failed.is_none() {
                match writer.row(&row) {
                    Ok(()) => each(&row),
                    Err(e) => {
                        failed = Some(e);
                        cancel.store(true, Ordering::Relaxed);
                    }
                }
            }
        },
    );
    if let Some(e) = failed {
        return Err(e);
    }
    if let Some(why) = record_failure
        .into_inner()
        .unwrap_or_else(|p| p.into_inner())
    {
        return Err(ResultsError::Bad {
            path: path.to_owned(),
            why: format!("a point's recording failed: {why}"),
        });
    }
    if done < range.end - range.start {
        return Ok(None);
    }
    writer.finish().map(Some)
}

/// The file shard `shard` of a plan writes in `dir`.
pub fn shard_file(dir: &Path, shard: u64) -> PathBuf {
    dir.join(format!("shard-{shard}.jsonl"))
}

/// Joins the shard files of `plan` in `dir` (`shard-0.jsonl` …) into `out`: checks
/// that each is of this plan, holds exactly its range in order, and copies the rows as
/// they are, so `out` is the file one machine writes for the whole plan.
pub fn reduce(plan: &CheckedPlan, dir: &Path, out: &Path) -> Result<PathBuf, ResultsError> {
    let mut writer = ResultsWriter::create(out, &Header::new(plan, 0..plan.len()))?;
    let result = (|| {
        for shard in 0..plan.plan().shards {
            let path = shard_file(dir, shard);
            let range = plan.shard_range(shard).expect("shard < shards");
            let (header, mut reader) = ResultsReader::open(&path)?;
            let expected = Header::new(plan, range.clone());
            if header != expected {
                return Err(reader.bad(format!(
                    "its header is not shard {shard} of this plan: plan {} points {} range {}..{}, expected plan {} points {} range {}..{}",
                    header.plan, header.points, header.first, header.end,
                    expected.plan, expected.points, range.start, range.end
                )));
            }
            let mut next = range.start;
            while let Some((index, line)) = reader.next_raw()? {
                if index != next || index >= range.end {
                    return Err(reader.bad(format!(
                        "row of point {index} where point {next} belongs (range {}..{})",
                        range.start, range.end
                    )));
                }
                writer.raw(&line)?;
                next += 1;
            }
            if next != range.end {
                return Err(reader.bad(format!(
                    "ends after point {} of {}..{}: the shard did not finish",
                    next.wrapping_sub(1),
                    range.start,
                    range.end
                )));
            }
        }
        Ok(())
    })();
    match result {
        Ok(()) => writer.finish(),
        Err(e) => {
            let partial = writer.partial.clone();
            drop(writer);
            let _ = fs::remove_file(partial);
            Err(e)
        }
    }
}
