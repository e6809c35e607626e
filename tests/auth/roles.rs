//! Tokens and roles on every RPC, typed and swept from the descriptor sets; open
//! health; no tokens on loopback; the message size limit.

use ckcm_proto::v1 as pb;
use ckcm_testkit::Connector;
use pb::rig_service_client::RigServiceClient;
use pb::safety_service_client::SafetyServiceClient;
use tonic::Code;
use tonic::service::interceptor::InterceptedService;
use tonic_health::pb::HealthCheckRequest;
use tonic_health::pb::health_check_response::ServingStatus;
use tonic_health::pb::health_client::HealthClient;

use crate::calls::{Method, call, documented_needs, methods, raw_call};
use crate::{As, RPCS, TOKENS_TOML, daemon, judge};

#[tokio::test]
async fn every_rpc_of_every_service_checks_token_and_role() {
    let daemon = daemon("table", TOKENS_TOML, &Connector::default()).await;
    let channel = daemon.channel().await;
    let mut wrong = Vec::new();
    let mut checked = 0;
    for (i, (service, method, needs)) in RPCS.iter().enumerate() {
        let variant = usize::from(i >= 15);
        let path = format!("/ckcm.v1.{service}/{method}");
        for who in As::ALL {
            let ch = InterceptedService::new(channel.clone(), who.header());
            let outcome = call(service, method, variant, ch).await;
            wrong.extend(judge(&path, *needs, who, &outcome));
            checked += 1;
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
    assert_eq!(checked, RPCS.len() * 4);

    // The records name the authenticated caller, whatever the request says.
    let ch = InterceptedService::new(channel.clone(), As::Operator.header());
    let lease = SafetyServiceClient::new(ch)
        .acquire_lease(pb::AcquireLeaseRequest {
            rig_id: "sim0".into(),
            holder: "someone-else".into(),
            ..Default::default()
        })
        .await
        .unwrap()
        .into_inner();
    assert_eq!(lease.holder, "alice");

    // Health is open: no token, a bad one, a good one.
    for who in As::ALL {
        let ch = InterceptedService::new(channel.clone(), who.header());
        let status = HealthClient::new(ch)
            .check(HealthCheckRequest {
                service: "ckcm.v1.RunService".into(),
            })
            .await
            .unwrap_or_else(|s| panic!("health as {who:?}: {s:?}"))
            .into_inner()
            .status;
        assert_eq!(status, ServingStatus::Serving as i32);
    }
}

#[tokio::test]
async fn every_method_the_daemon_serves_is_default_deny_for_non_readers() {
    let daemon = daemon("sweep", TOKENS_TOML, &Connector::default()).await;
    let channel = daemon.channel().await;
    let mut all = methods(ckcm_proto::FILE_DESCRIPTOR_SET);
    let known: Vec<String> = RPCS
        .iter()
        .map(|(s, m, _)| format!("/ckcm.v1.{s}/{m}"))
        .collect();
    for m in &all {
        // The typed table must keep up with the API (future RPCs are swept below too).
        if !known.contains(&m.path) {
            eprintln!(
                "note: {} has no typed row in RPCS; swept generically",
                m.path
            );
        }
    }
    assert!(all.len() >= 15, "{} methods", all.len());
    all.extend(methods(tonic_health::pb::FILE_DESCRIPTOR_SET));
    for path in [
        "/grpc.reflection.v1.ServerReflection/ServerReflectionInfo",
        "/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo",
    ] {
        all.push(Method {
            path: path.into(),
            client_streaming: true,
            server_streaming: true,
        });
    }
    // An RPC no service has yet: refused before routing, as an operator's.
    all.push(Method {
        path: "/ckcm.v1.RigService/EStopEverything".into(),
        client_streaming: false,
        server_streaming: false,
    });
    let mut wrong = Vec::new();
    for m in &all {
        for who in As::ALL {
            let ch = InterceptedService::new(channel.clone(), who.header());
            let outcome = raw_call(ch, m).await;
            match documented_needs(&m.path) {
                Some(needs) => wrong.extend(judge(&m.path, needs, who, &outcome)),
                None => {
                    if let Err(s) = &outcome {
                        wrong.push(format!("{} as {who:?} is open: got {s:?}", m.path));
                    }
                }
            }
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

#[tokio::test]
async fn without_tokens_every_call_is_allowed_on_loopback() {
    let daemon = daemon("open", "", &Connector::default()).await;
    let channel = daemon.channel().await;
    for (i, (service, method, needs)) in RPCS.iter().enumerate() {
        let path = format!("/ckcm.v1.{service}/{method}");
        let ch = InterceptedService::new(channel.clone(), As::NoToken.header());
        let outcome = call(service, method, usize::from(i >= 15), ch).await;
        let failure = judge(&path, *needs, As::Operator, &outcome);
        assert!(failure.is_none(), "{failure:?}");
    }
}

#[tokio::test]
async fn oversized_requests_are_refused_by_max_message_bytes() {
    let config = format!("[server]\nmax_message_bytes = 1024\n{TOKENS_TOML}");
    let daemon = daemon("size", &config, &Connector::default()).await;
    let channel = daemon.channel().await;
    let ch = InterceptedService::new(channel, As::Viewer.header());
    let get = |len: usize| {
        let mut client = RigServiceClient::new(ch.clone());
        async move {
            client
                .get_rig(pb::GetRigRequest {
                    rig_id: "r".repeat(len),
                })
                .await
                .map(drop)
        }
    };
    // Under the limit the handler answers: a 900-byte id breaks the id rule (≤ 128 bytes).
    let small = get(900).await.unwrap_err();
    assert_eq!(small.code(), Code::InvalidArgument, "{small:?}");
    assert!(small.message().starts_with("rig_id: "), "{small:?}");
    let big = get(2000).await.unwrap_err();
    assert!(
        matches!(big.code(), Code::ResourceExhausted | Code::OutOfRange),
        "{big:?}"
    );
    assert!(big.message().contains("too large"), "{big:?}");
}
