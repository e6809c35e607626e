//! `ckcmctl tune …` (start a tuning from a spec file and follow it, list, get, cancel)
//! and `ckcmctl presets …` (the presets tunings stored: list, get with the objective's
//! history, delete).

use crate::stdout::{out, outln};
use std::time::Duration;

use ckcm_proto::v1 as pb;
use pb::tuning_service_client::TuningServiceClient;
use serde_json::{Value, json};

use super::session::Session;
use super::sweep::{base_controller, drop_preset};
use crate::cli::{PresetsCommand, TuneCommand};
use crate::failure::Failure;
use crate::output::{self, print_json, table};
use crate::tune_spec;

fn score_json(s: &Option<pb::TuneScore>) -> Value {
    s.as_ref().map_or(Value::Null, |s| {
        json!({"value": s.value, "aate_mm": s.aate_mm, "chattering_n": s.chattering_n, "saturated_fraction": s.saturated_fraction, "halted": s.halted})
    })
}

fn steps_json(steps: &[pb::TuneStep]) -> Value {
    Value::Array(
        steps
            .iter()
            .map(|t| json!({"phase": t.phase, "runs": t.runs, "best": t.best, "step_best": t.step_best, "sigma": if t.sigma.is_finite() { json!(t.sigma) } else { Value::Null }}))
            .collect(),
    )
}

fn tuning_json(t: &pb::Tuning) -> Value {
    json!({
        "tuning_id": t.tuning_id,
        "state": output::enum_name(t.state, pb::TuningState::as_str_name),
        "preset_name": t.preset_name,
        "controller_id": t.controller_id,
        "rig_id": t.rig_id,
        "budget": t.budget,
        "runs": t.runs,
        "refused": t.refused,
        "targets": t.targets,
        "values": t.values,
        "start": score_json(&t.start),
        "best": score_json(&t.best),
        "history": steps_json(&t.history),
        "error": t.error,
    })
}

fn preset_json(p: &pb::Preset) -> Value {
    json!({
        "name": p.name,
        "law": output::law_name(p.law),
        "tuning_id": p.tuning_id,
        "rig_id": p.rig_id,
        "targets": p.targets,
        "values": p.values,
        "start": score_json(&p.start),
        "best": score_json(&p.best),
        "history": steps_json(&p.history),
        "controller": output::controller_json(&pb::Controller {
            law: p.law,
            spec: p.spec.clone(),
            rig_id: p.rig_id.clone(),
            ..Default::default()
        }),
    })
}

fn value_text(s: &Option<pb::TuneScore>) -> String {
    s.as_ref()
        .map_or(String::new(), |s| format!("{:.6}", s.value))
}

fn tuning_row(t: &pb::Tuning) -> Vec<String> {
    vec![
        t.tuning_id.clone(),
        output::short_name(t.state, pb::TuningState::as_str_name, "TUNING_STATE_"),
        t.preset_name.clone(),
        format!("{}/{}", t.runs, t.budget),
        value_text(&t.start),
        value_text(&t.best),
    ]
}

const TUNING_HEADER: [&str; 6] = ["ID", "STATE", "PRESET", "RUNS", "START", "BEST"];

fn show(s: &Session, t: &pb::Tuning) {
    if s.json {
        print_json(&tuning_json(t));
        return;
    }
    out!("{}", table(&TUNING_HEADER, &[tuning_row(t)]));
    for (target, v) in t.targets.iter().zip(&t.values) {
        outln!("  {} = {v}", crate::text::shown(target));
    }
    if !t.error.is_empty() {
        outln!("{}", crate::text::shown(&t.error));
    }
}

