//! ControllerService: controllers on rigs, and live gain updates.

use crate::daemon::{ControllerId, RigId};
use ckcm_proto::v1 as pb;
use tonic::Request;

use super::convert::{
    ControllerSource, CreateController, IntoStatus, UpdateController, id, optional_id,
};
use super::{Api, Reply, caller_name, reply};

#[tonic::async_trait]
impl pb::controller_service_server::ControllerService for Api {
    async fn create_controller(
        &self,
        request: Request<pb::CreateControllerRequest>,
    ) -> Reply<pb::Controller> {
        let CreateController { rig_id, source } = request.into_inner().try_into().into_status()?;
        let view = match source {
            ControllerSource::Config(config) => self.daemon.create_controller(&rig_id, *config)?,
            ControllerSource::Tuned(name) => {
                let config = self.daemon.get_preset(&name)?.controller;
                self.daemon.create_controller(&rig_id, config)?
            }
            ControllerSource::Custom(config, module) => {
                self.daemon
                    .create_custom_controller(&rig_id, *config, module)
                    .await?
            }
        };
        reply(&view)
    }

    async fn get_controller(
        &self,
        request: Request<pb::GetControllerRequest>,
    ) -> Reply<pb::Controller> {
        let pb::GetControllerRequest { controller_id } = request.into_inner();
        let controller_id = id::<ControllerId>("controller_id", controller_id).into_status()?;
        let view = self.daemon.get_controller(&controller_id)?;
        reply(&view)
    }

    async fn list_controllers(
        &self,
        request: Request<pb::ListControllersRequest>,
    ) -> Reply<pb::ListControllersResponse> {
        let pb::ListControllersRequest { rig_id } = request.into_inner();
        let rig_id = optional_id::<RigId>("rig_id", rig_id).into_status()?;
        let controllers = self
            .daemon
            .list_controllers(rig_id.as_deref())
            .iter()
            .map(pb::Controller::from)
            .collect();
        reply(pb::ListControllersResponse { controllers })
    }

    async fn update_controller(
        &self,
        request: Request<pb::UpdateControllerRequest>,
    ) -> Reply<pb::UpdateControllerResponse> {
        let (_, extensions, request) = request.into_parts();
        let UpdateController {
            controller_id,
            config,
            module,
            lease_id,
        } = request.try_into().into_status()?;
        // The recording's update event names the token; without auth, `anonymous`.
        let caller = caller_name(&extensions, "");
        let (view, effective) = self
            .daemon
            .update_controller(&controller_id, config, module, lease_id.as_deref(), &caller)
            .await?;
        reply(pb::UpdateControllerResponse {
            controller: Some((&view).into()),
            applied_to_run: effective.is_some(),
            effective_tick: effective.unwrap_or(0),
        })
    }

    async fn delete_controller(
        &self,
        request: Request<pb::DeleteControllerRequest>,
    ) -> Reply<pb::DeleteControllerResponse> {
        let pb::DeleteControllerRequest { controller_id } = request.into_inner();
        let controller_id = id::<ControllerId>("controller_id", controller_id).into_status()?;
        self.daemon.delete_controller(&controller_id)?;
        reply(pb::DeleteControllerResponse {})
    }
}
