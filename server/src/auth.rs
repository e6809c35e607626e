//! Bearer-token authentication and role-based authorization of every gRPC call, as a
//! tower layer in front of all services: health is open, reads need a viewer, anything
//! else (present or future) needs an operator.
//!
//! Classification is by the HTTP/2 path `/package.Service/Method`:
//! `/grpc.health.v1.Health/*` is open to everyone (readiness probes);
//! `/grpc.reflection.*` and every method whose name begins with the word `Get`, `List`,
//! `Wait`, `Subscribe`, `Read`, `Export` or `Download` need [`Role::Viewer`]; every other method needs
//! [`Role::Operator`] (default deny). With no tokens configured, authentication is off and
//! every call runs as the operator `anonymous`.

use std::fmt;
use std::future::Future;
use std::pin::Pin;
use std::sync::Arc;
use std::task::{Context, Poll};

use ring::digest::{SHA256, digest};
use tonic::codegen::Service;
use tonic::codegen::http::{HeaderValue, Request, Response, header::AUTHORIZATION};

/// What a token may do.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Role {
    /// Read and stream: `Get*`, `List*`, `Wait*`, `Subscribe*`, `Read*`, `Export*`,
    /// reflection.
    Viewer,
    /// Everything a viewer may, and command: start and stop runs, change controllers,
    /// and every method that is not a read.
    Operator,
}

impl Role {
    /// The configuration spelling, `viewer` or `operator`.
    pub fn as_str(self) -> &'static str {
        match self {
            Role::Viewer => "viewer",
            Role::Operator => "operator",
        }
    }
}

impl fmt::Display for Role {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A role name that is neither `viewer` nor `operator`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown role `{0}`: expected viewer or operator")]
pub struct UnknownRole(pub String);

impl std::str::FromStr for Role {
    type Err = UnknownRole;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "viewer" => Ok(Role::Viewer),
            "operator" => Ok(Role::Operator),
            other => Err(UnknownRole(other.to_owned())),
        }
    }
}

impl serde::Serialize for Role {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.as_str())
    }
}

/// Parsed as [`FromStr`](std::str::FromStr) does, so a bad name gets its message.
impl<'de> serde::Deserialize<'de> for Role {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let name = String::deserialize(d)?;
        name.parse().map_err(serde::de::Error::custom)
    }
}

/// The caller's name when there is no token: authentication off, or an open method
/// (health) called without a valid one.
pub const ANONYMOUS: &str = "anonymous";
/// Who is calling, as handlers see it: `request.extensions().get::<Caller>()`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Caller {
    /// The token's configured name; `anonymous` when authentication is off or for an
    /// open method called without a valid token.
    pub name: String,
    /// What the caller may do.
    pub role: Role,
}

/// What a method needs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Access {
    /// Anyone, with or without a token (gRPC health).
    Open,
    /// At least a viewer token.
    Viewer,
    /// An operator token.
    Operator,
}

/// Method-name verbs that only read.
const READ_VERBS: [&str; 7] = [
    "Get",
    "List",
    "Wait",
    "Subscribe",
    "Read",
    "Export",
    "Download",
];

/// What the call on `path` (`/package.Service/Method`) needs.
pub fn required_access(path: &str) -> Access {
    if path.starts_with("/grpc.health.v1.Health/") {
        return Access::Open;
    }
    if path.starts_with("/grpc.reflection.") {
        return Access::Viewer;
    }
    let Some((service, method)) = path.strip_prefix('/').and_then(|rest| rest.split_once('/'))
    else {
        return Access::Operator;
    };
    if service.is_empty() || method.contains('/') {
        return Access::Operator;
    }
    // The verb must be a whole CamelCase word: `GetRun` reads, `Getaway` does not.
    let reads = READ_VERBS.iter().any(|verb| {
        method
            .strip_prefix(verb)
            .is_some_and(|rest| rest.chars().next().is_none_or(|c| c.is_ascii_uppercase()))
    });
    if reads {
        Access::Viewer
    } else {
        Access::Operator
    }
}

/// A configured token, kept only as its SHA-256.
#[derive(Clone)]
struct Entry {
    name: String,
    role: Role,
    digest: [u8; 32],
}

fn sha256(bytes: &[u8]) -> [u8; 32] {
    let mut out = [0u8; 32];
    out.copy_from_slice(digest(&SHA256, bytes).as_ref());
    out
}

/// Equal-length comparison whose time does not depend on where the inputs differ.
fn constant_time_eq(a: &[u8; 32], b: &[u8; 32]) -> bool {
    let diff = a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y));
    std::hint::black_box(diff) == 0
}

/// The configured tokens, and the decision for each call.
#[derive(Clone, Default)]
pub struct Authenticator {
    entries: Vec<Entry>,
}

impl fmt::Debug for Authenticator {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // Names and roles only: never the tokens, not even their digests.
        f.debug_list()
            .entries(self.entries.iter().map(|e| (&e.name, e.role)))
            .finish()
    }
}

