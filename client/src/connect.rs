//! The connection to the daemon: the transport and its TLS settings (checked here, so a
//! wrong flag is a usage error naming it), the bearer-token interceptor, why a
//! connection was not made, and how a failure is told to the user (`error: CODE:
//! message`, with a hint where a plaintext/TLS mismatch is the likely cause).

use std::path::Path;
use std::time::Duration;

use tonic::metadata::{Ascii, MetadataValue};
use tonic::service::interceptor::InterceptedService;
use tonic::transport::{Certificate, Channel, ClientTlsConfig, Endpoint, Identity};

use crate::cli::ConnectionArgs;
use crate::failure::Failure;

/// Adds the bearer token to every call.
#[derive(Clone)]
pub struct Auth(Option<MetadataValue<Ascii>>);

impl tonic::service::Interceptor for Auth {
    fn call(
        &mut self,
        mut request: tonic::Request<()>,
    ) -> Result<tonic::Request<()>, tonic::Status> {
        if let Some(token) = &self.0 {
            request
                .metadata_mut()
                .insert("authorization", token.clone());
        }
        Ok(request)
    }
}

/// The channel every client uses.
pub type Ch = InterceptedService<Channel, Auth>;

/// Why a connection was not made.
pub enum ConnectError {
    /// Nothing answered there.
    Unreachable(Failure),
    /// The options are wrong.
    Options(Failure),
}

impl From<ConnectError> for Failure {
    fn from(e: ConnectError) -> Self {
        match e {
            ConnectError::Unreachable(f) | ConnectError::Options(f) => f,
        }
    }
}

const TLS_HINT: &str = " (does the daemon serve TLS? then use an https:// --server)";

/// Connects to `server` (the --server flag's, or a private daemon's) with the
/// connection flags, allowing `timeout_s` for the connection.
pub async fn connect_to(
    flags: &ConnectionArgs,
    server: &str,
    timeout_s: f64,
) -> Result<Ch, ConnectError> {
    let options = |m: String| ConnectError::Options(Failure::Usage(m));
    let token = match &flags.token {
        Some(t) => Some(
            format!("Bearer {t}")
                .parse::<MetadataValue<Ascii>>()
                .map_err(|_| options("--token: must be printable ASCII".into()))?,
        ),
        None => None,
    };
    let tls = tls_config(flags, server).map_err(options)?;
    let mut endpoint = Endpoint::from_shared(server.to_owned())
        .map_err(|e| options(format!("--server: not a URL ({e}): {server}")))?
        .connect_timeout(Duration::from_secs_f64(timeout_s.max(0.001)));
    if let Some(tls) = tls {
        endpoint = endpoint.tls_config(tls).map_err(|e| {
            options(format!(
                "--ca-cert/--client-cert/--client-key: not usable for TLS: {}",
                causes(&e)
            ))
        })?;
    }
    let channel = endpoint.connect().await.map_err(|e| {
        let why = causes(&e);
        ConnectError::Unreachable(Failure::Other(if is_tls_error(&why) {
            format!(
                "TLS with {server} failed: {why} (check --ca-cert, --tls-domain, --client-cert)"
            )
        } else {
            let hint = if server.starts_with("http://")
                && !why.contains("tcp connect error")
                && !why.contains("timed out")
            {
                TLS_HINT
            } else {
                ""
            };
            format!("cannot reach {server}: {why}{hint}")
        }))
    })?;
    Ok(InterceptedService::new(channel, Auth(token)))
}

/// Whether an error text speaks of the TLS layer.
fn is_tls_error(text: &str) -> bool {
    let text = text.to_ascii_lowercase();
    ["tls", "certificate", "handshake", "alert"]
        .iter()
        .any(|w| text.contains(w))
}

