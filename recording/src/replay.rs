//! Replay: re-simulates a simulated-rig run offline from its recording and compares every
//! recomputed sample with the recorded one, bit for bit.
//!
//! The engine is rebuilt from the manifest exactly as the daemon built it
//! ([`crate::Manifest::engine`]); each recorded update is swapped in at its effective
//! tick through the loop's own path (`swap_controller_parameters`, before the tick is
//! computed, as the run loop does after draining its commands); a halt from outside the
//! loop (a stop, an e-stop, a lapsed heartbeat or lease, a recording failure, a shutdown)
//! is input, so it is injected at its recorded tick as the loop injects it
//! (`step_with(Some(ExternalHalt))`), while a limit trip must recur by itself.

use ckcm_control::Controller;
use ckcm_custom_law::{ModuleError, ModuleStore};
use ckcm_engine::{ExternalHalt, Halt, Sample, SetupError};

use super::{Recording, RigKind, UpdateEvent};

pub mod integrity;
use crate::outcome::EndReason;

/// The first place where the replay and the recording differ.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Mismatch {
    /// The tick.
    pub tick: u64,
    /// The sample field (`force_n[1]`, the proto's names), or `sample` (one side has
    /// no sample there), `halt` (the run halted differently) or `end`.
    pub field: String,
    /// The recorded value (a float with its bits: `0.25 (0x3fd0000000000000)`).
    pub recorded: String,
    /// The replayed value.
    pub replayed: String,
}

impl std::fmt::Display for Mismatch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "tick {}: {} recorded {}, replayed {}",
            self.tick, self.field, self.recorded, self.replayed
        )
    }
}

/// What a replay found.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ReplayReport {
    /// The run.
    pub run_id: String,
    /// Samples in the recording.
    pub recorded: u64,
    /// Samples recomputed and found equal to the recorded ones, bit for bit (up to the
    /// first mismatch).
    pub compared: u64,
    /// Updates swapped in.
    pub updates: u64,
    /// Halts from outside the loop injected.
    pub halts_injected: u64,
    /// Whether the recording has its end event (`false`: an interrupted run, replayed up
    /// to its last sample).
    pub complete: bool,
    /// The first difference; `None`: every sample matched.
    pub mismatch: Option<Mismatch>,
}

impl ReplayReport {
    /// Whether every recorded sample was recomputed bit for bit (and the run ended alike).
    pub fn matches(&self) -> bool {
        self.mismatch.is_none()
    }
}

/// Why a recording cannot be replayed at all.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// Not a simulated rig: its plant's motion is not a function of the recording. The
    /// file's integrity is still checked ([`integrity::check`]).
    #[error(
        "run `{run_id}` ran on a `{kind}` rig: only runs on a simulated rig can be re-simulated; {}",
        match integrity {
            Ok(intact) => format!("its file is intact: {intact}"),
            Err(defect) => format!("its file is damaged: {defect}"),
        }
    )]
    NotSimulated {
        /// The run.
        run_id: String,
        /// The rig kind its manifest names.
        kind: RigKind,
        /// What the integrity check found.
        integrity: Result<integrity::Intact, String>,
    },
    /// The manifest does not build an engine.
    #[error("run `{run_id}`: its manifest does not rebuild the engine: {source}")]
    Setup {
        /// The run.
        run_id: String,
        /// Why.
        source: SetupError,
    },
    /// A custom-law module the recording holds is refused by this build's runtime.
    #[error("run `{run_id}`: a law module of its recording does not load: {source}")]
    Module {
        /// The run.
        run_id: String,
        /// Why.
        source: ModuleError,
    },
    /// A recorded update does not build, or its period is not the run's.
    #[error("run `{run_id}`: update {sequence} (tick {tick}) cannot be applied: {message}")]
    Update {
        /// The run.
        run_id: String,
        /// The update's sequence number.
        sequence: u64,
        /// Its effective tick.
        tick: u64,
        /// Why.
        message: String,
    },
}

