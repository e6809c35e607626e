//! SafetyService: the e-stop, resets, and rig leases. Who pressed, reset or holds is
//! the authenticated caller when there is one (see [`super::caller_name`]).

use crate::daemon::{LeaseId, RigId};
use ckcm_proto::v1 as pb;
use tonic::Request;

use super::convert::{IntoStatus, id, optional_id};
use super::{Api, Reply, caller_name, or_default, reply};

#[tonic::async_trait]
impl pb::safety_service_server::SafetyService for Api {
    async fn e_stop(&self, request: Request<pb::EStopRequest>) -> Reply<pb::EStopResponse> {
        // The halt record keeps when the request arrived, before anything else is done.
        let arrived_unix_s = crate::wall_clock::unix_now();
        let (_, extensions, pb::EStopRequest { rig_id, by }) = request.into_parts();
        let rig_id = optional_id::<RigId>("rig_id", rig_id).into_status()?;
        let by = caller_name(&extensions, &by);
        let rigs = self
            .daemon
            .estop(rig_id.as_deref(), &by, arrived_unix_s)
            .await?
            .iter()
            .map(pb::Rig::from)
            .collect();
        reply(pb::EStopResponse { rigs })
    }

    async fn reset_rig(&self, request: Request<pb::ResetRigRequest>) -> Reply<pb::Rig> {
        let (_, extensions, pb::ResetRigRequest { rig_id, by }) = request.into_parts();
        let rig_id = id::<RigId>("rig_id", rig_id).into_status()?;
        let by = caller_name(&extensions, &by);
        let view = self.daemon.reset_rig(&rig_id, &by)?;
        reply(&view)
    }

    async fn acquire_lease(&self, request: Request<pb::AcquireLeaseRequest>) -> Reply<pb::Lease> {
        let (_, extensions, message) = request.into_parts();
        let pb::AcquireLeaseRequest {
            rig_id,
            holder,
            timeout_s,
            take_over,
        } = message;
        let rig_id = id::<RigId>("rig_id", rig_id).into_status()?;
        let holder = caller_name(&extensions, &holder);
        let view = self
            .daemon
            .acquire_lease(&rig_id, &holder, or_default(timeout_s), take_over)?;
        reply(&view)
    }

    async fn retain_lease(&self, request: Request<pb::RetainLeaseRequest>) -> Reply<pb::Lease> {
        let pb::RetainLeaseRequest { lease_id } = request.into_inner();
        let lease_id = id::<LeaseId>("lease_id", lease_id).into_status()?;
        let view = self.daemon.retain_lease(&lease_id)?;
        reply(&view)
    }

    async fn release_lease(
        &self,
        request: Request<pb::ReleaseLeaseRequest>,
    ) -> Reply<pb::ReleaseLeaseResponse> {
        let pb::ReleaseLeaseRequest { lease_id } = request.into_inner();
        let lease_id = id::<LeaseId>("lease_id", lease_id).into_status()?;
        self.daemon.release_lease(&lease_id)?;
        reply(pb::ReleaseLeaseResponse {})
    }
}
