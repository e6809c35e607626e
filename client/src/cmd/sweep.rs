//! `ckcmctl sweep …`: start a sweep from a spec file and follow it, list, get, cancel,
//! watch, export its rows (CSV built here from the streamed rows, or the stored JSON
//! Lines file as it is), write the plan `ckcm-sweep` runs for Kubernetes shards, and
//! reduce the shards' files into one (locally, no daemon).

use crate::stdout::{out, outln};
use std::io::{IsTerminal as _, Write as _};
use std::path::Path;

use ckcm_proto::v1 as pb;
use clap::ValueEnum as _;
use pb::controller_service_client::ControllerServiceClient;
use pb::sweep_service_client::SweepServiceClient;
use serde_json::{Value, json};

use super::recordings::save_file;
use super::session::Session;
use crate::cli::{ExportFormat, SweepCommand, SweepSpecArgs};
use crate::failure::Failure;
use crate::output::{self, print_json, table};
use crate::sweep_spec;

/// `ckcmctl sweep …` on a connected daemon.
pub async fn sweep(s: &Session, command: &SweepCommand) -> Result<(), Failure> {
    let mut client = SweepServiceClient::new(s.channel.clone());
    match command {
        SweepCommand::Start {
            spec,
            workers,
            follow,
            record,
        } => {
            let (request, preset) = spec_of(s, spec).await?;
            let started = s
                .call(client.start_sweep(pb::StartSweepRequest {
                    spec: Some(request),
                    workers: *workers,
                    record_points: *record,
                }))
                .await;
            drop_preset(s, preset).await;
            let started = started?;
            if *follow {
                return watch(s, &started.sweep_id, 0).await;
            }
            show(s, &started);
            Ok(())
        }
        SweepCommand::Plan { spec, shards, out } => {
            let (request, preset) = spec_of(s, spec).await?;
            let plan = s
                .call(client.plan_sweep(pb::PlanSweepRequest {
                    spec: Some(request),
                    shards: *shards,
                }))
                .await;
            drop_preset(s, preset).await;
            let plan = plan?;
            write_new(out, plan.plan_json.as_bytes())?;
            if s.json {
                print_json(
                    &json!({"path": out, "points": plan.points, "shards": plan.shards, "digest": plan.digest}),
                );
            } else {
                outln!(
                    "wrote the plan of {} points in {} shards (digest {}) to {}",
                    plan.points,
                    plan.shards,
                    plan.digest,
                    out.display()
                );
            }
            Ok(())
        }
        SweepCommand::List => {
            let list = s.call(client.list_sweeps(pb::ListSweepsRequest {})).await?;
            output::print_list(s.json, "sweeps", &list.sweeps, sweep_json, |sweeps| {
                table(&HEADER, &sweeps.iter().map(row).collect::<Vec<_>>())
            });
            Ok(())
        }
        SweepCommand::Get { sweep } => {
            let got = s
                .call(client.get_sweep(pb::GetSweepRequest {
                    sweep_id: sweep.clone(),
                }))
                .await?;
            show(s, &got);
            Ok(())
        }
        SweepCommand::Cancel { sweep } => {
            let got = s
                .call(client.cancel_sweep(pb::CancelSweepRequest {
                    sweep_id: sweep.clone(),
                }))
                .await?;
            show(s, &got);
            Ok(())
        }
        SweepCommand::Watch { sweep, from } => watch(s, sweep, *from).await,
        SweepCommand::Export { sweep, format, out } => {
            export(s, sweep, *format, out.as_deref()).await
        }
        SweepCommand::Reduce { .. } | SweepCommand::Plot { .. } => {
            unreachable!("`reduce` and `plot` run without a daemon")
        }
    }
}

/// `ckcmctl sweep reduce`: joins the shard files in `dir` of the plan at `plan` into
/// `out` (refused if it exists), checking each shard against the plan.
pub fn reduce(plan: &Path, dir: &Path, out: &Path, json: bool) -> Result<(), Failure> {
    let text = std::fs::read_to_string(plan)
        .map_err(|e| Failure::Usage(format!("--plan {}: {e}", plan.display())))?;
    let parsed: ckcm_sweep::SweepPlan = serde_json::from_str(&text)
        .map_err(|e| Failure::Usage(format!("--plan {}: not a sweep plan: {e}", plan.display())))?;
    let checked = parsed
        .check()
        .map_err(|e| Failure::Usage(format!("--plan {}: {e}", plan.display())))?;
    if out.exists() {
        return Err(Failure::Other(format!(
            "--out {}: exists; choose a new file name",
            out.display()
        )));
    }
    let written = ckcm_sweep::results::reduce(&checked, dir, out)
        .map_err(|e| Failure::Other(e.to_string()))?;
    if json {
        print_json(
            &json!({"path": written, "points": checked.len(), "shards": checked.plan().shards, "digest": checked.digest()}),
        );
    } else {
        outln!(
            "reduced {} shards of {} points into {}",
            checked.plan().shards,
            checked.len(),
            written.display()
        );
    }
    Ok(())
}

