//! The one list of the ckcm.v1 services. It feeds the router (each service with the
//! message-size limit), the health reporter (SERVING for each) and reflection (which
//! advertises what is served, in reflection v1 and v1alpha), so a new service is added
//! in one line here.

use std::convert::Infallible;

use ckcm_proto::v1 as pb;
use prost::Message as _;
use tonic::body::Body;
use tonic::codegen::Service;
use tonic::codegen::http::{Request, Response};
use tonic::server::NamedService;
use tonic::service::{Routes, RoutesBuilder};
use tonic_health::ServingStatus;
use tonic_health::server::HealthReporter;

/// The gRPC handlers of every ckcm.v1 service (the one place that names their type).
pub use crate::api::Api;

/// The service whose health turns NOT_SERVING first at shutdown (no run may start).
pub const RUN_SERVICE: &str = <pb::run_service_server::RunServiceServer<Api> as NamedService>::NAME;

/// The services served, by name, and their routes.
struct ServiceList {
    names: Vec<&'static str>,
    routes: RoutesBuilder,
}

impl ServiceList {
    fn add<S>(&mut self, service: S) -> &mut Self
    where
        S: Service<Request<Body>, Response = Response<Body>, Error = Infallible>
            + NamedService
            + Clone
            + Send
            + Sync
            + 'static,
        S::Future: Send + 'static,
    {
        self.names.push(S::NAME);
        self.routes.add_service(service);
        self
    }
}

/// Every service of the daemon: the six ckcm.v1 services over `api`, health and
/// reflection, each refusing requests over `max_message_bytes`; health says SERVING for
/// each service and for the server as a whole ("").
pub async fn routes(
    api: Api,
    max_message_bytes: usize,
) -> Result<(HealthReporter, Routes), tonic_reflection::server::Error> {
    let max = max_message_bytes;
    let mut list = ServiceList {
        names: Vec::new(),
        routes: RoutesBuilder::default(),
    };
    list.add(
        pb::rig_service_server::RigServiceServer::new(api.clone()).max_decoding_message_size(max),
    )
    .add(
        pb::controller_service_server::ControllerServiceServer::new(api.clone())
            .max_decoding_message_size(max),
    )
    .add(pb::run_service_server::RunServiceServer::new(api.clone()).max_decoding_message_size(max))
    .add(
        pb::telemetry_service_server::TelemetryServiceServer::new(api.clone())
            .max_decoding_message_size(max),
    )
    .add(
        pb::recording_service_server::RecordingServiceServer::new(api.clone())
            .max_decoding_message_size(max),
    )
    .add(
        pb::safety_service_server::SafetyServiceServer::new(api.clone())
            .max_decoding_message_size(max),
    )
    .add(
        pb::sweep_service_server::SweepServiceServer::new(api.clone())
            .max_decoding_message_size(max),
    )
    .add(pb::tuning_service_server::TuningServiceServer::new(api).max_decoding_message_size(max));

    let (health, health_service) = tonic_health::server::health_reporter();
    for name in &list.names {
        health
            .set_service_status(name, ServingStatus::Serving)
            .await;
    }
    health.set_service_status("", ServingStatus::Serving).await;
    list.add(health_service.max_decoding_message_size(max));

    // Reflection advertises what is served: the list so far, and itself in both
    // versions (v1, and v1alpha for the stock Python client, Evans and Postman).
    let names = list.names.clone();
    let reflection = || {
        let mut builder = tonic_reflection::server::Builder::configure()
            .register_encoded_file_descriptor_set(ckcm_proto::FILE_DESCRIPTOR_SET)
            .register_encoded_file_descriptor_set(tonic_health::pb::FILE_DESCRIPTOR_SET)
            .with_service_name(tonic_reflection::pb::v1::server_reflection_server::SERVICE_NAME)
            .with_service_name(
                tonic_reflection::pb::v1alpha::server_reflection_server::SERVICE_NAME,
            );
        for name in &names {
            builder = builder.with_service_name(*name);
        }
        builder
    };
    // Each build adds only its own version's descriptors: the other's are registered
    // here, or `buf curl --list-methods` stops at the version it cannot describe.
    let v1alpha = tonic_reflection::pb::v1alpha::FILE_DESCRIPTOR_SET;
    let v1 = tonic_reflection::pb::v1::FILE_DESCRIPTOR_SET;
    list.add(
        reflection()
            .register_encoded_file_descriptor_set(v1alpha)
            .build_v1()?
            .max_decoding_message_size(max),
    );
    list.add(
        reflection()
            .register_encoded_file_descriptor_set(v1)
            .build_v1alpha()?
            .max_decoding_message_size(max),
    );
    Ok((health, list.routes.routes()))
}

/// The path `/package.Service/Method` of every method served: the six ckcm.v1
/// services, health and reflection (v1 and v1alpha), from their descriptor sets.
pub fn method_paths() -> Vec<String> {
    let sets = [
        ckcm_proto::FILE_DESCRIPTOR_SET,
        tonic_health::pb::FILE_DESCRIPTOR_SET,
        tonic_reflection::pb::v1::FILE_DESCRIPTOR_SET,
        tonic_reflection::pb::v1alpha::FILE_DESCRIPTOR_SET,
    ];
    let mut paths = Vec::new();
    for bytes in sets {
        // Compiled into the binary: a set that does not decode is a build defect.
        let set = prost_types::FileDescriptorSet::decode(bytes).expect("a descriptor set");
        for file in &set.file {
            let package = file.package();
            for service in &file.service {
                for method in &service.method {
                    paths.push(format!("/{package}.{}/{}", service.name(), method.name()));
                }
            }
        }
    }
    paths.sort();
    paths.dedup();
    paths
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_served_method_has_its_path() {
        let paths = method_paths();
        for path in [
            "/ckcm.v1.RunService/StartRun",
            "/ckcm.v1.RunService/GetRun",
            "/ckcm.v1.TelemetryService/Subscribe",
            "/grpc.health.v1.Health/Check",
            "/grpc.reflection.v1.ServerReflection/ServerReflectionInfo",
            "/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo",
        ] {
            assert!(paths.iter().any(|p| p == path), "{path} not in {paths:?}");
        }
        assert!(paths.iter().all(|p| p.matches('/').count() == 2));
    }
}
