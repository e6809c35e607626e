//! The CPU priority of sweep and tuning work: the lowest the kernel has. A sweep's
//! thread lowers itself before its pool starts, and the pool's threads inherit it, so
//! every point runs SCHED_IDLE (the scheduler gives such threads only what nothing else
//! wants), or at nice 19 where SCHED_IDLE is refused. A going REALTIME run, SCHED_FIFO
//! or not, then keeps its core.

/// What [`lower_current_thread`] achieved.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Lowered {
    /// SCHED_IDLE.
    Idle,
    /// SCHED_IDLE was refused (the reason); nice 19 instead.
    Nice19(String),
    /// Neither could be set (both reasons); the thread runs as it was.
    Unchanged(String),
}

/// Puts the calling thread (and the threads it starts from now on) at the lowest CPU
/// priority: SCHED_IDLE, else nice 19.
pub fn lower_current_thread() -> Lowered {
    use thread_priority::{
        NormalThreadSchedulePolicy, ThreadPriority, ThreadSchedulePolicy,
        set_thread_priority_and_policy, thread_native_id,
    };
    let idle = set_thread_priority_and_policy(
        thread_native_id(),
        ThreadPriority::Min,
        ThreadSchedulePolicy::Normal(NormalThreadSchedulePolicy::Idle),
    );
    match idle {
        Ok(()) => Lowered::Idle,
        Err(e) => {
            let idle_refused = format!("SCHED_IDLE: {e:?}");
            // On Linux the nice value of PRIO_PROCESS 0 is the calling thread's own.
            match rustix::process::setpriority_process(None, 19) {
                Ok(()) => Lowered::Nice19(idle_refused),
                Err(e) => Lowered::Unchanged(format!("{idle_refused}; nice 19: {e}")),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use thread_priority::{NormalThreadSchedulePolicy, ThreadSchedulePolicy};

    #[test]
    fn a_lowered_thread_and_the_threads_it_starts_run_sched_idle() {
        let (own, child) = std::thread::spawn(|| {
            let own = lower_current_thread();
            let child = std::thread::spawn(thread_priority::thread_schedule_policy)
                .join()
                .unwrap();
            (own, child)
        })
        .join()
        .unwrap();
        assert_eq!(own, Lowered::Idle);
        assert_eq!(
            child.unwrap(),
            ThreadSchedulePolicy::Normal(NormalThreadSchedulePolicy::Idle)
        );
        // The test's own thread is untouched.
        assert_eq!(
            thread_priority::thread_schedule_policy().unwrap(),
            ThreadSchedulePolicy::Normal(NormalThreadSchedulePolicy::Other)
        );
    }
}
