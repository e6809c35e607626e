//! The integrity of a recording that cannot be re-simulated (a run on a remote rig):
//! what can be checked without the plant — the samples' ticks in order, each at its
//! time, each with the rig's time on a remote rig, and an end record that agrees with
//! them.

use crate::outcome::EndReason;
use crate::{Recording, RigKind};

/// What the check found in an intact file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Intact {
    /// Samples in the file.
    pub samples: u64,
    /// Whether the end record is there (`false`: an interrupted run).
    pub complete: bool,
}

impl std::fmt::Display for Intact {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match (self.samples, self.complete) {
            (0, true) => write!(f, "no samples and its end record"),
            (0, false) => write!(f, "no samples and no end record (interrupted)"),
            (n, true) => write!(
                f,
                "{n} samples, ticks 0-{} in order, and its end record",
                n - 1
            ),
            (n, false) => write!(
                f,
                "{n} samples, ticks 0-{} in order, no end record (interrupted)",
                n - 1
            ),
        }
    }
}

/// Checks `recording` as far as it can be without re-simulating it: `Ok` with what was
/// found, or `Err` naming the first defect.
pub fn check(recording: &Recording) -> Result<Intact, String> {
    let period_s = recording.manifest.period_s;
    let remote = recording.manifest.identity.rig_kind == RigKind::Remote;
    // A queue overflow ends the run having dropped samples: gaps are expected then.
    let overflow = recording
        .end
        .as_ref()
        .is_some_and(|e| e.reason == EndReason::Overflow);
    let mut next = 0u64;
    for (i, s) in recording.samples.iter().enumerate() {
        if s.tick < next || (s.tick != next && !overflow) {
            return Err(format!(
                "sample {i} has tick {}, expected {next} (ticks must follow one another)",
                s.tick
            ));
        }
        let t_s = s.tick as f64 * period_s;
        if s.t_s.to_bits() != t_s.to_bits() {
            return Err(format!(
                "tick {}: t_s is {:?}, not tick × period_s = {t_s:?}",
                s.tick, s.t_s
            ));
        }
        if remote && s.link.is_none() {
            return Err(format!(
                "tick {}: a remote rig's sample without the rig's time (rig_time_s)",
                s.tick
            ));
        }
        next = s.tick + 1;
    }
    if let Some(end) = &recording.end
        && end.reason != EndReason::Overflow
        && end.ticks != next
    {
        return Err(format!(
            "the end record says {} ticks, the file holds samples up to tick {next}",
            end.ticks
        ));
    }
    Ok(Intact {
        samples: recording.samples.len() as u64,
        complete: recording.end.is_some(),
    })
}