/// `ckcmctl tune …`.
pub async fn tune(s: &Session, command: &TuneCommand) -> Result<(), Failure> {
    let mut client = TuningServiceClient::new(s.channel.clone());
    match command {
        TuneCommand::Start {
            spec,
            workers,
            follow,
        } => {
            let file = tune_spec::read(&spec.spec).map_err(Failure::Usage)?;
            let trajectory = spec.trajectory.to_proto()?;
            let (controller_id, made) = base_controller(
                s,
                &spec.spec,
                file.controller.as_deref(),
                file.law.as_deref(),
                &file.rig,
                file.switching.as_deref(),
            )
            .await?;
            let request = file
                .to_proto(&controller_id, trajectory, *workers)
                .map_err(|e| Failure::Usage(format!("{}: {e}", spec.spec.display())));
            let started = match request {
                Ok(r) => s.call(client.start_tuning(r)).await,
                Err(e) => Err(e),
            };
            drop_preset(s, made).await;
            let started = started?;
            if !*follow {
                show(s, &started);
                return Ok(());
            }
            follow_to_end(s, &started.tuning_id).await
        }
        TuneCommand::List => {
            let list = s
                .call(client.list_tunings(pb::ListTuningsRequest {}))
                .await?;
            output::print_list(s.json, "tunings", &list.tunings, tuning_json, |t| {
                table(
                    &TUNING_HEADER,
                    &t.iter().map(tuning_row).collect::<Vec<_>>(),
                )
            });
            Ok(())
        }
        TuneCommand::Get { tuning } => {
            let t = s
                .call(client.get_tuning(pb::GetTuningRequest {
                    tuning_id: tuning.clone(),
                }))
                .await?;
            show(s, &t);
            Ok(())
        }
        TuneCommand::Cancel { tuning } => {
            let t = s
                .call(client.cancel_tuning(pb::CancelTuningRequest {
                    tuning_id: tuning.clone(),
                }))
                .await?;
            show(s, &t);
            Ok(())
        }
    }
}

/// Asks for the tuning every 200 ms until it ends, printing each new best (stderr).
async fn follow_to_end(s: &Session, id: &str) -> Result<(), Failure> {
    let mut client = TuningServiceClient::new(s.channel.clone());
    let mut shown = f64::INFINITY;
    loop {
        let t = s
            .call(client.get_tuning(pb::GetTuningRequest {
                tuning_id: id.to_owned(),
            }))
            .await?;
        if let Some(last) = t.history.last()
            && last.best < shown
        {
            shown = last.best;
            eprintln!(
                "{id}: {} of {} runs, best {:.6} ({})",
                last.runs, t.budget, last.best, last.phase
            );
        }
        if t.state() != pb::TuningState::Running {
            show(s, &t);
            return if t.state() == pb::TuningState::Completed {
                Ok(())
            } else {
                Err(Failure::Other(format!(
                    "tuning {id} ended {}: {}",
                    output::short_name(t.state, pb::TuningState::as_str_name, "TUNING_STATE_"),
                    crate::text::shown(&t.error)
                )))
            };
        }
        tokio::time::sleep(Duration::from_millis(200)).await;
    }
}

/// `ckcmctl presets …`.
pub async fn presets(s: &Session, command: &PresetsCommand) -> Result<(), Failure> {
    let mut client = TuningServiceClient::new(s.channel.clone());
    match command {
        PresetsCommand::List => {
            let list = s
                .call(client.list_presets(pb::ListPresetsRequest {}))
                .await?;
            output::print_list(s.json, "presets", &list.presets, preset_json, |p| {
                let rows: Vec<Vec<String>> = p
                    .iter()
                    .map(|p| {
                        vec![
                            p.name.clone(),
                            output::law_label(p.law),
                            p.tuning_id.clone(),
                            value_text(&p.start),
                            value_text(&p.best),
                        ]
                    })
                    .collect();
                table(&["NAME", "LAW", "TUNING", "START", "BEST"], &rows)
            });
            Ok(())
        }
        PresetsCommand::Get { name } => {
            let p = s
                .call(client.get_preset(pb::GetPresetRequest { name: name.clone() }))
                .await?;
            if s.json {
                print_json(&preset_json(&p));
            } else {
                outln!(
                    "{} ({}, tuned by {} on the twin of {})",
                    p.name,
                    output::law_label(p.law),
                    p.tuning_id,
                    p.rig_id
                );
                if let Some(spec) = &p.spec {
                    out!("{}", output::spec_lines(spec));
                }
                outln!(
                    "objective: start {} → best {}",
                    value_text(&p.start),
                    value_text(&p.best)
                );
                let rows: Vec<Vec<String>> = p
                    .history
                    .iter()
                    .map(|t| {
                        vec![
                            t.phase.clone(),
                            t.runs.to_string(),
                            format!("{:.6}", t.best),
                            format!("{:.6}", t.step_best),
                        ]
                    })
                    .collect();
                out!("{}", table(&["PHASE", "RUNS", "BEST", "STEP BEST"], &rows));
            }
            Ok(())
        }
        PresetsCommand::Delete { name } => {
            s.call(client.delete_preset(pb::DeletePresetRequest { name: name.clone() }))
                .await?;
            if s.json {
                print_json(&json!({"deleted": name}));
            } else {
                outln!("deleted preset {name}");
            }
            Ok(())
        }
    }
}
