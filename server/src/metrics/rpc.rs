//! The RPC layer: a tower layer outside every gRPC service (authentication included)
//! that counts each call when it starts, and when it ends counts it again by its gRPC
//! status code and observes its duration.
//!
//! The code of a call is where gRPC puts it: in the response headers of a
//! trailers-only response (every unary error, and every refusal of the auth layer), or
//! in the trailers at the end of the body (every success, and every stream's end). A
//! call whose response or body is dropped before either (the client went away) ends
//! CANCELLED; one whose inner service fails ends UNKNOWN.
//!
//! Its duration runs from the request reaching this layer to the response body's end:
//! a unary call's whole handling and reply, a server stream's whole life (a
//! subscription for as long as the client follows, a WaitRun until the run ends).
//!
//! Labels are bounded: the method of a path not served (from the daemon's own method
//! list) is `unknown`, and codes are the 17 of gRPC.

use std::collections::HashMap;
use std::future::Future;
use std::pin::Pin;
use std::sync::Arc;
use std::task::{Context, Poll};
use std::time::Instant;

use prometheus_client::encoding::{EncodeLabelSet, LabelSetEncoder};
use prometheus_client::metrics::counter::Counter;
use prometheus_client::metrics::family::{Family, MetricConstructor};
use prometheus_client::metrics::histogram::Histogram;
use prometheus_client::registry::Registry;
use tonic::codegen::Service;
use tonic::codegen::http::{HeaderMap, Request, Response};

/// Upper bounds of the call-duration buckets, s: from 50 µs (an in-process unary call)
/// to 10 min (a long subscription); longer streams land in +Inf.
pub const DURATION_BOUNDS_S: [f64; 16] = [
    50e-6, 100e-6, 250e-6, 500e-6, 1e-3, 2.5e-3, 5e-3, 10e-3, 25e-3, 50e-3, 0.1, 0.25, 1.0, 10.0,
    60.0, 600.0,
];

/// The gRPC status codes by number, as gRPC spells them.
pub const CODES: [&str; 17] = [
    "OK",
    "CANCELLED",
    "UNKNOWN",
    "INVALID_ARGUMENT",
    "DEADLINE_EXCEEDED",
    "NOT_FOUND",
    "ALREADY_EXISTS",
    "PERMISSION_DENIED",
    "RESOURCE_EXHAUSTED",
    "FAILED_PRECONDITION",
    "ABORTED",
    "OUT_OF_RANGE",
    "UNIMPLEMENTED",
    "INTERNAL",
    "UNAVAILABLE",
    "DATA_LOSS",
    "UNAUTHENTICATED",
];

const CANCELLED: &str = "CANCELLED";
const UNKNOWN_CODE: &str = "UNKNOWN";
/// The service and method label of a path the daemon does not serve.
pub const UNKNOWN_METHOD: &str = "unknown";

/// The code a `grpc-status` value names (a value out of range is UNKNOWN).
fn code_name(value: &[u8]) -> &'static str {
    std::str::from_utf8(value)
        .ok()
        .and_then(|v| v.trim().parse::<usize>().ok())
        .and_then(|n| CODES.get(n).copied())
        .unwrap_or(UNKNOWN_CODE)
}

/// The code in `grpc-status` of these headers or trailers, if there is one.
fn grpc_status(headers: &HeaderMap) -> Option<&'static str> {
    headers
        .get("grpc-status")
        .map(|value| code_name(value.as_bytes()))
}

/// A method's labels: `service` (`ckcm.v1.RunService`) and `method` (`StartRun`).
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
struct MethodLabels {
    service: Arc<str>,
    method: Arc<str>,
}

impl EncodeLabelSet for MethodLabels {
    fn encode(&self, encoder: &mut LabelSetEncoder) -> Result<(), std::fmt::Error> {
        use prometheus_client::encoding::EncodeLabel;
        ("service", &*self.service).encode(encoder.encode_label())?;
        ("method", &*self.method).encode(encoder.encode_label())
    }
}

/// A method's labels and a code.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
struct CallLabels {
    method: MethodLabels,
    code: &'static str,
}

impl EncodeLabelSet for CallLabels {
    fn encode(&self, encoder: &mut LabelSetEncoder) -> Result<(), std::fmt::Error> {
        use prometheus_client::encoding::EncodeLabel;
        self.method.encode(encoder)?;
        ("code", self.code).encode(encoder.encode_label())
    }
}

/// Builds each label set's duration histogram with [`DURATION_BOUNDS_S`].
#[derive(Clone, Copy, Debug)]
struct DurationBuckets;

