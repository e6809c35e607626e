//! Proves that a tick never touches the heap: a counting global allocator around 10,000
//! ticks of each law, the safety checks and halts, and a controller update taken at a
//! tick boundary (the loop's own `apply_command`, recorded through the event queue).
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use ckcm_control::{LawKind, Switching};
use ckcm_engine::reproduction::{PaperOptions, paper_controller, paper_engine};
use ckcm_engine::{EngineState, ExternalHalt, HaltRule, RunLimits, SafeState, simulated_engine};
use ckcm_plant_sim::{SimConfig, TrajectorySpec};
use ckcm_server::config::RigConfig;
use ckcm_server::recorder::UpdateEvent;
use ckcm_server::run::{
    Deadman, EVENT_QUEUE_CAPACITY, EventQueue, RunCommand, UpdateRefused, UpdateReply,
    apply_command,
};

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

#[test]
fn safety_checks_watchdogs_and_a_halt_allocate_nothing() {
    // A rig's default limits with a force limit, the deadman read every tick as the run
    // loop reads it, and an e-stop on the last tick.
    let rig: RigConfig = toml_rig();
    let options = PaperOptions::default();
    for kind in LawKind::ALL {
        let mut limits = RunLimits::unsaturated(12.0);
        limits.force_limit_n = [20.0, 20.0].into();
        limits.safety = rig.safety_limits();
        let mut engine = simulated_engine(
            SimConfig::default(),
            &paper_controller(kind, &options),
            TrajectorySpec::Paper,
            limits,
        )
        .expect("paper setup is valid");
        let deadman = Deadman::new(std::time::Duration::from_secs(60));
        let mut lapses = 0;
        let ops = heap_operations(|| {
            for k in 0..10_000u64 {
                if deadman.lapsed(std::time::Instant::now()).is_some() {
                    lapses += 1;
                }
                let external = (k == 9_999).then_some(ExternalHalt {
                    rule: HaltRule::EStop,
                    trigger_tick: k,
                    value: f64::NAN,
                    bound: f64::NAN,
                    requested_unix_s: f64::NAN,
                });
                engine.step_with(external).expect("running");
            }
        });
        assert_eq!(
            ops, 0,
            "{kind} allocated {ops} times in 10,000 checked ticks"
        );
        assert_eq!(lapses, 0);
        match engine.state() {
            EngineState::Halted(h) => assert_eq!((h.rule, h.tick), (HaltRule::EStop, 9_999)),
            other => panic!("{kind}: expected the e-stop halt, got {other:?}"),
        }
    }
}

/// A paper Syn-TDE-NFTSMC run 500 ticks in.
fn engine_500_ticks_in() -> ckcm_engine::SimulatedEngine {
    let mut engine =
        paper_engine(LawKind::SynTdeNftsmc, &PaperOptions::default()).expect("paper setup");
    for _ in 0..500 {
        engine.step().expect("running");
    }
    engine
}

#[test]
fn a_recording_failure_halt_allocates_nothing() {
    // The drain thread's request reaches the tick as an outside cause, like an e-stop.
    let mut engine = engine_500_ticks_in();
    let failed = ExternalHalt {
        rule: HaltRule::from_code(HaltRule::RecordingFailed.code()).expect("a code"),
        trigger_tick: 499,
        value: f64::NAN,
        bound: f64::NAN,
        requested_unix_s: f64::NAN,
    };
    let ops = heap_operations(|| {
        engine.step_with(Some(failed)).expect("the halt tick");
    });
    assert_eq!(ops, 0, "the recording-failure halt allocated {ops} times");
    assert!(matches!(
        engine.state(),
        EngineState::Halted(h) if (h.rule, h.tick, h.trigger_tick) == (HaltRule::RecordingFailed, 500, 499)
    ));
}

