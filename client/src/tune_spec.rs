//! The tuning spec file of `ckcmctl tune start SPEC`: TOML (JSON for `.json`) naming the
//! base (a controller id or a law's preset), the run length and simulation options, the
//! tuned values with their ranges, the scenarios, the objective, the budget and the
//! preset's name; read strictly into the StartTuning request. docs/tuning.md has it.

use std::path::Path;

use ckcm_proto::v1 as pb;
use serde::Deserialize;

use crate::job_spec::{ValueFile, job_spec_file, points, read_file};

job_spec_file! {
    /// The spec file.
    pub struct TuneFile {
        /// Runs to spend at most.
        pub budget: u64,
        /// The preset the tuning stores.
        pub preset: String,
        /// The optimizers' seed.
        #[serde(default)]
        pub seed: u64,
        /// The share of the budget for the Nelder–Mead polish.
        pub polish_share: Option<f64>,
        /// CMA-ES's population (0: default).
        #[serde(default)]
        pub population: u32,
        /// The objective's weights.
        #[serde(default)]
        pub objective: ObjectiveFile,
        /// The tuned values.
        pub params: Vec<ParamFile>,
        /// The scenarios a candidate is averaged over.
        #[serde(default)]
        pub scenarios: ScenariosFile,
    }
}

/// The objective's weights (absent: AATE alone).
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectiveFile {
    #[serde(default)]
    aate_weight: f64,
    #[serde(default)]
    chattering_weight: f64,
    #[serde(default)]
    saturation_weight: f64,
    #[serde(default)]
    halt_penalty: f64,
}

/// One tuned value.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParamFile {
    target: String,
    low: f64,
    high: f64,
    #[serde(default)]
    log: bool,
    /// `real` (default), `integer` or `odd`.
    #[serde(default)]
    kind: Option<String>,
}

/// The scenarios: their targets, and one value per target for each.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenariosFile {
    #[serde(default)]
    targets: Vec<String>,
    #[serde(default)]
    points: Vec<Vec<ValueFile>>,
}

/// Reads `path`.
pub fn read(path: &Path) -> Result<TuneFile, String> {
    read_file(path)
}

impl TuneFile {
    /// The request, on base controller `controller_id`, tracking `trajectory`.
    pub fn to_proto(
        &self,
        controller_id: &str,
        trajectory: pb::Trajectory,
        workers: u32,
    ) -> Result<pb::StartTuningRequest, String> {
        let params = self
            .params
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let kind = match p.kind.as_deref() {
                    None | Some("real") => pb::TuneKind::Real,
                    Some("integer") => pb::TuneKind::Integer,
                    Some("odd") => pb::TuneKind::Odd,
                    Some(other) => {
                        return Err(format!(
                            "params[{i}].kind: expected `real`, `integer` or `odd`, got `{other}`"
                        ));
                    }
                };
                Ok(pb::TuneParam {
                    target: p.target.clone(),
                    low: p.low,
                    high: p.high,
                    log: p.log,
                    kind: kind.into(),
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let o = &self.objective;
        Ok(pb::StartTuningRequest {
            controller_id: controller_id.to_owned(),
            trajectory: Some(trajectory),
            duration_s: self.duration_s,
            simulation: Some(self.simulation.to_proto()),
            params,
            scenario_targets: self.scenarios.targets.clone(),
            scenarios: points(&self.scenarios.points),
            objective: Some(pb::TuneObjective {
                aate_weight: o.aate_weight,
                chattering_weight: o.chattering_weight,
                saturation_weight: o.saturation_weight,
                halt_penalty: o.halt_penalty,
            }),
            budget: self.budget,
            polish_share: self.polish_share,
            population: self.population,
            seed: self.seed,
            preset_name: self.preset.clone(),
            workers,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_tuning_spec_reads_into_a_request() {
        let path =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../deploy/sweeps/tune-nftsmc-sat.toml");
        let file = read(&path).unwrap();
        let r = file
            .to_proto("ctl-1", pb::Trajectory::default(), 0)
            .unwrap();
        assert_eq!(
            (r.budget, r.preset_name.as_str(), r.params.len()),
            (2000, "nftsmc-sat", 5)
        );
        assert_eq!(r.params[4].kind(), pb::TuneKind::Odd);
        assert!(r.params[0].log);
        assert_eq!(r.scenario_targets, ["mass_scale"]);
        assert_eq!(r.scenarios.len(), 2);
        assert_eq!(r.objective.unwrap().chattering_weight, 0.01);
    }
}
