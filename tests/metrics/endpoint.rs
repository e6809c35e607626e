//! The HTTP endpoint itself: GET and HEAD of /metrics, 404 elsewhere, 405 for other
//! methods, an oversized request head refused, connections beyond the limit served once
//! a slot frees; and `promtool check metrics` (Prometheus's own linter) on the
//! exposition of a daemon that has run and refused calls.

use std::io::Write as _;
use std::process::{Command, Stdio};

use ckcm_proto::v1 as pb;
use ckcm_testkit::exposition::Exposition;
use ckcm_testkit::{grpc, http};
use tokio::io::AsyncWriteExt as _;

use super::{daemon, start, until_ended};

const TEXT_FORMAT: &str = "text/plain; version=0.0.4; charset=utf-8";

#[tokio::test]
async fn get_and_head_serve_the_exposition_and_nothing_else_is_served() {
    let (_daemon, _ch, metrics) = daemon("metrics-http", "").await;
    let get = http::request(metrics, "GET", "/metrics", &[])
        .await
        .unwrap();
    assert_eq!(get.status, 200);
    assert_eq!(get.header("content-type"), Some(TEXT_FORMAT));
    let text = get.text();
    Exposition::parse(&text).unwrap();
    assert!(
        text.contains("ckcm_runs_started_total{rig=\"sim0\"} 0"),
        "{text}"
    );

    let head = http::request(metrics, "HEAD", "/metrics", &[])
        .await
        .unwrap();
    assert_eq!(head.status, 200);
    assert_eq!(head.header("content-type"), Some(TEXT_FORMAT));
    assert!(head.body.is_empty(), "HEAD has no body");
    let length: usize = head.header("content-length").unwrap().parse().unwrap();
    assert!(length > 1000, "{length}");

    for path in [
        "/",
        "/metrics/",
        "/metrics/x",
        "/api/v1/query",
        "/favicon.ico",
    ] {
        let r = http::request(metrics, "GET", path, &[]).await.unwrap();
        assert_eq!(r.status, 404, "{path}");
        assert!(r.text().contains("/metrics"), "{path}: {}", r.text());
    }
    for method in ["POST", "PUT", "DELETE", "PATCH", "OPTIONS"] {
        let r = http::request(metrics, method, "/metrics", &["Content-Length: 0"])
            .await
            .unwrap();
        assert_eq!(r.status, 405, "{method}");
        assert_eq!(r.header("allow"), Some("GET, HEAD"), "{method}");
    }
    // A query string is not part of the path.
    let r = http::request(metrics, "GET", "/metrics?x=1", &[])
        .await
        .unwrap();
    assert_eq!(r.status, 200);
}

#[tokio::test]
async fn an_oversized_request_head_is_refused_and_the_endpoint_still_serves() {
    let (_daemon, _ch, metrics) = daemon("metrics-head", "").await;
    let huge = format!("X-Padding: {}", "a".repeat(64 * 1024));
    // hyper answers 431 and closes once the head outgrows its 8 KiB buffer; the close,
    // with the rest of our head unread, may reset the connection before we read it.
    if let Ok(r) = http::request(metrics, "GET", "/metrics", &[&huge]).await {
        assert_eq!(r.status, 431, "{}", r.text());
        assert_eq!(r.header("connection"), Some("close"));
    }
    http::get_ok(metrics, "/metrics").await;
}

#[tokio::test]
async fn a_scraper_beyond_the_connection_limit_is_served_once_a_slot_frees() {
    let (_daemon, _ch, metrics) = daemon("metrics-slots", "").await;
    // Every slot held by a client that sent half a request head.
    let mut idle = Vec::new();
    for _ in 0..ckcm_server::metrics::http::MAX_CONNECTIONS {
        let mut s = tokio::net::TcpStream::connect(metrics).await.unwrap();
        s.write_all(b"GET /metrics HTTP/1.1\r\nHost: x\r\n")
            .await
            .unwrap();
        idle.push(s);
    }
    let waiting = tokio::spawn(async move { http::request(metrics, "GET", "/metrics", &[]).await });
    // One slow client gives up: its slot goes to the one waiting in the accept queue.
    drop(idle.pop());
    let served = waiting.await.unwrap().expect("served once a slot freed");
    assert_eq!(served.status, 200);
}

/// `promtool check metrics` on `text`: its exit status and what it said.
fn promtool(text: &str) -> (bool, String) {
    let mut child = Command::new(crate::prometheus_tool("promtool"))
        .args(["check", "metrics"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| {
            panic!("promtool cannot run ({e}): `scripts/test --setup-only` installs it")
        });
    child
        .stdin
        .take()
        .unwrap()
        .write_all(text.as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    let said = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    (out.status.success(), said)
}

#[tokio::test]
async fn promtool_finds_nothing_to_fault_in_the_exposition() {
    let (_daemon, ch, metrics) = daemon("metrics-promtool", "").await;
    let run = start(&ch, "sim0", 0.2, pb::Clock::Accelerated).await;
    grpc::wait_run(&ch, &run.id).await;
    grpc::get_run(&ch, "no-such-run").await.unwrap_err();
    until_ended(metrics, "sim0", 1.0).await;
    let text = http::get_ok(metrics, "/metrics").await;
    assert!(text.contains("ckcm_rpc_duration_seconds_bucket"), "{text}");
    let (ok, said) = promtool(&text);
    assert!(ok && said.trim().is_empty(), "promtool: {said}");
    // The linter is real: a counter without its _total suffix is faulted.
    let (ok, said) = promtool("# HELP bad a counter\n# TYPE bad counter\nbad 1\n");
    assert!(
        !ok || !said.trim().is_empty(),
        "promtool let a bad name through"
    );
}

#[tokio::test]
async fn a_client_that_never_finishes_its_request_head_is_disconnected() {
    use tokio::io::AsyncReadExt as _;
    let (_daemon, _ch, metrics) = daemon("metrics-slowloris", "").await;
    let mut slow = tokio::net::TcpStream::connect(metrics).await.unwrap();
    slow.write_all(b"GET /metrics HTTP/1.1\r\nHost: x\r\n")
        .await
        .unwrap();
    // The server gives up on the head (a 408, or just the close) within its timeout.
    let within = ckcm_server::metrics::http::HEAD_TIMEOUT * 3;
    let mut answer = Vec::new();
    let read = tokio::time::timeout(within, slow.read_to_end(&mut answer)).await;
    // Ok (closed) or a reset: either way the connection and its slot are gone.
    let _closed = read.unwrap_or_else(|_| panic!("still open after {within:?}"));
    let text = String::from_utf8_lossy(&answer);
    assert!(
        text.is_empty() || text.starts_with("HTTP/1.1 408"),
        "{text}"
    );
}
