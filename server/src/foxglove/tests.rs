//! The live view's options and its server's life: what it refuses to bind, and that
//! dropping it closes the port. (Its protocol is tested by a Python client against a
//! real ckcmd, tests/foxglove.)

use std::time::{Duration, Instant};

use super::*;
use crate::config::{DaemonConfig, Overrides};

fn config(listen: &str, allow_remote: bool) -> FoxgloveConfig {
    FoxgloveConfig {
        listen: listen.parse().expect("an address"),
        allow_remote,
        ..FoxgloveConfig::default()
    }
}

#[test]
fn a_non_loopback_address_is_refused_unless_allowed() {
    let refused = view_options(&config("0.0.0.0:8765", false)).unwrap_err();
    assert!(matches!(refused, FoxgloveError::RemoteRefused(_)));
    assert_eq!(
        refused.to_string(),
        "foxglove.listen: 0.0.0.0:8765 is not a loopback address and foxglove.allow_remote is false (the Foxglove protocol has no authentication)"
    );
    assert!(view_options(&config("192.168.1.20:8765", false)).is_err());
    let allowed = view_options(&config("0.0.0.0:8765", true)).unwrap();
    assert_eq!(allowed.listen, "0.0.0.0:8765".parse().unwrap());
    for loopback in ["127.0.0.1:0", "[::1]:8765", "127.0.0.2:9"] {
        assert!(view_options(&config(loopback, false)).is_ok(), "{loopback}");
    }
}

fn daemon(dir: &std::path::Path) -> Arc<Daemon> {
    let overrides = Overrides {
        data_dir: Some(dir.to_path_buf()),
        ..Overrides::default()
    };
    let config = DaemonConfig::load(None, std::iter::empty(), &overrides).expect("defaults");
    Daemon::new(config)
}

fn scratch(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("ckcm-foxglove-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[tokio::test]
async fn the_server_binds_a_free_port_names_its_rig_and_closes_it_when_dropped() {
    let dir = scratch("drop");
    let daemon = daemon(&dir);
    let disabled = FoxgloveConfig {
        enabled: false,
        ..FoxgloveConfig::default()
    };
    assert!(
        start(&disabled, Arc::clone(&daemon))
            .await
            .unwrap()
            .is_none()
    );

    let unknown = FoxgloveConfig {
        rig: Some("lab9".into()),
        ..config("127.0.0.1:0", false)
    };
    let err = start(&unknown, Arc::clone(&daemon)).await.unwrap_err();
    assert_eq!(
        err.to_string(),
        "foxglove.rig: `lab9` is not a configured rig"
    );

    let server = start(&config("127.0.0.1:0", false), Arc::clone(&daemon))
        .await
        .unwrap()
        .expect("enabled by default");
    let addr = server.addr();
    assert!(addr.ip().is_loopback() && addr.port() != 0);
    assert_eq!(server.view_rig(), "sim0");
    assert_eq!(server.stats(), FoxgloveStats::default());
    // The port is taken while it serves: a second server on it cannot bind.
    let clash = start(&config(&addr.to_string(), false), Arc::clone(&daemon)).await;
    let clash = clash.unwrap_err();
    assert_eq!(
        clash.to_string(),
        format!("cannot listen on foxglove.listen {addr}")
    );
    assert!(matches!(clash, FoxgloveError::Listen { .. }));
    tokio::net::TcpStream::connect(addr)
        .await
        .expect("it accepts");

    drop(server);
    // The SDK's accept task ends on its cancellation: wait (bounded) until the port
    // refuses, which is when it has closed its listener.
    let deadline = Instant::now() + Duration::from_secs(5);
    loop {
        match tokio::net::TcpStream::connect(addr).await {
            Err(e) if e.kind() == std::io::ErrorKind::ConnectionRefused => break,
            _ if Instant::now() > deadline => panic!("{addr} still accepts 5 s after the drop"),
            _ => tokio::time::sleep(Duration::from_millis(10)).await,
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
