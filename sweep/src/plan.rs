//! A sweep plan: a base setup, the axes, and how they combine into numbered points
//! (their product, their values side by side, or points listed one by one), plus how
//! many shards it is cut into. Point `i`'s values come from `i` alone, so a plan never
//! expands its points in memory; a shard is a contiguous range of indices.

use ckcm_control::FieldErrors;
use std::ops::Range;

use serde::{Deserialize, Serialize};

use crate::axis::{Axis, Value};
use crate::setup::{PointCaps, PointSetup};
use crate::target;

mod caps;

/// The version of the plan format this code writes and reads.
pub const PLAN_VERSION: u32 = 1;

/// Most points a plan may have.
pub const MAX_POINTS: u64 = 100_000_000;

/// Most shards a plan may be cut into.
pub const MAX_SHARDS: u64 = 10_000;

/// Most axes a plan may have.
pub const MAX_AXES: usize = 32;

/// How the axes make points.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Combine {
    /// Every combination; the last axis varies fastest.
    #[default]
    Product,
    /// Value i of every axis together (all axes have as many values).
    Zip,
}

/// A sweep: the base every point starts from, what the points vary, how they are cut.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepPlan {
    /// [`PLAN_VERSION`].
    pub version: u32,
    /// The setup every point starts from.
    pub base: PointSetup,
    /// What the points vary.
    pub axes: Vec<Axis>,
    /// How the axes' values combine (ignored when `points` is given).
    #[serde(default)]
    pub combine: Combine,
    /// The points one by one, each with one value per axis (then no axis has values).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub points: Option<Vec<Vec<Value>>>,
    /// How many shards the points are cut into (1: one machine).
    #[serde(default = "one")]
    pub shards: u64,
}

fn one() -> u64 {
    1
}

/// What is wrong with a plan: every broken rule, each naming its field.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct PlanError(pub FieldErrors);

/// One point of a plan.
#[derive(Clone, Debug, PartialEq)]
pub struct Point {
    /// Its index, 0-based.
    pub index: u64,
    /// Its value on each axis.
    pub values: Vec<Value>,
}

/// A plan that passed its checks, with each axis's values and path at hand.
#[derive(Clone, Debug)]
pub struct CheckedPlan {
    plan: SweepPlan,
    values: Vec<Vec<Value>>,
    paths: Vec<Vec<(String, Option<usize>)>>,
    base_json: serde_json::Value,
    count: u64,
    caps: PointCaps,
}

impl SweepPlan {
    /// A plan of `axes` over `base`, combined as their product, on one machine.
    pub fn product(base: PointSetup, axes: Vec<Axis>) -> SweepPlan {
        SweepPlan {
            version: PLAN_VERSION,
            base,
            axes,
            combine: Combine::Product,
            points: None,
            shards: 1,
        }
    }

