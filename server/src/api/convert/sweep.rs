//! SweepService's messages: a spec into a [`SweepRequest`] (fields named as the client
//! spelled them, e.g. `spec.axes[1].linear.count`), and a sweep, a row and a plan out.

use crate::daemon::ControllerId;
use ckcm_plant_sim::TrajectorySpec;
use ckcm_proto::v1 as pb;
use ckcm_sweep::{Axis, AxisValues, Combine, Outcome, Row, Value};

use super::views::metrics;
use super::{AtField, FieldErrors, FromProto, ToProto, id};
use crate::daemon::{
    JobBase, JobPhase, ResolvedPlan, SimulationOverrides, SweepRequest, SweepView,
};

fn value(v: pb::SweepValue) -> Result<Value, FieldErrors> {
    match v.value {
        Some(pb::sweep_value::Value::Number(x)) => Ok(Value::Number(x)),
        Some(pb::sweep_value::Value::Text(t)) => Ok(Value::Text(t)),
        None => Err(FieldErrors::new("", "must be a number or a text")),
    }
}

/// A list of values, each named by its index.
pub(super) fn values(list: Vec<pb::SweepValue>) -> Result<Vec<Value>, FieldErrors> {
    list.into_iter()
        .enumerate()
        .map(|(i, v)| value(v).at(&format!("[{i}]")))
        .collect()
}

/// A target as the client gave it (field `field`): required, at most
/// [`ckcm_sweep::target::MAX_TARGET_CHARS`] characters (never quoted back whole).
pub(super) fn target(field: &str, target: String) -> Result<String, FieldErrors> {
    let max = ckcm_sweep::target::MAX_TARGET_CHARS;
    if target.is_empty() {
        return Err(FieldErrors::new(field, "is required"));
    }
    let chars = target.chars().count();
    if chars > max {
        return Err(FieldErrors::new(
            field,
            format!("must be at most {max} characters, got {chars}"),
        ));
    }
    Ok(target)
}

fn axis(a: pb::SweepAxis) -> Result<Axis, FieldErrors> {
    use pb::sweep_axis::Values;
    let pb::SweepAxis {
        target: t,
        values: v,
    } = a;
    let target = target("target", t)?;
    let values = match v {
        None => None,
        Some(Values::List(l)) => Some(AxisValues::List {
            values: values(l.values).at("list.values")?,
        }),
        Some(Values::Linear(r)) => Some(AxisValues::Linear {
            from: r.first,
            to: r.last,
            count: r.count,
        }),
        Some(Values::Log(r)) => Some(AxisValues::Log {
            from: r.first,
            to: r.last,
            count: r.count,
        }),
        Some(Values::Integers(r)) => Some(AxisValues::Integers {
            from: r.first,
            to: r.last,
            step: if r.step == 0 { 1 } else { r.step },
        }),
        Some(Values::Random(r)) => Some(AxisValues::Random {
            from: r.low,
            to: r.high,
            count: r.count,
            seed: r.seed,
            log: r.log,
        }),
    };
    Ok(Axis { target, values })
}

impl TryFrom<pb::SweepSpec> for SweepRequest {
    type Error = FieldErrors;

    fn try_from(spec: pb::SweepSpec) -> Result<Self, FieldErrors> {
        let pb::SweepSpec {
            controller_id,
            trajectory,
            duration_s,
            simulation,
            axes,
            combine,
            points,
        } = spec;
        let combine = match pb::SweepCombine::try_from(combine) {
            Ok(pb::SweepCombine::Product) => Combine::Product,
            Ok(pb::SweepCombine::Zip) => Combine::Zip,
            Err(_) => {
                return Err(FieldErrors::new(
                    "combine",
                    format!("must be SWEEP_COMBINE_PRODUCT or SWEEP_COMBINE_ZIP, got {combine}"),
                ));
            }
        };
        let axes = axes
            .into_iter()
            .enumerate()
            .map(|(i, a)| axis(a).at(&format!("axes[{i}]")))
            .collect::<Result<Vec<_>, _>>()?;
        let points = if points.is_empty() {
            None
        } else {
            Some(
                points
                    .into_iter()
                    .enumerate()
                    .map(|(i, p)| values(p.values).at(&format!("points[{i}].values")))
                    .collect::<Result<Vec<_>, _>>()?,
            )
        };
        Ok(SweepRequest {
            base: job_base(controller_id, trajectory, duration_s, simulation)?,
            axes,
            combine,
            points,
        })
    }
}