/// The messages of an error and of its sources, `: `-separated, leaving out a source
/// whose message the text already ends with (tonic's own Display says only "transport
/// error"; the why is in the sources).
fn causes(e: &(dyn std::error::Error + 'static)) -> String {
    let mut messages = std::iter::successors(Some(e), |e| e.source()).map(|e| e.to_string());
    let first = messages.next().unwrap_or_default();
    messages.fold(first, |text, next| {
        if text.ends_with(&next) {
            text
        } else {
            format!("{text}: {next}")
        }
    })
}

/// Reads a PEM file here, so a wrong path is a usage error naming the flag (tonic parses
/// it later).
fn read_pem(flag: &str, path: &Path, marker: &str, what: &str) -> Result<Vec<u8>, String> {
    let pem =
        std::fs::read(path).map_err(|e| format!("{flag} {}: cannot read: {e}", path.display()))?;
    if !String::from_utf8_lossy(&pem).contains(marker) {
        return Err(format!("{flag} {}: holds no {what}", path.display()));
    }
    Ok(pem)
}

fn read_certificate(flag: &str, path: &Path) -> Result<Vec<u8>, String> {
    read_pem(flag, path, "-----BEGIN CERTIFICATE-----", "PEM certificate")
}

/// The TLS settings for an `https://` server from --ca-cert, --client-cert, --client-key
/// and --tls-domain; `None` for `http://`. Errors are usage errors naming the flag.
fn tls_config(flags: &ConnectionArgs, server: &str) -> Result<Option<ClientTlsConfig>, String> {
    let https = server
        .get(..8)
        .is_some_and(|s| s.eq_ignore_ascii_case("https://"));
    if !https {
        let flag = [
            (flags.ca_cert.is_some(), "--ca-cert"),
            (flags.client_cert.is_some(), "--client-cert"),
            (flags.client_key.is_some(), "--client-key"),
            (flags.tls_domain.is_some(), "--tls-domain"),
        ]
        .into_iter()
        .find_map(|(given, flag)| given.then_some(flag));
        return match flag {
            Some(flag) => Err(format!(
                "{flag}: TLS options need an https:// --server, got {server}"
            )),
            None => Ok(None),
        };
    }
    let mut tls = match &flags.ca_cert {
        Some(path) => ClientTlsConfig::new()
            .ca_certificate(Certificate::from_pem(read_certificate("--ca-cert", path)?)),
        None => ClientTlsConfig::new().with_native_roots(),
    };
    match (&flags.client_cert, &flags.client_key) {
        (Some(cert), Some(key)) => {
            tls = tls.identity(Identity::from_pem(
                read_certificate("--client-cert", cert)?,
                read_pem("--client-key", key, "PRIVATE KEY-----", "PEM private key")?,
            ));
        }
        (Some(_), None) => return Err("--client-cert: needs --client-key".into()),
        (None, Some(_)) => return Err("--client-key: needs --client-cert".into()),
        (None, None) => {}
    }
    if let Some(domain) = &flags.tls_domain {
        tls = tls.domain_name(domain.clone());
    }
    Ok(Some(tls))
}

/// The canonical gRPC name of a status code (NOT_FOUND, …).
fn code_name(code: tonic::Code) -> String {
    if code == tonic::Code::Ok {
        return "OK".into();
    }
    let mut out = String::new();
    for (i, c) in format!("{code:?}").chars().enumerate() {
        if c.is_uppercase() && i > 0 {
            out.push('_');
        }
        out.push(c.to_ascii_uppercase());
    }
    out
}

/// The line a failure prints on stderr: `error: CODE: message` for a status (its causes
/// appended, and a hint when the transport failed in a way a TLS mismatch explains),
/// `error: message` otherwise. `plaintext`: the --server was `http://`.
pub fn render(failure: &Failure, plaintext: bool) -> String {
    let status = match failure {
        Failure::Server(status) => status,
        Failure::Other(message) | Failure::Usage(message) | Failure::RunFaulted(message) => {
            return format!("error: {message}");
        }
    };
    // A transport failure says only "transport error"; its causes say why.
    // The daemon's words, escaped: a message may echo what a client sent.
    let mut message = crate::text::shown(status.message());
    if let Some(source) = std::error::Error::source(status) {
        let why = causes(source);
        if why.starts_with(&message) {
            message = why;
        } else if !message.ends_with(&why) {
            message = format!("{message}: {why}");
        }
    }
    // A plaintext client talking to a TLS port sees only a broken HTTP/2 stream.
    let transport = matches!(
        status.code(),
        tonic::Code::Unknown | tonic::Code::Internal | tonic::Code::Unavailable
    ) && (message.contains("h2 protocol error")
        || message.contains("transport error"));
    let hint = if plaintext && transport {
        TLS_HINT
    } else if !plaintext && is_tls_error(&message) {
        " (TLS: check --ca-cert, --tls-domain, --client-cert and --client-key)"
    } else {
        ""
    };
    format!("error: {}: {message}{hint}", code_name(status.code()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, thiserror::Error)]
    #[error("{text}")]
    struct Layer {
        text: &'static str,
        #[source]
        source: Option<Box<Layer>>,
    }

    fn chain(texts: &[&'static str]) -> Layer {
        texts
            .iter()
            .rev()
            .fold(None, |source, text| {
                Some(Layer {
                    text,
                    source: source.map(Box::new),
                })
            })
            .expect("at least one layer")
    }

    #[test]
    fn causes_join_the_sources_once_each() {
        assert_eq!(causes(&chain(&["transport error"])), "transport error");
        assert_eq!(
            causes(&chain(&["transport error", "tcp connect error", "refused"])),
            "transport error: tcp connect error: refused"
        );
        // A layer that repeats its source's message is not said twice.
        assert_eq!(
            causes(&chain(&["a: refused", "refused", "refused"])),
            "a: refused"
        );
    }

    #[test]
    fn statuses_render_with_their_canonical_code() {
        let not_found = Failure::Server(tonic::Status::not_found("run `r` not found"));
        assert_eq!(
            render(&not_found, true),
            "error: NOT_FOUND: run `r` not found"
        );
        assert_eq!(code_name(tonic::Code::Ok), "OK");
        assert_eq!(
            code_name(tonic::Code::FailedPrecondition),
            "FAILED_PRECONDITION"
        );
        let broken = Failure::Server(tonic::Status::unknown("h2 protocol error: …"));
        assert!(render(&broken, true).ends_with(TLS_HINT));
        assert!(!render(&broken, false).ends_with(TLS_HINT));
        assert_eq!(
            render(&Failure::Usage("--x: bad".into()), false),
            "error: --x: bad"
        );
    }

    #[test]
    fn tls_flags_need_https() {
        let flags = ConnectionArgs {
            server: "http://127.0.0.1:1".into(),
            token: None,
            ca_cert: None,
            client_cert: None,
            client_key: None,
            tls_domain: Some("ckcm".into()),
        };
        let err = tls_config(&flags, &flags.server).unwrap_err();
        assert!(
            err.starts_with("--tls-domain: TLS options need an https://"),
            "{err}"
        );
        let plain = ConnectionArgs {
            tls_domain: None,
            ..flags
        };
        assert!(tls_config(&plain, &plain.server).unwrap().is_none());
    }
}