impl MetricConstructor<Histogram> for DurationBuckets {
    fn new_metric(&self) -> Histogram {
        Histogram::new(DURATION_BOUNDS_S)
    }
}

/// The RPC series of one daemon, fed by [`RpcLayer`].
#[derive(Debug)]
pub struct RpcMetrics {
    /// `/package.Service/Method` → its labels, for every method the daemon serves.
    methods: HashMap<String, MethodLabels>,
    unknown: MethodLabels,
    started: Family<MethodLabels, Counter>,
    handled: Family<CallLabels, Counter>,
    duration: Family<CallLabels, Histogram, DurationBuckets>,
}

impl RpcMetrics {
    /// The series for the methods at `paths` (`/package.Service/Method`), registered
    /// in `registry`.
    pub fn register(registry: &mut Registry, paths: &[String]) -> Arc<Self> {
        let methods = paths
            .iter()
            .filter_map(|path| {
                let (service, method) = path.strip_prefix('/')?.split_once('/')?;
                Some((
                    path.clone(),
                    MethodLabels {
                        service: service.into(),
                        method: method.into(),
                    },
                ))
            })
            .collect();
        let metrics = RpcMetrics {
            methods,
            unknown: MethodLabels {
                service: UNKNOWN_METHOD.into(),
                method: UNKNOWN_METHOD.into(),
            },
            started: Family::default(),
            handled: Family::default(),
            duration: Family::new_with_constructor(DurationBuckets),
        };
        registry.register(
            "ckcm_rpc_started",
            "gRPC calls started, by service and method",
            metrics.started.clone(),
        );
        registry.register(
            "ckcm_rpc_handled",
            "gRPC calls ended, by service, method and status code",
            metrics.handled.clone(),
        );
        registry.register(
            "ckcm_rpc_duration_seconds",
            "gRPC call durations, s, from the request to the response's end (a stream's whole life), by service, method and status code",
            metrics.duration.clone(),
        );
        Arc::new(metrics)
    }

    /// The labels of a call on `path`.
    fn labels(&self, path: &str) -> MethodLabels {
        self.methods.get(path).unwrap_or(&self.unknown).clone()
    }

    fn start(self: &Arc<Self>, path: &str) -> CallGuard {
        let method = self.labels(path);
        self.started.get_or_create(&method).inc();
        CallGuard {
            metrics: Arc::clone(self),
            method: Some(method),
            started: Instant::now(),
            code: None,
        }
    }
}

/// One call being counted: recorded once, when dropped, with the code seen by then
/// (none seen: CANCELLED).
struct CallGuard {
    metrics: Arc<RpcMetrics>,
    method: Option<MethodLabels>,
    started: Instant,
    code: Option<&'static str>,
}

impl Drop for CallGuard {
    fn drop(&mut self) {
        let Some(method) = self.method.take() else {
            return;
        };
        let labels = CallLabels {
            method,
            code: self.code.unwrap_or(CANCELLED),
        };
        self.metrics.handled.get_or_create(&labels).inc();
        self.metrics
            .duration
            .get_or_create(&labels)
            .observe(self.started.elapsed().as_secs_f64());
    }
}

/// The tower layer: `Server::builder().layer(RpcLayer::new(…))` before the auth layer,
/// so that refused calls are counted too. Without metrics it passes calls through.
#[derive(Clone, Debug, Default)]
pub struct RpcLayer {
    metrics: Option<Arc<RpcMetrics>>,
}

impl RpcLayer {
    /// Counts every call into `metrics` (`None`: counts nothing).
    pub fn new(metrics: Option<Arc<RpcMetrics>>) -> Self {
        RpcLayer { metrics }
    }
}

impl<S> tower_layer::Layer<S> for RpcLayer {
    type Service = RpcService<S>;
    fn layer(&self, inner: S) -> Self::Service {
        RpcService {
            inner,
            metrics: self.metrics.clone(),
        }
    }
}

/// The service [`RpcLayer`] wraps around the rest.
#[derive(Clone, Debug)]
pub struct RpcService<S> {
    inner: S,
    metrics: Option<Arc<RpcMetrics>>,
}

