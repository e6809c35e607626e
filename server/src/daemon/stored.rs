//! The daemon's own JSON files (sweeps' plan, meta and end, tunings, their progress,
//! presets, controllers): each written whole under a temporary name, synced and renamed,
//! after the free-space floor (`recording.min_free_bytes`) is checked for its directory;
//! a failed write is RESOURCE_EXHAUSTED when the disk is full. Every float these files
//! hold that may be non-finite is written through `ckcm_engine::json_float` so that it
//! reads back; a file that does not read gives its path and the reason, and the scans
//! log it (never a silent skip, never a deletion).

use std::path::Path;

use serde::{Serialize, de::DeserializeOwned};

use super::DaemonError;
use super::free_space::check_free_space;
use crate::config::RecordingConfig;

/// Writes `value` as JSON to `path` (its directory made if need be) through a temporary
/// name, once the free-space floor allows; `what` names the file in errors.
pub(super) fn write_json(
    path: &Path,
    value: &impl Serialize,
    floor: &RecordingConfig,
    what: &str,
) -> Result<(), DaemonError> {
    let dir = path.parent().unwrap_or(Path::new("."));
    check_free_space(dir, floor)?;
    let text = serde_json::to_string_pretty(value)
        .map_err(|e| DaemonError::Internal(format!("cannot encode {what}: {e}")))?;
    let write = || -> std::io::Result<()> {
        std::fs::create_dir_all(dir)?;
        let tmp = path.with_extension("tmp");
        std::fs::write(&tmp, text)?;
        std::fs::File::open(&tmp)?.sync_all()?;
        std::fs::rename(&tmp, path)
    };
    write().map_err(|e| DaemonError::storage(&format!("{what} ({})", path.display()), &e))
}

/// Reads `path` as JSON, or the reason it does not read (a missing file included).
pub(super) fn read_json<T: DeserializeOwned>(path: &Path) -> Result<T, String> {
    let text = std::fs::read_to_string(path).map_err(|e| e.to_string())?;
    serde_json::from_str(&text).map_err(|e| e.to_string())
}

/// [`read_json`], logging a file that exists but does not read (path and reason) as
/// `what`; `None` for it and for a missing file.
pub(super) fn read_logged<T: DeserializeOwned>(path: &Path, what: &str) -> Option<T> {
    if !path.exists() {
        return None;
    }
    match read_json(path) {
        Ok(v) => Some(v),
        Err(reason) => {
            tracing::warn!(path = %path.display(), %reason, "{what} does not read; skipped, left in place");
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_reads_back_and_a_damaged_one_says_why() {
        let dir = std::env::temp_dir().join(format!("ckcm-stored-{}", std::process::id()));
        let path = dir.join("a/b.json");
        let floor = RecordingConfig {
            min_free_bytes: 0,
            ..RecordingConfig::default()
        };
        write_json(&path, &vec![1.5, 2.0], &floor, "a list").unwrap();
        assert_eq!(read_json::<Vec<f64>>(&path).unwrap(), vec![1.5, 2.0]);
        assert!(!path.with_extension("tmp").exists());
        std::fs::write(&path, "[1.5, nul").unwrap();
        let reason = read_json::<Vec<f64>>(&path).unwrap_err();
        assert!(reason.contains("line 1"), "{reason}");
        assert_eq!(read_logged::<Vec<f64>>(&path, "a list"), None);
        assert_eq!(
            read_logged::<Vec<f64>>(&dir.join("none.json"), "a list"),
            None
        );
        let huge_floor = RecordingConfig {
            min_free_bytes: u64::MAX,
            ..RecordingConfig::default()
        };
        match write_json(&path, &1, &huge_floor, "a number") {
            Err(DaemonError::ResourceExhausted(m)) => {
                assert!(m.contains("recording.min_free_bytes"), "{m}")
            }
            other => panic!("expected RESOURCE_EXHAUSTED, got {other:?}"),
        }
        std::fs::remove_dir_all(&dir).ok();
    }
}
