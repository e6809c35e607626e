//! TLS: served to clients that trust the CA, refused otherwise; client certificates
//! required or optional as configured.

use std::path::Path;

use ckcm_proto::v1 as pb;
use ckcm_testkit::{Connector, ScratchDir, certs};
use pb::rig_service_client::RigServiceClient;
use tonic::Code;
use tonic::service::interceptor::InterceptedService;
use tonic_health::pb::health_check_response::ServingStatus;

use crate::calls::call;
use crate::{As, TOKENS_TOML, daemon};

fn tls_toml(pki: &certs::Pki, client_ca: Option<(&Path, Option<bool>)>) -> String {
    let mut text = format!(
        "[tls]\ncert_path = {:?}\nkey_path = {:?}\n",
        pki.server_cert, pki.server_key
    );
    if let Some((ca, require)) = client_ca {
        text += &format!("client_ca_path = {ca:?}\n");
        if let Some(require) = require {
            text += &format!("require_client_cert = {require}\n");
        }
    }
    text
}

#[tokio::test]
async fn tls_serves_clients_that_trust_the_ca_and_refuses_plaintext() {
    let dir = ScratchDir::new("tls-pki");
    let pki = certs::generate(dir.path());
    let config = format!("{}{TOKENS_TOML}", tls_toml(&pki, None));
    let with_ca = Connector::tls(&pki);
    let daemon = daemon("tls", &config, &with_ca).await;
    let addr = daemon.addr();

    // The handshake succeeds with the CA, and tokens still apply over TLS.
    let channel = daemon.channel().await;
    let viewer = InterceptedService::new(channel.clone(), As::Viewer.header());
    let rigs = RigServiceClient::new(viewer.clone())
        .list_rigs(pb::ListRigsRequest {})
        .await
        .unwrap()
        .into_inner()
        .rigs;
    assert_eq!(rigs.len(), 1);
    let denied = call("RunService", "StopRun", 0, viewer).await.unwrap_err();
    assert_eq!(denied.code(), Code::PermissionDenied);

    // A client that does not trust the CA, or one that trusts another CA, fails.
    let no_roots = Connector {
        tls_without_roots: true,
        ..Connector::default()
    };
    assert!(no_roots.health(addr).await.is_err());
    let other = Connector {
        ca: Some(std::fs::read(&pki.other_ca).unwrap()),
        ..Connector::default()
    };
    let err = other.health(addr).await.unwrap_err();
    assert!(
        err.contains("UnknownIssuer") || err.contains("certificate"),
        "{err}"
    );
    // Plaintext against the TLS port fails.
    assert!(Connector::default().health(addr).await.is_err());
}

#[tokio::test]
async fn client_certificates_are_required_or_optional_as_configured() {
    let dir = ScratchDir::new("mtls-pki");
    let pki = certs::generate(dir.path());
    let with_cert = Connector::tls(&pki).with_client_cert(&pki);
    let without_cert = Connector::tls(&pki);

    // Required (the default once client_ca_path is set).
    let config = tls_toml(&pki, Some((&pki.ca, None)));
    let daemon = daemon("mtls", &config, &with_cert).await;
    let addr = daemon.addr();
    assert_eq!(with_cert.health(addr).await, Ok(ServingStatus::Serving));
    assert!(
        without_cert.health(addr).await.is_err(),
        "a client without a certificate got in"
    );
    // A certificate from a CA the daemon does not trust is refused too.
    let foreign = ScratchDir::new("mtls-foreign");
    let foreign_pki = certs::generate(foreign.path());
    let foreign_cert = Connector::tls(&pki).with_client_cert(&foreign_pki);
    assert!(foreign_cert.health(addr).await.is_err());
    drop(daemon);

    // Optional: both get in.
    let config = tls_toml(&pki, Some((&pki.ca, Some(false))));
    let daemon = crate::daemon("mtls-optional", &config, &without_cert).await;
    let addr = daemon.addr();
    assert_eq!(without_cert.health(addr).await, Ok(ServingStatus::Serving));
    assert_eq!(with_cert.health(addr).await, Ok(ServingStatus::Serving));
}
