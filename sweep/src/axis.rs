//! One axis of a sweep: the value it varies (a target path, see [`crate::target`]) and
//! the values it takes: a list, a linear or logarithmic range, integers with a step, or
//! seeded uniform samples.

use ckcm_plant_sim::rng::SplitMix64;
use serde::{Deserialize, Serialize};

/// Most values one axis may take: each axis holds its values, so this bounds a plan's
/// memory (a point's values are found from its index, never all expanded at once).
pub const MAX_AXIS_VALUES: u64 = 1_000_000;

/// One value of an axis: a number (a gain, a scale, a seed, an odd exponent) or a word
/// (`sat:0.01` for the switching function, `difference` for the velocity source).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Value {
    /// A finite number; an integer field takes it only when it is integral.
    Number(f64),
    /// A word.
    Text(String),
}

impl std::fmt::Display for Value {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Value::Number(v) => write!(f, "{v}"),
            Value::Text(t) => f.write_str(t),
        }
    }
}

/// The values of an axis.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum AxisValues {
    /// These values, in this order.
    List {
        /// The values.
        values: Vec<Value>,
    },
    /// `count` values evenly spaced from `from` to `to`, both included.
    Linear {
        /// First value.
        from: f64,
        /// Last value.
        to: f64,
        /// How many (≥ 1; one value is `from`).
        count: u64,
    },
    /// `count` values evenly spaced in log from `from` to `to` (both > 0), both included.
    Log {
        /// First value.
        from: f64,
        /// Last value.
        to: f64,
        /// How many (≥ 1).
        count: u64,
    },
    /// The integers `from`, `from + step`, … up to `to` (odd exponents: step 2).
    Integers {
        /// First value.
        from: i64,
        /// Upper bound, included when reached.
        to: i64,
        /// Step (≥ 1).
        #[serde(default = "one")]
        step: i64,
    },
    /// `count` samples drawn uniformly from [`from`, `to`) (in log when `log`), from a
    /// SplitMix64 seeded with `seed`: the same seed gives the same values everywhere.
    Random {
        /// Lower bound.
        from: f64,
        /// Upper bound.
        to: f64,
        /// How many (≥ 1).
        count: u64,
        /// The generator's seed.
        seed: u64,
        /// Uniform in log(value) (both bounds > 0).
        #[serde(default)]
        log: bool,
    },
}

fn one() -> i64 {
    1
}

/// One axis: the target it varies and its values (absent when the plan lists its points).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Axis {
    /// What it varies, e.g. `gains.kp`, `gains.kp[1]`, `switching`, `mass_scale`,
    /// `sensor.position_noise_std_m`, `seed` (see [`crate::target`]).
    pub target: String,
    /// Its values; `None` when the plan gives its points one by one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub values: Option<AxisValues>,
}

impl AxisValues {
    /// How many values, or what is wrong (a rule for the field `values.…`).
    pub fn count(&self) -> Result<u64, (String, String)> {
        fn bad<T>(field: &str, rule: String) -> Result<T, (String, String)> {
            Err((field.to_owned(), rule))
        }
        let check_count = |count: u64| {
            if (1..=MAX_AXIS_VALUES).contains(&count) {
                Ok(count)
            } else {
                bad(
                    "count",
                    format!("must be between 1 and {MAX_AXIS_VALUES}, got {count}"),
                )
            }
        };
        let finite = |from: f64, to: f64| -> Result<(), (String, String)> {
            for (name, v) in [("from", from), ("to", to)] {
                if !v.is_finite() {
                    return bad(name, format!("must be finite, got {v}"));
                }
            }
            Ok(())
        };
        let positive = |from: f64, to: f64| -> Result<(), (String, String)> {
            for (name, v) in [("from", from), ("to", to)] {
                if !(v > 0.0) {
                    return bad(name, format!("must be > 0 on a log scale, got {v}"));
                }
            }
            Ok(())
        };
        match self {
            AxisValues::List { values } => {
                if values.is_empty() {
                    return bad("values", "must list at least one value".into());
                }
                if values.len() as u64 > MAX_AXIS_VALUES {
                    return bad(
                        "values",
                        format!("must list at most {MAX_AXIS_VALUES} values"),
                    );
                }
                for (i, v) in values.iter().enumerate() {
                    if let Value::Number(x) = v
                        && !x.is_finite()
                    {
                        return bad(&format!("values[{i}]"), format!("must be finite, got {x}"));
                    }
                }
                Ok(values.len() as u64)
            }
            AxisValues::Linear { from, to, count } => {
                finite(*from, *to)?;
                check_count(*count)
            }
            AxisValues::Log { from, to, count } => {
                finite(*from, *to)?;
                positive(*from, *to)?;
                check_count(*count)
            }
            AxisValues::Random {
                from,
                to,
                count,
                log,
                ..
            } => {
                finite(*from, *to)?;
                if *log {
                    positive(*from, *to)?;
                }
                if !(from < to) {
                    return bad("to", format!("must be > from ({from}), got {to}"));
                }
                check_count(*count)
            }
            AxisValues::Integers { from, to, step } => {
                if *step < 1 {
                    return bad("step", format!("must be ≥ 1, got {step}"));
                }
                if to < from {
                    return bad("to", format!("must be ≥ from ({from}), got {to}"));
                }
                let count = ((*to as i128 - *from as i128) / *step as i128 + 1) as u128;
                if count > MAX_AXIS_VALUES as u128 {
                    return bad(
                        "to",
                        format!("gives {count} values, more than {MAX_AXIS_VALUES}"),
                    );
                }
                Ok(count as u64)
            }
        }
    }

