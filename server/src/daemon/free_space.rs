//! The free-space floor (`recording.min_free_bytes`) every file the daemon writes is
//! checked against before it is created: a file that fills the disk ends its run
//! RECORDING_FAILED (and can take a going REALTIME run on the same disk with it).

use std::path::Path;

use super::DaemonError;
use crate::config::RecordingConfig;

/// Refuses a run when the file system `dir` is on (or would be, as its nearest existing
/// ancestor) has less free space than `recording.min_free_bytes`: a run that fills the
/// disk would end RECORDING_FAILED.
pub(super) fn check_free_space(dir: &Path, config: &RecordingConfig) -> Result<(), DaemonError> {
    let floor = config.min_free_bytes;
    if floor == 0 {
        return Ok(());
    }
    let existing = dir
        .ancestors()
        .find(|p| p.exists())
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let free = rustix::fs::statvfs(existing)
        .map(|s| s.f_bavail.saturating_mul(s.f_frsize))
        .map_err(|e| {
            DaemonError::Internal(format!(
                "cannot read the free space of `{}` for recording.min_free_bytes ({floor}; 0 disables the check): {e}",
                existing.display()
            ))
        })?;
    if config.too_little_free(free) {
        return Err(DaemonError::ResourceExhausted(format!(
            "the data dir `{}` has {free} bytes free, under recording.min_free_bytes ({floor}); free some space or lower the floor (0 disables the check)",
            existing.display()
        )));
    }
    Ok(())
}