#[test]
fn a_hold_after_a_halt_allocates_nothing() {
    let mut limits = RunLimits::unsaturated(12.0);
    limits.safe_state = SafeState::Hold {
        kp_n_per_m: 2000.0,
        kd_n_s_per_m: 200.0,
        ticks: 1000,
    };
    let options = PaperOptions::default();
    let mut engine = simulated_engine(
        SimConfig::default(),
        &paper_controller(LawKind::SynTdeNftsmc, &options),
        TrajectorySpec::Paper,
        limits,
    )
    .expect("paper setup is valid");
    for _ in 0..500 {
        engine.step().expect("running");
    }
    let stop = ExternalHalt {
        rule: HaltRule::Stopped,
        trigger_tick: 500,
        value: f64::NAN,
        bound: f64::NAN,
        requested_unix_s: f64::NAN,
    };
    let mut held = 0;
    let ops = heap_operations(|| {
        engine.step_with(Some(stop)).expect("the halt tick");
        while engine.step_with(None).is_some() {
            held += 1;
        }
    });
    assert_eq!(ops, 0, "the halt and its hold allocated {ops} times");
    assert_eq!(held, 1000);
    assert!(matches!(engine.state(), EngineState::Halted(h) if h.tick == 500));
}

/// An update to `kind`'s paper gains as the handler builds it (off the loop), and where
/// the loop's answer arrives.
fn update_to(kind: LawKind) -> (RunCommand, tokio::sync::oneshot::Receiver<UpdateReply>) {
    let config = paper_controller(kind, &PaperOptions::default());
    let (reply, answer) = tokio::sync::oneshot::channel();
    let command = RunCommand::Update {
        controller: Box::new(ckcm_control::Controller::<2>::new(&config).expect("valid")),
        event: Box::new(UpdateEvent {
            tick: 0,
            caller: "alice".into(),
            controller: config,
            sequence: 0,
        }),
        reply,
    };
    (command, answer)
}

#[test]
fn an_update_at_a_tick_boundary_allocates_nothing_and_a_full_event_queue_refuses_it() {
    let options = PaperOptions::default();
    let mut engine = engine_500_ticks_in();
    // The run's command channel and event queue, as `run::spawn` makes them.
    let (commands, received) = std::sync::mpsc::sync_channel(16);
    let events = EventQueue::new(EVENT_QUEUE_CAPACITY);
    let mut taken = 0;
    let (command, mut answer) = update_to(LawKind::TdeLinear);
    commands.send(command).expect("room");
    let ops = heap_operations(|| {
        while let Ok(command) = received.try_recv() {
            apply_command(&mut engine, &events, &mut taken, command);
        }
        for _ in 0..1000 {
            engine.step().expect("running");
        }
    });
    assert_eq!(
        ops, 0,
        "the update and 1,000 ticks after it allocated {ops} times"
    );
    let reply = answer.try_recv().expect("answered");
    assert_eq!(reply.effective, Ok(500));
    assert!(reply.event.is_none(), "the event went to the drain");
    let event = events.pop().expect("queued for the recording");
    assert_eq!((event.tick, event.sequence, taken), (500, 1, 1));
    assert_eq!(engine.controller().kind(), LawKind::TdeLinear);

    // A full event queue: the update is refused before the swap, nothing changes.
    let filler = || {
        Box::new(UpdateEvent {
            tick: 0,
            caller: String::new(),
            controller: paper_controller(LawKind::Linear, &options),
            sequence: 0,
        })
    };
    while events.push(filler()).is_ok() {}
    let (command, mut answer) = update_to(LawKind::SynTdeSmc);
    let ops = heap_operations(|| apply_command(&mut engine, &events, &mut taken, command));
    assert_eq!(ops, 0, "a refused update allocated {ops} times");
    let reply = answer.try_recv().expect("answered");
    assert_eq!(reply.effective, Err(UpdateRefused::EventQueueFull));
    assert!(reply.event.is_some(), "the refused event comes back");
    assert_eq!((engine.controller().kind(), taken), (LawKind::TdeLinear, 1));
}

