//! The run catalog: every ended run the daemon knows, from this life (moved here from the
//! registry's going runs once their recording is closed) and from earlier ones (rebuilt
//! from `DATA_DIR/runs/*.mcap` at start), each a compact record without threads, hub or
//! samples; the run ids (time-based, never reused); and the retention that deletes the
//! oldest runs, file and entry together.
//!
//! Plain data behind the registry's mutex, except [`Catalog::scan`], which reads the data
//! dir before the daemon serves.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use ckcm_control::ControllerConfig;

use super::DaemonError;
use super::views::RunPhase;
use crate::config::RecordingConfig;
use crate::recorder::{self, RecordingSummary};
use crate::run::{ClockMode, EndRecord};

/// A recording that does not read, as a request sees it: DATA_LOSS when the file is
/// damaged (not a recording, a malformed record, cut short), INTERNAL for any other I/O
/// failure (a permission, a device error). The message names the file and the cause.
pub(super) fn read_error(e: recorder::RecordingError) -> DaemonError {
    use std::io::ErrorKind;
    match &e {
        recorder::RecordingError::Format { .. } => {
            DaemonError::DataLoss(format!("the recording is damaged: {e}"))
        }
        recorder::RecordingError::Io { source, .. }
            if matches!(
                source.kind(),
                ErrorKind::UnexpectedEof | ErrorKind::InvalidData
            ) =>
        {
            DaemonError::DataLoss(format!("the recording is damaged: {e}"))
        }
        recorder::RecordingError::Io { .. } => DaemonError::Internal(e.to_string()),
    }
}

/// What the catalog keeps of an ended run: what `Run` reports, nothing more (the file
/// holds the rest).
#[derive(Clone, Debug)]
pub(super) struct EndedRun {
    pub(super) rig_id: String,
    pub(super) controller_id: String,
    pub(super) clock: ClockMode,
    pub(super) period_s: f64,
    pub(super) total_ticks: u64,
    pub(super) started_unix_s: f64,
    /// The recording's size, bytes.
    pub(super) recording_bytes: u64,
    /// How it ended: its end record or, its daemon killed, [`crate::outcome::EndReason::Interrupted`]
    /// with the ticks and metrics of the samples recovered.
    pub(super) ending: Box<EndRecord>,
    /// The law, gains and options in effect at the end.
    pub(super) spec: ControllerConfig,
    pub(super) updates: u64,
    pub(super) heartbeat_window_s: Option<f64>,
    pub(super) lease_id: Option<String>,
    pub(super) realtime_elevated: bool,
    pub(super) realtime_cpus: Vec<u32>,
    pub(super) telemetry_dropped: u64,
}

impl EndedRun {
    /// Ticks the run did (an interrupted one: the samples recovered).
    pub(super) fn ticks(&self) -> u64 {
        self.ending.ticks
    }

    pub(super) fn interrupted(&self) -> bool {
        self.ending.is_interrupted()
    }

    /// The phase ListRuns filters on.
    pub(super) fn phase(&self) -> RunPhase {
        if self.interrupted() {
            RunPhase::Interrupted
        } else {
            RunPhase::Ended
        }
    }

    /// The record of an earlier run, from its recording's summary.
    fn from_summary(summary: RecordingSummary, recording_bytes: u64) -> Self {
        let RecordingSummary {
            manifest,
            end,
            samples,
            recovered_metrics,
        } = summary;
        let (ending, spec, updates) = match end {
            Some(end) => {
                let spec = end.controller.clone().unwrap_or(manifest.recipe.controller);
                let updates = end.updates;
                (end, spec, updates)
            }
            None => (
                EndRecord::interrupted(samples, recovered_metrics.unwrap_or_default().summary()),
                manifest.recipe.controller,
                0,
            ),
        };
        EndedRun {
            rig_id: manifest.identity.rig_id,
            controller_id: manifest.identity.controller_id,
            clock: if manifest.identity.clock == ClockMode::Realtime.name() {
                ClockMode::Realtime
            } else {
                ClockMode::Accelerated
            },
            period_s: manifest.period_s,
            total_ticks: manifest.total_ticks,
            started_unix_s: manifest.identity.started_unix_s,
            recording_bytes,
            ending: Box::new(ending),
            spec,
            updates,
            heartbeat_window_s: None,
            lease_id: None,
            realtime_elevated: false,
            realtime_cpus: Vec::new(),
            telemetry_dropped: 0,
        }
    }
}

