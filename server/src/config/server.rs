//! `[server]`: where ckcmd listens, where recordings go, and the daemon-wide caps and
//! message-size limits; the address is a `SocketAddr` from the moment it is read.

use ckcm_control::FieldErrors;
use ckcm_control::params::short;
use std::net::SocketAddr;
use std::path::PathBuf;

use serde::{Deserialize, Deserializer, Serialize};

/// Log output format.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LogFormat {
    /// Human-readable lines.
    Text,
    /// One JSON object per line.
    Json,
}

/// `[server]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServerConfig {
    /// Address to serve gRPC on.
    #[serde(deserialize_with = "deserialize_listen")]
    pub listen: SocketAddr,
    /// Where recordings go.
    pub data_dir: PathBuf,
    /// Accelerated runs allowed at once (RESOURCE_EXHAUSTED beyond).
    pub max_accelerated_runs: u32,
    /// Longest run a client may ask for, s.
    pub max_duration_s: f64,
    /// Most ticks a run may have (duration / period), whatever its period.
    pub max_ticks: u64,
    /// Log format.
    pub log_format: LogFormat,
    /// SCHED_FIFO priority of REALTIME run threads (up to [`MAX_REALTIME_PRIORITY`]);
    /// 0 keeps normal scheduling.
    pub realtime_priority: u8,
    /// CPUs the REALTIME run threads are pinned to (indices below the machine's CPU
    /// count, no duplicates); empty leaves them where the scheduler puts them.
    pub cpu_affinity: Vec<usize>,
    /// `mlockall(MCL_CURRENT | MCL_FUTURE)` at start, so that no page of the daemon is
    /// ever paged out under a run (needs CAP_IPC_LOCK or an unlimited RLIMIT_MEMLOCK).
    pub lock_memory: bool,
    /// Hold the kernel's CPU wake-up latency request (`/dev/cpu_dma_latency`, PM QoS) at
    /// this many µs for the daemon's life, so idle CPUs stay in shallow states and a
    /// datagram wakes a waiting run thread in µs, not in the ~100 µs of a deep idle
    /// state (or a VM's halted vCPU). Absent: no request (the default). Needs root.
    #[serde(default)]
    pub cpu_wakeup_latency_us: Option<u32>,
    /// Largest request message any service decodes, bytes
    /// ([`MIN_MESSAGE_BYTES`] to [`MAX_MESSAGE_BYTES`]).
    pub max_message_bytes: usize,
    /// Serve a non-loopback address without tokens (anyone reaching it may command).
    pub allow_unauthenticated_remote: bool,
    /// Seconds of the most recent samples a live run's hub keeps for late subscribers
    /// (up to [`MAX_LIVE_HISTORY_S`]); older history is read from the recording.
    pub live_history_s: f64,
}

/// Smallest `server.max_message_bytes`.
pub const MIN_MESSAGE_BYTES: usize = 1024;
/// Largest `server.max_message_bytes`.
pub const MAX_MESSAGE_BYTES: usize = 64 * 1024 * 1024;
/// Longest `server.live_history_s`, s: ten minutes at 10 kHz is 6 M samples (1.3 GB).
pub const MAX_LIVE_HISTORY_S: f64 = 600.0;
/// Highest SCHED_FIFO priority (Linux allows 1-99).
pub const MAX_REALTIME_PRIORITY: u8 = 99;

const KIB: usize = 1024;
const MIB: usize = 1024 * KIB;

/// `server.listen` as written, or the rule it breaks.
pub(super) fn parse_listen(text: &str) -> Result<SocketAddr, String> {
    text.parse().map_err(|_| {
        format!("must be an IP address and port such as 127.0.0.1:50051, got `{text}`")
    })
}

pub(super) fn deserialize_listen<'de, D: Deserializer<'de>>(d: D) -> Result<SocketAddr, D::Error> {
    parse_listen(&String::deserialize(d)?).map_err(serde::de::Error::custom)
}

