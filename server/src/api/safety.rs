//! SafetyService: the e-stop, resets, and rig leases. Who pressed, reset or holds is
//! the authenticated caller when there is one (see [`super::caller_name`]).

use ckcm_proto::v1 as pb;
use tonic::{Request, Response, Status};

use super::{Api, caller_name, given, or_default};

#[tonic::async_trait]
impl pb::safety_service_server::SafetyService for Api {
    async fn e_stop(
        &self,
        request: Request<pb::EStopRequest>,
    ) -> Result<Response<pb::EStopResponse>, Status> {
        let by = caller_name(&request, &request.get_ref().by);
        let pb::EStopRequest { rig_id, by: _ } = request.into_inner();
        let rigs = self
            .daemon
            .estop(given(rig_id).as_deref(), &by)
            .await?
            .iter()
            .map(pb::Rig::from)
            .collect();
        Ok(Response::new(pb::EStopResponse { rigs }))
    }

    async fn reset_rig(
        &self,
        request: Request<pb::ResetRigRequest>,
    ) -> Result<Response<pb::Rig>, Status> {
        let by = caller_name(&request, &request.get_ref().by);
        let pb::ResetRigRequest { rig_id, by: _ } = request.into_inner();
        let view = self.daemon.reset_rig(&rig_id, &by)?;
        Ok(Response::new((&view).into()))
    }

    async fn acquire_lease(
        &self,
        request: Request<pb::AcquireLeaseRequest>,
    ) -> Result<Response<pb::Lease>, Status> {
        let holder = caller_name(&request, &request.get_ref().holder);
        let pb::AcquireLeaseRequest {
            rig_id,
            holder: _,
            timeout_s,
            take_over,
        } = request.into_inner();
        let view = self
            .daemon
            .acquire_lease(&rig_id, &holder, or_default(timeout_s), take_over)?;
        Ok(Response::new((&view).into()))
    }

    async fn retain_lease(
        &self,
        request: Request<pb::RetainLeaseRequest>,
    ) -> Result<Response<pb::Lease>, Status> {
        let pb::RetainLeaseRequest { lease_id } = request.into_inner();
        let view = self.daemon.retain_lease(&lease_id)?;
        Ok(Response::new((&view).into()))
    }

    async fn release_lease(
        &self,
        request: Request<pb::ReleaseLeaseRequest>,
    ) -> Result<Response<pb::ReleaseLeaseResponse>, Status> {
        let pb::ReleaseLeaseRequest { lease_id } = request.into_inner();
        self.daemon.release_lease(&lease_id)?;
        Ok(Response::new(pb::ReleaseLeaseResponse {}))
    }
}
