//! RigService: the rigs and their state.

use crate::daemon::RigId;
use ckcm_proto::v1 as pb;
use tonic::Request;

use super::convert::{IntoStatus, id};
use super::{Api, Reply, reply};

#[tonic::async_trait]
impl pb::rig_service_server::RigService for Api {
    async fn list_rigs(
        &self,
        request: Request<pb::ListRigsRequest>,
    ) -> Reply<pb::ListRigsResponse> {
        let pb::ListRigsRequest {} = request.into_inner();
        let rigs = self.daemon.list_rigs().iter().map(pb::Rig::from).collect();
        reply(pb::ListRigsResponse { rigs })
    }

    async fn get_rig(&self, request: Request<pb::GetRigRequest>) -> Reply<pb::Rig> {
        let pb::GetRigRequest { rig_id } = request.into_inner();
        let rig_id = id::<RigId>("rig_id", rig_id).into_status()?;
        let view = self.daemon.get_rig(&rig_id)?;
        reply(&view)
    }
}
