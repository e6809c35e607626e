//! RigService: the rigs and their state.

use ckcm_proto::v1 as pb;
use tonic::{Request, Response, Status};

use super::Api;

#[tonic::async_trait]
impl pb::rig_service_server::RigService for Api {
    async fn list_rigs(
        &self,
        request: Request<pb::ListRigsRequest>,
    ) -> Result<Response<pb::ListRigsResponse>, Status> {
        let pb::ListRigsRequest {} = request.into_inner();
        let rigs = self.daemon.list_rigs().iter().map(pb::Rig::from).collect();
        Ok(Response::new(pb::ListRigsResponse { rigs }))
    }

    async fn get_rig(
        &self,
        request: Request<pb::GetRigRequest>,
    ) -> Result<Response<pb::Rig>, Status> {
        let pb::GetRigRequest { rig_id } = request.into_inner();
        let view = self.daemon.get_rig(&rig_id)?;
        Ok(Response::new((&view).into()))
    }
}