/// Why a call was refused: the gRPC status it gets.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Denied {
    /// No `authorization: Bearer …` header, or not one that parses.
    #[error("missing bearer token (authorization: Bearer …)")]
    Missing,
    /// A bearer token that is not configured.
    #[error("unknown token")]
    Unknown,
    /// A valid token whose role is below the method's.
    #[error("token `{caller}` has role {role}; {method} needs operator")]
    Role {
        /// The token's name.
        caller: String,
        /// Its role.
        role: Role,
        /// The method's path.
        method: String,
    },
}

impl Denied {
    /// UNAUTHENTICATED or PERMISSION_DENIED, with this message.
    pub fn status(&self) -> tonic::Status {
        match self {
            Denied::Missing | Denied::Unknown => tonic::Status::unauthenticated(self.to_string()),
            Denied::Role { .. } => tonic::Status::permission_denied(self.to_string()),
        }
    }
}

impl Authenticator {
    /// From `(name, role, token)` triples; none means authentication is off.
    pub fn new<I, S>(tokens: I) -> Self
    where
        I: IntoIterator<Item = (String, Role, S)>,
        S: AsRef<str>,
    {
        Self {
            entries: tokens
                .into_iter()
                .map(|(name, role, token)| Entry {
                    name,
                    role,
                    digest: sha256(token.as_ref().as_bytes()),
                })
                .collect(),
        }
    }

    /// Whether any token is configured (otherwise every call is allowed).
    pub fn is_enabled(&self) -> bool {
        !self.entries.is_empty()
    }

    /// The caller a bearer token belongs to, checking every entry in constant time.
    fn lookup(&self, token: &str) -> Option<Caller> {
        let presented = sha256(token.as_bytes());
        let mut found = None;
        for entry in &self.entries {
            // No early exit: every entry is compared whatever matched before.
            if constant_time_eq(&presented, &entry.digest) && found.is_none() {
                found = Some(entry);
            }
        }
        found.map(|e| Caller {
            name: e.name.clone(),
            role: e.role,
        })
    }

    /// The caller of a call on `path` with this `authorization` header, or why it is
    /// refused.
    pub fn authorize(
        &self,
        path: &str,
        authorization: Option<&HeaderValue>,
    ) -> Result<Caller, Denied> {
        let anonymous = |role| Caller {
            name: ANONYMOUS.into(),
            role,
        };
        if !self.is_enabled() {
            return Ok(anonymous(Role::Operator));
        }
        let token = authorization.and_then(bearer_token);
        let access = required_access(path);
        if access == Access::Open {
            return Ok(token
                .and_then(|t| self.lookup(t))
                .unwrap_or_else(|| anonymous(Role::Viewer)));
        }
        let caller = self
            .lookup(token.ok_or(Denied::Missing)?)
            .ok_or(Denied::Unknown)?;
        if access == Access::Operator && caller.role < Role::Operator {
            return Err(Denied::Role {
                caller: caller.name,
                role: caller.role,
                // The path is the client's: quoted at most 128 characters.
                method: path.chars().take(128).collect(),
            });
        }
        Ok(caller)
    }
}

/// The token of `Bearer TOKEN` (scheme case-insensitive), if the header is one.
fn bearer_token(value: &HeaderValue) -> Option<&str> {
    let text = value.to_str().ok()?;
    let (scheme, token) = text.split_once(' ')?;
    let token = token.trim();
    (scheme.eq_ignore_ascii_case("bearer") && !token.is_empty()).then_some(token)
}

/// The tower layer: `Server::builder().layer(AuthLayer::new(authenticator))`.
#[derive(Clone, Debug)]
pub struct AuthLayer {
    auth: Arc<Authenticator>,
}

impl AuthLayer {
    /// Enforces `auth` on every call.
    pub fn new(auth: Authenticator) -> Self {
        Self {
            auth: Arc::new(auth),
        }
    }
}

impl<S> tower_layer::Layer<S> for AuthLayer {
    type Service = AuthService<S>;
    fn layer(&self, inner: S) -> Self::Service {
        AuthService {
            inner,
            auth: Arc::clone(&self.auth),
        }
    }
}

/// The service [`AuthLayer`] wraps around the router.
#[derive(Clone, Debug)]
pub struct AuthService<S> {
    inner: S,
    auth: Arc<Authenticator>,
}

