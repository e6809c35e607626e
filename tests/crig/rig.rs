//! The C99 reference rig as a child process: compiled from plant-sim/rig-c with the
//! system C compiler into a scratch directory, started on an ephemeral loopback port,
//! ready once it prints its `listening on` line; its event lines read as they come.

use std::collections::HashMap;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};

use ckcm_testkit::ScratchDir;

/// The C sources, and the flags the Makefile uses.
const SOURCES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../plant-sim/rig-c");
const CFLAGS: &[&str] = &[
    "-std=c99",
    "-Wall",
    "-Wextra",
    "-Werror",
    "-pedantic",
    "-O2",
];

/// How long the rig may take to say something expected (a bound on failure, not a wait).
pub const LINE_TIMEOUT: Duration = Duration::from_secs(10);

/// Compiles the rig into `dir` and returns the binary's path.
pub fn build(dir: &Path) -> PathBuf {
    let compiler = std::env::var("CC").unwrap_or_else(|_| "cc".to_owned());
    let out = dir.join("ckcm_rig");
    let src = Path::new(SOURCES);
    let result = Command::new(&compiler)
        .args(CFLAGS)
        .arg("-o")
        .arg(&out)
        .arg(src.join("ckcm_rig.c"))
        .arg(src.join("rig_core.c"))
        .arg("-lm")
        .output();
    let output = match result {
        Ok(output) => output,
        Err(e) => panic!(
            "no C compiler: running `{compiler}` failed ({e}); install one (apt-get install gcc) or set CC"
        ),
    };
    assert!(
        output.status.success(),
        "the C rig does not compile with {compiler} {}:\n{}",
        CFLAGS.join(" "),
        String::from_utf8_lossy(&output.stderr)
    );
    out
}

/// A running C rig.
pub struct CRig {
    child: Child,
    lines: Receiver<String>,
    /// Every line read so far.
    pub log: Vec<String>,
    /// Where it listens.
    pub addr: SocketAddr,
    _dir: ScratchDir,
}

impl CRig {
    /// Builds and starts the rig with `args` (after `--port 0 --bind 127.0.0.1`).
    pub fn start(name: &str, args: &[&str]) -> CRig {
        let dir = ScratchDir::new(name);
        let binary = build(dir.path());
        let mut child = Command::new(&binary)
            .args(["--port", "0", "--bind", "127.0.0.1"])
            .args(args)
            .stdout(Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {}: {e}", binary.display()));
        let stdout = child.stdout.take().expect("piped stdout");
        let lines = ckcm_testkit::child_lines::lines_of(stdout);
        let mut rig = CRig {
            child,
            lines,
            log: Vec::new(),
            addr: "127.0.0.1:0".parse().unwrap(),
            _dir: dir,
        };
        let ready = rig.expect_line("ckcm_rig listening on ");
        let addr = ready["ckcm_rig listening on ".len()..]
            .split_whitespace()
            .next()
            .unwrap_or_default();
        rig.addr = addr
            .parse()
            .unwrap_or_else(|e| panic!("readiness line {ready:?}: bad address: {e}"));
        rig
    }

    /// The process id.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// Reads lines until one starts with `prefix`; panics after [`LINE_TIMEOUT`].
    pub fn expect_line(&mut self, prefix: &str) -> String {
        if let Some(line) = self.log.iter().find(|l| l.starts_with(prefix)) {
            return line.clone();
        }
        let deadline = Instant::now() + LINE_TIMEOUT;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.lines.recv_timeout(left) {
                Ok(line) => {
                    self.log.push(line.clone());
                    if line.starts_with(prefix) {
                        return line;
                    }
                }
                Err(RecvTimeoutError::Timeout) => {
                    panic!(
                        "the C rig printed no line starting {prefix:?}; so far: {:#?}",
                        self.log
                    )
                }
                Err(RecvTimeoutError::Disconnected) => panic!(
                    "the C rig ended without a line starting {prefix:?}; so far: {:#?}",
                    self.log
                ),
            }
        }
    }

    /// Whether the process is still running.
    pub fn is_running(&mut self) -> bool {
        matches!(self.child.try_wait(), Ok(None))
    }

    /// SIGTERM, then its exit status must be 0; returns its final counters.
    pub fn terminate(&mut self) -> HashMap<String, String> {
        let status = Command::new("kill")
            .args(["-TERM", &self.pid().to_string()])
            .status()
            .expect("kill");
        assert!(status.success());
        let line = self.expect_line("ckcm_rig counters ");
        let exit = self.child.wait().expect("wait for the rig");
        assert_eq!(exit.code(), Some(0), "the C rig exits 0 on SIGTERM");
        fields(&line)
    }
}

impl Drop for CRig {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The `key=value` words of an event line.
pub fn fields(line: &str) -> HashMap<String, String> {
    line.split_whitespace()
        .filter_map(|w| w.split_once('='))
        .map(|(k, v)| (k.to_owned(), v.to_owned()))
        .collect()
}
