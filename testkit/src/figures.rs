//! What the bench binaries print their figures with: the machine's own jitter (the
//! baseline of any loop timing), quantiles, a process's resident memory, and a run's loop
//! timing on one line.

use std::time::{Duration, Instant};

use ckcm_proto::v1 as pb;

/// What the machine itself does to a thread that never sleeps: for `seconds`, a thread
/// at normal priority reads the clock in a loop and records every gap over 50 µs (at
/// SCHED_FIFO a spinner would also meet the kernel's real-time throttle, 95 % per
/// second). On a shared VM these gaps — the vCPU descheduled — bound any loop's timing.
pub fn machine_jitter(seconds: f64) -> (usize, f64, f64) {
    std::thread::spawn(move || {
        let end = Instant::now() + Duration::from_secs_f64(seconds);
        let mut last = Instant::now();
        let (mut count, mut total, mut max) = (0, 0.0, 0.0f64);
        loop {
            let now = Instant::now();
            if now > end {
                break;
            }
            let gap = (now - last).as_secs_f64();
            if gap > 50e-6 {
                count += 1;
                total += gap;
                max = max.max(gap);
            }
            last = now;
        }
        (count, total, max)
    })
    .join()
    .unwrap()
}

/// The `q` quantile of ascending `sorted` (nearest rank); NaN when empty.
pub fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

/// Seconds as microseconds, one decimal.
pub fn us(v: f64) -> String {
    format!("{:.1} µs", v * 1e6)
}

/// Resident memory of process `pid` (VmRSS), MiB; 0 when it cannot be read.
pub fn rss_mib(pid: u32) -> f64 {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.trim().trim_end_matches(" kB").trim().parse::<f64>().ok())
        .map_or(0.0, |kib| kib / 1024.0)
}

/// One line of a run's loop timing.
pub fn print_timing(label: &str, t: &pb::LoopTiming) {
    println!(
        "{label}: period error p50 {} p99 {} p99.9 {} max {}; overruns {}, missed {} ({} ticks)",
        us(t.period_error_p50_s),
        us(t.period_error_p99_s),
        us(t.period_error_p999_s),
        us(t.period_error_max_s),
        t.overruns,
        t.missed_ticks,
        t.samples
    );
}
