//! Access control of ckcmd: bearer tokens and roles on every RPC of every service (and
//! on every method the descriptor set lists, so a new RPC is covered the day it
//! appears), open health, the loopback rule, TLS with and without client certificates,
//! the message size limit, and the redaction of tokens. The daemon runs in-process
//! through `serve()`; the real binary where the test is about the process.

use ckcm_testkit::{Connector, Daemon, Setup};
use tonic::metadata::MetadataValue;
use tonic::service::interceptor::InterceptedService;
use tonic::transport::Channel;
use tonic::{Code, Status};

mod calls;
mod process;
mod roles;
mod tls;

const OPERATOR_TOKEN: &str = "operator-token-0123456789abcdef";
const VIEWER_TOKEN: &str = "viewer-token-from-env-0123456789";
const VIEWER_ENV: &str = "CKCM_TEST_DASH_TOKEN";

/// `[auth]` with an operator token inline and a viewer token from the environment.
const TOKENS_TOML: &str = r#"
[[auth.tokens]]
name = "alice"
role = "operator"
token = "operator-token-0123456789abcdef"

[[auth.tokens]]
name = "dash"
role = "viewer"
token_env = "CKCM_TEST_DASH_TOKEN"
"#;

/// The setup every test starts from: `config`, and the viewer's token in the environment.
fn setup(name: &str, config: &str) -> Setup {
    Setup::new(name).toml(config).env(VIEWER_ENV, VIEWER_TOKEN)
}

/// The daemon in-process with `config`, ready once `connector` sees it SERVING.
async fn daemon(name: &str, config: &str, connector: &Connector) -> Daemon {
    setup(name, config)
        .connector(connector.clone())
        .start()
        .await
}

/// Adds `authorization` as given (a whole header value) to every call.
#[derive(Clone)]
struct Header(Option<&'static str>);

impl tonic::service::Interceptor for Header {
    fn call(&mut self, mut request: tonic::Request<()>) -> Result<tonic::Request<()>, Status> {
        if let Some(value) = self.0 {
            request
                .metadata_mut()
                .insert("authorization", MetadataValue::from_static(value));
        }
        Ok(request)
    }
}

type Ch = InterceptedService<Channel, Header>;

/// Who calls.
#[derive(Clone, Copy, Debug, PartialEq)]
enum As {
    NoToken,
    BadToken,
    Viewer,
    Operator,
}

impl As {
    const ALL: [As; 4] = [As::NoToken, As::BadToken, As::Viewer, As::Operator];

    fn header(self) -> Header {
        Header(match self {
            As::NoToken => None,
            As::BadToken => Some("Bearer not-a-configured-token-at-all"),
            As::Viewer => Some("Bearer viewer-token-from-env-0123456789"),
            As::Operator => Some("Bearer operator-token-0123456789abcdef"),
        })
    }
}

/// What a method needs.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Needs {
    Viewer,
    Operator,
}

/// Every RPC of every ckcm.v1 service, with what it needs. Arguments name things that
/// do not exist, so a call that passes authorization changes nothing.
const RPCS: [(&str, &str, Needs); 24] = [
    ("RigService", "ListRigs", Needs::Viewer),
    ("RigService", "GetRig", Needs::Viewer),
    ("ControllerService", "CreateController", Needs::Operator),
    ("ControllerService", "GetController", Needs::Viewer),
    ("ControllerService", "ListControllers", Needs::Viewer),
    ("ControllerService", "UpdateController", Needs::Operator),
    ("ControllerService", "DeleteController", Needs::Operator),
    ("RunService", "StartRun", Needs::Operator),
    ("RunService", "StopRun", Needs::Operator),
    ("RunService", "GetRun", Needs::Viewer),
    ("RunService", "ListRuns", Needs::Viewer),
    ("RunService", "WaitRun", Needs::Viewer),
    ("TelemetryService", "Subscribe", Needs::Viewer),
    ("RecordingService", "ReadRecording", Needs::Viewer),
    ("RecordingService", "ExportCsv", Needs::Viewer),
    ("RunService", "Heartbeat", Needs::Operator),
    ("SafetyService", "EStop", Needs::Operator),
    ("SafetyService", "ResetRig", Needs::Operator),
    ("SafetyService", "AcquireLease", Needs::Operator),
    ("SafetyService", "RetainLease", Needs::Operator),
    ("SafetyService", "ReleaseLease", Needs::Operator),
    // Same RPCs, valid-looking arguments that still refer to nothing.
    ("RunService", "StartRun", Needs::Operator),
    ("ControllerService", "CreateController", Needs::Operator),
    ("RunService", "StopRun", Needs::Operator),
];

/// Checks one outcome; a mismatch is described.
fn judge(path: &str, needs: Needs, who: As, outcome: &Result<(), Status>) -> Option<String> {
    let code = outcome.as_ref().err().map(Status::code);
    let message = outcome
        .as_ref()
        .err()
        .map(|s| s.message().to_owned())
        .unwrap_or_default();
    let ok = match (who, needs) {
        (As::NoToken, _) => {
            code == Some(Code::Unauthenticated) && message.contains("missing bearer token")
        }
        (As::BadToken, _) => code == Some(Code::Unauthenticated) && message == "unknown token",
        (As::Viewer, Needs::Operator) => {
            code == Some(Code::PermissionDenied)
                && message == format!("token `dash` has role viewer; {path} needs operator")
        }
        (As::Viewer, Needs::Viewer) | (As::Operator, _) => {
            !matches!(code, Some(Code::Unauthenticated | Code::PermissionDenied))
        }
    };
    (!ok).then(|| format!("{path} as {who:?} (needs {needs:?}): got {code:?} {message:?}"))
}
