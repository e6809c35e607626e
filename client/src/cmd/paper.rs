//! `ckcmctl paper`: the paper's comparison through the daemon — the five laws with
//! Table 2's gains, (52) for 20 s ACCELERATED over real gRPC — printed as Tables 3-5 next
//! to the paper's values, or as the same JSON document as the offline example; on the
//! named daemon, or on a private one when none is named and the default address does
//! not answer.

use crate::stdout::{out, outln};
use ckcm_control::LawKind;
use ckcm_control::paper::{MeasuredTables, render_tables};
use ckcm_proto::v1 as pb;
use pb::controller_service_client::ControllerServiceClient;
use pb::run_service_client::RunServiceClient;
use serde_json::{Value, json};

use super::plot;
use crate::cli::{ConnectionArgs, PaperArgs};
use crate::connect::{Ch, ConnectError, connect_to};
use crate::failure::Failure;
use crate::local_daemon::LocalDaemon;
use crate::output::{self, LAWS};

/// The modelling choices of the comparison.
#[derive(Clone, Debug)]
pub struct Options {
    /// Rig to run on.
    pub rig: String,
    /// Run length, s.
    pub duration_s: f64,
    /// Control period, s.
    pub period_s: f64,
    /// The desired path.
    pub trajectory: pb::Trajectory,
    /// Synchronization matrix.
    pub sync: pb::SyncMatrix,
    /// Velocity source.
    pub velocity: pb::VelocitySource,
    /// Switching of the sliding-mode laws.
    pub switching: pb::Switching,
    /// Simulation options of every run (substeps, disturbances, sensor, mass scale).
    pub simulation: pb::SimulationOptions,
}

impl Options {
    /// The comparison `ckcmctl paper` was asked for (a usage error names the flag that
    /// does not form a trajectory or simulation).
    pub fn from_args(p: &PaperArgs) -> Result<Self, Failure> {
        Ok(Self {
            rig: p.rig.clone(),
            duration_s: p.length.duration,
            period_s: p.period,
            trajectory: p.trajectory.to_proto()?,
            sync: p.sync.into(),
            velocity: p.velocity.into(),
            switching: p.switching,
            simulation: p.simulation.to_proto()?,
        })
    }
}

/// `ckcmctl paper`: connects to --server, or, when none was named and the default does
/// not answer, to a private ckcmd started for the command (and stopped after it).
pub async fn paper(
    flags: &ConnectionArgs,
    timeout_s: f64,
    server_named: bool,
    p: &PaperArgs,
    json: bool,
) -> Result<(), Failure> {
    let options = Options::from_args(p)?;
    let (ch, local) = connect_or_local(flags, timeout_s, server_named).await?;
    let outcome = compare(&ch, p, &options, json || p.json).await;
    if let Some(local) = local {
        local.stop().await;
    }
    outcome
}

/// A channel to --server, or, when none was named and the default does not answer, to
/// a private ckcmd started for the command (stop it after).
pub async fn connect_or_local(
    flags: &ConnectionArgs,
    timeout_s: f64,
    server_named: bool,
) -> Result<(Ch, Option<LocalDaemon>), Failure> {
    match connect_to(flags, &flags.server, timeout_s).await {
        Ok(ch) => Ok((ch, None)),
        Err(ConnectError::Unreachable(_)) if !server_named => {
            let local = LocalDaemon::start()
                .await
                .map_err(|e| Failure::Other(format!("no daemon at {}; {e}", flags.server)))?;
            eprintln!(
                "no daemon at {}; started a private ckcmd at {} for this command",
                flags.server, local.url
            );
            Ok((connect_to(flags, &local.url, timeout_s).await?, Some(local)))
        }
        Err(e) => Err(e.into()),
    }
}

