//! `[recording]`: how the run recordings are written, what the daemon asks of the disk
//! they go to, and how long it keeps them. A run whose recording cannot be written ends
//! RECORDING_FAILED, so StartRun refuses to begin one when the data dir is already nearly
//! full; the retention limits remove the oldest ended runs.

use ckcm_control::FieldErrors;
use std::time::Duration;

use serde::{Deserialize, Serialize};

/// `recording.min_free_bytes` by default: 256 MiB, about 20 minutes of a 1 kHz run at
/// the MCAP recording's 213 bytes a sample.
pub const DEFAULT_MIN_FREE_BYTES: u64 = 256 * 1024 * 1024;
/// Default `recording.flush_interval_ms`: a `kill -9` loses at most this much of a run.
pub const DEFAULT_FLUSH_INTERVAL_MS: u64 = 100;
/// Allowed `recording.flush_interval_ms` (a chunk per 1 ms is already a chunk a tick).
pub const FLUSH_INTERVAL_RANGE_MS: std::ops::RangeInclusive<u64> = 1..=60_000;

/// Default `recording.max_runs`: a lab scripting 500 runs a day, for about six weeks
/// (docs/daemon.md argues the three retention defaults).
pub const DEFAULT_MAX_RUNS: u64 = 20_000;
/// Default `recording.max_bytes`: 200 GiB, a month of 8 hours a day of 1 kHz REALTIME
/// runs (≈ 6.1 GiB a day at 213 bytes a sample) with room to spare.
pub const DEFAULT_MAX_BYTES: u64 = 200 * 1024 * 1024 * 1024;
/// Default `recording.max_age_days`: three months, a month of work and its write-up.
pub const DEFAULT_MAX_AGE_DAYS: u64 = 90;
/// Largest `recording.max_runs`: the catalog keeps every run in memory (about 2 KB
/// each, docs/daemon.md), so a million runs is 2 GB.
pub const MAX_RUNS_CAP: u64 = 1_000_000;
/// Largest `recording.max_age_days`: a century (and no overflow in seconds).
pub const MAX_AGE_DAYS_CAP: u64 = 36_500;

/// `[recording]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RecordingConfig {
    /// Free space the data dir's file system must have for StartRun to start a run,
    /// bytes (RESOURCE_EXHAUSTED below it); 0 disables the check.
    pub min_free_bytes: u64,
    /// Longest time recorded samples wait in memory before their chunk is written, ms.
    pub flush_interval_ms: u64,
    /// Most ended runs kept; the oldest beyond it are deleted (0: no limit).
    pub max_runs: u64,
    /// Most bytes of ended runs' recordings kept; the oldest beyond it are deleted (0: no
    /// limit).
    pub max_bytes: u64,
    /// Ended runs started longer ago than this many days are deleted (0: no limit).
    pub max_age_days: u64,
}

impl Default for RecordingConfig {
    fn default() -> Self {
        RecordingConfig {
            min_free_bytes: DEFAULT_MIN_FREE_BYTES,
            flush_interval_ms: DEFAULT_FLUSH_INTERVAL_MS,
            max_runs: DEFAULT_MAX_RUNS,
            max_bytes: DEFAULT_MAX_BYTES,
            max_age_days: DEFAULT_MAX_AGE_DAYS,
        }
    }
}

impl RecordingConfig {
    /// Whether `free` bytes are too few to start a run.
    pub fn too_little_free(&self, free: u64) -> bool {
        free < self.min_free_bytes
    }

    /// The flush interval as a duration, for the recording writer.
    pub fn flush_interval(&self) -> Duration {
        Duration::from_millis(self.flush_interval_ms)
    }

    /// Records every rule `[recording]` breaks.
    pub fn validate(&self, errors: &mut FieldErrors) {
        if !FLUSH_INTERVAL_RANGE_MS.contains(&self.flush_interval_ms) {
            errors.push(
                "recording.flush_interval_ms",
                format!(
                    "must be {} to {} ms, got {}",
                    FLUSH_INTERVAL_RANGE_MS.start(),
                    FLUSH_INTERVAL_RANGE_MS.end(),
                    self.flush_interval_ms
                ),
            );
        }
        if self.max_runs > MAX_RUNS_CAP {
            errors.push(
                "recording.max_runs",
                format!(
                    "must be ≤ {MAX_RUNS_CAP} (0: no limit), got {}",
                    self.max_runs
                ),
            );
        }
        if self.max_age_days > MAX_AGE_DAYS_CAP {
            errors.push(
                "recording.max_age_days",
                format!(
                    "must be ≤ {MAX_AGE_DAYS_CAP} (0: no limit), got {}",
                    self.max_age_days
                ),
            );
        }
    }

