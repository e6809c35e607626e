//! What a connected command's handler is given: the channel, the call timeout, the
//! lease and the output form; and the run reference `latest`.

use std::time::Duration;

use ckcm_proto::v1 as pb;
use pb::run_service_client::RunServiceClient;

use crate::connect::Ch;
use crate::failure::Failure;

/// A connected command's context.
pub struct Session {
    /// The channel to the daemon.
    pub channel: Ch,
    /// The --server address, as given.
    pub server: String,
    /// --timeout, s.
    pub timeout_s: f64,
    /// --lease, sent with the commands that act on a leased rig.
    pub lease: Option<String>,
    /// `--output json`: one JSON document instead of text for people.
    pub json: bool,
}

impl Session {
    /// Bounds one unary call by --timeout.
    pub async fn call<T>(
        &self,
        fut: impl Future<Output = Result<tonic::Response<T>, tonic::Status>>,
    ) -> Result<T, Failure> {
        bounded(self.timeout_s, fut).await
    }

    /// The lease id to send (empty: none).
    pub fn lease_id(&self) -> String {
        self.lease.clone().unwrap_or_default()
    }

    /// The run id `run` names: `latest` is the newest run the daemon lists (NOT_FOUND
    /// if it lists none); anything else is an id, passed through.
    pub async fn resolve_run(&self, run: &str) -> Result<String, Failure> {
        if run != LATEST_RUN {
            return Ok(run.to_owned());
        }
        let mut client = RunServiceClient::new(self.channel.clone());
        let request = pb::ListRunsRequest {
            page_size: 1,
            order: pb::RunOrder::NewestFirst.into(),
            ..Default::default()
        };
        let page = self.call(client.list_runs(request)).await?;
        match page.runs.into_iter().next() {
            Some(newest) => Ok(newest.id),
            None => Err(Failure::Server(tonic::Status::not_found(
                "run `latest`: the daemon lists no run yet",
            ))),
        }
    }
}

/// The run reference that stands for the newest run.
pub const LATEST_RUN: &str = "latest";

/// The reply of `fut`, or DEADLINE_EXCEEDED naming --timeout after `timeout_s` (at least
/// 1 ms).
async fn bounded<T>(
    timeout_s: f64,
    fut: impl Future<Output = Result<tonic::Response<T>, tonic::Status>>,
) -> Result<T, Failure> {
    let limit = Duration::from_secs_f64(timeout_s.max(0.001));
    match tokio::time::timeout(limit, fut).await {
        Ok(reply) => Ok(reply?.into_inner()),
        Err(_) => Err(Failure::Server(tonic::Status::deadline_exceeded(format!(
            "no answer within {timeout_s} s (--timeout)"
        )))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn a_call_is_bounded_by_the_timeout() {
        let ok = bounded(1.0, async { Ok(tonic::Response::new(7)) }).await;
        assert_eq!(ok.unwrap(), 7);
        let late = bounded(
            0.0,
            std::future::pending::<Result<tonic::Response<()>, _>>(),
        )
        .await;
        match late {
            Err(Failure::Server(status)) => {
                assert_eq!(status.code(), tonic::Code::DeadlineExceeded);
                assert_eq!(status.message(), "no answer within 0 s (--timeout)");
            }
            other => panic!("{other:?}"),
        }
        let refused = bounded::<()>(1.0, async { Err(tonic::Status::not_found("x")) }).await;
        assert!(matches!(refused, Err(Failure::Server(s)) if s.code() == tonic::Code::NotFound));
    }
}
