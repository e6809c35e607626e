//! TuningService: starting, reading and cancelling tunings; the presets they store.

use crate::daemon::{PresetId, TuningId};
use std::sync::Arc;

use ckcm_proto::v1 as pb;
use tonic::{Request, Response, Status};

use super::convert::{IntoStatus, id};
use super::{Api, Reply};
use crate::daemon::TuneRequest;

#[tonic::async_trait]
impl pb::tuning_service_server::TuningService for Api {
    async fn start_tuning(&self, request: Request<pb::StartTuningRequest>) -> Reply<pb::Tuning> {
        let request = TuneRequest::try_from(request.into_inner()).into_status()?;
        let daemon = Arc::clone(&self.daemon);
        // Resolving checks the base's whole path: off the async workers.
        let view = tokio::task::spawn_blocking(move || daemon.start_tuning(request))
            .await
            .map_err(|e| Status::internal(format!("start_tuning task failed: {e}")))??;
        Ok(Response::new(view.into()))
    }

    async fn get_tuning(&self, request: Request<pb::GetTuningRequest>) -> Reply<pb::Tuning> {
        let pb::GetTuningRequest { tuning_id } = request.into_inner();
        let tuning_id = id::<TuningId>("tuning_id", tuning_id).into_status()?;
        Ok(Response::new(self.daemon.get_tuning(&tuning_id)?.into()))
    }

    async fn list_tunings(
        &self,
        _: Request<pb::ListTuningsRequest>,
    ) -> Reply<pb::ListTuningsResponse> {
        let tunings = self
            .daemon
            .list_tunings()
            .into_iter()
            .map(pb::Tuning::from)
            .collect();
        Ok(Response::new(pb::ListTuningsResponse { tunings }))
    }

    async fn cancel_tuning(&self, request: Request<pb::CancelTuningRequest>) -> Reply<pb::Tuning> {
        let pb::CancelTuningRequest { tuning_id } = request.into_inner();
        let tuning_id = id::<TuningId>("tuning_id", tuning_id).into_status()?;
        Ok(Response::new(self.daemon.cancel_tuning(&tuning_id)?.into()))
    }

    async fn get_preset(&self, request: Request<pb::GetPresetRequest>) -> Reply<pb::Preset> {
        let pb::GetPresetRequest { name } = request.into_inner();
        let name = id::<PresetId>("name", name).into_status()?;
        Ok(Response::new(pb::Preset::from(
            &self.daemon.get_preset(&name)?,
        )))
    }

    async fn list_presets(
        &self,
        _: Request<pb::ListPresetsRequest>,
    ) -> Reply<pb::ListPresetsResponse> {
        let presets = self
            .daemon
            .list_presets()
            .iter()
            .map(pb::Preset::from)
            .collect();
        Ok(Response::new(pb::ListPresetsResponse { presets }))
    }

    async fn delete_preset(
        &self,
        request: Request<pb::DeletePresetRequest>,
    ) -> Reply<pb::DeletePresetResponse> {
        let pb::DeletePresetRequest { name } = request.into_inner();
        let name = id::<PresetId>("name", name).into_status()?;
        self.daemon.delete_preset(&name)?;
        Ok(Response::new(pb::DeletePresetResponse {}))
    }
}