impl ServerConfig {
    /// Records every rule `[server]` breaks that needs no other section.
    pub(super) fn validate(&self, errors: &mut FieldErrors) {
        if !(MIN_MESSAGE_BYTES..=MAX_MESSAGE_BYTES).contains(&self.max_message_bytes) {
            errors.push(
                "server.max_message_bytes",
                format!(
                    "must be {MIN_MESSAGE_BYTES} ({} KiB) to {MAX_MESSAGE_BYTES} ({} MiB), got {}",
                    MIN_MESSAGE_BYTES / KIB,
                    MAX_MESSAGE_BYTES / MIB,
                    self.max_message_bytes
                ),
            );
        }
        if self.data_dir.as_os_str().is_empty() {
            errors.push("server.data_dir", "must not be empty");
        }
        if self.max_accelerated_runs == 0 {
            errors.push("server.max_accelerated_runs", "must be ≥ 1, got 0");
        }
        if self.max_ticks == 0 {
            errors.push("server.max_ticks", "must be ≥ 1, got 0");
        }
        if !(self.max_duration_s.is_finite() && self.max_duration_s > 0.0) {
            errors.push(
                "server.max_duration_s",
                format!("must be finite and > 0, got {}", short(self.max_duration_s)),
            );
        }
        if !(self.live_history_s.is_finite()
            && self.live_history_s > 0.0
            && self.live_history_s <= MAX_LIVE_HISTORY_S)
        {
            errors.push(
                "server.live_history_s",
                format!(
                    "must be finite, > 0 and ≤ {} s, got {}",
                    short(MAX_LIVE_HISTORY_S),
                    short(self.live_history_s)
                ),
            );
        }
        validate_cpu_affinity(&self.cpu_affinity, machine_cpu_count(), errors);
        if let Some(us) = self.cpu_wakeup_latency_us
            && us > MAX_CPU_WAKEUP_LATENCY_US
        {
            errors.push(
                "server.cpu_wakeup_latency_us",
                format!(
                    "must be 0-{MAX_CPU_WAKEUP_LATENCY_US} µs (or absent: no request), got {us}"
                ),
            );
        }
        if self.realtime_priority > MAX_REALTIME_PRIORITY {
            errors.push(
                "server.realtime_priority",
                format!(
                    "must be 0 (off) or a SCHED_FIFO priority 1-{MAX_REALTIME_PRIORITY}, got {}",
                    self.realtime_priority
                ),
            );
        }
    }
}

/// Largest `server.cpu_wakeup_latency_us`: beyond 10 ms the request asks for nothing.
pub const MAX_CPU_WAKEUP_LATENCY_US: u32 = 10_000;

/// Records every entry of `server.cpu_affinity` that is not a CPU of a machine with
/// `cpu_count` CPUs, or that repeats an earlier one.
fn validate_cpu_affinity(cpus: &[usize], cpu_count: usize, errors: &mut FieldErrors) {
    for (i, &cpu) in cpus.iter().enumerate() {
        if cpu >= cpu_count {
            errors.push(
                format!("server.cpu_affinity[{i}]"),
                format!(
                    "must be a CPU index below this machine's {cpu_count} CPUs (0-{}), got {cpu}",
                    cpu_count.saturating_sub(1)
                ),
            );
        } else if let Some(first) = cpus[..i].iter().position(|&c| c == cpu) {
            errors.push(
                format!("server.cpu_affinity[{i}]"),
                format!(
                    "must not repeat a CPU, got {cpu} again (also server.cpu_affinity[{first}])"
                ),
            );
        }
    }
}

/// CPUs of this machine: one past the highest index in /sys/devices/system/cpu/present
/// (`0-3`, `0-3,8-11`), which counts CPUs that `isolcpus` keeps out of the process's
/// default affinity (those are the ones a lab pins its runs to); where that file cannot
/// be read, the CPUs the process may run on.
pub(super) fn machine_cpu_count() -> usize {
    std::fs::read_to_string("/sys/devices/system/cpu/present")
        .ok()
        .and_then(|text| highest_cpu(&text))
        .map(|highest| highest + 1)
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, usize::from))
}

