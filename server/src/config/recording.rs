//! `[recording]`: how the run recordings are written. (Another part of issue 10 adds
//! `min_free_bytes` beside `flush_interval_ms` here.)

use std::time::Duration;

use serde::{Deserialize, Serialize};

/// Default `recording.flush_interval_ms`: a `kill -9` loses at most this much of a run.
pub const DEFAULT_FLUSH_INTERVAL_MS: u64 = 100;
/// Allowed `recording.flush_interval_ms` (a chunk per 1 ms is already a chunk a tick).
pub const FLUSH_INTERVAL_RANGE_MS: std::ops::RangeInclusive<u64> = 1..=60_000;

/// `[recording]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RecordingConfig {
    /// Longest time recorded samples wait in memory before their chunk is written, ms.
    pub flush_interval_ms: u64,
}

impl Default for RecordingConfig {
    fn default() -> Self {
        RecordingConfig {
            flush_interval_ms: DEFAULT_FLUSH_INTERVAL_MS,
        }
    }
}

impl RecordingConfig {
    /// The flush interval as a duration, for the recording writer.
    pub fn flush_interval(&self) -> Duration {
        Duration::from_millis(self.flush_interval_ms)
    }

    /// Records every rule `[recording]` breaks.
    pub fn validate(&self, errors: &mut Vec<String>) {
        if !FLUSH_INTERVAL_RANGE_MS.contains(&self.flush_interval_ms) {
            errors.push(format!(
                "recording.flush_interval_ms: must be {} to {} ms, got {}",
                FLUSH_INTERVAL_RANGE_MS.start(),
                FLUSH_INTERVAL_RANGE_MS.end(),
                self.flush_interval_ms
            ));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_flush_interval_defaults_to_100_ms_and_must_be_1_ms_to_a_minute() {
        let config = RecordingConfig::default();
        assert_eq!(config.flush_interval(), Duration::from_millis(100));
        let mut errors = Vec::new();
        config.validate(&mut errors);
        assert!(errors.is_empty());
        for bad in [0, 60_001] {
            RecordingConfig {
                flush_interval_ms: bad,
            }
            .validate(&mut errors);
        }
        assert_eq!(
            errors,
            [
                "recording.flush_interval_ms: must be 1 to 60000 ms, got 0",
                "recording.flush_interval_ms: must be 1 to 60000 ms, got 60001"
            ]
        );
    }
}