/// One run the retention took out of the catalog, its file still to delete.
pub(super) struct Expired {
    pub(super) id: String,
    pub(super) path: PathBuf,
    pub(super) run: EndedRun,
    /// The limit that took it: `max_age_days`, `max_runs` or `max_bytes`.
    pub(super) limit: &'static str,
}

/// Every ended run, by id (ids sort in creation order), and the folder of their files.
pub(super) struct Catalog {
    dir: PathBuf,
    runs: BTreeMap<String, EndedRun>,
    /// The sum of `recording_bytes`.
    bytes: u64,
}

impl Catalog {
    /// An empty catalog of the recordings in `dir`.
    pub(super) fn empty(dir: PathBuf) -> Self {
        Catalog {
            dir,
            runs: BTreeMap::new(),
            bytes: 0,
        }
    }

    /// The catalog of every recording in `dir` (`*.mcap`; the id is the file's stem). A
    /// file that is not a readable recording is logged and skipped, never touched.
    pub(super) fn scan(dir: PathBuf) -> Self {
        let mut catalog = Catalog::empty(dir);
        let entries = match std::fs::read_dir(&catalog.dir) {
            Ok(entries) => entries,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return catalog,
            Err(e) => {
                tracing::error!(dir = %catalog.dir.display(), error = %e, "cannot list the recordings; the catalog starts empty");
                return catalog;
            }
        };
        let files: Vec<(String, PathBuf)> = entries
            .filter_map(Result::ok)
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|x| x == recorder::FILE_EXTENSION))
            .filter_map(|p| Some((p.file_stem()?.to_str()?.to_owned(), p)))
            .collect();
        // Summaries are a few small reads each, cut files a whole read: spread them.
        let workers = std::thread::available_parallelism().map_or(1, |n| n.get());
        let per_worker = files.len().div_ceil(workers).max(1);
        let found: Vec<(String, EndedRun)> = std::thread::scope(|scope| {
            let handles: Vec<_> = files
                .chunks(per_worker)
                .map(|part| scope.spawn(move || part.iter().filter_map(summarize).collect()))
                .collect();
            handles
                .into_iter()
                .flat_map(|h| h.join().unwrap_or_else(|_| Vec::new()))
                .collect::<Vec<_>>()
        });
        for (id, run) in found {
            catalog.insert(id, run);
        }
        let interrupted = catalog.runs.values().filter(|r| r.interrupted()).count();
        tracing::info!(runs = catalog.runs.len(), interrupted, bytes = catalog.bytes, dir = %catalog.dir.display(), "run catalog rebuilt");
        catalog
    }

    /// The file of run `id`.
    pub(super) fn path(&self, id: &str) -> PathBuf {
        recording_file(&self.dir, id)
    }

    pub(super) fn get(&self, id: &str) -> Option<&EndedRun> {
        self.runs.get(id)
    }

    pub(super) fn runs(&self) -> &BTreeMap<String, EndedRun> {
        &self.runs
    }

    pub(super) fn insert(&mut self, id: String, run: EndedRun) {
        self.bytes += run.recording_bytes;
        if let Some(old) = self.runs.insert(id, run) {
            self.bytes -= old.recording_bytes;
        }
    }

    /// Takes run `id`'s entry out; its file stays, for the caller to delete outside the
    /// registry lock ([`delete_file`]) and to [`Catalog::restore`] the entry if that fails.
    pub(super) fn take(&mut self, id: &str) -> Option<EndedRun> {
        let run = self.runs.remove(id)?;
        self.bytes -= run.recording_bytes;
        Some(run)
    }

    /// Puts back an entry whose file could not be deleted.
    pub(super) fn restore(&mut self, id: String, run: EndedRun) {
        self.insert(id, run);
    }

    /// Takes out the oldest runs (skipping those `keep` names) until every limit of
    /// `config` holds at `now_unix_s`; returns them, oldest first, with the limit that
    /// took each. Their files are the caller's to delete, outside the registry lock.
    pub(super) fn take_expired(
        &mut self,
        config: &RecordingConfig,
        now_unix_s: f64,
        keep: impl Fn(&str) -> bool,
    ) -> Vec<Expired> {
        let mut taken = Vec::new();
        // The oldest run not kept, again after each one taken: only the runs it takes and
        // the few it keeps (latching ones) are visited, never the whole catalog.
        while let Some((id, run)) = self.runs.iter().find(|(id, _)| !keep(id)) {
            let limit = if config
                .max_age_s()
                .is_some_and(|age| run.started_unix_s < now_unix_s - age)
            {
                "max_age_days"
            } else if config.max_runs > 0 && self.runs.len() as u64 > config.max_runs {
                "max_runs"
            } else if config.max_bytes > 0 && self.bytes > config.max_bytes {
                "max_bytes"
            } else {
                // Oldest first: once the oldest is within every limit the rest are too,
                // except by age, which only grows older further back.
                break;
            };
            let id = id.clone();
            let path = self.path(&id);
            let run = self.take(&id).expect("found above");
            taken.push(Expired {
                id,
                path,
                run,
                limit,
            });
        }
        taken
    }
}

