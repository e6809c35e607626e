//! The gRPC layer: one file per service, each handler converting its request
//! ([`convert`]), calling one daemon operation, and converting the answer; plus the one
//! mapping from daemon errors to status codes. Proto types stop here.

mod controllers;
pub mod convert;
mod recordings;
mod rigs;
mod runs;
mod safety;
mod sweeps;
mod telemetry;
mod tunings;

use std::sync::Arc;

use tonic::{Extensions, Response, Status};

use crate::daemon::{Daemon, DaemonError};

/// Every service, sharing one daemon.
#[derive(Clone)]
pub struct Api {
    daemon: Arc<Daemon>,
}

impl Api {
    /// The services over `daemon`.
    pub fn new(daemon: Arc<Daemon>) -> Self {
        Api { daemon }
    }
}

impl From<DaemonError> for Status {
    fn from(e: DaemonError) -> Self {
        match e {
            DaemonError::InvalidArgument(m) => Status::invalid_argument(m),
            DaemonError::NotFound { .. } => Status::not_found(e.to_string()),
            DaemonError::FailedPrecondition(m) => Status::failed_precondition(m),
            DaemonError::ResourceExhausted(m) => Status::resource_exhausted(m),
            DaemonError::AlreadyExists(m) => Status::already_exists(m),
            DaemonError::Unavailable(m) => Status::unavailable(m),
            DaemonError::Internal(m) => Status::internal(m),
            DaemonError::DataLoss(m) => Status::data_loss(m),
        }
    }
}

/// What a handler answers.
type Reply<M> = Result<Response<M>, Status>;

/// A daemon answer in its proto form.
fn reply<M>(answer: impl Into<M>) -> Reply<M> {
    Ok(Response::new(answer.into()))
}

/// A proto double where 0 means "the configured default".
fn or_default(v: f64) -> Option<f64> {
    (v != 0.0).then_some(v)
}

/// Who is calling, for the records (e-stop, reset, lease holder): the authenticated
/// token's name when there is one; otherwise the name the request gives, else
/// `anonymous`.
fn caller_name(extensions: &Extensions, named: &str) -> String {
    match extensions.get::<crate::auth::Caller>() {
        Some(caller) if caller.name != crate::auth::ANONYMOUS => caller.name.clone(),
        _ if named.is_empty() => crate::auth::ANONYMOUS.to_owned(),
        _ => named.chars().take(128).collect(),
    }
}