/// The highest CPU of a kernel CPU list such as `0-3,8-11`.
fn highest_cpu(list: &str) -> Option<usize> {
    list.trim()
        .split(',')
        .filter_map(|range| range.rsplit('-').next()?.trim().parse().ok())
        .max()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::tests::{errors_of, listen_flag, load};
    use crate::config::{DaemonConfig, Overrides};

    const OP: &str = "operator-token-0123456789";

    #[test]
    fn a_remote_address_needs_tokens_or_the_explicit_opt_out() {
        let remote = listen_flag("0.0.0.0:50051");
        let errors = load(None, &[], &remote).unwrap_err();
        assert_eq!(errors.len(), 1, "{errors:?}");
        assert!(
            errors[0].starts_with("server.listen: `0.0.0.0:50051` is not a loopback address"),
            "{errors:?}"
        );
        let allowed = Overrides {
            allow_unauthenticated_remote: true,
            ..remote.clone()
        };
        let c = load(None, &[], &allowed).unwrap();
        assert!(c.serves_remote_unauthenticated());
        let c = load(
            Some("[server]\nallow_unauthenticated_remote = true\n"),
            &[],
            &remote,
        )
        .unwrap();
        assert!(c.server.allow_unauthenticated_remote);
        let with_token =
            format!("[[auth.tokens]]\nname = \"alice\"\nrole = \"operator\"\ntoken = \"{OP}\"\n");
        let c = load(Some(&with_token), &[], &remote).unwrap();
        assert!(!c.serves_remote_unauthenticated());
        for loopback in ["127.0.0.1:0", "127.1.2.3:9", "[::1]:50051"] {
            assert!(
                load(None, &[], &listen_flag(loopback)).is_ok(),
                "{loopback}"
            );
        }
    }

    #[test]
    fn max_message_bytes_defaults_to_4_mib_within_1_kib_to_64_mib() {
        let c = load(None, &[], &Overrides::default()).unwrap();
        assert_eq!(c.server.max_message_bytes, 4 * 1024 * 1024);
        for bad in [0usize, 1023, 64 * 1024 * 1024 + 1] {
            let errors = errors_of(&format!("[server]\nmax_message_bytes = {bad}\n"), &[]);
            assert!(
                errors[0].starts_with(
                    "server.max_message_bytes: must be 1024 (1 KiB) to 67108864 (64 MiB)"
                ),
                "{errors:?}"
            );
        }
        for good in [1024usize, 64 * 1024 * 1024] {
            assert!(
                load(
                    Some(&format!("[server]\nmax_message_bytes = {good}\n")),
                    &[],
                    &Overrides::default()
                )
                .is_ok()
            );
        }
    }

    #[test]
    fn live_history_defaults_to_ten_seconds_and_must_be_finite_positive_and_capped() {
        let c = load(None, &[], &Overrides::default()).unwrap();
        assert_eq!(c.server.live_history_s, 10.0);
        for bad in ["0.0", "-1.0", "601.0", "nan", "inf"] {
            let errors = errors_of(&format!("[server]\nlive_history_s = {bad}\n"), &[]);
            assert_eq!(errors.len(), 1, "{errors:?}");
            assert!(
                errors[0]
                    .starts_with("server.live_history_s: must be finite, > 0 and ≤ 600 s, got"),
                "{errors:?}"
            );
        }
        let c = load(
            Some("[server]\nlive_history_s = 0.5\n"),
            &[],
            &Overrides::default(),
        )
        .unwrap();
        assert_eq!(c.server.live_history_s, 0.5);
    }

    #[test]
    fn a_bad_listen_address_is_listed_with_the_other_errors() {
        let errors = errors_of(
            "[server]\nlisten = \"localhost\"\nmax_ticks = 0\nrealtime_priority = 100\n",
            &[],
        );
        assert_eq!(
            errors.iter().map(ToString::to_string).collect::<Vec<_>>(),
            [
                "server.listen: must be an IP address and port such as 127.0.0.1:50051, got `localhost`",
                "server.max_ticks: must be ≥ 1, got 0",
                "server.realtime_priority: must be 0 (off) or a SCHED_FIFO priority 1-99, got 100",
            ]
        );
        // The same rule for --listen, which reaches the configuration as a string.
        let errors = load(
            Some("[server]\nmax_ticks = 0\n"),
            &[],
            &listen_flag("50051"),
        )
        .unwrap_err();
        assert_eq!(errors.len(), 2, "{errors:?}");
        assert_eq!(
            errors[0],
            "server.listen: must be an IP address and port such as 127.0.0.1:50051, got `50051`"
        );
        let env = [("CKCM__SERVER__LISTEN", "[::1]")];
        let errors = load(None, &env, &Overrides::default()).unwrap_err();
        assert_eq!(errors.len(), 1, "{errors:?}");
        assert!(errors[0].starts_with("server.listen:"), "{errors:?}");
    }

    #[test]
    fn the_listen_address_is_typed_and_prints_as_written() {
        let c = load(
            Some("[server]\nlisten = \"[::1]:6000\"\n"),
            &[],
            &Overrides::default(),
        )
        .unwrap();
        assert_eq!(c.server.listen, "[::1]:6000".parse::<SocketAddr>().unwrap());
        let json = serde_json::to_value(&c).unwrap();
        assert_eq!(json["server"]["listen"], "[::1]:6000");
        let back: DaemonConfig = serde_json::from_value(json).unwrap();
        assert_eq!(back, c);
    }

    #[test]
    fn cpu_affinity_names_each_bad_entry_and_its_rule() {
        let mut errors = FieldErrors::none();
        validate_cpu_affinity(&[0, 4, 2, 0, 2, 3], 4, &mut errors);
        assert_eq!(
            errors.iter().map(ToString::to_string).collect::<Vec<_>>(),
            [
                "server.cpu_affinity[1]: must be a CPU index below this machine's 4 CPUs (0-3), got 4",
                "server.cpu_affinity[3]: must not repeat a CPU, got 0 again (also server.cpu_affinity[0])",
                "server.cpu_affinity[4]: must not repeat a CPU, got 2 again (also server.cpu_affinity[2])",
            ]
        );
        let mut errors = FieldErrors::none();
        validate_cpu_affinity(&[], 1, &mut errors);
        validate_cpu_affinity(&[3, 0, 1], 4, &mut errors);
        assert!(errors.is_empty(), "{errors:?}");
    }

    #[test]
    fn cpu_affinity_and_lock_memory_load_validated_and_default_off() {
        let c = load(None, &[], &Overrides::default()).unwrap();
        assert!(c.server.cpu_affinity.is_empty());
        assert!(!c.server.lock_memory);
        let n = machine_cpu_count();
        assert!(n >= 1);
        let c = load(
            Some(&format!(
                "[server]\ncpu_affinity = [{}]\nlock_memory = true\n",
                n - 1
            )),
            &[],
            &Overrides::default(),
        )
        .unwrap();
        assert_eq!(c.server.cpu_affinity, [n - 1]);
        assert!(c.server.lock_memory);
        let errors = errors_of(&format!("[server]\ncpu_affinity = [0, {n}, 0]\n"), &[]);
        assert_eq!(
            errors.iter().map(ToString::to_string).collect::<Vec<_>>(),
            [
                format!(
                    "server.cpu_affinity[1]: must be a CPU index below this machine's {n} CPUs (0-{}), got {n}",
                    n - 1
                ),
                "server.cpu_affinity[2]: must not repeat a CPU, got 0 again (also server.cpu_affinity[0])"
                    .to_string(),
            ]
        );
        let errors = errors_of("[server]\ncpu_affinity = [-1]\n", &[]);
        assert!(errors[0].contains("cpu_affinity"), "{errors:?}");
    }

    #[test]
    fn the_machine_cpu_count_comes_from_the_kernel_cpu_list() {
        assert_eq!(highest_cpu("0-1\n"), Some(1));
        assert_eq!(highest_cpu("0-3,8-11"), Some(11));
        assert_eq!(highest_cpu("0"), Some(0));
        assert_eq!(highest_cpu(""), None);
        let present = std::fs::read_to_string("/sys/devices/system/cpu/present").unwrap();
        assert_eq!(machine_cpu_count(), highest_cpu(&present).unwrap() + 1);
        assert!(machine_cpu_count() >= std::thread::available_parallelism().unwrap().get());
    }
}
