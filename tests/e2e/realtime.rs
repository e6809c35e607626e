//! `server.cpu_affinity` for real: a REALTIME run's loop thread is pinned to the
//! configured CPU (the kernel's own account, /proc/self/task/TID/status), GetRun says so
//! from StartRun on and after the run ended, and an ACCELERATED run is never pinned.

use ckcm_control::LawKind;
use ckcm_proto::v1 as pb;
use ckcm_testkit::{Setup, grpc};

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