/// Runs the comparison on `ch` and prints it (and draws it with --out). On a simulated
/// rig without --out the five laws are one sweep on the daemon's pool, all cores at once;
/// the figures need every tick, and a remote rig its link, so otherwise they are five
/// recorded runs.
async fn compare(ch: &Ch, p: &PaperArgs, options: &Options, json: bool) -> Result<(), Failure> {
    // A sweep runs on the rig's simulation twin: for a remote rig the comparison must
    // go over its link, so only a simulated rig's laws run on the pool.
    let simulated = pb::rig_service_client::RigServiceClient::new(ch.clone())
        .get_rig(pb::GetRigRequest {
            rig_id: options.rig.clone(),
        })
        .await?
        .into_inner()
        .kind()
        == pb::RigKind::Simulated;
    let ended = if p.out.is_some() || !simulated {
        run(ch, options).await?
    } else {
        match run_on_pool(ch, options).await {
            // A pool taken by another sweep, or a daemon without sweeps: one law at a time.
            Err(Failure::Server(s))
                if matches!(
                    s.code(),
                    tonic::Code::ResourceExhausted | tonic::Code::Unimplemented
                ) =>
            {
                eprintln!(
                    "the daemon cannot sweep now ({}); running the five laws one after another",
                    crate::text::shown(s.message())
                );
                run(ch, options).await?
            }
            other => other?,
        }
    };
    if json {
        outln!("{}", json_report(options, &ended));
    } else {
        out!("{}", tables(options, &ended));
    }
    if let Some(dir) = &p.out {
        let files = plot::plot_runs(ch, &ended, dir).await?;
        // stdout carries the tables or the JSON document; the file list goes to stderr.
        eprint!("{}", plot::files_text(&files));
    }
    Ok(())
}

/// Runs the five laws one after another and returns the ended runs.
pub async fn run(channel: &Ch, o: &Options) -> Result<Vec<pb::Run>, tonic::Status> {
    let mut controllers = ControllerServiceClient::new(channel.clone());
    let mut runs = RunServiceClient::new(channel.clone());
    let mut ended = Vec::new();
    for (law, _) in LAWS {
        let created = controllers
            .create_controller(pb::CreateControllerRequest {
                rig_id: o.rig.clone(),
                source: Some(pb::create_controller_request::Source::Preset(law.into())),
                preset_switching: Some(o.switching),
            })
            .await?
            .into_inner();
        // The preset carries Table 2's gains; the options go on top of them.
        let mut spec = created.spec.clone().unwrap_or_default();
        spec.period_s = o.period_s;
        spec.sync = o.sync.into();
        spec.velocity = o.velocity.into();
        controllers
            .update_controller(pb::UpdateControllerRequest {
                controller_id: created.id.clone(),
                spec: Some(spec),
                ..Default::default()
            })
            .await?;
        let run = runs
            .start_run(pb::StartRunRequest {
                controller_id: created.id.clone(),
                trajectory: Some(o.trajectory.clone()),
                duration_s: o.duration_s,
                clock: pb::Clock::Accelerated.into(),
                simulation: Some(o.simulation.clone()),
                ..Default::default()
            })
            .await?
            .into_inner();
        ended.push(
            runs.wait_run(pb::WaitRunRequest { run_id: run.id })
                .await?
                .into_inner(),
        );
        controllers
            .delete_controller(pb::DeleteControllerRequest {
                controller_id: created.id,
            })
            .await?;
    }
    Ok(ended)
}

