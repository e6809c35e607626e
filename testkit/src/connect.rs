//! How a test client reaches a daemon: plaintext, or TLS trusting a CA (or none), with
//! or without a client certificate; and readiness as the health service's answer.

use std::net::SocketAddr;
use std::time::Duration;

use tokio_stream::StreamExt as _;
use tonic::transport::{Certificate, Channel, ClientTlsConfig, Endpoint, Identity};
use tonic_health::pb::HealthCheckRequest;
use tonic_health::pb::health_check_response::ServingStatus;
use tonic_health::pb::health_client::HealthClient;

use crate::certs::Pki;

/// How a test client reaches the daemon; the default is plaintext.
#[derive(Clone, Debug, Default)]
pub struct Connector {
    /// `Some`: TLS trusting this CA (PEM); `None`: plaintext (unless `tls_without_roots`).
    pub ca: Option<Vec<u8>>,
    /// TLS without any trusted root (the server's certificate cannot verify).
    pub tls_without_roots: bool,
    /// Client certificate and key (PEM).
    pub identity: Option<(Vec<u8>, Vec<u8>)>,
}

impl Connector {
    /// TLS trusting the CA of `pki`.
    pub fn tls(pki: &Pki) -> Self {
        Connector {
            ca: Some(read(&pki.ca)),
            ..Connector::default()
        }
    }

    /// The same, presenting the client certificate of `pki`.
    pub fn with_client_cert(mut self, pki: &Pki) -> Self {
        self.identity = Some((read(&pki.client_cert), read(&pki.client_key)));
        self
    }

    /// Whether it speaks TLS.
    pub fn is_tls(&self) -> bool {
        self.ca.is_some() || self.tls_without_roots
    }

    /// `http://ADDR` or `https://ADDR`.
    pub fn url(&self, addr: SocketAddr) -> String {
        let scheme = if self.is_tls() { "https" } else { "http" };
        format!("{scheme}://{addr}")
    }

    /// A connected channel (5 s to connect, 10 s per call), or why not.
    pub async fn channel(&self, addr: SocketAddr) -> Result<Channel, String> {
        let mut endpoint = Endpoint::from_shared(self.url(addr))
            .map_err(|e| format!("{e:?}"))?
            .connect_timeout(Duration::from_secs(5))
            .timeout(Duration::from_secs(10));
        if self.is_tls() {
            let mut tls = ClientTlsConfig::new().domain_name("localhost");
            if let Some(ca) = &self.ca {
                tls = tls.ca_certificate(Certificate::from_pem(ca));
            }
            if let Some((cert, key)) = &self.identity {
                tls = tls.identity(Identity::from_pem(cert, key));
            }
            endpoint = endpoint.tls_config(tls).map_err(|e| format!("{e:?}"))?;
        }
        endpoint.connect().await.map_err(|e| format!("{e:?}"))
    }

    /// Connects and asks health once; either failing is an error.
    pub async fn health(&self, addr: SocketAddr) -> Result<ServingStatus, String> {
        let channel = self.channel(addr).await?;
        let status = HealthClient::new(channel)
            .check(HealthCheckRequest {
                service: String::new(),
            })
            .await
            .map_err(|s| format!("{s:?}"))?
            .into_inner()
            .status;
        ServingStatus::try_from(status).map_err(|e| format!("{e:?}"))
    }

    /// Waits until the daemon at `addr` (already listening) says SERVING, watching its
    /// health service; panics with what it saw instead.
    pub async fn wait_serving(&self, addr: SocketAddr) {
        let channel = self
            .channel(addr)
            .await
            .unwrap_or_else(|e| panic!("cannot connect to ckcmd at {addr}: {e}"));
        let mut watch = HealthClient::new(channel)
            .watch(HealthCheckRequest {
                service: String::new(),
            })
            .await
            .unwrap_or_else(|s| panic!("ckcmd at {addr} has no health service: {s:?}"))
            .into_inner();
        let mut last = None;
        while let Some(answer) = watch.next().await {
            match answer {
                Ok(r) if r.status == ServingStatus::Serving as i32 => return,
                Ok(r) => last = Some(format!("{:?}", r.status)),
                Err(s) => last = Some(format!("{s:?}")),
            }
        }
        panic!("ckcmd at {addr} never reported SERVING (last: {last:?})");
    }
}

fn read(path: &std::path::Path) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()))
}