/// The spec message of `args`, and the preset made for it (to delete once the daemon has
/// copied it into the sweep's plan).
async fn spec_of(
    s: &Session,
    args: &SweepSpecArgs,
) -> Result<(pb::SweepSpec, Option<String>), Failure> {
    let file = sweep_spec::read(&args.spec).map_err(Failure::Usage)?;
    let trajectory = args.trajectory.to_proto()?;
    let (controller_id, preset) = base_controller(
        s,
        &args.spec,
        file.controller.as_deref(),
        file.law.as_deref(),
        &file.rig,
        file.switching.as_deref(),
    )
    .await?;
    let spec = file
        .to_proto(&controller_id, trajectory)
        .map_err(|e| Failure::Usage(format!("{}: {e}", args.spec.display())))?;
    Ok((spec, preset))
}

/// The base controller of a spec file (`spec`, for messages): `controller`, or a new
/// controller of `law`'s Table 2 preset on `rig` (returned also as the one to delete).
pub(crate) async fn base_controller(
    s: &Session,
    spec: &Path,
    controller: Option<&str>,
    law: Option<&str>,
    rig: &str,
    switching: Option<&str>,
) -> Result<(String, Option<String>), Failure> {
    match (controller, law) {
        (Some(id), None) => Ok((id.to_owned(), None)),
        (None, Some(law)) => {
            let law = crate::cli::values::Law::from_str(law, true).map_err(|_| {
                Failure::Usage(format!(
                    "{}: law: expected one of linear, tde-linear, syn-tde-linear, syn-tde-smc, syn-tde-nftsmc, got `{law}`",
                    spec.display()
                ))
            })?;
            let switching =
                match switching {
                    Some(text) => Some(crate::cli::values::switching(text).map_err(|e| {
                        Failure::Usage(format!("{}: switching: {e}", spec.display()))
                    })?),
                    None => None,
                };
            let created = s
                .call(
                    ControllerServiceClient::new(s.channel.clone()).create_controller(
                        pb::CreateControllerRequest {
                            rig_id: rig.to_owned(),
                            source: Some(pb::create_controller_request::Source::Preset(
                                pb::Law::from(law).into(),
                            )),
                            preset_switching: switching,
                        },
                    ),
                )
                .await?;
            Ok((created.id.clone(), Some(created.id)))
        }
        _ => Err(Failure::Usage(format!(
            "{}: give `controller` (an id) or `law` (a preset), one of them",
            spec.display()
        ))),
    }
}

/// Deletes the controller [`base_controller`] made, once the daemon has copied it.
pub(crate) async fn drop_preset(s: &Session, preset: Option<String>) {
    if let Some(controller_id) = preset {
        let deleted = ControllerServiceClient::new(s.channel.clone())
            .delete_controller(pb::DeleteControllerRequest {
                controller_id: controller_id.clone(),
            })
            .await;
        // The command's own outcome stands; a controller left behind is only said.
        if let Err(e) = deleted {
            eprintln!(
                "note: the preset controller {controller_id} made for the spec was not deleted: {}",
                crate::text::shown(e.message())
            );
        }
    }
}

const HEADER: [&str; 8] = [
    "ID",
    "STATE",
    "DONE",
    "COMPLETED",
    "HALTED",
    "FAULTED",
    "INVALID",
    "AXES",
];

fn state_word(state: i32) -> String {
    output::short_name(state, pb::SweepState::as_str_name, "SWEEP_STATE_")
}

fn row(w: &pb::Sweep) -> Vec<String> {
    vec![
        w.sweep_id.clone(),
        state_word(w.state),
        format!("{}/{}", w.done, w.points),
        w.completed.to_string(),
        w.halted.to_string(),
        w.faulted.to_string(),
        w.invalid.to_string(),
        w.axes.join(" × "),
    ]
}