    /// Checks every rule and readies the plan to give points.
    pub fn check(self) -> Result<CheckedPlan, PlanError> {
        let mut errors = FieldErrors::none();
        let mut err = |field: String, rule: String| errors.push(field, rule);
        if self.version != PLAN_VERSION {
            err(
                "version".into(),
                format!(
                    "this ckcm reads plan version {PLAN_VERSION}, got {}",
                    self.version
                ),
            );
        }
        if !(1..=MAX_SHARDS).contains(&self.shards) {
            err(
                "shards".into(),
                format!("must be between 1 and {MAX_SHARDS}, got {}", self.shards),
            );
        }
        if self.axes.is_empty() {
            err("axes".into(), "must name at least one axis".into());
        }
        if self.axes.len() > MAX_AXES {
            err(
                "axes".into(),
                format!("must name at most {MAX_AXES} axes, got {}", self.axes.len()),
            );
        }
        let mut paths = Vec::new();
        let mut values = Vec::new();
        for (i, axis) in self.axes.iter().enumerate() {
            match target::resolve(&axis.target) {
                Ok(path) => paths.push(path),
                Err(rule) => err(format!("axes[{i}].target"), rule),
            }
            if self.points.is_some() {
                if axis.values.is_some() {
                    err(
                        format!("axes[{i}].values"),
                        "must be absent when the plan lists its points".into(),
                    );
                }
                continue;
            }
            match &axis.values {
                None => err(
                    format!("axes[{i}].values"),
                    "missing (or list the plan's points)".into(),
                ),
                Some(v) => match v.count() {
                    Ok(_) => values.push(v.expand()),
                    Err((field, rule)) => err(format!("axes[{i}].values.{field}"), rule),
                },
            }
        }
        let mut count = 0u64;
        if let Some(points) = &self.points {
            if points.is_empty() {
                err("points".into(), "must list at least one point".into());
            }
            for (p, point) in points.iter().enumerate() {
                // A non-finite number would be written `null` in the row and could not
                // be read back; it is never a value a setup takes.
                for (a, v) in point.iter().enumerate() {
                    if let Value::Number(x) = v
                        && !x.is_finite()
                    {
                        err(
                            format!("points[{p}][{a}]"),
                            format!("must be finite, got {x}"),
                        );
                    }
                }
                if point.len() != self.axes.len() {
                    err(
                        format!("points[{p}]"),
                        format!(
                            "must have one value per axis ({}), got {}",
                            self.axes.len(),
                            point.len()
                        ),
                    );
                }
            }
            count = points.len() as u64;
        } else if values.len() == self.axes.len() && !values.is_empty() {
            match self.combine {
                Combine::Product => {
                    let total = values
                        .iter()
                        .try_fold(1u64, |acc, v| acc.checked_mul(v.len() as u64));
                    match total {
                        Some(n) => count = n,
                        None => err("axes".into(), "their product overflows".into()),
                    }
                }
                Combine::Zip => {
                    let n = values[0].len();
                    if let Some(i) = values.iter().position(|v| v.len() != n) {
                        err(
                            format!("axes[{i}].values"),
                            format!(
                                "a zip needs as many values on every axis ({n} on axes[0]), got {}",
                                values[i].len()
                            ),
                        );
                    }
                    count = n as u64;
                }
            }
        }
        if count > MAX_POINTS {
            err(
                "axes".into(),
                format!("give {count} points, more than {MAX_POINTS}"),
            );
        }
        let base_json = match serde_json::to_value(&self.base) {
            Ok(json) => json,
            Err(e) => {
                err("base".into(), e.to_string());
                serde_json::Value::Null
            }
        };
        if !errors.is_empty() {
            return Err(PlanError(errors));
        }
        Ok(CheckedPlan {
            plan: self,
            values,
            paths,
            base_json,
            count,
            caps: PointCaps::default(),
        })
    }
}

impl CheckedPlan {
    /// The same plan, each point held to `caps` (a point past one is invalid).
    pub fn with_caps(mut self, caps: PointCaps) -> CheckedPlan {
        self.caps = caps;
        self
    }

    /// The caps its points are held to.
    pub fn caps(&self) -> PointCaps {
        self.caps
    }

    /// The plan.
    pub fn plan(&self) -> &SweepPlan {
        &self.plan
    }

    /// How many points.
    pub fn len(&self) -> u64 {
        self.count
    }

    /// Whether it has no points (never, once checked).
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    /// The indices of shard `shard` (0-based): contiguous, the shards together cover
    /// every point once, their sizes differ by at most one.
    pub fn shard_range(&self, shard: u64) -> Option<Range<u64>> {
        let n = self.plan.shards;
        (shard < n).then(|| {
            let at = |s: u64| ((self.count as u128 * s as u128) / n as u128) as u64;
            at(shard)..at(shard + 1)
        })
    }

    /// Point `index`'s values.
    pub fn point(&self, index: u64) -> Point {
        let values = match &self.plan.points {
            Some(points) => points[index as usize].clone(),
            None => match self.plan.combine {
                Combine::Zip => self
                    .values
                    .iter()
                    .map(|v| v[index as usize].clone())
                    .collect(),
                Combine::Product => {
                    let mut rest = index;
                    let mut out = vec![Value::Number(0.0); self.values.len()];
                    for (slot, v) in out.iter_mut().zip(&self.values).rev() {
                        let n = v.len() as u64;
                        *slot = v[(rest % n) as usize].clone();
                        rest /= n;
                    }
                    out
                }
            },
        };
        Point { index, values }
    }

