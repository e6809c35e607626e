//! Keeps the daemon's heap from holding on to memory after a burst of stream reads: one
//! malloc arena for the whole process, trimmed once the last recording stream has ended.
//!
//! glibc's malloc gives each thread that allocates its own arena (up to 8 per core), and
//! returns memory only from the top of each; every blocking thread that produced a
//! stream kept its share (measured: 16 unread streams on a 1-hour recording left RSS
//! +35 MiB above idle 2 s after they closed, with `malloc_trim` after each). With one
//! arena the same streams hold less (+32 MiB instead of +47) and RSS is back within
//! 1.2 MiB of idle 52 ms after they close. The run loop never allocates, so the arena's
//! lock is not on its path. Also `server.lock_memory`: every page locked in RAM.

/// Makes every thread allocate from one arena (glibc); elsewhere nothing. Must run
/// first thing in `main`, before any other thread exists.
#[allow(unsafe_code)]
pub fn use_one_arena() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: `mallopt` takes two integers and no pointer. glibc marks it MT-Unsafe (it
    // changes malloc's parameters without the arenas' locks), so it is sound only while
    // no other thread allocates: `main` calls this before it spawns anything, and no
    // library in the binary starts a thread from a static constructor. A refused value
    // (return 0) only leaves glibc's default.
    unsafe {
        libc::mallopt(libc::M_ARENA_MAX, 1);
    }
}

/// Releases the heap's free pages to the operating system (glibc); elsewhere nothing.
#[allow(unsafe_code)]
pub fn release_free_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: `malloc_trim` takes a byte count and no pointer, touches no memory the
    // caller owns, and is MT-Safe (glibc manual, malloc_trim(3)): it takes each arena's
    // lock as malloc does, so it may run beside any allocation on any thread. Its return
    // value only says whether memory was released.
    unsafe {
        libc::malloc_trim(0);
    }
}

/// Why [`lock_all`] did not lock.
#[derive(Debug, thiserror::Error)]
pub enum LockError {
    /// Neither CAP_IPC_LOCK nor an unlimited RLIMIT_MEMLOCK: not tried (see [`lock_all`]).
    #[error(
        "needs CAP_IPC_LOCK or an unlimited RLIMIT_MEMLOCK (the limit is {limit_bytes} bytes): \
         systemd LimitMEMLOCK=infinity, docker --ulimit memlock=-1 or --cap-add IPC_LOCK"
    )]
    NotPermitted {
        /// The soft RLIMIT_MEMLOCK, bytes.
        limit_bytes: u64,
    },
    /// The kernel refused `mlockall`.
    #[error("mlockall: {0}")]
    Refused(std::io::Error),
}

/// Locks every page the process has mapped and will map into RAM
/// (`mlockall(MCL_CURRENT | MCL_FUTURE)`), so that a REALTIME tick never waits on a page
/// fault that reads from swap or a file. Tried only with CAP_IPC_LOCK or an unlimited
/// RLIMIT_MEMLOCK: under a finite limit MCL_FUTURE makes every mapping past the limit
/// fail, which would turn the heap's next growth into an allocation failure (an abort)
/// long after start. No `unsafe`: rustix's `mlockall` takes no pointer.
pub fn lock_all() -> Result<(), LockError> {
    use rustix::mm::{MlockAllFlags, mlockall};
    use rustix::process::{Resource, getrlimit};
    use rustix::thread::{CapabilitySet, capabilities};
    let limit = getrlimit(Resource::Memlock).current;
    let capable = capabilities(None).is_ok_and(|c| c.effective.contains(CapabilitySet::IPC_LOCK));
    if limit.is_some() && !capable {
        return Err(LockError::NotPermitted {
            limit_bytes: limit.unwrap_or(0),
        });
    }
    mlockall(MlockAllFlags::CURRENT | MlockAllFlags::FUTURE)
        .map_err(|e| LockError::Refused(e.into()))
}

/// Whether the process's pages are locked: `VmLck` of /proc/self/status is not 0 kB.
pub fn is_locked() -> bool {
    std::fs::read_to_string("/proc/self/status").is_ok_and(|s| {
        s.lines()
            .find_map(|l| l.strip_prefix("VmLck:"))
            .is_some_and(|v| v.trim() != "0 kB")
    })
}
