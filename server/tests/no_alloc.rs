//! Proves that a tick never touches the heap: a counting global allocator around 10,000
//! ticks of each law.
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicU64, Ordering};

use ckcm_control::{LawKind, Switching};
use ckcm_server::reproduction::{PaperOptions, paper_engine};

struct CountingAllocator;

static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

thread_local! {
    // Const-initialised, so reading it inside the allocator never allocates itself.
    static COUNTING: Cell<bool> = const { Cell::new(false) };
}

// SAFETY: every method forwards its arguments unchanged to `System`, which upholds the
// `GlobalAlloc` contract; the only addition is an atomic counter increment and a read of a
// const-initialised thread-local `Cell<bool>`, neither of which allocates or unwinds.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.with(Cell::get) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: same layout the caller gave us, as `GlobalAlloc::alloc` requires.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        if COUNTING.with(Cell::get) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: `ptr` was allocated by `System` with `layout` (we forward every alloc).
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.with(Cell::get) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: `ptr`/`layout` come from `System` via this allocator; new_size is the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

/// Heap operations made by this thread while `f` runs.
fn heap_operations(f: impl FnOnce()) -> u64 {
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    COUNTING.with(|c| c.set(true));
    f();
    COUNTING.with(|c| c.set(false));
    ALLOCATIONS.load(Ordering::Relaxed) - before
}

#[test]
fn the_counter_sees_allocations() {
    let n = heap_operations(|| {
        let v: Vec<u64> = std::hint::black_box((0..100).collect());
        assert_eq!(v.len(), 100);
    });
    assert!(
        n >= 2,
        "a Vec must show up as an allocation and a free, saw {n}"
    );
}

#[test]
fn ten_thousand_ticks_of_each_law_allocate_nothing() {
    for switching in [Switching::Sign, Switching::Tanh { phi: 0.01 }] {
        let options = PaperOptions {
            duration_s: 12.0,
            switching,
            ..PaperOptions::default()
        };
        for kind in LawKind::ALL {
            let mut engine = paper_engine(kind, &options).expect("paper setup is valid");
            let mut checksum = 0.0;
            let ops = heap_operations(|| {
                for _ in 0..10_000 {
                    let sample = engine.step().expect("run is longer than 10,000 ticks");
                    checksum += sample.force[0];
                }
            });
            assert_eq!(
                ops, 0,
                "{kind} ({switching}) allocated {ops} times in 10,000 ticks"
            );
            assert_eq!(engine.tick(), 10_000);
            assert!(checksum.is_finite());
        }
    }
}