impl<S, B, ResBody> Service<Request<B>> for AuthService<S>
where
    S: Service<Request<B>, Response = Response<ResBody>>,
    S::Future: Send + 'static,
    S::Error: Send + 'static,
    ResBody: Default + Send + 'static,
{
    type Response = Response<ResBody>;
    type Error = S::Error;
    type Future = Pin<Box<dyn Future<Output = Result<Self::Response, Self::Error>> + Send>>;

    fn poll_ready(&mut self, cx: &mut Context<'_>) -> Poll<Result<(), Self::Error>> {
        self.inner.poll_ready(cx)
    }

    fn call(&mut self, mut request: Request<B>) -> Self::Future {
        let path = request.uri().path();
        match self
            .auth
            .authorize(path, request.headers().get(AUTHORIZATION))
        {
            Ok(caller) => {
                request.extensions_mut().insert(caller);
                Box::pin(self.inner.call(request))
            }
            Err(denied) => {
                match &denied {
                    Denied::Role { caller, .. } => {
                        tracing::warn!(method = path, caller = %caller, "call denied: {denied}")
                    }
                    _ => tracing::info!(
                        method = path,
                        caller = "unauthenticated",
                        "call denied: {denied}"
                    ),
                }
                let response = denied.status().into_http::<ResBody>();
                Box::pin(std::future::ready(Ok(response)))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn auth() -> Authenticator {
        Authenticator::new([
            (
                "alice".to_owned(),
                Role::Operator,
                "operator-token-0123456789",
            ),
            ("dash".to_owned(), Role::Viewer, "viewer-token-0123456789"),
        ])
    }

    fn header(text: &str) -> HeaderValue {
        HeaderValue::from_str(text).unwrap()
    }

    #[test]
    fn methods_are_classified_by_their_verb_and_unknown_ones_need_an_operator() {
        for path in [
            "/ckcm.v1.RigService/ListRigs",
            "/ckcm.v1.RigService/GetRig",
            "/ckcm.v1.RunService/WaitRun",
            "/ckcm.v1.TelemetryService/Subscribe",
            "/ckcm.v1.RecordingService/ReadRecording",
            "/ckcm.v1.RecordingService/ExportCsv",
            "/ckcm.v1.RecordingService/ExportJsonl",
            "/ckcm.v1.RecordingService/DownloadRecording",
            "/grpc.reflection.v1.ServerReflection/ServerReflectionInfo",
            "/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo",
        ] {
            assert_eq!(required_access(path), Access::Viewer, "{path}");
        }
        for path in [
            "/ckcm.v1.RunService/StartRun",
            "/ckcm.v1.RunService/StopRun",
            "/ckcm.v1.RunService/DeleteRun",
            "/ckcm.v1.ControllerService/CreateController",
            "/ckcm.v1.ControllerService/UpdateController",
            "/ckcm.v1.ControllerService/DeleteController",
            "/ckcm.v1.RigService/EStop",
            "/ckcm.v1.RigService/ResetRig",
            "/ckcm.v1.RigService/AcquireLease",
            "/ckcm.v1.RigService/RetainLease",
            "/ckcm.v1.RigService/ReleaseLease",
            "/ckcm.v1.RigService/Heartbeat",
            "/ckcm.v1.RigService/Getaway",
            "/ckcm.v1.RigService/Listen",
            "/ckcm.v1.RigService/",
            "/",
            "",
            "/GetRig",
            "/ckcm.v1.RigService/GetRig/extra",
        ] {
            assert_eq!(required_access(path), Access::Operator, "{path:?}");
        }
        assert_eq!(
            required_access("/grpc.health.v1.Health/Check"),
            Access::Open
        );
        assert_eq!(
            required_access("/grpc.health.v1.Health/Watch"),
            Access::Open
        );
    }

    #[test]
    fn tokens_map_to_callers_and_roles_gate_methods() {
        let a = auth();
        let start = "/ckcm.v1.RunService/StartRun";
        let get = "/ckcm.v1.RunService/GetRun";
        assert_eq!(a.authorize(get, None), Err(Denied::Missing));
        assert_eq!(
            a.authorize(get, Some(&header("Basic abc"))),
            Err(Denied::Missing)
        );
        assert_eq!(
            a.authorize(get, Some(&header("Bearer "))),
            Err(Denied::Missing)
        );
        assert_eq!(
            a.authorize(get, Some(&header("Bearer nope-nope-nope-nope"))),
            Err(Denied::Unknown)
        );
        let viewer = header("Bearer viewer-token-0123456789");
        assert_eq!(a.authorize(get, Some(&viewer)).unwrap().name, "dash");
        let denied = a.authorize(start, Some(&viewer)).unwrap_err();
        assert_eq!(
            denied.to_string(),
            "token `dash` has role viewer; /ckcm.v1.RunService/StartRun needs operator"
        );
        assert_eq!(denied.status().code(), tonic::Code::PermissionDenied);
        assert_eq!(
            Denied::Unknown.status().code(),
            tonic::Code::Unauthenticated
        );
        let operator = header("bearer operator-token-0123456789");
        assert_eq!(
            a.authorize(start, Some(&operator)),
            Ok(Caller {
                name: "alice".into(),
                role: Role::Operator
            })
        );
        let health = a
            .authorize("/grpc.health.v1.Health/Check", Some(&header("Bearer bad")))
            .unwrap();
        assert_eq!(health.name, "anonymous");
    }

    #[test]
    fn without_tokens_everyone_is_the_anonymous_operator() {
        let a = Authenticator::default();
        assert!(!a.is_enabled());
        let caller = a.authorize("/ckcm.v1.RunService/StartRun", None).unwrap();
        assert_eq!(caller.name, "anonymous");
        assert_eq!(caller.role, Role::Operator);
    }

    #[test]
    fn debug_output_names_tokens_but_never_shows_them() {
        let text = format!("{:?}", auth());
        assert!(text.contains("alice") && text.contains("dash"), "{text}");
        assert!(!text.contains("token-0123456789"), "{text}");
    }
}
