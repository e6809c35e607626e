//! The caps of a plan's points found before any runs: the base, then every axis that
//! sets the substeps, the period or the length, checked against the plan's
//! [`PointCaps`](crate::setup::PointCaps) (a product's worst combination at once; a
//! zip's or a listed plan's points one by one), so a sweep past StartRun's caps is
//! refused at its start rather than its points run invalid.

use ckcm_control::FieldErrors;

use super::{CheckedPlan, Combine};
use crate::axis::Value;

impl CheckedPlan {
    /// Every point the plan would refuse for its caps, found before any runs, as
    /// (field, rule): the base, then each axis that sets substeps, a period or a length
    /// (a product's worst combination; a zip's or a list's points one by one).
    pub fn cap_errors(&self) -> FieldErrors {
        if let Some((field, rule)) = self.caps.check(&self.plan.base) {
            return FieldErrors::new(format!("base.{field}"), rule);
        }
        let kinds: Vec<Option<Capped>> = self.paths.iter().map(|p| Capped::of(p)).collect();
        if kinds.iter().all(Option::is_none) {
            return FieldErrors::none();
        }
        let base = &self.plan.base;
        let worst = |values: &mut dyn Iterator<Item = (u64, Vec<&Value>)>| {
            for (index, point) in values {
                let mut at = (
                    base.plant.substeps as f64,
                    base.controller.period_s,
                    base.duration_s,
                );
                for (kind, value) in kinds.iter().zip(point) {
                    if let (Some(kind), Value::Number(x)) = (kind, value) {
                        match kind {
                            Capped::Substeps => at.0 = *x,
                            Capped::Period => at.1 = *x,
                            Capped::Duration => at.2 = *x,
                        }
                    }
                }
                if let Some(e) = self.caps_of(at) {
                    return Some((index, e));
                }
            }
            None
        };
        let found = match (&self.plan.points, self.plan.combine) {
            (Some(points), _) => worst(
                &mut points
                    .iter()
                    .enumerate()
                    .map(|(i, p)| (i as u64, p.iter().collect())),
            ),
            (None, Combine::Zip) => worst(
                &mut (0..self.count as usize)
                    .map(|i| (i as u64, self.values.iter().map(|v| &v[i]).collect())),
            ),
            (None, Combine::Product) => {
                // The product holds the worst value of each axis together.
                let pick = |kind: &Option<Capped>, values: &[Value]| -> Value {
                    let numbers = values.iter().filter_map(|v| match v {
                        Value::Number(x) => Some(*x),
                        Value::Text(_) => None,
                    });
                    let x = match kind {
                        Some(Capped::Period) => numbers.fold(f64::INFINITY, f64::min),
                        Some(_) => numbers.fold(f64::NEG_INFINITY, f64::max),
                        None => return values[0].clone(),
                    };
                    Value::Number(x)
                };
                let point: Vec<Value> = kinds
                    .iter()
                    .zip(&self.values)
                    .map(|(k, v)| pick(k, v))
                    .collect();
                worst(&mut std::iter::once((0, point.iter().collect()))).map(|(_, e)| (u64::MAX, e))
            }
        };
        match found {
            None => FieldErrors::none(),
            Some((index, (field, rule))) => {
                let axes: Vec<String> = kinds
                    .iter()
                    .enumerate()
                    .filter(|(_, k)| k.is_some())
                    .map(|(i, _)| format!("axes[{i}]"))
                    .collect();
                let which = if index == u64::MAX {
                    format!("{} (their product's worst point)", axes.join(", "))
                } else {
                    format!("{} (point {index})", axes.join(", "))
                };
                FieldErrors::new(which, format!("{field}: {rule}"))
            }
        }
    }

    /// What the caps say of (substeps, period, length).
    fn caps_of(
        &self,
        (substeps, period_s, duration_s): (f64, f64, f64),
    ) -> Option<(String, String)> {
        let mut probe = self.plan.base.clone();
        // Past u32, a substeps value is past every cap (and `apply` would refuse it).
        probe.plant.substeps = if substeps > f64::from(u32::MAX) {
            u32::MAX
        } else {
            substeps.max(0.0) as u32
        };
        probe.controller.period_s = period_s;
        probe.duration_s = duration_s;
        self.caps.check(&probe)
    }
}

/// A value the caps bound, by the path an axis sets.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Capped {
    Substeps,
    Period,
    Duration,
}

impl Capped {
    fn of(path: &[(String, Option<usize>)]) -> Option<Capped> {
        let names: Vec<&str> = path.iter().map(|(n, _)| n.as_str()).collect();
        match names.as_slice() {
            ["plant", "substeps"] => Some(Capped::Substeps),
            ["controller", "period_s"] => Some(Capped::Period),
            ["duration_s"] => Some(Capped::Duration),
            _ => None,
        }
    }
}
