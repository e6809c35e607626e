//! One point's result, as a results file holds it: the point's index and values, how it
//! ended, its ticks and saturation counts, and its metrics, every float exact (a
//! non-finite one, as a diverged point may have, written as `"nan"`, `"inf"`, `"-inf"`).

use ckcm_engine::{HaltRule, MetricsSummary};
use serde::{Deserialize, Serialize};

use crate::axis::Value;

/// How a point ended.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "state", rename_all = "snake_case")]
pub enum Outcome {
    /// Every tick ran.
    Completed,
    /// A limit tripped: the safe state was applied at `tick` (a diverging point).
    Halted {
        /// The rule.
        rule: HaltRule,
        /// The tick that applied the safe state.
        tick: u64,
        /// The joint, if one.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        joint: Option<usize>,
        /// The offending value.
        #[serde(with = "ckcm_engine::json_float::bound")]
        value: f64,
        /// The bound it broke.
        #[serde(with = "ckcm_engine::json_float::bound")]
        bound: f64,
    },
    /// The plant failed (left its workspace, lost its numbers) at `tick`.
    Faulted {
        /// What happened.
        error: String,
        /// The last tick.
        tick: u64,
    },
    /// The point's setup broke a rule, so it never ran.
    Invalid {
        /// Every rule broken, each naming its field.
        error: String,
    },
}

impl Outcome {
    /// The halt record of a halted point (the trigger tick is the halt tick: a trip).
    pub fn halt(&self) -> Option<ckcm_engine::Halt> {
        match self {
            Outcome::Halted {
                rule,
                tick,
                joint,
                value,
                bound,
            } => Some(ckcm_engine::Halt {
                rule: *rule,
                tick: *tick,
                trigger_tick: *tick,
                joint: *joint,
                value: *value,
                bound: *bound,
                requested_unix_s: f64::NAN,
            }),
            _ => None,
        }
    }

    /// The word of the outcome (`completed`, `halted`, `faulted`, `invalid`).
    pub fn word(&self) -> &'static str {
        match self {
            Outcome::Completed => "completed",
            Outcome::Halted { .. } => "halted",
            Outcome::Faulted { .. } => "faulted",
            Outcome::Invalid { .. } => "invalid",
        }
    }
}

/// A run's metrics with every float exact, non-finite ones included.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RowMetrics {
    /// AATE per joint, mm.
    #[serde(with = "floats")]
    pub aate_mm: Vec<f64>,
    /// AASE per joint, mm.
    #[serde(with = "floats")]
    pub aase_mm: Vec<f64>,
    /// AACE per joint, mm.
    #[serde(with = "floats")]
    pub aace_mm: Vec<f64>,
    /// AAEE per joint, N (absent for a law without Ĥ).
    #[serde(with = "opt_floats", default)]
    pub aaee_n: Option<Vec<f64>>,
    /// RMS e per joint, mm.
    #[serde(with = "floats")]
    pub rms_e_mm: Vec<f64>,
    /// max |e| per joint, mm.
    #[serde(with = "floats")]
    pub max_abs_e_mm: Vec<f64>,
    /// max |τ|, N.
    #[serde(with = "ckcm_engine::json_float::bound")]
    pub max_abs_force_n: f64,
    /// Mean |Δτ| per joint, N.
    #[serde(with = "floats")]
    pub chattering_n: Vec<f64>,
}

impl From<MetricsSummary> for RowMetrics {
    fn from(m: MetricsSummary) -> Self {
        RowMetrics {
            aate_mm: m.aate_mm,
            aase_mm: m.aase_mm,
            aace_mm: m.aace_mm,
            aaee_n: m.aaee_n,
            rms_e_mm: m.rms_e_mm,
            max_abs_e_mm: m.max_abs_e_mm,
            max_abs_force_n: m.max_abs_force_n,
            chattering_n: m.chattering_n,
        }
    }
}

impl From<RowMetrics> for MetricsSummary {
    fn from(m: RowMetrics) -> Self {
        MetricsSummary {
            aate_mm: m.aate_mm,
            aase_mm: m.aase_mm,
            aace_mm: m.aace_mm,
            aaee_n: m.aaee_n,
            rms_e_mm: m.rms_e_mm,
            max_abs_e_mm: m.max_abs_e_mm,
            max_abs_force_n: m.max_abs_force_n,
            chattering_n: m.chattering_n,
        }
    }
}

/// One point's result.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// The point's index in its plan.
    pub index: u64,
    /// Its value on each axis, in the plan's axis order.
    pub values: Vec<Value>,
    /// How it ended.
    pub outcome: Outcome,
    /// Ticks run (0 for an invalid point).
    pub ticks: u64,
    /// Ticks on which the force was clipped, per joint.
    pub saturated_ticks: [u64; 2],
    /// Its metrics over the ticks it ran (absent for an invalid point).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub metrics: Option<RowMetrics>,
}

/// A float written as `json_float::bound` writes it.
#[derive(Serialize, Deserialize)]
#[serde(transparent)]
struct Exact(#[serde(with = "ckcm_engine::json_float::bound")] f64);

mod floats {
    use super::Exact;
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &[f64], s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(v.iter().map(|x| Exact(*x)))
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
        Ok(Vec::<Exact>::deserialize(d)?
            .into_iter()
            .map(|e| e.0)
            .collect())
    }
}

mod opt_floats {
    use super::Exact;
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub fn serialize<S: Serializer>(v: &Option<Vec<f64>>, s: S) -> Result<S::Ok, S::Error> {
        v.as_ref()
            .map(|v| v.iter().map(|x| Exact(*x)).collect::<Vec<_>>())
            .serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<Vec<f64>>, D::Error> {
        Ok(Option::<Vec<Exact>>::deserialize(d)?.map(|v| v.into_iter().map(|e| e.0).collect()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_row_reads_back_exactly_with_non_finite_metrics() {
        let row = Row {
            index: 7,
            values: vec![Value::Number(0.1 + 0.2), Value::Text("sat:0.01".into())],
            outcome: Outcome::Halted {
                rule: HaltRule::SurfaceDivergence,
                tick: 43,
                joint: Some(1),
                value: 10.34,
                bound: 10.0,
            },
            ticks: 44,
            saturated_ticks: [3, 0],
            metrics: Some(RowMetrics {
                aate_mm: vec![1.0 / 3.0, f64::INFINITY],
                aase_mm: vec![0.0, f64::NAN],
                aace_mm: vec![1e-300, 2.0],
                aaee_n: Some(vec![f64::NEG_INFINITY, 5.0]),
                rms_e_mm: vec![1.0, 2.0],
                max_abs_e_mm: vec![1.0, 2.0],
                max_abs_force_n: f64::INFINITY,
                chattering_n: vec![0.5, 0.25],
            }),
        };
        let line = serde_json::to_string(&row).unwrap();
        assert!(
            line.contains("\"aate_mm\":[0.3333333333333333,\"inf\"]"),
            "{line}"
        );
        let back: Row = serde_json::from_str(&line).unwrap();
        assert_eq!(serde_json::to_string(&back).unwrap(), line);
        let m = back.metrics.unwrap();
        assert!(m.aase_mm[1].is_nan());
        assert_eq!(m.aaee_n.unwrap()[0], f64::NEG_INFINITY);
        assert_eq!(back.values[0], Value::Number(0.30000000000000004));
    }
}
