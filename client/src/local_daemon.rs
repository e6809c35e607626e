//! A private ckcmd for one command: `ckcmctl paper` starts the daemon found next to its
//! own binary on an ephemeral loopback port when no `--server` is given and none answers,
//! and stops it gracefully (closing its standard input) when the command ends.

use std::path::PathBuf;
use std::process::Stdio;

use tokio::io::{AsyncBufReadExt as _, BufReader};
use tokio::process::{Child, Command};

/// A ckcmd child serving on loopback, with its own data directory.
pub struct LocalDaemon {
    child: Child,
    /// `http://127.0.0.1:PORT`.
    pub url: String,
    data_dir: PathBuf,
}

/// Where ckcmd is expected: next to this ckcmctl.
pub fn ckcmd_path() -> Result<PathBuf, String> {
    let exe = std::env::current_exe().map_err(|e| format!("cannot locate ckcmctl: {e}"))?;
    Ok(exe.with_file_name("ckcmd"))
}

impl LocalDaemon {
    /// Starts ckcmd on 127.0.0.1:0 and returns once it has printed its address.
    pub async fn start() -> Result<Self, String> {
        let path = ckcmd_path()?;
        if !path.exists() {
            return Err(format!(
                "no ckcmd next to ckcmctl ({}): build it with `cargo build --release` or pass --server",
                path.display()
            ));
        }
        let data_dir =
            std::env::temp_dir().join(format!("ckcmctl-local-ckcmd-{}", std::process::id()));
        let mut child = Command::new(&path)
            .args([
                "--listen",
                "127.0.0.1:0",
                "--exit-on-stdin-eof",
                "--data-dir",
            ])
            .arg(&data_dir)
            .env("RUST_LOG", "warn")
            // A private daemon for one command has no dashboards, and must not take the
            // default /metrics and Foxglove ports of a lab daemon on the same machine.
            .env("CKCM__METRICS__ENABLED", "false")
            .env("CKCM__FOXGLOVE__ENABLED", "false")
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .kill_on_drop(true)
            .spawn()
            .map_err(|e| format!("cannot start {}: {e}", path.display()))?;
        let stdout = child
            .stdout
            .take()
            .ok_or_else(|| "ckcmd's output is not piped".to_owned())?;
        let mut line = String::new();
        BufReader::new(stdout)
            .read_line(&mut line)
            .await
            .map_err(|e| format!("cannot read ckcmd's address: {e}"))?;
        // ckcm_server::READINESS_PREFIX, spelled again: ckcmctl speaks only the proto.
        let Some(addr) = line.trim().strip_prefix("ckcmd listening on ") else {
            let status = child.wait().await.ok();
            return Err(format!(
                "{} did not start (exit {status:?}; its messages are above)",
                path.display()
            ));
        };
        Ok(Self {
            url: format!("http://{addr}"),
            child,
            data_dir,
        })
    }

    /// Closes ckcmd's standard input, so it stops every run, closes the recordings and
    /// exits; then removes its data directory.
    pub async fn stop(mut self) {
        drop(self.child.stdin.take());
        let _ = self.child.wait().await;
        let _ = std::fs::remove_dir_all(&self.data_dir);
    }
}