/// Deletes a recording file; one already gone counts as deleted.
pub(super) fn delete_file(path: &Path) -> std::io::Result<()> {
    match std::fs::remove_file(path) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(e),
    }
}

/// The file of run `id` in `dir`.
pub(super) fn recording_file(dir: &Path, id: &str) -> PathBuf {
    dir.join(format!("{id}.{}", recorder::FILE_EXTENSION))
}

/// The catalog record of the file `(id, path)`; `None` (logged) if it is not a readable
/// recording.
fn summarize((id, path): &(String, PathBuf)) -> Option<(String, EndedRun)> {
    let result = std::fs::metadata(path)
        .map_err(|e| e.to_string())
        .and_then(|m| {
            let summary = recorder::summarize(path).map_err(|e| e.to_string())?;
            Ok((summary, m.len()))
        });
    match result {
        Ok((summary, bytes)) => {
            if summary.manifest.identity.run_id != *id {
                tracing::warn!(path = %path.display(), manifest_run_id = %summary.manifest.identity.run_id, "recording's file name and manifest disagree; listed under the file name");
            }
            Some((id.clone(), EndedRun::from_summary(summary, bytes)))
        }
        Err(why) => {
            tracing::warn!(path = %path.display(), error = %why, "not a readable recording; skipped (left in place)");
            None
        }
    }
}

/// Run ids `run-YYYYMMDD-HHMMSS-mmm` (UTC): fixed width, so string order is creation
/// order; each strictly after the newest one known.
pub(super) mod run_id {
    const PREFIX: &str = "run-";
    const MS_PER_DAY: u64 = 86_400_000;

    /// The id of the wall-clock millisecond `ms` since the Unix epoch.
    pub(in crate::daemon) fn format(ms: u64) -> String {
        let (days, in_day) = (ms / MS_PER_DAY, ms % MS_PER_DAY);
        let (y, m, d) = civil_from_days(days as i64);
        let (s, milli) = (in_day / 1000, in_day % 1000);
        format!(
            "{PREFIX}{y:04}{m:02}{d:02}-{:02}{:02}{:02}-{milli:03}",
            s / 3600,
            s / 60 % 60,
            s % 60
        )
    }

