//! Wall-clock time as the daemon reports it: seconds since the Unix epoch.
//!
//! Only for timestamps shown to people and written to recordings; every interval the
//! daemon measures (deadlines, timeouts, heartbeats) uses the monotonic `Instant`.

use std::time::{SystemTime, UNIX_EPOCH};

/// Now, in seconds since the Unix epoch (0 if the system clock is set before it).
pub fn unix_now() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}
