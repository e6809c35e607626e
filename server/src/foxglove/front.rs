//! The live view's public listener, in front of the SDK's server: it also accepts the
//! protocol's original subprotocol name, `foxglove.websocket.v1` (the specification's,
//! offered alone by ws-protocol clients and older apps), which the SDK refuses, by
//! naming it `foxglove.sdk.v1` (the same messages) on the way in and back on the way
//! out. Past the handshake it copies bytes both ways; viewer sockets get TCP_NODELAY,
//! and the SDK's frames are acknowledged at once (TCP_QUICKACK), since it keeps Nagle on.

use std::io;
use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

use tokio::io::{AsyncRead, AsyncReadExt as _, AsyncWriteExt as _};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::Semaphore;
use tokio::task::JoinHandle;

/// The subprotocol name of the protocol's specification (foxglove/ws-protocol).
pub const LEGACY_SUBPROTOCOL: &str = "foxglove.websocket.v1";
/// The SDK's name for the same protocol, with inline schemas.
const SDK_SUBPROTOCOL: &str = "foxglove.sdk.v1";
/// The SDK's newer variant (a schema table per connection).
const SDK_SUBPROTOCOL_1_1: &str = "foxglove.sdk.v1.1";
/// Longest handshake head read, bytes (a browser's is under 1 KiB).
const MAX_HEAD_BYTES: usize = 16 * 1024;
/// How long a connection may take to send its handshake head.
const HEAD_TIMEOUT: Duration = Duration::from_secs(10);
/// Viewer connections at once; more are closed at accept.
pub const MAX_CONNECTIONS: usize = 256;

/// The public listener; stops accepting when dropped (open connections end with the
/// SDK's server).
#[derive(Debug)]
pub struct Front {
    addr: SocketAddr,
    accept: JoinHandle<()>,
}

impl Front {
    /// Binds `listen` and forwards every connection to the SDK's server at `upstream`.
    pub async fn bind(listen: SocketAddr, upstream: SocketAddr) -> io::Result<Front> {
        let listener = TcpListener::bind(listen).await?;
        let addr = listener.local_addr()?;
        let slots = Arc::new(Semaphore::new(MAX_CONNECTIONS));
        let accept = tokio::spawn(async move {
            loop {
                let Ok((viewer, peer)) = listener.accept().await else {
                    continue;
                };
                let Ok(slot) = Arc::clone(&slots).try_acquire_owned() else {
                    tracing::warn!(%peer, max = MAX_CONNECTIONS, "foxglove: too many viewers; connection closed");
                    continue;
                };
                tokio::spawn(async move {
                    if let Err(e) = forward(viewer, upstream).await {
                        tracing::debug!(%peer, error = %e, "foxglove viewer connection ended");
                    }
                    drop(slot);
                });
            }
        });
        Ok(Front { addr, accept })
    }

    /// Where it listens.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }
}

impl Drop for Front {
    fn drop(&mut self) {
        self.accept.abort();
    }
}

/// One viewer: its handshake (renamed if it offers only the legacy name), the SDK's
/// answer (renamed back), then bytes both ways until either side closes.
async fn forward(mut viewer: TcpStream, upstream: SocketAddr) -> io::Result<()> {
    viewer.set_nodelay(true)?;
    let (request, early) = read_head(&mut viewer).await?;
    let (request, legacy) = rename_offer(&request);
    let mut sdk = TcpStream::connect(upstream).await?;
    sdk.set_nodelay(true)?;
    sdk.write_all(&request).await?;
    sdk.write_all(&early).await?;
    let (response, early) = read_head(&mut sdk).await?;
    let response = if legacy {
        rename_answer(&response)
    } else {
        response
    };
    viewer.write_all(&response).await?;
    viewer.write_all(&early).await?;
    let (mut from_viewer, mut to_viewer) = viewer.into_split();
    let (mut from_sdk, mut to_sdk) = sdk.into_split();
    let upstream = tokio::io::copy(&mut from_viewer, &mut to_sdk);
    let downstream = async {
        let mut chunk = vec![0u8; 64 * 1024];
        loop {
            let n = from_sdk.read(&mut chunk).await?;
            if n == 0 {
                return Ok::<(), io::Error>(());
            }
            // The SDK leaves Nagle on: acknowledging at once lets it send the next
            // frame now, not after a delayed ACK (up to 40 ms).
            from_sdk.as_ref().set_quickack(true)?;
            to_viewer.write_all(&chunk[..n]).await?;
        }
    };
    // Either side closing ends the connection; dropping the halves closes both sockets.
    tokio::select! {
        copied = upstream => copied.map(drop),
        copied = downstream => copied,
    }
}

/// An HTTP head up to and including its blank line, and whatever came after it.
async fn read_head(stream: &mut (impl AsyncRead + Unpin)) -> io::Result<(Vec<u8>, Vec<u8>)> {
    let read = async {
        let mut buf = Vec::with_capacity(1024);
        let mut chunk = [0u8; 2048];
        loop {
            let n = stream.read(&mut chunk).await?;
            if n == 0 {
                return Err(io::Error::new(
                    io::ErrorKind::UnexpectedEof,
                    "closed in the handshake",
                ));
            }
            buf.extend_from_slice(&chunk[..n]);
            if let Some(end) = buf.windows(4).position(|w| w == b"\r\n\r\n") {
                let rest = buf.split_off(end + 4);
                return Ok((buf, rest));
            }
            if buf.len() > MAX_HEAD_BYTES {
                return Err(io::Error::new(
                    io::ErrorKind::InvalidData,
                    "handshake head too long",
                ));
            }
        }
    };
    tokio::time::timeout(HEAD_TIMEOUT, read)
        .await
        .map_err(|_| io::Error::new(io::ErrorKind::TimedOut, "no handshake in time"))?
}

