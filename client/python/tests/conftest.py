"""The fixtures of the suite: a real ckcmd per test, started on an ephemeral port with
its own data dir, health-checked, and stopped when the test ends.

The binary is env CKCMD or `<repo>/target/release/ckcmd` (build it with `cargo build
--release -p ckcm-server`). The daemon runs with `--exit-on-stdin-eof`, so it cannot
outlive the test process: its standard input is a pipe this process holds.
"""

from __future__ import annotations

import os
import pathlib
import selectors
import subprocess
import threading
import time
from collections.abc import Iterator

import grpc
import pytest
from grpc_health.v1 import health_pb2, health_pb2_grpc

import ckcm

REPO = pathlib.Path(__file__).resolve().parents[3]
READY = "ckcmd listening on "
START_DEADLINE_S = 30.0


def ckcmd_binary() -> pathlib.Path:
    """The daemon under test, or a failure that says how to get it."""
    path = pathlib.Path(os.environ.get("CKCMD") or REPO / "target" / "release" / "ckcmd")
    if not path.is_file() or not os.access(path, os.X_OK):
        pytest.fail(
            f"no ckcmd binary at {path}: build it with `cargo build --release -p ckcm-server` or set CKCMD to one",
            pytrace=False,
        )
    return path


class Daemon:
    """A running ckcmd: `url`, `data_dir`, its log, and `stop()`."""

    def __init__(self, tmp: pathlib.Path, config: str | None = None, env: dict[str, str] | None = None) -> None:
        self.data_dir = tmp / "data"
        self.log_path = tmp / "ckcmd.log"
        args = [str(ckcmd_binary()), "--listen", "127.0.0.1:0", "--data-dir", str(self.data_dir), "--exit-on-stdin-eof"]
        if config is not None:
            config_path = tmp / "ckcmd.toml"
            config_path.write_text(config)
            args += ["--config", str(config_path)]
        # Only this daemon's own settings: nothing a developer's shell exports leaks in.
        environment = {k: v for k, v in os.environ.items() if not k.startswith("CKCM")}
        environment.update(env or {})
        self._log = open(self.log_path, "wb")
        self.process = subprocess.Popen(
            args, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self._log, env=environment
        )
        self.lines: list[str] = []
        try:
            self.address = self._read_readiness(time.monotonic() + START_DEADLINE_S)
            self.url = f"http://{self.address}"
            self._drain = threading.Thread(target=self._drain_stdout, daemon=True)
            self._drain.start()
        except BaseException:
            self.stop()
            raise

    def _read_readiness(self, deadline: float) -> str:
        """Reads stdout until `ckcmd listening on ADDR` (earlier lines are kept in
        `lines`), within the deadline; a daemon that exits or stays silent fails."""
        assert self.process.stdout is not None
        fd = self.process.stdout.fileno()
        os.set_blocking(fd, False)
        buffered = b""
        with selectors.DefaultSelector() as selector:
            selector.register(fd, selectors.EVENT_READ)
            while True:
                left = deadline - time.monotonic()
                if left <= 0:
                    raise RuntimeError(
                        f"ckcmd printed no readiness line within {START_DEADLINE_S} s; {self.log_tail()}"
                    )
                if not selector.select(left):
                    continue
                chunk = os.read(fd, 4096)
                if not chunk:
                    code = self.process.wait(timeout=10)
                    raise RuntimeError(f"ckcmd exited {code} before it was ready; {self.log_tail()}")
                buffered += chunk
                while b"\n" in buffered:
                    line, buffered = buffered.split(b"\n", 1)
                    text = line.decode()
                    self.lines.append(text)
                    if text.startswith(READY):
                        os.set_blocking(fd, True)
                        return text[len(READY) :].split()[0]

    def _drain_stdout(self) -> None:
        # Whatever it prints later is kept, so a full pipe can never block it.
        assert self.process.stdout is not None
        for line in self.process.stdout:
            self.lines.append(line.decode().rstrip("\n"))

    def wait_serving(
        self, deadline_s: float = START_DEADLINE_S, credentials: grpc.ChannelCredentials | None = None
    ) -> None:
        """Waits until gRPC health says SERVING (a Watch stream, bounded by the deadline;
        `credentials` for a daemon that serves TLS)."""
        channel = (
            grpc.secure_channel(self.address, credentials)
            if credentials is not None
            else grpc.insecure_channel(self.address)
        )
        with channel:
            health = health_pb2_grpc.HealthStub(channel)
            stream = health.Watch(health_pb2.HealthCheckRequest(service=""), timeout=deadline_s, wait_for_ready=True)
            for reply in stream:
                if reply.status == health_pb2.HealthCheckResponse.SERVING:
                    stream.cancel()
                    return
        raise RuntimeError("ckcmd's health stream ended before SERVING")

    def log_tail(self, n: int = 3000) -> str:
        """The end of the daemon's stderr, for failure messages."""
        self._log.flush()
        return "ckcmd's log ends: " + self.log_path.read_text(errors="replace")[-n:]

    def stop(self) -> int:
        """Closes its stdin (it shuts down as on SIGTERM) and waits for it; kills it if it
        does not exit within 20 s. Returns the exit code."""
        if self.process.poll() is None:
            assert self.process.stdin is not None
            self.process.stdin.close()
            try:
                self.process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait(timeout=10)
        self._log.close()
        return self.process.returncode


def plumbing_env() -> dict[str, str]:
    """The side listeners (metrics, Foxglove) on ephemeral ports, so parallel daemons do
    not collide on their default ports."""
    return {"CKCM__METRICS__LISTEN": "127.0.0.1:0", "CKCM__FOXGLOVE__LISTEN": "127.0.0.1:0"}


def start_daemon(
    tmp: pathlib.Path,
    config: str | None = None,
    env: dict[str, str] | None = None,
    credentials: grpc.ChannelCredentials | None = None,
) -> Daemon:
    """A ckcmd that serves (readiness line read, health SERVING); `config` is TOML,
    `credentials` what its health check needs when it serves TLS."""
    daemon = Daemon(tmp, config, {**plumbing_env(), **(env or {})})
    try:
        daemon.wait_serving(credentials=credentials)
    except BaseException:
        daemon.stop()
        raise
    return daemon


@pytest.fixture
def daemon(tmp_path: pathlib.Path) -> Iterator[Daemon]:
    """A fresh ckcmd for one test (rig `sim0`, the default configuration)."""
    d = start_daemon(tmp_path)
    yield d
    code = d.stop()
    assert code == 0, f"ckcmd exited {code}; {d.log_tail()}"


@pytest.fixture
def client(daemon: Daemon) -> Iterator[ckcm.Client]:
    """A client connected to the test's daemon."""
    with ckcm.connect(daemon.url) as c:
        yield c