fn sweep_json(w: &pb::Sweep) -> Value {
    json!({
        "sweep_id": w.sweep_id,
        "state": output::enum_name(w.state, pb::SweepState::as_str_name),
        "points": w.points,
        "done": w.done,
        "completed": w.completed,
        "halted": w.halted,
        "faulted": w.faulted,
        "invalid": w.invalid,
        "ticks": w.ticks,
        "workers": w.workers,
        "axes": w.axes,
        "digest": w.digest,
        "controller_id": w.controller_id,
        "rig_id": w.rig_id,
        "created_unix_s": w.created_unix_s,
        "ended_unix_s": w.ended_unix_s,
        "error": w.error,
        "recorded": w.recorded,
    })
}

fn show(s: &Session, w: &pb::Sweep) {
    if s.json {
        print_json(&sweep_json(w));
    } else {
        out!("{}", table(&HEADER, &[row(w)]));
        if !w.error.is_empty() {
            outln!("{}", crate::text::shown(&w.error));
        }
    }
}

/// Follows a sweep to its end: a progress bar on a terminal, a line per update
/// otherwise (JSON: one object per row), then the sweep.
async fn watch(s: &Session, sweep: &str, from: u64) -> Result<(), Failure> {
    let mut stream = SweepServiceClient::new(s.channel.clone())
        .watch_sweep(pb::WatchSweepRequest {
            sweep_id: sweep.to_owned(),
            from_index: from,
        })
        .await?
        .into_inner();
    let terminal = std::io::stderr().is_terminal() && !s.json;
    let bar = terminal.then(|| indicatif::ProgressBar::new(0));
    let mut last = None;
    while let Some(update) = stream.message().await? {
        let Some(w) = update.sweep else { continue };
        if s.json {
            for r in &update.rows {
                outln!("{}", row_json(r, &w.axes));
            }
        } else if let Some(bar) = &bar {
            bar.set_length(w.points);
            bar.set_position(w.done);
            bar.set_message(format!(
                "{} halted, {} faulted, {} invalid",
                w.halted, w.faulted, w.invalid
            ));
        } else if !update.rows.is_empty() {
            outln!(
                "{}: {}/{} done ({} completed, {} halted, {} faulted, {} invalid)",
                w.sweep_id,
                w.done,
                w.points,
                w.completed,
                w.halted,
                w.faulted,
                w.invalid
            );
        }
        last = Some(w);
    }
    if let Some(bar) = bar {
        bar.finish_and_clear();
    }
    let last =
        last.ok_or_else(|| Failure::Other(format!("sweep `{sweep}`: the daemon sent no update")))?;
    if !s.json {
        show(s, &last);
    }
    Ok(())
}

fn value_json(v: &pb::SweepValue) -> Value {
    match &v.value {
        Some(pb::sweep_value::Value::Number(x)) => json!(x),
        Some(pb::sweep_value::Value::Text(t)) => json!(t),
        None => Value::Null,
    }
}

fn row_json(r: &pb::SweepRow, axes: &[String]) -> Value {
    json!({
        "index": r.index,
        "values": axes.iter().zip(&r.values).map(|(a, v)| (a.clone(), value_json(v))).collect::<serde_json::Map<_, _>>(),
        "outcome": output::enum_name(r.outcome, pb::SweepOutcome::as_str_name),
        "halt": r.halt.as_ref().map(output::halt_json),
        "error": r.error,
        "ticks": r.ticks,
        "saturated_ticks": r.saturated_ticks,
        "metrics": r.metrics.as_ref().map(output::metrics_json),
    })
}

/// The CSV columns of a row after its values: outcome, ticks, then each metric per joint.
const METRICS: [&str; 7] = [
    "aate_mm",
    "aase_mm",
    "aace_mm",
    "aaee_n",
    "rms_e_mm",
    "max_abs_e_mm",
    "chattering_n",
];

fn csv_header(axes: &[String]) -> String {
    let mut cells: Vec<String> = vec!["index".into()];
    cells.extend(axes.iter().cloned());
    cells.extend(
        [
            "outcome",
            "ticks",
            "saturated_1",
            "saturated_2",
            "max_abs_force_n",
        ]
        .map(String::from),
    );
    for m in METRICS {
        cells.push(format!("{m}_1"));
        cells.push(format!("{m}_2"));
    }
    cells.extend(["halt_rule", "error"].map(String::from));
    cells
        .iter()
        .map(|c| csv_cell(c))
        .collect::<Vec<_>>()
        .join(",")
}

