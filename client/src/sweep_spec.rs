//! The sweep spec file of `ckcmctl sweep start|plan SPEC`: TOML (or JSON when the file
//! ends in `.json`) naming the base (a controller id, or a law's Table 2 preset on a
//! rig), the run length, the simulation options, the axes and how they combine; read
//! strictly (an unknown key is an error naming it) into the `SweepSpec` message. The
//! trajectory comes from the command's flags. docs/tuning.md has the format.

use std::collections::BTreeMap;
use std::path::Path;

use ckcm_proto::v1 as pb;
use serde::Deserialize;

use crate::job_spec::{ValueFile, job_spec_file, points, read_file, value};

job_spec_file! {
    /// The spec file.
    pub struct SpecFile {
        /// `product` (default) or `zip`.
        #[serde(default)]
        pub combine: Option<String>,
        /// The axes.
        #[serde(default)]
        pub axes: Vec<AxisFile>,
        /// The points one by one (one value per axis).
        #[serde(default)]
        pub points: Vec<Vec<ValueFile>>,
    }
}

/// A range: `first`, `last`, `count`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RangeFile {
    first: f64,
    last: f64,
    count: u64,
}

/// Integers: `first`, `last`, `step`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IntegersFile {
    first: i64,
    last: i64,
    #[serde(default)]
    step: i64,
}

/// Random samples: `low`, `high`, `count`, `seed`, `log`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomFile {
    low: f64,
    high: f64,
    count: u64,
    seed: u64,
    #[serde(default)]
    log: bool,
}

/// One axis: its target and one of `list`, `linear`, `log`, `integers`, `random`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AxisFile {
    target: String,
    list: Option<Vec<ValueFile>>,
    linear: Option<RangeFile>,
    log: Option<RangeFile>,
    integers: Option<IntegersFile>,
    random: Option<RandomFile>,
}

/// Reads `path` (TOML, or JSON for `.json`).
pub fn read(path: &Path) -> Result<SpecFile, String> {
    read_file(path)
}

impl AxisFile {
    fn to_proto(&self, i: usize) -> Result<pb::SweepAxis, String> {
        use pb::sweep_axis::Values;
        let mut given: BTreeMap<&str, Values> = BTreeMap::new();
        if let Some(l) = &self.list {
            given.insert(
                "list",
                Values::List(pb::SweepValueList {
                    values: l.iter().map(value).collect(),
                }),
            );
        }
        let range = |r: &RangeFile| pb::SweepRange {
            first: r.first,
            last: r.last,
            count: r.count,
        };
        if let Some(r) = &self.linear {
            given.insert("linear", Values::Linear(range(r)));
        }
        if let Some(r) = &self.log {
            given.insert("log", Values::Log(range(r)));
        }
        if let Some(r) = &self.integers {
            given.insert(
                "integers",
                Values::Integers(pb::SweepIntegers {
                    first: r.first,
                    last: r.last,
                    step: r.step,
                }),
            );
        }
        if let Some(r) = &self.random {
            given.insert(
                "random",
                Values::Random(pb::SweepRandom {
                    low: r.low,
                    high: r.high,
                    count: r.count,
                    seed: r.seed,
                    log: r.log,
                }),
            );
        }
        if given.len() > 1 {
            let names: Vec<&str> = given.keys().copied().collect();
            return Err(format!(
                "axes[{i}]: give one of list, linear, log, integers, random; got {}",
                names.join(", ")
            ));
        }
        Ok(pb::SweepAxis {
            target: self.target.clone(),
            values: given.into_values().next(),
        })
    }
}

impl SpecFile {
    /// The spec message, with `controller_id` the base controller (`controller`, or the
    /// preset the caller made for `law`).
    pub fn to_proto(
        &self,
        controller_id: &str,
        trajectory: pb::Trajectory,
    ) -> Result<pb::SweepSpec, String> {
        let combine = match self.combine.as_deref() {
            None | Some("product") => pb::SweepCombine::Product,
            Some("zip") => pb::SweepCombine::Zip,
            Some(other) => {
                return Err(format!(
                    "combine: expected `product` or `zip`, got `{other}`"
                ));
            }
        };
        let simulation = self.simulation.to_proto();
        Ok(pb::SweepSpec {
            controller_id: controller_id.to_owned(),
            trajectory: Some(trajectory),
            duration_s: self.duration_s,
            simulation: Some(simulation),
            axes: self
                .axes
                .iter()
                .enumerate()
                .map(|(i, a)| a.to_proto(i))
                .collect::<Result<_, _>>()?,
            combine: combine.into(),
            points: points(&self.points),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_sweep_spec_reads_into_a_spec() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../deploy/sweeps/nftsmc-grid.toml");
        let file = read(&path).unwrap();
        assert_eq!(file.law.as_deref(), Some("syn-tde-nftsmc"));
        let spec = file.to_proto("ctl-1", pb::Trajectory::default()).unwrap();
        assert_eq!(spec.axes.len(), 2);
        assert_eq!(spec.simulation.unwrap().mass_scale, 1.1);
        let Some(pb::sweep_axis::Values::Log(r)) = &spec.axes[0].values else {
            panic!()
        };
        assert_eq!((r.first, r.last, r.count), (0.5, 50.0, 9));
    }
}
