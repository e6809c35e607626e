//! `ckcmctl rigs list|describe`.

use crate::stdout::out;
use ckcm_proto::v1 as pb;
use pb::rig_service_client::RigServiceClient;

use super::session::Session;
use crate::cli::RigsCommand;
use crate::failure::Failure;
use crate::output::{self, print_json, print_list};

/// The table of rigs.
fn rig_rows(rigs: &[pb::Rig]) -> String {
    let rows: Vec<Vec<String>> = rigs
        .iter()
        .map(|r| {
            let link = r.link.as_ref().map_or_else(String::new, |l| {
                let state = output::short_name(l.state, pb::LinkState::as_str_name, "LINK_STATE_");
                format!("{state} {}", l.address)
            });
            vec![
                r.id.clone(),
                output::short_name(r.kind, pb::RigKind::as_str_name, "RIG_KIND_"),
                r.dof.to_string(),
                output::short_name(r.state, pb::RigState::as_str_name, "RIG_STATE_"),
                r.active_run_id.clone(),
                link,
            ]
        })
        .collect();
    output::table(
        &["RIG", "KIND", "DOF", "STATE", "ACTIVE RUN", "LINK"],
        &rows,
    )
}

/// `ckcmctl rigs …`.
pub async fn rigs(s: &Session, command: &RigsCommand) -> Result<(), Failure> {
    let mut client = RigServiceClient::new(s.channel.clone());
    match command {
        RigsCommand::List => {
            let rigs = s.call(client.list_rigs(pb::ListRigsRequest {})).await?.rigs;
            print_list(s.json, "rigs", &rigs, output::rig_json, rig_rows);
        }
        RigsCommand::Describe { rig } => {
            let request = pb::GetRigRequest {
                rig_id: rig.clone(),
            };
            let rig = s.call(client.get_rig(request)).await?;
            if s.json {
                print_json(&output::rig_json(&rig));
            } else {
                out!("{}", output::rig_lines(&rig));
            }
        }
    }
    Ok(())
}