/// Whether `line` is a `Sec-WebSocket-Protocol` header; its value if so.
fn protocol_header(line: &str) -> Option<&str> {
    let (name, value) = line.split_once(':')?;
    name.trim()
        .eq_ignore_ascii_case("sec-websocket-protocol")
        .then_some(value)
}

/// The request with the legacy name offered as the SDK's, when the viewer offers the
/// legacy name and neither of the SDK's; and whether it was renamed.
pub fn rename_offer(head: &[u8]) -> (Vec<u8>, bool) {
    let Ok(text) = std::str::from_utf8(head) else {
        return (head.to_vec(), false);
    };
    let offered: Vec<&str> = text
        .split("\r\n")
        .filter_map(protocol_header)
        .flat_map(|v| v.split(','))
        .map(str::trim)
        .collect();
    let sdk = offered
        .iter()
        .any(|p| *p == SDK_SUBPROTOCOL || *p == SDK_SUBPROTOCOL_1_1);
    if sdk || !offered.contains(&LEGACY_SUBPROTOCOL) {
        return (head.to_vec(), false);
    }
    let renamed = text
        .split("\r\n")
        .map(|line| match protocol_header(line) {
            Some(value) => {
                let name = &line[..line.len() - value.len() - 1];
                let value: Vec<&str> = value
                    .split(',')
                    .map(str::trim)
                    .map(|p| {
                        if p == LEGACY_SUBPROTOCOL {
                            SDK_SUBPROTOCOL
                        } else {
                            p
                        }
                    })
                    .collect();
                format!("{name}: {}", value.join(", "))
            }
            None => line.to_owned(),
        })
        .collect::<Vec<_>>()
        .join("\r\n");
    (renamed.into_bytes(), true)
}

/// The SDK's answer with the subprotocol it chose named as the viewer asked.
pub fn rename_answer(head: &[u8]) -> Vec<u8> {
    let Ok(text) = std::str::from_utf8(head) else {
        return head.to_vec();
    };
    text.split("\r\n")
        .map(|line| match protocol_header(line) {
            Some(value) if value.trim() == SDK_SUBPROTOCOL => {
                let name = &line[..line.len() - value.len() - 1];
                format!("{name}: {LEGACY_SUBPROTOCOL}")
            }
            _ => line.to_owned(),
        })
        .collect::<Vec<_>>()
        .join("\r\n")
        .into_bytes()
}

#[cfg(test)]
mod tests {
    use super::*;

    const REQUEST: &str = "GET / HTTP/1.1\r\nHost: 127.0.0.1:8765\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n";

    fn request(protocols: &str) -> Vec<u8> {
        format!("{REQUEST}Sec-WebSocket-Protocol: {protocols}\r\n\r\n").into_bytes()
    }

    #[test]
    fn the_legacy_name_alone_is_offered_as_the_sdk_name_and_answered_back() {
        let (renamed, legacy) = rename_offer(&request("foxglove.websocket.v1"));
        assert!(legacy);
        let text = String::from_utf8(renamed).unwrap();
        assert!(
            text.ends_with("Sec-WebSocket-Protocol: foxglove.sdk.v1\r\n\r\n"),
            "{text:?}"
        );
        assert!(text.starts_with(REQUEST), "the other headers are untouched");
        let answer = b"HTTP/1.1 101 Switching Protocols\r\nupgrade: websocket\r\nsec-websocket-protocol: foxglove.sdk.v1\r\n\r\n";
        assert_eq!(
            String::from_utf8(rename_answer(answer)).unwrap(),
            "HTTP/1.1 101 Switching Protocols\r\nupgrade: websocket\r\nsec-websocket-protocol: foxglove.websocket.v1\r\n\r\n"
        );
    }

    #[test]
    fn an_offer_the_sdk_understands_is_passed_unchanged() {
        for offer in [
            "foxglove.sdk.v1",
            "foxglove.sdk.v1.1, foxglove.websocket.v1",
            "foxglove.websocket.v1, foxglove.sdk.v1",
            "something.else",
        ] {
            let head = request(offer);
            assert_eq!(rename_offer(&head), (head.clone(), false), "{offer}");
        }
        let none = format!("{REQUEST}\r\n").into_bytes();
        assert_eq!(rename_offer(&none), (none.clone(), false));
    }

    #[test]
    fn the_legacy_name_is_found_among_others_and_in_any_header_case() {
        let head = format!("{REQUEST}sec-websocket-protocol: other, foxglove.websocket.v1\r\n\r\n");
        let (renamed, legacy) = rename_offer(head.as_bytes());
        assert!(legacy);
        assert!(
            String::from_utf8(renamed)
                .unwrap()
                .contains("sec-websocket-protocol: other, foxglove.sdk.v1\r\n"),
        );
    }
}
