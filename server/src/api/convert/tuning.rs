//! TuningService's messages: a StartTuning request into a [`TuneRequest`] (fields named
//! as the client spelled them), and a tuning, a score, a step and a preset out.

use ckcm_proto::v1 as pb;
use ckcm_sweep::tune::Step;
use ckcm_sweep::tune::objective::{Objective, Score};
use ckcm_sweep::tune::space::{Kind, Param, Scale};

use super::sweep::{job_base, target as sweep_target, values as sweep_values};
use super::{AtField, FieldErrors, ToProto};
use crate::daemon::{JobPhase, PresetRecord, TuneRequest, TuningView};

impl TryFrom<pb::StartTuningRequest> for TuneRequest {
    type Error = FieldErrors;

    fn try_from(r: pb::StartTuningRequest) -> Result<Self, FieldErrors> {
        let pb::StartTuningRequest {
            controller_id,
            trajectory,
            duration_s,
            simulation,
            params,
            scenario_targets,
            scenarios,
            objective,
            budget,
            polish_share,
            population,
            seed,
            preset_name,
            workers,
        } = r;
        let params = params
            .into_iter()
            .enumerate()
            .map(|(i, p)| {
                let kind = match pb::TuneKind::try_from(p.kind) {
                    Ok(pb::TuneKind::Real) => Kind::Real,
                    Ok(pb::TuneKind::Integer) => Kind::Integer,
                    Ok(pb::TuneKind::Odd) => Kind::Odd,
                    Err(_) => {
                        return Err(FieldErrors::new(
                            format!("params[{i}].kind"),
                            format!("must be a TuneKind, got {}", p.kind),
                        ));
                    }
                };
                Ok(Param {
                    target: sweep_target(&format!("params[{i}].target"), p.target)?,
                    low: p.low,
                    high: p.high,
                    scale: if p.log { Scale::Log } else { Scale::Linear },
                    kind,
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let scenario_targets = scenario_targets
            .into_iter()
            .enumerate()
            .map(|(i, t)| sweep_target(&format!("scenario_targets[{i}]"), t))
            .collect::<Result<Vec<_>, _>>()?;
        let scenarios = scenarios
            .into_iter()
            .enumerate()
            .map(|(i, s)| sweep_values(s.values).at(&format!("scenarios[{i}].values")))
            .collect::<Result<Vec<_>, _>>()?;
        let defaults = Objective::default();
        let objective = match objective {
            None => defaults,
            Some(o) => Objective {
                aate_weight: if o.aate_weight == 0.0
                    && o.chattering_weight == 0.0
                    && o.saturation_weight == 0.0
                {
                    defaults.aate_weight
                } else {
                    o.aate_weight
                },
                chattering_weight: o.chattering_weight,
                saturation_weight: o.saturation_weight,
                halt_penalty: if o.halt_penalty == 0.0 {
                    defaults.halt_penalty
                } else {
                    o.halt_penalty
                },
            },
        };
        for (name, v) in [
            ("objective.aate_weight", objective.aate_weight),
            ("objective.chattering_weight", objective.chattering_weight),
            ("objective.saturation_weight", objective.saturation_weight),
            ("objective.halt_penalty", objective.halt_penalty),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(FieldErrors::new(
                    name,
                    format!("must be finite and ≥ 0, got {v}"),
                ));
            }
        }
        Ok(TuneRequest {
            base: job_base(controller_id, trajectory, duration_s, simulation)?,
            params,
            scenario_targets,
            scenarios,
            objective,
            budget,
            polish_share: polish_share.unwrap_or(0.2),
            population: population as usize,
            seed,
            preset_name,
            workers: (workers != 0).then_some(workers),
        })
    }
}

impl ToProto for Score {
    type Proto = pb::TuneScore;

    fn to_proto(&self) -> pb::TuneScore {
        pb::TuneScore {
            value: self.value,
            aate_mm: self.aate_mm,
            chattering_n: self.chattering_n,
            saturated_fraction: self.saturated_fraction,
            halted: self.halted,
        }
    }
}

impl ToProto for Step {
    type Proto = pb::TuneStep;

    fn to_proto(&self) -> pb::TuneStep {
        pb::TuneStep {
            phase: self.phase.clone(),
            runs: self.runs,
            best: self.best,
            step_best: self.step_best,
            sigma: self.sigma,
        }
    }
}

impl From<&TuningView> for pb::Tuning {
    fn from(v: &TuningView) -> Self {
        let state = match v.status.phase {
            JobPhase::Running => pb::TuningState::Running,
            JobPhase::Completed => pb::TuningState::Completed,
            JobPhase::Cancelled => pb::TuningState::Cancelled,
            JobPhase::Failed => pb::TuningState::Failed,
            JobPhase::Interrupted => pb::TuningState::Interrupted,
        };
        pb::Tuning {
            tuning_id: v.status.id.clone(),
            state: state.into(),
            preset_name: v.preset_name.clone(),
            controller_id: v.status.controller_id.clone(),
            rig_id: v.status.rig_id.clone(),
            budget: v.budget,
            runs: v.runs,
            refused: v.refused,
            targets: v.targets.clone(),
            start: v.start.map(|s| s.to_proto()),
            best: v.best.map(|s| s.to_proto()),
            values: v.values.clone(),
            history: v.history.iter().map(ToProto::to_proto).collect(),
            error: v.status.error.clone().unwrap_or_default(),
            created_unix_s: v.status.created_unix_s,
            ended_unix_s: v.status.ended_unix_s.unwrap_or(0.0),
        }
    }
}

impl From<TuningView> for pb::Tuning {
    fn from(v: TuningView) -> Self {
        pb::Tuning::from(&v)
    }
}

impl From<&PresetRecord> for pb::Preset {
    fn from(p: &PresetRecord) -> Self {
        pb::Preset {
            name: p.name.clone(),
            law: p.controller.law.kind().to_proto().into(),
            spec: Some(p.controller.to_proto()),
            tuning_id: p.tuning_id.clone(),
            rig_id: p.rig_id.clone(),
            targets: p.targets.clone(),
            values: p.values.clone(),
            start: Some(p.start.to_proto()),
            best: Some(p.best.to_proto()),
            history: p.history.iter().map(ToProto::to_proto).collect(),
            created_unix_s: p.created_unix_s,
        }
    }
}