fn toml_rig() -> RigConfig {
    RigConfig {
        kind: ckcm_server::config::RigKindConfig::Simulated,
        model: Default::default(),
        legs: Default::default(),
        substeps: 10,
        force_limit_n: Some([20.0, 20.0]),
        limits: Default::default(),
        deadman_accelerated: false,
        safe_state: Default::default(),
        remote: None,
    }
}

/// A remote plant's ticks over loopback: COMMAND out, STATE in, stats and the link
/// summary, for a lockstep and a rig-clocked rig. The rig and the link's idle thread are
/// other threads; only the ticking thread is counted.
#[test]
fn ticks_of_a_remote_plant_allocate_nothing() {
    use ckcm_plant_sim::rig::{RigOptions, RigServer};
    use ckcm_server::config::{RemoteConfig, RemoteMode};
    use ckcm_server::link::{LinkState, RigLink, rig_engine};
    for (mode, ticks) in [
        (RemoteMode::Lockstep, 10_000u64),
        (RemoteMode::RigClocked, 1_000),
    ] {
        // N = 1000 on both sides (the WELCOME's N is the one applied).
        let rig_options = RigOptions {
            max_missed_in_row_cap: 1000,
            ..RigOptions::default()
        };
        let rig = RigServer::bind("127.0.0.1:0".parse().unwrap(), rig_options)
            .unwrap()
            .spawn();
        let remote = RemoteConfig {
            address: rig.local_addr().to_string(),
            mode,
            max_missed_in_row: 1000,
            connect_timeout_ms: 500,
            lockstep_timeout_ms: 2000,
            lockstep_retry_ms: 20,
            period_range_ms: [0.01, 1000.0],
        };
        let link = RigLink::start("noalloc", &remote, [100.0, 100.0]).unwrap();
        let give_up = std::time::Instant::now() + std::time::Duration::from_secs(10);
        while link.state() != LinkState::Connected {
            assert!(std::time::Instant::now() < give_up, "{:?}", link.view());
            std::thread::sleep(std::time::Duration::from_millis(10));
        }
        let options = PaperOptions::default();
        let plant = link.plant(options.period_s).unwrap();
        let recipe = ckcm_engine::RunRecipe {
            controller: paper_controller(LawKind::Linear, &options),
            plant: SimConfig::default(),
            trajectory: TrajectorySpec::Paper,
            duration_s: ticks as f64 * options.period_s,
            force_limit_n: None,
            safety: ckcm_engine::SafetyLimits::unlimited(),
            safe_state: SafeState::ZeroForce,
        };
        let mut engine = rig_engine(Some(plant), &recipe, None).expect("the rig starts");
        let mut checksum = 0.0;
        let ops = heap_operations(|| {
            while let Some(sample) = engine.step() {
                checksum += sample.link.map_or(0.0, |l| l.rig_time_s);
                if sample.tick % 4096 == 0 {
                    let summary = engine.plant().remote().unwrap().summary();
                    checksum += summary.success_rate;
                }
            }
        });
        assert_eq!(
            ops,
            0,
            "{mode:?}: {ops} heap operations in {} ticks",
            engine.tick()
        );
        assert_eq!(engine.state(), EngineState::Finished, "{mode:?}");
        assert!(checksum.is_finite());
        drop(engine);
        rig.stop();
    }
}

#[test]
fn the_side_counters_the_loop_writes_for_the_metrics_allocate_nothing() {
    use ckcm_server::run::SideCounters;
    let side = SideCounters::new();
    let ops = heap_operations(|| {
        for ns in 0..10_000u64 {
            side.record_period_error(ns * 37);
            if ns % 64 == 0 {
                side.publish_timing(ns / 64, 0);
            }
        }
    });
    assert_eq!(ops, 0, "the side counters allocated {ops} times");
    let counts = side.snapshot().period_error;
    assert_eq!(counts.count(), 10_000);
}