impl<S, B, ResBody> Service<Request<B>> for RpcService<S>
where
    S: Service<Request<B>, Response = Response<ResBody>>,
    S::Future: Send + 'static,
    S::Error: Send + 'static,
    ResBody: Send + 'static,
{
    type Response = Response<CountedBody<ResBody>>;
    type Error = S::Error;
    type Future = Pin<Box<dyn Future<Output = Result<Self::Response, Self::Error>> + Send>>;

    fn poll_ready(&mut self, cx: &mut Context<'_>) -> Poll<Result<(), Self::Error>> {
        self.inner.poll_ready(cx)
    }

    fn call(&mut self, request: Request<B>) -> Self::Future {
        // Dropped with the future if the client goes before the response: CANCELLED.
        let mut guard = self.metrics.as_ref().map(|m| m.start(request.uri().path()));
        let response = self.inner.call(request);
        Box::pin(async move {
            match response.await {
                Ok(response) => {
                    if let Some(g) = guard.as_mut() {
                        g.code = grpc_status(response.headers());
                    }
                    Ok(response.map(|inner| CountedBody { inner, guard }))
                }
                Err(e) => {
                    if let Some(g) = guard.as_mut() {
                        g.code = Some(UNKNOWN_CODE);
                    }
                    Err(e)
                }
            }
        })
    }
}

pin_project_lite::pin_project! {
    /// A response body that records its call when it is dropped, with the code of its
    /// trailers if it had them.
    pub struct CountedBody<B> {
        #[pin]
        inner: B,
        guard: Option<CallGuard>,
    }
}

impl<B: http_body::Body> http_body::Body for CountedBody<B> {
    type Data = B::Data;
    type Error = B::Error;

    fn poll_frame(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
    ) -> Poll<Option<Result<http_body::Frame<Self::Data>, Self::Error>>> {
        let this = self.project();
        let polled = this.inner.poll_frame(cx);
        if let (Poll::Ready(Some(Ok(frame))), Some(guard)) = (&polled, this.guard.as_mut())
            && let Some(trailers) = frame.trailers_ref()
            && let Some(code) = grpc_status(trailers)
        {
            guard.code = Some(code);
        }
        polled
    }

    fn is_end_stream(&self) -> bool {
        self.inner.is_end_stream()
    }

    fn size_hint(&self) -> http_body::SizeHint {
        self.inner.size_hint()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tonic::codegen::http::HeaderValue;

    #[test]
    fn status_values_name_their_code_and_anything_else_is_unknown() {
        assert_eq!(code_name(b"0"), "OK");
        assert_eq!(code_name(b"5"), "NOT_FOUND");
        assert_eq!(code_name(b"16"), "UNAUTHENTICATED");
        for bad in [&b"17"[..], b"-1", b"", b"five", b"\xff"] {
            assert_eq!(code_name(bad), "UNKNOWN", "{bad:?}");
        }
        let mut headers = HeaderMap::new();
        assert_eq!(grpc_status(&headers), None);
        headers.insert("grpc-status", HeaderValue::from_static("3"));
        assert_eq!(grpc_status(&headers), Some("INVALID_ARGUMENT"));
    }

    #[test]
    fn a_path_not_served_is_labelled_unknown() {
        let mut registry = Registry::default();
        let rpc = RpcMetrics::register(
            &mut registry,
            &[
                "/ckcm.v1.RunService/GetRun".to_owned(),
                "nonsense".to_owned(),
            ],
        );
        let known = rpc.labels("/ckcm.v1.RunService/GetRun");
        assert_eq!(
            (&*known.service, &*known.method),
            ("ckcm.v1.RunService", "GetRun")
        );
        for path in ["/ckcm.v1.RunService/Nope", "nonsense", "/", ""] {
            let l = rpc.labels(path);
            assert_eq!((&*l.service, &*l.method), ("unknown", "unknown"), "{path}");
        }
    }

    #[test]
    fn a_call_is_recorded_once_with_the_code_it_saw_or_cancelled() {
        let mut registry = Registry::default();
        let rpc = RpcMetrics::register(&mut registry, &["/s.S/M".to_owned()]);
        let mut ok = rpc.start("/s.S/M");
        ok.code = Some("OK");
        drop(ok);
        drop(rpc.start("/s.S/M"));
        let mut text = String::new();
        prometheus_client::encoding::text::encode(&mut text, &registry).unwrap();
        for line in [
            r#"ckcm_rpc_started_total{service="s.S",method="M"} 2"#,
            r#"ckcm_rpc_handled_total{service="s.S",method="M",code="OK"} 1"#,
            r#"ckcm_rpc_handled_total{service="s.S",method="M",code="CANCELLED"} 1"#,
            r#"ckcm_rpc_duration_seconds_count{service="s.S",method="M",code="OK"} 1"#,
        ] {
            assert!(text.lines().any(|l| l == line), "{line} not in\n{text}");
        }
    }
}
