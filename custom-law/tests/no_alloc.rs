//! Proves that a tick of a custom law never touches the heap: a counting global
//! allocator (as server/tests/no_alloc.rs counts the built-in laws) around 10,000 engine
//! ticks of each example module, and around a module swapped in at a tick.
#![allow(unsafe_code)]

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use ckcm_control::{Controller, LawKind, LawParams};
use ckcm_custom_law::ModuleStore;
use ckcm_engine::RunRecipe;
use common::{custom, example};

struct CountingAllocator;

thread_local! {
    // Const-initialised, so reading it inside the allocator never allocates itself.
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    // Per thread, so tests running side by side don't see each other's allocations.
    static OPS: Cell<u64> = const { Cell::new(0) };
}

// SAFETY: every method forwards its arguments unchanged to `System`, which upholds the
// `GlobalAlloc` contract; the only addition is a read and an increment of
// const-initialised thread-local `Cell`s, neither of which allocates or unwinds.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.with(Cell::get) {
            OPS.with(|n| n.set(n.get() + 1));
        }
        // SAFETY: same layout the caller gave us, as `GlobalAlloc::alloc` requires.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        if COUNTING.with(Cell::get) {
            OPS.with(|n| n.set(n.get() + 1));
        }
        // SAFETY: `ptr` was allocated by `System` with `layout` (we forward every alloc).
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.with(Cell::get) {
            OPS.with(|n| n.set(n.get() + 1));
        }
        // SAFETY: `ptr`/`layout` come from `System` via this allocator; new_size is the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

/// Heap operations made by this thread while `f` runs.
fn heap_operations(f: impl FnOnce()) -> u64 {
    let before = OPS.with(Cell::get);
    COUNTING.with(|c| c.set(true));
    f();
    COUNTING.with(|c| c.set(false));
    OPS.with(Cell::get) - before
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
fn ten_thousand_ticks_of_each_example_module_allocate_nothing() {
    for name in ["syn_tde_nftsmc", "pd"] {
        let mut store = ModuleStore::new();
        let module = store.insert_bytes(&example(name)).unwrap();
        let mut recipe = RunRecipe::paper(LawKind::SynTdeNftsmc, 12.0);
        recipe.controller.law = LawParams::Custom(custom(module.sha256(), &[]));
        let mut engine = recipe
            .engine_on_with(recipe.simulated_plant().unwrap(), &store)
            .unwrap();
        // The first tick of a store may size per-thread runtime state; count after it.
        engine.step().unwrap();
        let mut checksum = 0.0;
        let ops = heap_operations(|| {
            for _ in 0..10_000 {
                let sample = engine.step().expect("run is longer than 10,000 ticks");
                checksum += sample.force[0];
            }
        });
        assert_eq!(ops, 0, "{name} allocated {ops} times in 10,000 ticks");
        assert!(checksum.is_finite() && checksum != 0.0);
        assert!(engine.controller().last_fault().is_none());
    }
}

#[test]
fn a_module_swapped_in_at_a_tick_allocates_nothing_in_the_loop() {
    let mut store = ModuleStore::new();
    let module = store.insert_bytes(&example("syn_tde_nftsmc")).unwrap();
    let recipe = RunRecipe::paper(LawKind::SynTdeNftsmc, 12.0);
    let mut engine = recipe.engine().unwrap();
    let mut config = recipe.controller.clone();
    config.law = LawParams::Custom(custom(module.sha256(), &[("k1", 20.0)]));
    // Built and instantiated off the loop, moved in at a tick.
    let mut incoming = Controller::<2>::with_laws(&config, &store).unwrap();
    engine.step().unwrap();
    let ops = heap_operations(|| {
        for k in 0..5_000u64 {
            if k == 2_500 {
                assert!(engine.swap_controller_parameters(&mut incoming).is_some());
            }
            engine.step().unwrap();
        }
    });
    assert_eq!(ops, 0, "the swap and 5,000 ticks allocated {ops} times");
    assert_eq!(engine.controller().kind(), LawKind::Custom);
    // The old law leaves with `incoming`, dropped here, off the loop.
    drop(incoming);
}