    /// The millisecond of an id [`format`] made; `None` for any other string (an id of
    /// an older build, `run-2`).
    pub(in crate::daemon) fn parse(id: &str) -> Option<u64> {
        let rest = id.strip_prefix(PREFIX)?;
        let b = rest.as_bytes();
        if b.len() != 19 || b[8] != b'-' || b[15] != b'-' {
            return None;
        }
        let num = |r: std::ops::Range<usize>| -> Option<u64> {
            let s = rest.get(r)?;
            s.bytes()
                .all(|c| c.is_ascii_digit())
                .then(|| s.parse().ok())?
        };
        let (y, mo, d) = (num(0..4)?, num(4..6)?, num(6..8)?);
        let (h, mi, s, ms) = (num(9..11)?, num(11..13)?, num(13..15)?, num(16..19)?);
        if !(1..=12).contains(&mo) || !(1..=31).contains(&d) || h > 23 || mi > 59 || s > 59 {
            return None;
        }
        let days = u64::try_from(days_from_civil(y as i64, mo as i64, d as i64)).ok()?;
        let parsed = days * MS_PER_DAY + ((h * 60 + mi) * 60 + s) * 1000 + ms;
        // Only canonical ids (no 31 February).
        (format(parsed) == id).then_some(parsed)
    }

    /// The next id: the later of `now_ms` and one past `last_ms`.
    pub(in crate::daemon) fn next_ms(now_ms: u64, last_ms: Option<u64>) -> u64 {
        match last_ms {
            Some(last) if now_ms <= last => last + 1,
            _ => now_ms,
        }
    }

    /// Howard Hinnant's `civil_from_days`: the proleptic Gregorian date of a day count.
    fn civil_from_days(z: i64) -> (i64, i64, i64) {
        let z = z + 719_468;
        let era = z.div_euclid(146_097);
        let doe = z.rem_euclid(146_097);
        let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
        let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
        let mp = (5 * doy + 2) / 153;
        let d = doy - (153 * mp + 2) / 5 + 1;
        let m = if mp < 10 { mp + 3 } else { mp - 9 };
        (yoe + era * 400 + i64::from(m <= 2), m, d)
    }

    /// Its inverse, `days_from_civil`.
    fn days_from_civil(y: i64, m: i64, d: i64) -> i64 {
        let y = if m <= 2 { y - 1 } else { y };
        let era = y.div_euclid(400);
        let yoe = y.rem_euclid(400);
        let mp = if m > 2 { m - 3 } else { m + 9 };
        let doy = (153 * mp + 2) / 5 + d - 1;
        let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
        era * 146_097 + doe - 719_468
    }
}

#[cfg(test)]
mod tests {
    use super::run_id;

    #[test]
    fn run_ids_are_fixed_width_utc_times_that_parse_back_and_sort_in_time_order() {
        assert_eq!(run_id::format(0), "run-19700101-000000-000");
        // 2026-12-12 13:45:06.789 UTC.
        let ms = 1_797_083_106_789;
        assert_eq!(run_id::format(ms), "run-20261212-134506-789");
        assert_eq!(run_id::parse("run-20261212-134506-789"), Some(ms));
        let leap = run_id::parse("run-20280229-235959-999").unwrap();
        assert_eq!(run_id::format(leap + 1), "run-20280301-000000-000");
        for bad in [
            "run-2",
            "run-20270229-000000-000",
            "run-20261312-000000-000",
            "run-20261212-246000-000",
            "run-2026121-134506-7890",
            "ctl-20261212-134506-789",
        ] {
            assert_eq!(run_id::parse(bad), None, "{bad}");
        }
        let mut ids: Vec<String> = [ms + 1, 999, ms, 86_400_000 * 400]
            .iter()
            .map(|&m| run_id::format(m))
            .collect();
        ids.sort();
        let back: Vec<u64> = ids.iter().map(|i| run_id::parse(i).unwrap()).collect();
        assert!(back.windows(2).all(|w| w[0] < w[1]), "{ids:?}");
        // The clock going back (or standing still) never repeats an id.
        assert_eq!(run_id::next_ms(ms, Some(ms)), ms + 1);
        assert_eq!(run_id::next_ms(ms - 5000, Some(ms)), ms + 1);
        assert_eq!(run_id::next_ms(ms + 7, Some(ms)), ms + 7);
        assert_eq!(run_id::next_ms(ms, None), ms);
    }
}
