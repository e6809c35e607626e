//! `[tls]`: the PEM files are read and checked when the configuration loads, so a
//! missing or broken certificate is a configuration error (exit 64), and the same files
//! become tonic's rustls `ServerTlsConfig` at bind.

use ckcm_control::FieldErrors;
use std::path::{Path, PathBuf};

use rustls_pki_types::pem::PemObject as _;
use rustls_pki_types::{CertificateDer, PrivateKeyDer};
use serde::{Deserialize, Serialize};
use tonic::transport::{Certificate, Identity, ServerTlsConfig};

/// `[tls]`: serve TLS when `cert_path` and `key_path` are set.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TlsConfig {
    /// PEM certificate chain of the server.
    pub cert_path: Option<PathBuf>,
    /// PEM private key of the server.
    pub key_path: Option<PathBuf>,
    /// PEM bundle of the CAs that sign client certificates; set: they are verified.
    pub client_ca_path: Option<PathBuf>,
    /// Refuse clients without a certificate (default true once `client_ca_path` is set).
    pub require_client_cert: Option<bool>,
}

/// How the daemon treats client certificates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ClientCerts {
    /// None are asked for.
    None,
    /// Verified against `tls.client_ca_path` when offered; a client may offer none.
    Optional,
    /// Every client must present one that `tls.client_ca_path` signed.
    Required,
}

impl TlsConfig {
    /// Whether the daemon serves TLS (a certificate and key are configured).
    pub fn enabled(&self) -> bool {
        self.cert_path.is_some() || self.key_path.is_some()
    }

    /// The client-certificate policy: required by default once a CA is configured.
    pub fn client_certs(&self) -> ClientCerts {
        match (&self.client_ca_path, self.require_client_cert) {
            (None, _) => ClientCerts::None,
            (Some(_), Some(false)) => ClientCerts::Optional,
            (Some(_), _) => ClientCerts::Required,
        }
    }

    /// Every rule `[tls]` breaks, as `field: rule` lines (reads the files).
    pub fn validate(&self) -> FieldErrors {
        let mut errors = FieldErrors::none();
        match (&self.cert_path, &self.key_path) {
            (Some(_), None) => {
                errors.push("tls.key_path", "must be set together with tls.cert_path")
            }
            (None, Some(_)) => {
                errors.push("tls.cert_path", "must be set together with tls.key_path")
            }
            _ => {}
        }
        if self.client_ca_path.is_some() && !self.enabled() {
            errors.push(
                "tls.client_ca_path",
                "client certificates need TLS: set tls.cert_path and tls.key_path",
            );
        }
        if self.require_client_cert.is_some() && self.client_ca_path.is_none() {
            errors.push(
                "tls.require_client_cert",
                "needs tls.client_ca_path (the CA that signs client certificates)",
            );
        }
        let mut files_ok = true;
        if let Some(path) = &self.cert_path {
            files_ok &= check(&mut errors, "tls.cert_path", path, certificates);
        }
        if let Some(path) = &self.key_path {
            files_ok &= check(&mut errors, "tls.key_path", path, private_key);
        }
        if let Some(path) = &self.client_ca_path {
            files_ok &= check(&mut errors, "tls.client_ca_path", path, certificates);
        }
        // The files parse one by one; whether the key fits the certificate (and the CA
        // bundle makes a verifier) only rustls can tell.
        if errors.is_empty()
            && files_ok
            && let Ok(Some(config)) = self.server_tls_config()
            && let Err(e) = tonic::transport::Server::builder().tls_config(config)
        {
            errors.push(
                "tls.key_path",
                format!(
                    "the certificate and key do not make a TLS identity: {}",
                    error_chain(&e)
                ),
            );
        }
        errors
    }

    /// tonic's server TLS configuration, or `None` when TLS is off.
    pub fn server_tls_config(&self) -> std::io::Result<Option<ServerTlsConfig>> {
        let (Some(cert), Some(key)) = (&self.cert_path, &self.key_path) else {
            return Ok(None);
        };
        let mut config = ServerTlsConfig::new().identity(Identity::from_pem(
            std::fs::read(cert)?,
            std::fs::read(key)?,
        ));
        if let Some(ca) = &self.client_ca_path {
            config = config
                .client_ca_root(Certificate::from_pem(std::fs::read(ca)?))
                .client_auth_optional(self.client_certs() == ClientCerts::Optional);
        }
        Ok(Some(config))
    }
}

/// Reads `path` and applies `parse`; records `key: rule` on failure.
fn check(
    errors: &mut FieldErrors,
    key: &str,
    path: &Path,
    parse: fn(&[u8]) -> Result<(), String>,
) -> bool {
    let outcome = std::fs::read(path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))
        .and_then(|bytes| parse(&bytes).map_err(|e| format!("{}: {e}", path.display())));
    match outcome {
        Ok(()) => true,
        Err(e) => {
            errors.push(key, e);
            false
        }
    }
}

fn certificates(pem: &[u8]) -> Result<(), String> {
    let certs = CertificateDer::pem_slice_iter(pem)
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| format!("not a PEM certificate file ({e})"))?;
    if certs.is_empty() {
        return Err("holds no PEM certificate (-----BEGIN CERTIFICATE-----)".into());
    }
    Ok(())
}

fn private_key(pem: &[u8]) -> Result<(), String> {
    PrivateKeyDer::from_pem_slice(pem)
        .map(|_| ())
        .map_err(|e| format!("holds no PEM private key (PKCS#8, PKCS#1 or SEC1): {e}"))
}

/// An error and its sources, `: `-separated: tonic's transport errors put the reason
/// (rustls's) in a source that their own message leaves out.
pub fn error_chain(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        let next = s.to_string();
        if !text.ends_with(&next) {
            text.push_str(": ");
            text.push_str(&next);
        }
        source = s.source();
    }
    text
}

#[cfg(test)]
mod tests {
    use crate::config::Overrides;
    use crate::config::tests::{errors_of, load};

    #[test]
    fn tls_paths_come_in_pairs_and_must_exist() {
        let errors = errors_of("[tls]\nkey_path = \"/nonexistent/key.pem\"\n", &[]);
        let text = errors.join("\n");
        assert!(
            text.contains("tls.cert_path: must be set together with tls.key_path"),
            "{text}"
        );
        assert!(
            text.contains("tls.key_path: cannot read /nonexistent/key.pem"),
            "{text}"
        );
        let errors = errors_of("[tls]\nrequire_client_cert = false\n", &[]);
        assert!(
            errors[0].starts_with("tls.require_client_cert: needs tls.client_ca_path"),
            "{errors:?}"
        );
        let errors = errors_of("[tls]\nclient_ca_path = \"/nonexistent/ca.pem\"\n", &[]);
        let text = errors.join("\n");
        assert!(
            text.contains("tls.client_ca_path: client certificates need TLS"),
            "{text}"
        );
        assert!(text.contains("tls.client_ca_path: cannot read"), "{text}");
        let c = load(None, &[], &Overrides::default()).unwrap();
        assert!(!c.tls.enabled());
    }
}