    /// The setup of `point`: the base with each axis's value put in, or what is wrong
    /// with it (the axis and the rule).
    pub fn setup(&self, point: &Point) -> Result<PointSetup, String> {
        let mut json = self.base_json.clone();
        for (i, (path, value)) in self.paths.iter().zip(&point.values).enumerate() {
            target::apply(&mut json, path, value)
                .map_err(|e| format!("axes[{i}] ({}): {e}", self.plan.axes[i].target))?;
        }
        let setup: PointSetup =
            serde_json::from_value(json).map_err(|e| format!("the point's setup: {e}"))?;
        match self.caps.check(&setup) {
            Some((field, rule)) => Err(format!("{field}: {rule}")),
            None => Ok(setup),
        }
    }

    /// A digest of what the plan computes (its base, axes, combination and points, not
    /// its shard count): a results file names it, and `reduce` refuses shards of
    /// another plan. FNV-1a over the canonical JSON; it tells plans apart, it is not a
    /// security measure.
    pub fn digest(&self) -> String {
        let mut what = self.plan.clone();
        what.shards = 1;
        let text = serde_json::to_string(&what).unwrap_or_default();
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for b in text.as_bytes() {
            h ^= u64::from(*b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
        format!("{h:016x}")
    }

    /// The axes' targets, in order.
    pub fn targets(&self) -> Vec<String> {
        self.plan.axes.iter().map(|a| a.target.clone()).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::axis::AxisValues;
    use ckcm_control::LawKind;

    fn grid() -> SweepPlan {
        SweepPlan::product(
            PointSetup::paper(LawKind::Linear, 0.1),
            vec![
                Axis {
                    target: "gains.kp".into(),
                    values: Some(AxisValues::Linear {
                        from: 1000.0,
                        to: 3000.0,
                        count: 3,
                    }),
                },
                Axis {
                    target: "mass_scale".into(),
                    values: Some(AxisValues::List {
                        values: vec![Value::Number(0.5), Value::Number(1.5)],
                    }),
                },
            ],
        )
    }

    #[test]
    fn a_product_varies_the_last_axis_fastest() {
        let plan = grid().check().unwrap();
        assert_eq!(plan.len(), 6);
        let v: Vec<_> = (0..6).map(|i| plan.point(i).values).collect();
        assert_eq!(v[0], vec![Value::Number(1000.0), Value::Number(0.5)]);
        assert_eq!(v[1], vec![Value::Number(1000.0), Value::Number(1.5)]);
        assert_eq!(v[5], vec![Value::Number(3000.0), Value::Number(1.5)]);
        let s = plan.setup(&plan.point(3)).unwrap();
        assert_eq!(s.plant.mass_scale, 1.5);
    }

    #[test]
    fn shards_cover_every_point_once() {
        let mut p = grid();
        p.shards = 4;
        let plan = p.check().unwrap();
        let ranges: Vec<_> = (0..4).map(|s| plan.shard_range(s).unwrap()).collect();
        assert_eq!(ranges, vec![0..1, 1..3, 3..4, 4..6]);
        assert_eq!(plan.shard_range(4), None);
        let mut one = grid();
        one.shards = 1;
        assert_eq!(
            one.check().unwrap().digest(),
            plan.digest(),
            "the shard count is not in the digest"
        );
    }

    #[test]
    fn every_broken_rule_is_named_at_once() {
        let mut p = grid();
        p.version = 9;
        p.shards = 0;
        p.axes[0].target = "gainz.kp".into();
        p.axes[1].values = Some(AxisValues::Linear {
            from: 0.0,
            to: 1.0,
            count: 0,
        });
        let e = p.check().unwrap_err();
        let fields: Vec<_> = e.0.iter().map(|e| e.field.as_str()).collect();
        assert_eq!(
            fields,
            [
                "version",
                "shards",
                "axes[0].target",
                "axes[1].values.count"
            ]
        );
        assert!(e.to_string().starts_with("version: this ckcm reads plan version 1, got 9; shards: must be between 1 and 10000, got 0"), "{e}");
    }

    #[test]
    fn a_point_that_breaks_a_rule_says_which_axis() {
        let mut p = grid();
        p.axes[0].values = Some(AxisValues::List {
            values: vec![Value::Text("high".into())],
        });
        let plan = p.check().unwrap();
        let e = plan.setup(&plan.point(0)).unwrap_err();
        assert_eq!(
            e,
            "axes[0] (gains.kp): `controller.law.kp`: takes a number, got `high`"
        );
    }
}