/// The base of a sweep or a tuning from its request's four shared fields.
pub(super) fn job_base(
    controller_id: String,
    trajectory: Option<pb::Trajectory>,
    duration_s: f64,
    simulation: Option<pb::SimulationOptions>,
) -> Result<JobBase, FieldErrors> {
    Ok(JobBase {
        controller_id: id::<ControllerId>("controller_id", controller_id)?,
        trajectory: TrajectorySpec::from_proto(trajectory.unwrap_or_default()).at("trajectory")?,
        duration_s,
        simulation: simulation
            .map(SimulationOverrides::try_from)
            .transpose()
            .at("simulation")?
            .unwrap_or_default(),
    })
}

/// The proto form of a value.
pub fn sweep_value(v: &Value) -> pb::SweepValue {
    pb::SweepValue {
        value: Some(match v {
            Value::Number(x) => pb::sweep_value::Value::Number(*x),
            Value::Text(t) => pb::sweep_value::Value::Text(t.clone()),
        }),
    }
}

impl From<&SweepView> for pb::Sweep {
    fn from(v: &SweepView) -> Self {
        let state = match v.status.phase {
            JobPhase::Running => pb::SweepState::Running,
            JobPhase::Completed => pb::SweepState::Completed,
            JobPhase::Cancelled => pb::SweepState::Cancelled,
            JobPhase::Failed => pb::SweepState::Failed,
            JobPhase::Interrupted => pb::SweepState::Interrupted,
        };
        pb::Sweep {
            sweep_id: v.status.id.clone(),
            state: state.into(),
            points: v.points,
            done: v.done,
            completed: v.counts[0],
            halted: v.counts[1],
            faulted: v.counts[2],
            invalid: v.counts[3],
            ticks: v.ticks,
            workers: v.workers,
            axes: v.axes.clone(),
            digest: v.digest.clone(),
            controller_id: v.status.controller_id.clone(),
            rig_id: v.status.rig_id.clone(),
            created_unix_s: v.status.created_unix_s,
            ended_unix_s: v.status.ended_unix_s.unwrap_or(0.0),
            error: v.status.error.clone().unwrap_or_default(),
            recorded: v.recorded,
        }
    }
}

impl From<SweepView> for pb::Sweep {
    fn from(v: SweepView) -> Self {
        pb::Sweep::from(&v)
    }
}

impl ToProto for Row {
    type Proto = pb::SweepRow;

    fn to_proto(&self) -> pb::SweepRow {
        let r = self;
        let (outcome, halt, error) = match &r.outcome {
            Outcome::Completed => (pb::SweepOutcome::Completed, None, String::new()),
            Outcome::Halted { .. } => (
                pb::SweepOutcome::Halted,
                r.outcome.halt().map(|h| h.to_proto()),
                String::new(),
            ),
            Outcome::Faulted { error, .. } => (pb::SweepOutcome::Faulted, None, error.clone()),
            Outcome::Invalid { error } => (pb::SweepOutcome::Invalid, None, error.clone()),
        };
        pb::SweepRow {
            index: r.index,
            values: r.values.iter().map(sweep_value).collect(),
            outcome: outcome.into(),
            halt,
            error,
            ticks: r.ticks,
            saturated_ticks: r.saturated_ticks.to_vec(),
            metrics: r.metrics.clone().map(|m| metrics(&m.into(), r.ticks)),
        }
    }
}

impl From<&ResolvedPlan> for pb::SweepPlanFile {
    fn from(p: &ResolvedPlan) -> Self {
        pb::SweepPlanFile {
            plan_json: serde_json::to_string_pretty(p.plan.plan()).expect("a plan serializes"),
            points: p.plan.len(),
            shards: p.plan.plan().shards,
            digest: p.plan.digest(),
        }
    }
}