    /// Every value, in order (call after [`AxisValues::count`] accepted them).
    pub fn expand(&self) -> Vec<Value> {
        let spaced = |from: f64, to: f64, count: u64, map: &dyn Fn(f64) -> f64| {
            (0..count)
                .map(|i| {
                    if i == 0 {
                        from
                    } else if i + 1 == count {
                        to
                    } else {
                        map(i as f64 / (count - 1) as f64)
                    }
                })
                .map(Value::Number)
                .collect()
        };
        match self {
            AxisValues::List { values } => values.clone(),
            AxisValues::Linear { from, to, count } => {
                spaced(*from, *to, *count, &|u| from + (to - from) * u)
            }
            AxisValues::Log { from, to, count } => {
                let (a, b) = (from.ln(), to.ln());
                spaced(*from, *to, *count, &|u| (a + (b - a) * u).exp())
            }
            AxisValues::Integers { from, to, step } => (*from..=*to)
                .step_by(*step as usize)
                .map(|v| Value::Number(v as f64))
                .collect(),
            AxisValues::Random {
                from,
                to,
                count,
                seed,
                log,
            } => {
                let mut rng = SplitMix64::new(*seed);
                (0..*count)
                    .map(|_| {
                        let u = rng.next_open_unit();
                        Value::Number(if *log {
                            (from.ln() + (to.ln() - from.ln()) * u).exp()
                        } else {
                            from + (to - from) * u
                        })
                    })
                    .collect()
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn numbers(values: &AxisValues) -> Vec<f64> {
        values
            .expand()
            .into_iter()
            .map(|v| match v {
                Value::Number(x) => x,
                Value::Text(t) => panic!("a word {t}"),
            })
            .collect()
    }

    #[test]
    fn ranges_include_both_ends_exactly() {
        let lin = AxisValues::Linear {
            from: 0.1,
            to: 0.7,
            count: 4,
        };
        assert_eq!(lin.count(), Ok(4));
        let v = numbers(&lin);
        assert_eq!((v[0], v[3]), (0.1, 0.7));
        assert!((v[1] - 0.3).abs() < 1e-15 && (v[2] - 0.5).abs() < 1e-15);
        let log = AxisValues::Log {
            from: 1.0,
            to: 1000.0,
            count: 4,
        };
        let v = numbers(&log);
        assert_eq!((v[0], v[3]), (1.0, 1000.0));
        assert!((v[1] - 10.0).abs() < 1e-12 && (v[2] - 100.0).abs() < 1e-10);
        let odd = AxisValues::Integers {
            from: 3,
            to: 10,
            step: 2,
        };
        assert_eq!(odd.count(), Ok(4));
        assert_eq!(numbers(&odd), vec![3.0, 5.0, 7.0, 9.0]);
    }

    #[test]
    fn random_samples_repeat_with_the_seed_and_stay_in_range() {
        let r = |seed| AxisValues::Random {
            from: 10.0,
            to: 1000.0,
            count: 500,
            seed,
            log: true,
        };
        let a = numbers(&r(7));
        assert_eq!(a, numbers(&r(7)));
        assert_ne!(a, numbers(&r(8)));
        assert!(a.iter().all(|v| (10.0..1000.0).contains(v)));
        let below_100 = a.iter().filter(|v| **v < 100.0).count();
        assert!(
            (200..300).contains(&below_100),
            "log-uniform: {below_100} of 500 below 100"
        );
    }

    #[test]
    fn bad_values_name_the_field_and_the_rule() {
        let cases = [
            (
                AxisValues::Linear {
                    from: 0.0,
                    to: 1.0,
                    count: 0,
                },
                "count",
                "must be between 1 and 1000000, got 0",
            ),
            (
                AxisValues::Log {
                    from: 0.0,
                    to: 1.0,
                    count: 3,
                },
                "from",
                "must be > 0 on a log scale, got 0",
            ),
            (
                AxisValues::List {
                    values: vec![Value::Number(1.0), Value::Number(f64::NAN)],
                },
                "values[1]",
                "must be finite, got NaN",
            ),
            (
                AxisValues::Integers {
                    from: 1,
                    to: 0,
                    step: 2,
                },
                "to",
                "must be ≥ from (1), got 0",
            ),
        ];
        for (values, field, rule) in cases {
            assert_eq!(values.count(), Err((field.to_owned(), rule.to_owned())));
        }
    }
}