/// The five laws as one sweep over the `law` target, on a base made with the options
/// (a Syn-TDE-NFTSMC preset carries the switching function); each row's metrics are
/// those of the run StartRun would make, bit for bit. Returns the rows as runs that
/// hold only their metrics, in the paper's order.
pub async fn run_on_pool(channel: &Ch, o: &Options) -> Result<Vec<pb::Run>, Failure> {
    use pb::sweep_service_client::SweepServiceClient;
    let mut controllers = ControllerServiceClient::new(channel.clone());
    let created = controllers
        .create_controller(pb::CreateControllerRequest {
            rig_id: o.rig.clone(),
            source: Some(pb::create_controller_request::Source::Preset(
                pb::Law::SynTdeNftsmc.into(),
            )),
            preset_switching: Some(o.switching),
        })
        .await?
        .into_inner();
    let mut spec = created.spec.clone().unwrap_or_default();
    spec.period_s = o.period_s;
    spec.sync = o.sync.into();
    spec.velocity = o.velocity.into();
    let started = async {
        controllers
            .update_controller(pb::UpdateControllerRequest {
                controller_id: created.id.clone(),
                spec: Some(spec),
                ..Default::default()
            })
            .await?;
        let laws = LAWS.iter().map(|(_, kind)| pb::SweepValue {
            value: Some(pb::sweep_value::Value::Text(kind.name().to_owned())),
        });
        SweepServiceClient::new(channel.clone())
            .start_sweep(pb::StartSweepRequest {
                spec: Some(pb::SweepSpec {
                    controller_id: created.id.clone(),
                    trajectory: Some(o.trajectory.clone()),
                    duration_s: o.duration_s,
                    simulation: Some(o.simulation.clone()),
                    axes: vec![pb::SweepAxis {
                        target: "law".into(),
                        values: Some(pb::sweep_axis::Values::List(pb::SweepValueList {
                            values: laws.collect(),
                        })),
                    }],
                    ..Default::default()
                }),
                workers: 0,
                record_points: false,
            })
            .await
            .map(tonic::Response::into_inner)
    }
    .await;
    // The sweep copied the controller into its plan.
    let _ = controllers
        .delete_controller(pb::DeleteControllerRequest {
            controller_id: created.id.clone(),
        })
        .await;
    let sweep = started?;
    let mut stream = SweepServiceClient::new(channel.clone())
        .watch_sweep(pb::WatchSweepRequest {
            sweep_id: sweep.sweep_id.clone(),
            from_index: 0,
        })
        .await?
        .into_inner();
    let mut rows = Vec::new();
    let mut last = None;
    while let Some(update) = stream.message().await? {
        rows.extend(update.rows);
        last = update.sweep;
    }
    if let Some(row) = rows
        .iter()
        .find(|r| r.outcome() != pb::SweepOutcome::Completed)
    {
        let law = LAWS.get(row.index as usize).map_or("?", |(_, k)| k.name());
        return Err(Failure::Other(format!(
            "{law} did not complete in sweep {}: {} {}",
            sweep.sweep_id,
            output::short_name(row.outcome, pb::SweepOutcome::as_str_name, "SWEEP_OUTCOME_"),
            crate::text::shown(&row.error)
        )));
    }
    if rows.len() != LAWS.len() {
        let state = last
            .map(|w| output::short_name(w.state, pb::SweepState::as_str_name, "SWEEP_STATE_"))
            .unwrap_or_default();
        return Err(Failure::Other(format!(
            "sweep {} ended {state} after {} of {} laws",
            sweep.sweep_id,
            rows.len(),
            LAWS.len()
        )));
    }
    Ok(rows
        .into_iter()
        .map(|r| pb::Run {
            metrics: r.metrics,
            ..Default::default()
        })
        .collect())
}

/// The JSON document of the offline example: `{"duration_s","period_s","schemes":[…]}`.
pub fn json_report(o: &Options, runs: &[pb::Run]) -> Value {
    let schemes: Vec<Value> = runs
        .iter()
        .zip(LAWS)
        .map(|(r, (_, kind))| {
            // The run's metrics as `runs get` shows them, less the tick count.
            let metrics = output::metrics_json(&r.metrics.clone().unwrap_or_default());
            let mut scheme = json!({"scheme": kind.name()});
            if let (Value::Object(scheme), Value::Object(metrics)) = (&mut scheme, metrics) {
                scheme.extend(metrics.into_iter().filter(|(key, _)| key != "ticks"));
            }
            scheme
        })
        .collect();
    json!({"duration_s": o.duration_s, "period_s": o.period_s, "schemes": schemes})
}

/// Tables 3-5, ours next to the paper's (the paper's values and the renderer are
/// `ckcm_control::paper`'s, shared with the offline example).
pub fn tables(o: &Options, runs: &[pb::Run]) -> String {
    let metrics: Vec<(LawKind, pb::Metrics)> = runs
        .iter()
        .zip(LAWS)
        .map(|(r, (_, kind))| (kind, r.metrics.clone().unwrap_or_default()))
        .collect();
    let measured: Vec<MeasuredTables<'_>> = metrics
        .iter()
        .map(|(kind, m)| MeasuredTables {
            kind: *kind,
            aate_mm: &m.aate_mm,
            aase_mm: &m.aase_mm,
            aace_mm: &m.aace_mm,
            aaee_n: (!m.aaee_n.is_empty()).then_some(m.aaee_n.as_slice()),
        })
        .collect();
    render_tables(o.duration_s, o.period_s, &measured)
}