    /// The age limit in seconds (`None`: no limit).
    pub fn max_age_s(&self) -> Option<f64> {
        (self.max_age_days > 0).then_some(self.max_age_days as f64 * 86_400.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_floor_defaults_to_256_mib_and_zero_disables_it() {
        let c = RecordingConfig::default();
        assert_eq!(c.min_free_bytes, 268_435_456);
        assert!(c.too_little_free(268_435_455));
        assert!(!c.too_little_free(268_435_456));
        let off = RecordingConfig {
            min_free_bytes: 0,
            ..RecordingConfig::default()
        };
        assert!(!off.too_little_free(0));
    }

    #[test]
    fn the_flush_interval_defaults_to_100_ms_and_must_be_1_ms_to_a_minute() {
        let config = RecordingConfig::default();
        assert_eq!(config.flush_interval(), Duration::from_millis(100));
        let mut errors = FieldErrors::none();
        config.validate(&mut errors);
        assert!(errors.is_empty());
        for bad in [0, 60_001] {
            RecordingConfig {
                flush_interval_ms: bad,
                ..RecordingConfig::default()
            }
            .validate(&mut errors);
        }
        assert_eq!(
            errors.iter().map(ToString::to_string).collect::<Vec<_>>(),
            [
                "recording.flush_interval_ms: must be 1 to 60000 ms, got 0",
                "recording.flush_interval_ms: must be 1 to 60000 ms, got 60001"
            ]
        );
    }

    #[test]
    fn the_section_loads_from_the_file_and_the_environment() {
        use crate::config::Overrides;
        use crate::config::tests::load as load_with;
        let load =
            |toml: &str, env: &[(&str, &str)]| load_with(Some(toml), env, &Overrides::default());
        let defaults = load("", &[]).unwrap().recording;
        assert_eq!(defaults, RecordingConfig::default());
        let off = load("[recording]\nmin_free_bytes = 0\n", &[]).unwrap();
        assert_eq!(off.recording.min_free_bytes, 0);
        let env = load("", &[("CKCM__RECORDING__MIN_FREE_BYTES", "4096")]).unwrap();
        assert_eq!(env.recording.min_free_bytes, 4096);
        let flush = load("[recording]\nflush_interval_ms = 250\n", &[]).unwrap();
        assert_eq!(flush.recording.flush_interval(), Duration::from_millis(250));
        let kept = load(
            "[recording]\nmax_runs = 5\nmax_bytes = 0\nmax_age_days = 7\n",
            &[("CKCM__RECORDING__MAX_BYTES", "1000")],
        )
        .unwrap()
        .recording;
        assert_eq!((kept.max_runs, kept.max_bytes), (5, 1000));
        assert_eq!(kept.max_age_s(), Some(7.0 * 86_400.0));
        assert_eq!((defaults.max_runs, defaults.max_age_days), (20_000, 90));
        assert_eq!(defaults.max_bytes, 200 << 30);
        let errors = load(
            "[recording]\nmax_runs = 1000001\nmax_age_days = 36501\n",
            &[],
        )
        .unwrap_err();
        assert_eq!(
            errors.iter().map(ToString::to_string).collect::<Vec<_>>(),
            [
                "recording.max_runs: must be ≤ 1000000 (0: no limit), got 1000001",
                "recording.max_age_days: must be ≤ 36500 (0: no limit), got 36501"
            ]
        );
        let errors = load("[recording]\nmax_bytes = -1\n", &[]).unwrap_err();
        assert!(errors.join("\n").contains("max_bytes"), "{errors:?}");
        let errors = load("[recording]\nmin_free_byte = 1\n", &[]).unwrap_err();
        assert!(errors.join("\n").contains("min_free_byte"), "{errors:?}");
        let errors = load("[recording]\nflush_interval_ms = 0\n", &[]).unwrap_err();
        assert!(
            errors
                .iter()
                .any(|e| e == "recording.flush_interval_ms: must be 1 to 60000 ms, got 0"),
            "{errors:?}"
        );
    }
}
