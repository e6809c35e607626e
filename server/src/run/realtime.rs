//! Real-time setup of a REALTIME run's loop thread: pinning to the CPUs of
//! `server.cpu_affinity` and SCHED_FIFO priority `server.realtime_priority`, both done by
//! the thread to itself before its first tick. A refusal (no CAP_SYS_NICE, RLIMIT_RTPRIO
//! 0, CPUs outside the container's or cgroup's set) is warned about once per process,
//! not once per run, and the run goes on as it is: what was achieved is in its status.

use std::sync::atomic::{AtomicBool, Ordering};

use rustix::thread::{CpuSet, sched_getaffinity, sched_setaffinity};

/// What a REALTIME run thread asks for (from `[server]`).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct RealtimePolicy {
    /// SCHED_FIFO priority 1-99; 0 keeps normal scheduling.
    pub priority: u8,
    /// CPUs the thread is pinned to; empty leaves the affinity it inherited.
    pub cpus: Vec<usize>,
}

/// What the thread got.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Achieved {
    /// It runs SCHED_FIFO at the asked priority.
    pub elevated: bool,
    /// The CPUs it is pinned to, as the kernel reports them after pinning (empty: not
    /// pinned, or the pinning was refused).
    pub pinned_cpus: Vec<u32>,
}

/// Set once the priority refusal has been logged.
static PRIORITY_WARNED: AtomicBool = AtomicBool::new(false);
/// Set once the pinning refusal has been logged.
static AFFINITY_WARNED: AtomicBool = AtomicBool::new(false);

impl RealtimePolicy {
    /// Applies the policy to the calling thread: pinning first (so that a SCHED_FIFO
    /// thread never starts on a CPU it is about to leave), then the priority.
    pub fn apply_to_current_thread(&self) -> Achieved {
        let mut achieved = Achieved::default();
        if !self.cpus.is_empty() {
            match pin_current_thread(&self.cpus) {
                Ok(cpus) => achieved.pinned_cpus = cpus,
                Err(e) => warn_once(&AFFINITY_WARNED, || {
                    tracing::warn!(
                        cpus = ?self.cpus,
                        error = %e,
                        "cannot pin REALTIME run threads to server.cpu_affinity; they run on any CPU (warned once)"
                    )
                }),
            }
        }
        if self.priority > 0 {
            match elevate(self.priority) {
                Ok(()) => achieved.elevated = true,
                Err(e) => warn_once(&PRIORITY_WARNED, || {
                    tracing::warn!(
                        priority = self.priority,
                        error = %e,
                        "cannot give REALTIME run threads SCHED_FIFO priority (needs CAP_SYS_NICE or RLIMIT_RTPRIO); they run at normal priority and may miss deadlines under load (warned once)"
                    )
                }),
            }
        }
        achieved
    }
}

/// Logs with `log` the first time only; later refusals go to debug.
fn warn_once(flag: &AtomicBool, log: impl FnOnce()) {
    if flag.swap(true, Ordering::Relaxed) {
        tracing::debug!("real-time setting refused again (warned before)");
    } else {
        log();
    }
}

/// Gives the calling thread SCHED_FIFO priority `priority` (1-99), so that the
/// scheduler runs it ahead of the daemon's other threads and the clients on the machine.
fn elevate(priority: u8) -> Result<(), String> {
    // The same call a stand-in rig makes for its own thread.
    ckcm_plant_sim::rig::elevate_current_thread(priority)
}

/// Pins the calling thread to `cpus` and returns the CPUs the kernel then reports. The
/// kernel silently narrows a mask to the CPUs the process's cpuset allows; a narrowed
/// result is an error here, since the thread is not where the configuration put it.
pub fn pin_current_thread(cpus: &[usize]) -> Result<Vec<u32>, String> {
    let mut set = CpuSet::new();
    for &cpu in cpus {
        if cpu >= CpuSet::MAX_CPU {
            return Err(format!(
                "CPU {cpu} is beyond the {} a CPU set holds",
                CpuSet::MAX_CPU
            ));
        }
        set.set(cpu);
    }
    sched_setaffinity(None, &set).map_err(|e| format!("sched_setaffinity: {e}"))?;
    let got = current_thread_cpus().map_err(|e| format!("sched_getaffinity: {e}"))?;
    let mut wanted: Vec<u32> = cpus.iter().map(|&c| c as u32).collect();
    wanted.sort_unstable();
    wanted.dedup();
    if got == wanted {
        Ok(got)
    } else {
        Err(format!(
            "the kernel allows only CPUs {got:?} of {wanted:?} (a cpuset or container limit)"
        ))
    }
}

