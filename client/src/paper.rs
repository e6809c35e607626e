//! `ckcmctl paper`: the paper's comparison through the daemon — the five laws with
//! Table 2's gains, (52) for 20 s ACCELERATED over real gRPC — printed as Tables 3-5 next
//! to the paper's values, or as the same JSON document as the offline example.

use ckcm_proto::v1 as pb;
use pb::controller_service_client::ControllerServiceClient;
use pb::run_service_client::RunServiceClient;
use serde_json::{Value, json};

/// The five laws in the paper's order, with their machine names.
pub const LAWS: [(pb::Law, &str, &str); 5] = [
    (pb::Law::Linear, "linear", "LINEAR"),
    (pb::Law::TdeLinear, "tde-linear", "TDE-LINEAR"),
    (pb::Law::SynTdeLinear, "syn-tde-linear", "Syn-TDE-LINEAR"),
    (pb::Law::SynTdeSmc, "syn-tde-smc", "Syn-TDE-SMC"),
    (pb::Law::SynTdeNftsmc, "syn-tde-nftsmc", "Syn-TDE-NFTSMC"),
];

/// The paper's printed AATE (Table 3), mm, per law and joint.
const PRINTED_AATE: [[f64; 2]; 5] = [
    [0.32, 0.26],
    [0.0197, 0.0192],
    [0.0197, 0.0192],
    [7.17e-3, 6.95e-3],
    [4.07e-3, 5.06e-3],
];
/// Table 4 (synchronized laws): AASE and AACE, mm.
const PRINTED_AASE: [Option<[f64; 2]>; 5] = [
    None,
    None,
    Some([0.0206, 0.0206]),
    Some([3.82e-3, 3.82e-3]),
    Some([2.16e-3, 2.16e-3]),
];
const PRINTED_AACE: [Option<[f64; 2]>; 5] = [
    None,
    None,
    Some([0.028, 0.016]),
    Some([1.03e-2, 5.33e-3]),
    Some([9.07e-3, 4.99e-3]),
];
/// Table 5: AAEE of Syn-TDE-NFTSMC, N.
const PRINTED_AAEE: [f64; 2] = [0.0177, 0.0172];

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
    LAWS.iter().find(|(l, _, _)| *l as i32 == law).map_or_else(
        || crate::output::law_name(law),
        |(_, _, label)| (*label).to_owned(),
    )
}

/// Runs the five laws one after another and returns the ended runs.
pub async fn run(channel: &crate::Ch, o: &Options) -> Result<Vec<pb::Run>, tonic::Status> {
    let mut controllers = ControllerServiceClient::new(channel.clone());
    let mut runs = RunServiceClient::new(channel.clone());
    let mut ended = Vec::new();
    for (law, _, _) in LAWS {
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
        .map(|(r, (_, name, _))| {
            let m = r.metrics.clone().unwrap_or_default();
            json!({
                "scheme": name,
                "aate_mm": m.aate_mm, "aase_mm": m.aase_mm, "aace_mm": m.aace_mm,
                "aaee_n": if m.aaee_n.is_empty() { Value::Null } else { json!(m.aaee_n) },
                "rms_e_mm": m.rms_e_mm, "max_abs_e_mm": m.max_abs_e_mm,
                "max_abs_force_n": m.max_abs_force_n, "chattering_n": m.chattering_n,
            })
        })
        .collect();
    json!({"duration_s": o.duration_s, "period_s": o.period_s, "schemes": schemes})
}

fn pair(ours: Option<&[f64]>, paper: Option<[f64; 2]>, j: usize) -> String {
    let fmt = |v: Option<f64>| v.map_or_else(|| "—".to_owned(), |v| format!("{v:.3e}"));
    format!(
        "{:>10} | {:<10}",
        fmt(ours.and_then(|v| v.get(j).copied())),
        fmt(paper.map(|p| p[j]))
    )
}

/// Tables 3-5, ours next to the paper's.
pub fn tables(o: &Options, runs: &[pb::Run]) -> String {
    let metrics: Vec<pb::Metrics> = runs
        .iter()
        .map(|r| r.metrics.clone().unwrap_or_default())
        .collect();
    let mut out = format!(
        "Table 3. AATE, mm ({} s, L = {} s)  (each cell: ours | paper)\n{:<12}",
        o.duration_s, o.period_s, ""
    );
    for (_, _, label) in LAWS {
        out.push_str(&format!("{label:^25}"));
    }
    for j in 0..2 {
        out.push_str(&format!("\ne{} (mm)     ", j + 1));
        for (i, m) in metrics.iter().enumerate() {
            out.push_str(&format!(
                "{:^25}",
                pair(Some(&m.aate_mm), Some(PRINTED_AATE[i]), j)
            ));
        }
    }
    out.push_str(&format!(
        "\n\nTable 4. AASE and AACE, mm  (each cell: ours | paper)\n{:<12}",
        ""
    ));
    for (_, _, label) in &LAWS[2..] {
        out.push_str(&format!("{label:^25}"));
    }
    for (name, pick, printed) in [("es", 0, PRINTED_AASE), ("ec", 1, PRINTED_AACE)] {
        for j in 0..2 {
            out.push_str(&format!("\n{name}{} (mm)    ", j + 1));
            for (i, m) in metrics.iter().enumerate().skip(2) {
                let ours = if pick == 0 { &m.aase_mm } else { &m.aace_mm };
                out.push_str(&format!("{:^25}", pair(Some(ours), printed[i], j)));
            }
        }
    }
    out.push_str(&format!(
        "\n\nTable 5. AAEE, N  (each cell: ours | paper)\n{:<12}",
        ""
    ));
    for (_, _, label) in &LAWS[1..] {
        out.push_str(&format!("{label:^25}"));
    }
    for j in 0..2 {
        out.push_str(&format!("\neest{} (N)   ", j + 1));
        for (i, m) in metrics.iter().enumerate().skip(1) {
            let printed = (i == 4).then_some(PRINTED_AAEE);
            out.push_str(&format!("{:^25}", pair(Some(&m.aaee_n), printed, j)));
        }
    }
    out.push('\n');
    out
}
