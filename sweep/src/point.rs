//! Runs one point: builds its engine from its setup (refusing a setup that breaks a
//! rule, so an invalid point is never evaluated), steps it to the end and makes its row.
//! The loop is the engine's own `step`, as in every other run; the cancel flag is
//! looked at after every tick and, by the simulated plant, every
//! [`ckcm_plant_sim::ABORT_CHECK_SUBSTEPS`] substeps within a tick, so a cancelled point
//! stops within about 0.1 ms of work whatever its substeps (≤ the cap of a run).

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use ckcm_engine::{EngineState, Sample};

use crate::axis::Value;
use crate::row::{Outcome, Row};
use crate::setup::PointSetup;

/// The row of point `index` (with `values`), whose setup is `setup` (or the reason it
/// has none), handing each sample to `sink`. `None` if `cancel` was raised before it
/// ended: a cancelled point has no row.
pub fn run_point(
    index: u64,
    values: Vec<Value>,
    setup: Result<PointSetup, String>,
    cancel: &Arc<AtomicBool>,
    mut sink: impl FnMut(&Sample<2>),
) -> Option<Row> {
    let invalid = |error: String| Row {
        index,
        values: values.clone(),
        outcome: Outcome::Invalid { error },
        ticks: 0,
        saturated_ticks: [0, 0],
        metrics: None,
    };
    let setup = match setup {
        Ok(setup) => setup,
        Err(error) => return Some(invalid(error)),
    };
    let mut engine = match setup.abortable_engine(Arc::clone(cancel)) {
        Ok(engine) => engine,
        Err(error) => return Some(invalid(error.to_string())),
    };
    let mut ticks = 0u64;
    while let Some(sample) = engine.step() {
        sink(&sample);
        ticks += 1;
        // One relaxed load a tick: nothing next to the tick's own work.
        if cancel.load(Ordering::Relaxed) {
            return None;
        }
    }
    if cancel.load(Ordering::Relaxed) {
        // Stopped inside a period by the plant's abort flag (or just after its end).
        return None;
    }
    let outcome = match engine.state() {
        EngineState::Halted(halt) | EngineState::Holding(halt) => Outcome::Halted {
            rule: halt.rule,
            tick: halt.tick,
            joint: halt.joint,
            value: halt.value,
            bound: halt.bound,
        },
        EngineState::Faulted(fault) => Outcome::Faulted {
            error: fault.to_string(),
            tick: ticks.saturating_sub(1),
        },
        EngineState::Running | EngineState::Finished => Outcome::Completed,
    };
    Some(Row {
        index,
        values,
        outcome,
        ticks,
        saturated_ticks: engine.saturated_ticks(),
        metrics: Some(engine.metrics().summary().into()),
    })
}
