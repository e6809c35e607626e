//! The search space of a tuning: each tuned value's target and range, mapped to and
//! from the unit interval the optimizers search (linearly or in log; integers rounded,
//! odd integers to the nearest odd one), so every candidate they propose is inside the
//! ranges and of the field's kind. Rules between values (p/q between 1 and 2) are the
//! law's own: a candidate that breaks one is refused before it runs, never evaluated.

use serde::{Deserialize, Serialize};

use crate::axis::Value;

/// How a tuned value spreads over its range.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Scale {
    /// Evenly.
    #[default]
    Linear,
    /// Evenly in log (both bounds > 0): for gains that matter by their order.
    Log,
}

/// The kind of a tuned value.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Kind {
    /// A real number.
    #[default]
    Real,
    /// An integer.
    Integer,
    /// An odd integer (the NFTSMC exponents).
    Odd,
}

/// One tuned value.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Param {
    /// Its target (as an axis's, e.g. `gains.k1`, `switching.phi`).
    pub target: String,
    /// Lowest value.
    #[serde(with = "ckcm_engine::json_float::bound")]
    pub low: f64,
    /// Highest value.
    #[serde(with = "ckcm_engine::json_float::bound")]
    pub high: f64,
    /// Spread.
    #[serde(default)]
    pub scale: Scale,
    /// Kind.
    #[serde(default)]
    pub kind: Kind,
}

impl Param {
    /// What is wrong with it (field, rule), if anything.
    pub fn check(&self) -> Option<(&'static str, String)> {
        if !(self.low.is_finite() && self.high.is_finite() && self.low < self.high) {
            return Some((
                "high",
                format!(
                    "low and high must be finite with low < high, got {} and {}",
                    self.low, self.high
                ),
            ));
        }
        if self.scale == Scale::Log && !(self.low > 0.0) {
            return Some((
                "low",
                format!("must be > 0 on a log scale, got {}", self.low),
            ));
        }
        if self.kind == Kind::Integer && self.low.ceil() > self.high.floor() {
            return Some((
                "high",
                format!("no integer in [{}, {}]", self.low, self.high),
            ));
        }
        if self.kind == Kind::Odd {
            let (lo, hi) = (odd_at_least(self.low), odd_at_most(self.high));
            if lo > hi {
                return Some((
                    "high",
                    format!("no odd integer in [{}, {}]", self.low, self.high),
                ));
            }
        }
        None
    }

    /// The value at `u` of the unit interval (clipped into it).
    pub fn value(&self, u: f64) -> f64 {
        let u = if u.is_finite() {
            u.clamp(0.0, 1.0)
        } else {
            0.5
        };
        let x = match self.scale {
            Scale::Linear => self.low + u * (self.high - self.low),
            Scale::Log => (self.low.ln() + u * (self.high.ln() - self.low.ln())).exp(),
        };
        match self.kind {
            Kind::Real => x.clamp(self.low, self.high),
            // `max` then `min`, never `clamp`: a range without an integer (refused by
            // `check`) must not panic a tuning's thread.
            Kind::Integer => x.round().max(self.low.ceil()).min(self.high.floor()),
            Kind::Odd => {
                let nearest = 2.0 * ((x - 1.0) / 2.0).round() + 1.0;
                nearest
                    .max(odd_at_least(self.low))
                    .min(odd_at_most(self.high))
            }
        }
    }

    /// Where `value` sits in the unit interval (the start of a search).
    pub fn unit(&self, value: f64) -> f64 {
        let u = match self.scale {
            Scale::Linear => (value - self.low) / (self.high - self.low),
            Scale::Log => (value.ln() - self.low.ln()) / (self.high.ln() - self.low.ln()),
        };
        if u.is_finite() {
            u.clamp(0.0, 1.0)
        } else {
            0.5
        }
    }

    /// The axis value of `x`.
    pub fn axis_value(&self, x: f64) -> Value {
        Value::Number(x)
    }
}

fn odd_at_least(x: f64) -> f64 {
    let c = x.ceil();
    if c.rem_euclid(2.0) == 1.0 { c } else { c + 1.0 }
}

fn odd_at_most(x: f64) -> f64 {
    let f = x.floor();
    if f.rem_euclid(2.0) == 1.0 { f } else { f - 1.0 }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_unit_interval_maps_onto_the_range_and_the_kind() {
        let log = Param {
            target: "gains.k1".into(),
            low: 1.0,
            high: 100.0,
            scale: Scale::Log,
            kind: Kind::Real,
        };
        assert_eq!((log.value(0.0), log.value(1.0)), (1.0, 100.0));
        assert!((log.value(0.5) - 10.0).abs() < 1e-12);
        assert!((log.unit(10.0) - 0.5).abs() < 1e-12);
        assert_eq!(log.value(-3.0), 1.0, "clipped");
        let odd = Param {
            target: "gains.p1".into(),
            low: 3.0,
            high: 30.0,
            scale: Scale::Linear,
            kind: Kind::Odd,
        };
        for k in 0..=100 {
            let v = odd.value(k as f64 / 100.0);
            assert!(v.rem_euclid(2.0) == 1.0 && (3.0..=29.0).contains(&v), "{v}");
        }
        assert_eq!((odd.value(0.0), odd.value(1.0)), (3.0, 29.0));
        let bad = Param {
            target: "gains.p1".into(),
            low: 4.0,
            high: 4.5,
            scale: Scale::Linear,
            kind: Kind::Odd,
        };
        assert_eq!(bad.check().unwrap().0, "high");
    }

    #[test]
    fn an_integer_range_without_an_integer_is_refused_and_never_panics() {
        let p = Param {
            target: "substeps".into(),
            low: 1.2,
            high: 1.8,
            scale: Scale::Linear,
            kind: Kind::Integer,
        };
        assert_eq!(
            p.check(),
            Some(("high", "no integer in [1.2, 1.8]".to_owned()))
        );
        // Unchecked, it still gives a value (the old `clamp` panicked here).
        assert!(p.value(0.5).is_finite());
        let one = Param {
            low: 1.2,
            high: 2.0,
            ..p.clone()
        };
        assert_eq!(one.check(), None);
        assert_eq!((one.value(0.0), one.value(1.0)), (2.0, 2.0));
        let odd = Param {
            kind: Kind::Odd,
            low: 4.0,
            high: 4.5,
            ..p
        };
        assert!(odd.value(0.3).is_finite());
    }
}