/// Re-simulates `recording` and compares it with what was recorded, stopping at the first
/// difference.
pub fn replay(recording: &Recording) -> Result<ReplayReport, ReplayError> {
    let manifest = &recording.manifest;
    let run_id = manifest.identity.run_id.clone();
    if manifest.identity.rig_kind != RigKind::Simulated {
        return Err(ReplayError::NotSimulated {
            run_id,
            kind: manifest.identity.rig_kind,
            integrity: integrity::check(recording),
        });
    }
    // The custom-law modules the run used, from its recording.
    let mut laws = ModuleStore::new();
    for bytes in recording.law_modules.values() {
        laws.insert_bytes(bytes)
            .map_err(|source| ReplayError::Module {
                run_id: run_id.clone(),
                source,
            })?;
    }
    let mut engine = manifest
        .engine_with(&laws)
        .map_err(|source| ReplayError::Setup {
            run_id: run_id.clone(),
            source,
        })?;
    let mut updates: Vec<&UpdateEvent> = recording.updates().collect();
    // Stable: updates at one tick keep the order the loop took them in.
    updates.sort_by_key(|u| u.tick);
    let mut updates = updates.into_iter().peekable();
    let halt = recording.halt();
    let mut report = ReplayReport {
        run_id,
        recorded: recording.samples.len() as u64,
        compared: 0,
        updates: 0,
        halts_injected: 0,
        complete: recording.end.is_some(),
        mismatch: None,
    };
    for recorded in &recording.samples {
        let tick = engine.tick();
        while let Some(update) = updates.next_if(|u| u.tick <= tick) {
            let refused = |message: String| ReplayError::Update {
                run_id: report.run_id.clone(),
                sequence: update.sequence,
                tick: update.tick,
                message,
            };
            let mut incoming = Controller::<2>::with_laws(&update.controller, &laws)
                .map_err(|e| refused(e.to_string()))?;
            engine
                .swap_controller_parameters(&mut incoming)
                .ok_or_else(|| refused("its period is not the run's".into()))?;
            report.updates += 1;
        }
        let external = halt
            .filter(|h| h.tick == tick && !h.rule.is_trip())
            .map(|h| ExternalHalt {
                rule: h.rule,
                trigger_tick: h.trigger_tick,
                value: h.value,
                bound: h.bound,
                requested_unix_s: h.requested_unix_s,
            });
        report.halts_injected += u64::from(external.is_some());
        let Some(replayed) = engine.step_with(external) else {
            report.mismatch = Some(Mismatch {
                tick: recorded.tick,
                field: "sample".into(),
                recorded: format!("tick {}", recorded.tick),
                replayed: format!("none: the replay ended ({:?})", engine.state()),
            });
            return Ok(report);
        };
        if let Some(mismatch) = first_difference(recorded, &replayed) {
            report.mismatch = Some(mismatch);
            return Ok(report);
        }
        report.compared += 1;
    }
    report.mismatch = ending_difference(recording, &engine, halt);
    Ok(report)
}

/// Whether the run ended alike, once every recorded sample matched: a recording with
/// its end event must not stop while the replay goes on (unless samples were lost to a
/// queue overflow, which the replay cannot see), and a recorded halt must recur.
fn ending_difference(
    recording: &Recording,
    engine: &ckcm_engine::SimulatedEngine,
    halt: Option<Halt>,
) -> Option<Mismatch> {
    let end = recording.end.as_ref()?;
    if end.reason == EndReason::Overflow {
        return None;
    }
    if engine.state().is_stepping() {
        return Some(Mismatch {
            tick: engine.tick(),
            field: "end".into(),
            recorded: format!("the run ended {:?} after {} ticks", end.reason, end.ticks),
            replayed: "the run goes on".into(),
        });
    }
    let replayed_halt = match engine.state() {
        ckcm_engine::EngineState::Halted(h) | ckcm_engine::EngineState::Holding(h) => Some(h),
        _ => None,
    };
    let key = |h: Option<Halt>| h.map(|h| (h.rule, h.tick, h.trigger_tick, h.joint));
    (key(halt.or(end.halt)) != key(replayed_halt)).then(|| Mismatch {
        tick: engine.tick(),
        field: "halt".into(),
        recorded: format!("{:?}", halt.or(end.halt)),
        replayed: format!("{replayed_halt:?}"),
    })
}

/// A float as it compares: its value and its bits.
fn show(v: f64) -> String {
    format!("{v:?} ({:#018x})", v.to_bits())
}

/// The first field of two samples whose bits differ.
fn first_difference(recorded: &Sample<2>, replayed: &Sample<2>) -> Option<Mismatch> {
    let mismatch = |field: String, a: String, b: String| {
        Some(Mismatch {
            tick: recorded.tick,
            field,
            recorded: a,
            replayed: b,
        })
    };
    if recorded.tick != replayed.tick {
        return mismatch(
            "tick".into(),
            recorded.tick.to_string(),
            replayed.tick.to_string(),
        );
    }
    if recorded.t_s.to_bits() != replayed.t_s.to_bits() {
        return mismatch("t_s".into(), show(recorded.t_s), show(replayed.t_s));
    }
    let vectors = [
        ("q_d_m", Some(recorded.q_d), Some(replayed.q_d)),
        ("q_m", Some(recorded.q), Some(replayed.q)),
        ("e_m", Some(recorded.e), Some(replayed.e)),
        ("e_s_m", Some(recorded.e_s), Some(replayed.e_s)),
        ("e_c_m", Some(recorded.e_c), Some(replayed.e_c)),
        ("s", recorded.s, replayed.s),
        ("force_n", Some(recorded.force), Some(replayed.force)),
        ("h_hat_n", recorded.h_hat, replayed.h_hat),
        (
            "estimation_error_n",
            recorded.estimation_error,
            replayed.estimation_error,
        ),
        ("x_m", Some(recorded.x), Some(replayed.x)),
        ("x_d_m", Some(recorded.x_d), Some(replayed.x_d)),
    ];
    for (name, a, b) in vectors {
        match (a, b) {
            (Some(a), Some(b)) => {
                if let Some(i) = (0..2).find(|&i| a[i].to_bits() != b[i].to_bits()) {
                    return mismatch(format!("{name}[{i}]"), show(a[i]), show(b[i]));
                }
            }
            (None, None) => {}
            (a, b) => {
                let present = |v: Option<_>| if v.is_some() { "set" } else { "absent" };
                return mismatch(name.into(), present(a).into(), present(b).into());
            }
        }
    }
    None
}

#[cfg(test)]
mod tests;
