//! Proves that a streamed run's ticks never touch the heap: a counting global allocator
//! (as `server/tests/no_alloc.rs` counts the loop's thread) around 10,000 ticks of a
//! streamed engine taking in points as they arrive, logging them, publishing its
//! playback time, then going dry and halting SETPOINTS_STARVED; and a closed stream
//! ending at its last point.
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use ckcm_control::LawKind;
use ckcm_engine::reproduction::{PaperOptions, paper_controller};
use ckcm_engine::{
    EngineState, HaltRule, RunRecipe, SafeState, SafetyLimits, Setpoint, StreamedSpec,
    setpoint_stream,
};
use ckcm_plant_sim::{SimConfig, TrajectorySpec};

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

/// Heap operations on this thread while `f` runs.
fn heap_operations(f: impl FnOnce()) -> u64 {
    OPS.with(|n| n.set(0));
    COUNTING.with(|c| c.set(true));
    f();
    COUNTING.with(|c| c.set(false));
    OPS.with(Cell::get)
}

fn recipe(duration_s: f64) -> RunRecipe {
    let options = PaperOptions {
        duration_s,
        ..PaperOptions::default()
    };
    RunRecipe {
        controller: paper_controller(LawKind::SynTdeNftsmc, &options),
        plant: SimConfig::default(),
        trajectory: TrajectorySpec::Streamed(StreamedSpec {
            start_m: [0.37, -0.45],
            max_gap_s: 0.1,
            ..StreamedSpec::default()
        }),
        duration_s,
        force_limit_n: Some([200.0, 200.0]),
        safety: SafetyLimits::unlimited(),
        safe_state: SafeState::ZeroForce,
    }
}

fn point(k: u64) -> Setpoint {
    let t_s = k as f64 * 0.01;
    Setpoint::at(
        t_s,
        [0.37 + 0.02 * (t_s).sin(), -0.45 + 0.01 * (2.0 * t_s).sin()],
    )
}

#[test]
fn streamed_ticks_allocate_nothing_taking_points_in_running_dry_and_halting() {
    let (sender, feed) = setpoint_stream(4096);
    let log = feed.log();
    let mut engine = recipe(30.0).streamed_engine(feed).expect("a valid recipe");
    let mut logged = 0u64;
    let mut halted_at = None;
    let ops = heap_operations(|| {
        // 10 s of a 100 Hz stream, each point pushed 0.1 s ahead of its time…
        for k in 0..10_000u64 {
            if k.is_multiple_of(10) {
                sender.push(point(k / 10 + 10)).expect("room");
            }
            engine.step().expect("running");
            while log.pop().is_some() {
                logged += 1;
            }
        }
        // …then nothing more: dry, and halted once the gap passes 0.1 s.
        while let Some(s) = engine.step() {
            halted_at = Some(s.tick);
        }
    });
    assert_eq!(ops, 0, "a streamed run allocated {ops} times");
    assert_eq!(logged, 1000);
    assert!(matches!(
        engine.state(),
        EngineState::Halted(h) if h.rule == HaltRule::SetpointsStarved && Some(h.tick) == halted_at
    ));
}

#[test]
fn a_closed_stream_ending_allocates_nothing() {
    let (sender, feed) = setpoint_stream(4096);
    let mut engine = recipe(30.0).streamed_engine(feed).expect("a valid recipe");
    for k in 1..=100 {
        sender.push(point(k)).expect("room");
    }
    let mut ticks = 0u64;
    let ops = heap_operations(|| {
        sender.close();
        while engine.step().is_some() {
            ticks += 1;
        }
    });
    assert_eq!(ops, 0, "a closing stream allocated {ops} times");
    assert_eq!(engine.state(), EngineState::Finished);
    assert!(ticks > 1000 && ticks < 1100, "{ticks}");
}
