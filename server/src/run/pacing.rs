//! The run loop: one tick per iteration, paced by its [`Pacer`] (absolute deadlines for
//! a REALTIME run, the rig's STATEs on a rig-clocked rig, as fast as the drain allows for
//! an ACCELERATED one), which keeps the period-error statistics.
//!
//! Runs on the run's own OS thread. Per tick it neither allocates, nor logs, nor takes a
//! lock it could wait on: commands come through `try_recv`, outside halts through one
//! atomic load, samples go out through the lock-free queue, the live snapshot is
//! published with `try_lock`, and the side counters (`super::side`) with relaxed atomics.

use std::sync::atomic::Ordering;
use std::sync::mpsc::Receiver;
use std::time::{Duration, Instant};

use crossbeam_queue::ArrayQueue;

use super::pacer::{MonotonicClock, Pacer, Pacing};
use super::status::RunStatus;
use super::{ClockMode, EventQueue, LoopReference, Watchdogs, apply_command};
use crate::link::RigPlant;
use crate::outcome::{EndReason, EndRecord, TimingStats, end_reason};
use crate::wall_clock::unix_now;
use ckcm_engine::{Engine, EngineState, ExternalHalt, HaltRule, Sample};
use ckcm_plant_interface::PlantError;

/// Ticks between two publications of live metrics and timing.
const PUBLISH_EVERY: u64 = 64;
/// Ticks between two recomputations of the timing percentiles (a scan of the
/// histogram's buckets, tens of microseconds: kept rare so it never costs a deadline).
const TIMING_EVERY: u64 = 4096;
/// Runs `engine` to its end, pushing every sample into `queue` and every update it takes
/// into `events` (before its tick's sample); applies the safe state last and publishes
/// the final snapshot.
pub(super) fn run_loop<R: LoopReference>(
    mut engine: Engine<2, RigPlant, R>,
    clock: ClockMode,
    commands: &Receiver<super::RunCommand>,
    (queue, events): (&ArrayQueue<Sample<2>>, &EventQueue),
    status: &RunStatus,
    watchdogs: &Watchdogs,
) -> EndRecord {
    let period = Duration::from_secs_f64(engine.period_s());
    // A rig-clocked rig paces the run: the loop waits on its STATEs (in the plant's
    // advance), not on its own deadlines, and its period error is the STATE
    // inter-arrival's distance from the period.
    let rig_paced = engine.plant().remote().is_some_and(|p| p.rig_clocked());
    let mode = match clock {
        _ if rig_paced => Pacing::RigPaced,
        ClockMode::Realtime => Pacing::Periodic,
        ClockMode::Accelerated => Pacing::Unpaced,
    };
    let mut pacer = Pacer::new(MonotonicClock, mode, period);
    let now_unix_s = unix_now();
    if let Ok(mut started) = status.started_unix_s.lock() {
        *started = now_unix_s
            + pacer
                .start()
                .saturating_duration_since(pacer.now())
                .as_secs_f64();
    }
    let mut timing_snapshot = TimingStats::default();
    let mut link_snapshot = engine.plant().remote().map(|p| p.summary());
    let mut publish = |engine: &Engine<2, RigPlant, R>, pacer: &Pacer<MonotonicClock>| {
        if engine.tick().is_multiple_of(TIMING_EVERY) {
            timing_snapshot = pacer.stats();
            link_snapshot = engine.plant().remote().map(|p| p.summary());
            if let Some(link) = &link_snapshot {
                status.side.publish_link(link);
            }
        }
        let (overruns, missed) = pacer.counts();
        status.side.publish_timing(overruns, missed);
        if let Ok(mut live) = status.live.try_lock() {
            live.metrics = *engine.metrics();
            live.timing = timing_snapshot;
            live.saturated_ticks = engine.saturated_ticks();
            live.link = link_snapshot;
        }
    };
    let watched = watchdogs.any();
    let mut updates_taken = 0;
    // An ACCELERATED streamed run that waited its longest for points runs on (to its
    // starvation, counted in run time) until points come again.
    let mut gave_up_waiting = false;
    let mut end = 'ticks: loop {
        let tick = engine.tick();
        pacer.wait(tick, &status.side);
        if clock == ClockMode::Accelerated {
            let ready = engine.reference().ready(tick);
            if ready {
                gave_up_waiting = false;
            } else if !gave_up_waiting {
                gave_up_waiting = !wait_for_points(engine.reference(), tick, status, watchdogs);
            }
        }
        // Updates swap in here, before the tick is computed: the replay of a recording
        // swaps them in at the same point.
        while let Ok(command) = commands.try_recv() {
            apply_command(&mut engine, events, &mut updates_taken, command);
        }
        // Outside causes first (an e-stop, a stop), then the timers: one atomic load,
        // and a clock read when a timer is armed.
        let external = match status.requested_halt() {
            Some((rule, trigger_tick, requested_unix_s)) => Some(ExternalHalt {
                rule,
                trigger_tick,
                value: f64::NAN,
                bound: f64::NAN,
                requested_unix_s,
            }),
            None if watched => watchdogs.lapsed(pacer.now(), tick),
            None => None,
        };
        let Some(mut sample) = engine.step_with(external) else {
            break ending(engine.state(), engine.controller().last_fault());
        };
        loop {
            match queue.push(sample) {
                Ok(()) => break,
                Err(back) if clock == ClockMode::Accelerated => {
                    // Simulated time can pause: wait for the drain thread to make room.
                    sample = back;
                    std::thread::yield_now();
                }
                Err(_) => {
                    break 'ticks EndRecord::new(
                        EndReason::Overflow,
                        Some("telemetry queue overflow".into()),
                        None,
                    );
                }
            }
        }
        status.ticks_done.store(engine.tick(), Ordering::Relaxed);
        pacer.done(
            engine.tick(),
            || engine.plant().remote().and_then(|p| p.interarrival_ns()),
            &status.side,
        );
        if engine.tick().is_multiple_of(PUBLISH_EVERY) {
            publish(&engine, &pacer);
        }
        if !engine.state().is_stepping() {
            break ending(engine.state(), engine.controller().last_fault());
        }
    };
    engine.make_safe();
    status.ticks_done.store(engine.tick(), Ordering::Relaxed);
    let final_link = engine.plant().remote().map(|p| p.summary());
    if let Some(link) = &final_link {
        status.side.publish_link(link);
    }
    let (overruns, missed) = pacer.counts();
    status.side.publish_timing(overruns, missed);
    // The final snapshot must land: wait for the lock this once.
    if let Ok(mut live) = status.live.lock() {
        live.metrics = *engine.metrics();
        live.timing = pacer.stats();
        live.saturated_ticks = engine.saturated_ticks();
        live.link = final_link;
    }
    end.ticks = engine.tick();
    end.metrics = engine.metrics().summary();
    end.timing = pacer.stats();
    end.saturated_ticks = engine.saturated_ticks();
    end.link = final_link;
    end
}

