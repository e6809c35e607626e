//! `[recording]`: what the daemon asks of the disk its recordings go to. A run whose
//! recording cannot be written ends RECORDING_FAILED, so StartRun refuses to begin one
//! when the data dir is already nearly full.

use serde::{Deserialize, Serialize};

/// `recording.min_free_bytes` by default: 256 MiB, about 7 minutes of a 1 kHz run at
/// today's 590 bytes a sample, and far more in a compressed file.
pub const DEFAULT_MIN_FREE_BYTES: u64 = 256 * 1024 * 1024;

/// `[recording]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RecordingConfig {
    /// Free space the data dir's file system must have for StartRun to start a run,
    /// bytes (RESOURCE_EXHAUSTED below it); 0 disables the check.
    pub min_free_bytes: u64,
}

impl Default for RecordingConfig {
    fn default() -> Self {
        RecordingConfig {
            min_free_bytes: DEFAULT_MIN_FREE_BYTES,
        }
    }
}

impl RecordingConfig {
    /// Whether `free` bytes are too few to start a run.
    pub fn too_little_free(&self, free: u64) -> bool {
        free < self.min_free_bytes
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
        let off = RecordingConfig { min_free_bytes: 0 };
        assert!(!off.too_little_free(0));
    }

    #[test]
    fn the_section_loads_from_the_file_and_the_environment() {
        use crate::config::Overrides;
        use crate::config::tests::load as load_with;
        let load =
            |toml: &str, env: &[(&str, &str)]| load_with(Some(toml), env, &Overrides::default());
        assert_eq!(
            load("", &[]).unwrap().recording.min_free_bytes,
            DEFAULT_MIN_FREE_BYTES
        );
        let off = load("[recording]\nmin_free_bytes = 0\n", &[]).unwrap();
        assert_eq!(off.recording.min_free_bytes, 0);
        let env = load("", &[("CKCM__RECORDING__MIN_FREE_BYTES", "4096")]).unwrap();
        assert_eq!(env.recording.min_free_bytes, 4096);
        let errors = load("[recording]\nmin_free_byte = 1\n", &[]).unwrap_err();
        assert!(errors.join("\n").contains("min_free_byte"), "{errors:?}");
    }
}