fn csv_cell(text: &str) -> String {
    if text.contains([',', '"', '\n']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_owned()
    }
}

fn csv_row(r: &pb::SweepRow) -> String {
    let mut cells: Vec<String> = vec![r.index.to_string()];
    cells.extend(r.values.iter().map(|v| match &v.value {
        Some(pb::sweep_value::Value::Number(x)) => x.to_string(),
        Some(pb::sweep_value::Value::Text(t)) => t.clone(),
        None => String::new(),
    }));
    cells.push(output::short_name(
        r.outcome,
        pb::SweepOutcome::as_str_name,
        "SWEEP_OUTCOME_",
    ));
    cells.push(r.ticks.to_string());
    for j in 0..2 {
        cells.push(
            r.saturated_ticks
                .get(j)
                .map(u64::to_string)
                .unwrap_or_default(),
        );
    }
    let m = r.metrics.clone().unwrap_or_default();
    cells.push(if r.metrics.is_some() {
        m.max_abs_force_n.to_string()
    } else {
        String::new()
    });
    for v in [
        &m.aate_mm,
        &m.aase_mm,
        &m.aace_mm,
        &m.aaee_n,
        &m.rms_e_mm,
        &m.max_abs_e_mm,
        &m.chattering_n,
    ] {
        for j in 0..2 {
            cells.push(v.get(j).map(f64::to_string).unwrap_or_default());
        }
    }
    cells.push(
        r.halt
            .as_ref()
            .map(|h| output::short_name(h.rule, pb::HaltRule::as_str_name, "HALT_RULE_"))
            .unwrap_or_default(),
    );
    cells.push(r.error.clone());
    cells
        .iter()
        .map(|c| csv_cell(c))
        .collect::<Vec<_>>()
        .join(",")
}

/// `sweep export`: CSV from the rows (a header naming the axes, then a line per point,
/// floats as Rust prints them: the shortest text that reads back exactly), or the
/// stored JSON Lines file as it is.
async fn export(
    s: &Session,
    sweep: &str,
    format: ExportFormat,
    out: Option<&Path>,
) -> Result<(), Failure> {
    let mut client = SweepServiceClient::new(s.channel.clone());
    if format == ExportFormat::Jsonl {
        let stream = client
            .download_sweep_results(pb::DownloadSweepResultsRequest {
                sweep_id: sweep.to_owned(),
            })
            .await?
            .into_inner();
        let Some(out) = out else {
            return Err(Failure::Usage(
                "--out: required with --format jsonl (the file is written whole, then renamed)"
                    .into(),
            ));
        };
        let written = save_file(stream, out).await?;
        outln!("wrote {written} bytes to {}", out.display());
        return Ok(());
    }
    let w = s
        .call(client.get_sweep(pb::GetSweepRequest {
            sweep_id: sweep.to_owned(),
        }))
        .await?;
    let mut rows = client
        .read_sweep_results(pb::ReadSweepResultsRequest {
            sweep_id: sweep.to_owned(),
        })
        .await?
        .into_inner();
    let mut sink: Box<dyn std::io::Write> = match out {
        Some(path) => Box::new(std::io::BufWriter::new(
            std::fs::File::create(path)
                .map_err(|e| Failure::Other(format!("--out {}: {e}", path.display())))?,
        )),
        None => Box::new(crate::stdout::Stdout),
    };
    let io = |e: std::io::Error| Failure::Other(e.to_string());
    writeln!(sink, "{}", csv_header(&w.axes)).map_err(io)?;
    let mut n = 0u64;
    while let Some(batch) = rows.message().await? {
        for r in &batch.rows {
            writeln!(sink, "{}", csv_row(r)).map_err(io)?;
            n += 1;
        }
    }
    sink.flush().map_err(io)?;
    if let Some(path) = out {
        eprintln!("wrote {n} rows to {}", path.display());
    }
    Ok(())
}

fn write_new(path: &Path, bytes: &[u8]) -> Result<(), Failure> {
    let io = |e: std::io::Error| Failure::Other(format!("--out {}: {e}", path.display()));
    let mut file = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(path)
        .map_err(io)?;
    file.write_all(bytes).map_err(io)?;
    file.sync_all().map_err(io)
}