/// Waits, parked, until tick `tick` may run (`true`), a halt is asked or a timer lapsed
/// (`true`: the tick takes it), or the reference's longest wait passed (`false`). Parks
/// for at most 1 ms at a time (a batch unparks it at once), so it neither spins a core
/// nor misses a stop for longer than that; it takes no lock.
fn wait_for_points<R: LoopReference>(
    reference: &R,
    tick: u64,
    status: &RunStatus,
    watchdogs: &Watchdogs,
) -> bool {
    let give_up = Instant::now() + reference.max_wait();
    loop {
        if reference.ready(tick) || status.requested_halt().is_some() {
            return true;
        }
        let now = Instant::now();
        if watchdogs.lapsed(now, tick).is_some() {
            return true;
        }
        if now >= give_up {
            return false;
        }
        std::thread::park_timeout((give_up - now).min(Duration::from_millis(1)));
    }
}

/// The cause of an engine's end (its figures are filled in after the safe state); a
/// custom law's fault (`law_fault`) is told in the end's fault text.
fn ending(state: EngineState, law_fault: Option<&ckcm_control::LawFault>) -> EndRecord {
    match state {
        EngineState::Faulted(fault) => {
            let reason = match fault {
                PlantError::LinkLost { .. } | PlantError::RigStart { .. } => {
                    EndReason::PlantLinkLost
                }
                PlantError::RigEstop { .. } => EndReason::RigEstop,
                PlantError::RigFault { .. } => EndReason::RigFault,
                _ => EndReason::Fault,
            };
            EndRecord::new(reason, Some(fault.to_string()), None)
        }
        EngineState::Halted(halt) | EngineState::Holding(halt) => {
            let fault = match (halt.rule, law_fault) {
                (HaltRule::Stopped | HaltRule::Shutdown, _) => None,
                (HaltRule::ControllerFault, Some(f)) => Some(format!("{halt}: {f}")),
                _ => Some(halt.to_string()),
            };
            EndRecord::new(end_reason(halt.rule), fault, Some(halt))
        }
        EngineState::Running | EngineState::Finished => {
            EndRecord::new(EndReason::Completed, None, None)
        }
    }
}
