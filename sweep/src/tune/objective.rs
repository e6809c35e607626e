//! What a tuning minimizes, per run: the mean AATE over the joints (mm), plus a
//! chattering penalty (the mean |Δτ| over the joints, N), plus a saturation penalty (the
//! fraction of joint-ticks clipped); a run that halts or faults scores above every
//! finished one, more the earlier it stopped. A candidate's value is the mean over its
//! scenarios (seeds, payloads, disturbances).

use serde::{Deserialize, Serialize};

use crate::row::{Outcome, Row};

/// The weights of the objective.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Objective {
    /// Per mm of mean AATE.
    #[serde(with = "ckcm_engine::json_float::bound")]
    pub aate_weight: f64,
    /// Per N of mean |Δτ|.
    #[serde(with = "ckcm_engine::json_float::bound")]
    pub chattering_weight: f64,
    /// Per unit of clipped fraction.
    #[serde(with = "ckcm_engine::json_float::bound")]
    pub saturation_weight: f64,
    /// A halted or faulted run scores `halt_penalty × (2 − the fraction it ran)`.
    #[serde(with = "ckcm_engine::json_float::bound")]
    pub halt_penalty: f64,
}

impl Default for Objective {
    fn default() -> Self {
        Objective {
            aate_weight: 1.0,
            chattering_weight: 0.0,
            saturation_weight: 0.0,
            halt_penalty: 1000.0,
        }
    }
}

/// One run's parts of the objective.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Score {
    /// The weighted sum.
    #[serde(with = "ckcm_engine::json_float::bound")]
    pub value: f64,
    /// Mean AATE over the joints, mm.
    #[serde(with = "ckcm_engine::json_float::bound")]
    pub aate_mm: f64,
    /// Mean |Δτ| over the joints, N.
    #[serde(with = "ckcm_engine::json_float::bound")]
    pub chattering_n: f64,
    /// Clipped joint-ticks over all joint-ticks.
    #[serde(with = "ckcm_engine::json_float::bound")]
    pub saturated_fraction: f64,
    /// Runs that halted or faulted.
    pub halted: u64,
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

impl Objective {
    /// The score of one run of `total_ticks`; `None` for an invalid point (never run).
    pub fn score(&self, row: &Row, total_ticks: u64) -> Option<Score> {
        let metrics = row.metrics.as_ref()?;
        let aate_mm = mean(&metrics.aate_mm);
        let chattering_n = mean(&metrics.chattering_n);
        let saturated_fraction =
            row.saturated_ticks.iter().sum::<u64>() as f64 / (2 * row.ticks.max(1)) as f64;
        let finished = matches!(row.outcome, Outcome::Completed);
        let mut value = self.aate_weight * aate_mm
            + self.chattering_weight * chattering_n
            + self.saturation_weight * saturated_fraction;
        if !finished || !value.is_finite() {
            value = self.halt_penalty * (2.0 - row.ticks as f64 / total_ticks.max(1) as f64);
        }
        Some(Score {
            value,
            aate_mm,
            chattering_n,
            saturated_fraction,
            halted: u64::from(!finished),
        })
    }

    /// The mean of a candidate's scenario scores.
    pub fn combine(scores: &[Score]) -> Score {
        let n = scores.len().max(1) as f64;
        let sum = |f: fn(&Score) -> f64| scores.iter().map(f).sum::<f64>() / n;
        Score {
            value: sum(|s| s.value),
            aate_mm: sum(|s| s.aate_mm),
            chattering_n: sum(|s| s.chattering_n),
            saturated_fraction: sum(|s| s.saturated_fraction),
            halted: scores.iter().map(|s| s.halted).sum(),
        }
    }
}
