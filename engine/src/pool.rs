//! The worker pool of sweeps and of the offline comparison: `workers` OS threads take
//! indices in order, run them, and the calling thread hands each result to its sink in
//! index order. A worker runs ahead of the sink by at most `window` points, so the
//! results waiting for an earlier, slower point are bounded (`window` of them), whatever
//! the sweep's size. A panic in a point's work or in the sink ends the pool (every
//! worker stops, none is left waiting) and is raised again on the calling thread, so a
//! job's own guard ([`panic_message`]) can end it FAILED instead of hanging.

use std::any::Any;
use std::collections::BTreeMap;
use std::ops::Range;
use std::panic::{AssertUnwindSafe, catch_unwind, resume_unwind};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Condvar, Mutex, mpsc};

/// The text of a panic's payload (what `panic!` was given), for a job's error.
pub fn panic_message(payload: &(dyn Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| (*s).to_owned())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic without a message".to_owned())
}

/// The workers to use by default: every core this process may run on.
pub fn default_workers() -> usize {
    std::thread::available_parallelism().map_or(1, usize::from)
}

struct Claims {
    next: u64,
    /// The lowest index the sink has not had yet.
    delivered: u64,
}

/// Runs `work(i)` for every `i` in `indices` on `workers` threads (at least 1) and calls
/// `sink(i, result)` in increasing `i`, on the calling thread. `work` returning `None`
/// (a cancelled point) ends the pool: no later index is delivered. Once `cancel` is
/// raised no new index is started. Returns how many were delivered. A panic in `work`
/// or `sink` raises `cancel`, lets every worker end, and is raised again here.
pub fn run_ordered<T: Send>(
    indices: Range<u64>,
    workers: usize,
    window: usize,
    cancel: &AtomicBool,
    work: impl Fn(u64) -> Option<T> + Sync,
    mut sink: impl FnMut(u64, T),
) -> u64 {
    let workers = workers.max(1);
    let window = window.max(workers) as u64;
    let claims = Mutex::new(Claims {
        next: indices.start,
        delivered: indices.start,
    });
    let room = Condvar::new();
    let panicked: Mutex<Option<Box<dyn Any + Send>>> = Mutex::new(None);
    let (tx, rx) = mpsc::sync_channel::<(u64, Option<T>)>(workers);
    let keep = |payload: Box<dyn Any + Send>| {
        panicked
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .get_or_insert(payload);
        cancel.store(true, Ordering::Relaxed);
    };
    let delivered = std::thread::scope(|scope| {
        for w in 0..workers {
            let tx = tx.clone();
            let (claims, room, work, indices, keep) =
                (&claims, &room, &work, indices.clone(), &keep);
            std::thread::Builder::new()
                .name(format!("sweep-{w}"))
                .spawn_scoped(scope, move || {
                    loop {
                        let index = {
                            let mut c = claims.lock().unwrap_or_else(|p| p.into_inner());
                            while c.next < indices.end
                                && c.next >= c.delivered + window
                                && !cancel.load(Ordering::Relaxed)
                            {
                                c = room.wait(c).unwrap_or_else(|p| p.into_inner());
                            }
                            if c.next >= indices.end || cancel.load(Ordering::Relaxed) {
                                break;
                            }
                            c.next += 1;
                            c.next - 1
                        };
                        let result = match catch_unwind(AssertUnwindSafe(|| work(index))) {
                            Ok(result) => result,
                            Err(payload) => {
                                keep(payload);
                                room.notify_all();
                                None
                            }
                        };
                        let stop = result.is_none();
                        if tx.send((index, result)).is_err() || stop {
                            break;
                        }
                    }
                })
                .expect("spawn a sweep worker");
        }
        drop(tx);
        let mut pending: BTreeMap<u64, Option<T>> = BTreeMap::new();
        let mut next = indices.start;
        let mut ended = false;
        for (index, result) in rx {
            if ended {
                continue;
            }
            pending.insert(index, result);
            while let Some(result) = pending.remove(&next) {
                match result {
                    Some(t) => {
                        if let Err(payload) = catch_unwind(AssertUnwindSafe(|| sink(next, t))) {
                            keep(payload);
                            ended = true;
                            break;
                        }
                        next += 1;
                    }
                    None => {
                        ended = true;
                        cancel.store(true, Ordering::Relaxed);
                        break;
                    }
                }
            }
            claims.lock().unwrap_or_else(|p| p.into_inner()).delivered = next;
            room.notify_all();
        }
        // Wake any worker still waiting for room so that it sees the end.
        room.notify_all();
        next - indices.start
    });
    if let Some(payload) = panicked.into_inner().unwrap_or_else(|p| p.into_inner()) {
        resume_unwind(payload);
    }
    delivered
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicU64;

    #[test]
    fn results_come_in_order_whatever_order_they_finish_in() {
        let cancel = AtomicBool::new(false);
        let mut seen = Vec::new();
        let n = run_ordered(
            10..60,
            3,
            4,
            &cancel,
            |i| {
                // Later points finish first within each group of 3.
                std::thread::yield_now();
                let mut x = 0u64;
                for k in 0..(60 - i) * 2_000 {
                    x = x.wrapping_add(k ^ i);
                }
                Some((i, x))
            },
            |i, (j, _)| {
                assert_eq!(i, j);
                seen.push(i);
            },
        );
        assert_eq!(n, 50);
        assert_eq!(seen, (10..60).collect::<Vec<_>>());
    }

    #[test]
    fn workers_run_at_most_a_window_ahead_of_the_sink() {
        let cancel = AtomicBool::new(false);
        let started = AtomicU64::new(0);
        let max_ahead = AtomicU64::new(0);
        let delivered = AtomicU64::new(0);
        run_ordered(
            0..200,
            4,
            8,
            &cancel,
            |i| {
                started.fetch_add(1, Ordering::SeqCst);
                let ahead = i.saturating_sub(delivered.load(Ordering::SeqCst));
                max_ahead.fetch_max(ahead, Ordering::SeqCst);
                Some(i)
            },
            |_, _| {
                delivered.fetch_add(1, Ordering::SeqCst);
            },
        );
        assert_eq!(started.load(Ordering::SeqCst), 200);
        assert!(
            max_ahead.load(Ordering::SeqCst) < 8,
            "ran {} ahead",
            max_ahead.load(Ordering::SeqCst)
        );
    }

    #[test]
    fn a_panicking_point_ends_the_pool_and_is_raised_again_on_the_caller() {
        for workers in [1, 3] {
            let cancel = AtomicBool::new(false);
            let started = AtomicU64::new(0);
            let caught = std::panic::catch_unwind(AssertUnwindSafe(|| {
                run_ordered(
                    0..100_000,
                    workers,
                    4,
                    &cancel,
                    |i| {
                        started.fetch_add(1, Ordering::SeqCst);
                        if i == 7 {
                            panic!("point {i} broke");
                        }
                        Some(i)
                    },
                    |_, _| {},
                )
            }));
            let payload = caught.expect_err("the panic reaches the caller");
            assert_eq!(panic_message(payload.as_ref()), "point 7 broke");
            assert!(cancel.load(Ordering::SeqCst));
            // Every worker stopped soon after: at most a window and the workers beyond.
            assert!(started.load(Ordering::SeqCst) < 7 + 4 + 2 * workers as u64 + 1);
        }
    }

    #[test]
    fn a_panicking_sink_ends_the_pool_without_leaving_a_worker_waiting() {
        let cancel = AtomicBool::new(false);
        let caught = std::panic::catch_unwind(AssertUnwindSafe(|| {
            run_ordered(0..100_000, 2, 2, &cancel, Some, |i, _| {
                if i == 3 {
                    panic!("sink broke at {i}");
                }
            })
        }));
        let payload = caught.expect_err("the panic reaches the caller");
        assert_eq!(panic_message(payload.as_ref()), "sink broke at 3");
    }

    #[test]
    fn a_cancelled_point_ends_the_pool_and_nothing_after_it_is_delivered() {
        let cancel = AtomicBool::new(false);
        let mut seen = Vec::new();
        let n = run_ordered(
            0..1000,
            2,
            4,
            &cancel,
            |i| (i != 20).then_some(i),
            |i, _| seen.push(i),
        );
        assert_eq!(n, 20);
        assert_eq!(seen, (0..20).collect::<Vec<_>>());
        assert!(cancel.load(Ordering::SeqCst));
    }
}
