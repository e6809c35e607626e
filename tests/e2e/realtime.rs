//! `server.cpu_affinity` for real: a REALTIME run's loop thread is pinned to the
//! configured CPU (the kernel's own account, /proc/self/task/TID/status), GetRun says so
//! from StartRun on and after the run ended, and an ACCELERATED run is never pinned;
//! `server.lock_memory` locks the real binary's pages where the process may (VmLck), and
//! warns exactly once where it may not.

use std::io::Read as _;
use std::process::Stdio;

use ckcm_control::LawKind;
use ckcm_proto::v1 as pb;
use ckcm_testkit::{Ckcmd, Setup, grpc};

use crate::start_preset;

/// The CPUs of a kernel CPU list such as `0-3,8` (Cpus_allowed_list), ascending.
fn cpu_list(text: &str) -> Vec<u32> {
    let mut cpus = Vec::new();
    for range in text.trim().split(',').filter(|r| !r.is_empty()) {
        let (a, b) = range.split_once('-').unwrap_or((range, range));
        cpus.extend(a.parse::<u32>().unwrap()..=b.parse::<u32>().unwrap());
    }
    cpus
}

fn cpus_allowed(status_path: &str) -> Option<Vec<u32>> {
    let status = std::fs::read_to_string(status_path).ok()?;
    let line = status
        .lines()
        .find_map(|l| l.strip_prefix("Cpus_allowed_list:"))?;
    Some(cpu_list(line))
}

/// CPU masks of this process's run loop threads (`ckcm-run-…`, the name cut to 15 bytes).
fn run_thread_masks() -> Vec<Vec<u32>> {
    let mut masks = Vec::new();
    for task in std::fs::read_dir("/proc/self/task").unwrap().flatten() {
        let dir = task.path();
        let comm = std::fs::read_to_string(dir.join("comm")).unwrap_or_default();
        if comm.starts_with("ckcm-run-")
            && let Some(mask) = cpus_allowed(&format!("{}/status", dir.display()))
        {
            masks.push(mask);
        }
    }
    masks
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_realtime_run_thread_is_pinned_to_server_cpu_affinity() {
    let allowed = cpus_allowed("/proc/self/status").unwrap();
    // The last CPU this process may use: pinning there is always permitted.
    let cpu = *allowed.last().unwrap();
    let daemon = Setup::new("cpu-affinity")
        .toml(&format!(
            "[server]\ncpu_affinity = [{cpu}]\nrealtime_priority = 0\n"
        ))
        .start()
        .await;
    let channel = daemon.channel().await;
    let run = start_preset(&channel, LawKind::TdeLinear, 30.0, pb::Clock::Realtime).await;
    assert_eq!(run.realtime_cpus, [cpu], "StartRun's answer");
    assert!(!run.realtime_elevated, "priority 0 asks for no SCHED_FIFO");
    // The kernel's account of the loop thread: some run thread of this process has
    // exactly the configured CPU (other tests' run threads keep the process's mask).
    let masks = run_thread_masks();
    assert!(
        masks.iter().any(|m| m == &[cpu]),
        "no run thread pinned to CPU {cpu}: {masks:?} (allowed {allowed:?})"
    );
    assert_eq!(
        grpc::get_run(&channel, &run.id)
            .await
            .unwrap()
            .realtime_cpus,
        [cpu]
    );
    grpc::stop_run(&channel, &run.id, "").await.unwrap();
    let ended = grpc::wait_run(&channel, &run.id).await;
    assert_eq!(ended.state, pb::RunState::Ended as i32);
    assert_eq!(ended.realtime_cpus, [cpu], "an ended run keeps what it got");
    let accelerated = start_preset(&channel, LawKind::TdeLinear, 0.2, pb::Clock::Accelerated).await;
    assert!(accelerated.realtime_cpus.is_empty(), "{accelerated:?}");
}

/// The value of `key` in /proc/PID/status (`self` for this process).
fn proc_status(pid: &str, key: &str) -> String {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap();
    status
        .lines()
        .find_map(|l| l.strip_prefix(key))
        .unwrap()
        .trim()
        .to_string()
}

/// Whether a child of this process may lock all its memory: CAP_IPC_LOCK (bit 14) in
/// the effective set, or an unlimited RLIMIT_MEMLOCK (what ckcmd checks before trying).
fn may_lock_memory() -> bool {
    let effective = u64::from_str_radix(&proc_status("self", "CapEff:"), 16).unwrap();
    let limits = std::fs::read_to_string("/proc/self/limits").unwrap();
    let unlimited = limits
        .lines()
        .any(|l| l.starts_with("Max locked memory") && l.contains("unlimited"));
    effective & (1 << 14) != 0 || unlimited
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn lock_memory_locks_the_daemon_where_permitted_and_warns_once_where_not() {
    let setup = Setup::new("lock-memory").toml("[server]\nlock_memory = true\n");
    let mut command = setup.command(env!("CARGO_BIN_EXE_ckcmd"));
    command
        .args(["--listen", "127.0.0.1:0", "--log-format", "text"])
        .env("RUST_LOG", "info")
        .env("NO_COLOR", "1")
        .stderr(Stdio::piped());
    let mut daemon = tokio::task::spawn_blocking(move || Ckcmd::spawn(command, setup))
        .await
        .unwrap();
    let locked_kib: u64 = proc_status(&daemon.pid().to_string(), "VmLck:")
        .trim_end_matches("kB")
        .trim()
        .parse()
        .unwrap();
    let mut stderr = daemon.stderr().unwrap();
    let status = tokio::task::block_in_place(|| daemon.terminate());
    assert_eq!(status.code(), Some(0));
    let mut log = String::new();
    stderr.read_to_string(&mut log).unwrap();
    let warnings = log.matches("server.lock_memory: cannot lock").count();
    if may_lock_memory() {
        assert!(locked_kib > 0, "VmLck {locked_kib} kB\n{log}");
        assert!(log.contains("memory locked (mlockall"), "{log}");
        assert_eq!(warnings, 0, "{log}");
        assert!(log.contains("memory_locked=true"), "{log}");
    } else {
        assert_eq!(locked_kib, 0, "{log}");
        assert_eq!(warnings, 1, "{log}");
        assert!(log.contains("memory_locked=false"), "{log}");
    }
}