/// The CPUs the calling thread may run on, ascending.
pub fn current_thread_cpus() -> std::io::Result<Vec<u32>> {
    let set = sched_getaffinity(None)?;
    Ok((0..CpuSet::MAX_CPU)
        .filter(|&c| set.is_set(c))
        .map(|c| c as u32)
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The kernel's own account of a thread's CPUs: `Cpus_allowed_list` of
    /// /proc/self/task/TID/status, e.g. `0-1` or `0,2`.
    fn proc_cpus_allowed(tid: i32) -> String {
        let status = std::fs::read_to_string(format!("/proc/self/task/{tid}/status")).unwrap();
        status
            .lines()
            .find_map(|l| l.strip_prefix("Cpus_allowed_list:"))
            .unwrap()
            .trim()
            .to_string()
    }

    #[test]
    fn pinning_moves_only_the_calling_thread_onto_the_asked_cpu() {
        let before = current_thread_cpus().unwrap();
        let last = *before.last().unwrap() as usize;
        let (achieved, on) = std::thread::spawn(move || {
            let policy = RealtimePolicy {
                priority: 0,
                cpus: vec![last],
            };
            let achieved = policy.apply_to_current_thread();
            // Whatever CPU it ran on before, it now runs on the one it was given.
            (achieved, rustix::thread::sched_getcpu())
        })
        .join()
        .unwrap();
        assert_eq!(achieved.pinned_cpus, [last as u32]);
        assert!(!achieved.elevated);
        assert_eq!(on, last);
        // The thread has ended; its mask was its own, not the process's.
        assert_eq!(current_thread_cpus().unwrap(), before);
    }

    #[test]
    fn the_kernel_reports_the_pinned_set_for_the_thread() {
        let before = current_thread_cpus().unwrap();
        let first = before[0] as usize;
        let (tx, rx) = std::sync::mpsc::channel();
        let (done_tx, done_rx) = std::sync::mpsc::channel::<()>();
        let thread = std::thread::spawn(move || {
            let pinned = pin_current_thread(&[first, first]).unwrap();
            tx.send((rustix::thread::gettid().as_raw_nonzero().get(), pinned))
                .unwrap();
            // Alive while the test reads its /proc entry.
            done_rx.recv().unwrap();
        });
        let (tid, pinned) = rx.recv().unwrap();
        assert_eq!(pinned, [first as u32]);
        assert_eq!(proc_cpus_allowed(tid), first.to_string());
        let main_tid = rustix::thread::gettid().as_raw_nonzero().get();
        assert_ne!(proc_cpus_allowed(main_tid), "");
        done_tx.send(()).unwrap();
        thread.join().unwrap();
    }

    #[test]
    fn a_cpu_beyond_any_set_is_refused_and_nothing_changes() {
        let before = current_thread_cpus().unwrap();
        let err = std::thread::spawn(|| {
            let e = pin_current_thread(&[CpuSet::MAX_CPU]).unwrap_err();
            (e, current_thread_cpus().unwrap())
        })
        .join()
        .unwrap();
        assert!(err.0.contains("is beyond the"), "{}", err.0);
        assert_eq!(err.1, before);
        // Through the policy: refused, so nothing is reported pinned.
        let achieved = std::thread::spawn(|| {
            RealtimePolicy {
                priority: 0,
                cpus: vec![CpuSet::MAX_CPU],
            }
            .apply_to_current_thread()
        })
        .join()
        .unwrap();
        assert_eq!(achieved, Achieved::default());
    }
}
