//! `server.cpu_wakeup_latency_us`: the daemon's PM QoS request on `/dev/cpu_dma_latency`,
//! held (the file kept open) for the process's life, as cyclictest does.

use std::fs::File;
use std::io::Write;

/// Asks the kernel to keep every CPU's wake-up latency at most `us` µs; the request lasts
/// as long as the returned file is open.
///
/// # Errors
/// The device cannot be opened (not root, no PM QoS in the kernel) or written.
pub fn hold(us: u32) -> std::io::Result<File> {
    let mut file = File::options().write(true).open("/dev/cpu_dma_latency")?;
    // The device takes a native-endian 32-bit integer (or its decimal text).
    file.write_all(&(us as i32).to_ne_bytes())?;
    Ok(file)
}
