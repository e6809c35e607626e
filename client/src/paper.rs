//! `ckcmctl paper`: the paper's comparison through the daemon — the five laws with
//! Table 2's gains, (52) for 20 s ACCELERATED over real gRPC — printed as Tables 3-5 next
//! to the paper's values, or as the same JSON document as the offline example.

use ckcm_control::LawKind;
use ckcm_control::paper::{MeasuredTables, render_tables};
use ckcm_proto::v1 as pb;
use pb::controller_service_client::ControllerServiceClient;
use pb::run_service_client::RunServiceClient;
use serde_json::{Value, json};

/// The five laws in the paper's order, as the API names them and as the tables do.
pub const LAWS: [(pb::Law, LawKind); 5] = [
    (pb::Law::Linear, LawKind::Linear),
    (pb::Law::TdeLinear, LawKind::TdeLinear),
    (pb::Law::SynTdeLinear, LawKind::SynTdeLinear),
    (pb::Law::SynTdeSmc, LawKind::SynTdeSmc),
    (pb::Law::SynTdeNftsmc, LawKind::SynTdeNftsmc),
];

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

/// The paper's name of a law (`Syn-TDE-NFTSMC`), or its proto name when unknown.
pub fn display_name(law: i32) -> String {
    LAWS.iter().find(|(l, _)| *l as i32 == law).map_or_else(
        || crate::output::law_name(law),
        |(_, kind)| kind.paper_label().to_owned(),
    )
}

/// Runs the five laws one after another and returns the ended runs.
pub async fn run(channel: &crate::Ch, o: &Options) -> Result<Vec<pb::Run>, tonic::Status> {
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

/// The JSON document of the offline example: `{"duration_s","period_s","schemes":[…]}`.
pub fn json_report(o: &Options, runs: &[pb::Run]) -> Value {
    let schemes: Vec<Value> = runs
        .iter()
        .zip(LAWS)
        .map(|(r, (_, kind))| {
            let m = r.metrics.clone().unwrap_or_default();
            json!({
                "scheme": kind.name(),
                "aate_mm": m.aate_mm, "aase_mm": m.aase_mm, "aace_mm": m.aace_mm,
                "aaee_n": if m.aaee_n.is_empty() { Value::Null } else { json!(m.aaee_n) },
                "rms_e_mm": m.rms_e_mm, "max_abs_e_mm": m.max_abs_e_mm,
                "max_abs_force_n": m.max_abs_force_n, "chattering_n": m.chattering_n,
            })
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
