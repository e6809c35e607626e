//! The daemon's one way to take a `std::sync::Mutex`: a poisoned lock is taken as it is.
//! A panic under a lock (a sweep's, a hub's) must not take the daemon's other threads
//! down with it, and every value the daemon keeps behind a mutex is whole between two
//! statements, so the poison carries nothing to act on.

use std::sync::{Mutex, MutexGuard};

/// `mutex` locked, poisoned or not.
pub(crate) fn lock<T: ?Sized>(mutex: &Mutex<T>) -> MutexGuard<'_, T> {
    mutex
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_poisoned_lock_is_taken_with_its_value() {
        let m = std::sync::Arc::new(Mutex::new(7));
        let held = std::sync::Arc::clone(&m);
        let _ = std::thread::spawn(move || {
            let mut g = held.lock().unwrap();
            *g = 8;
            panic!("poisons the lock");
        })
        .join();
        assert!(m.is_poisoned());
        assert_eq!(*lock(&m), 8);
    }
}
