"""The sync client: `connect()` and `Client`, one method per call of the API (rigs,
safety, leases, controllers, runs, recordings; sweeps, tunings and presets in `jobs`), each answering with the API's own
protobuf message or a handle (`Run`, `Lease`, `Recording`) and raising `CkcmError`
subclasses for refusals."""

from __future__ import annotations

import getpass
import threading
from collections.abc import Callable, Iterable, Iterator
from typing import Any, TypeVar

import grpc
from grpc_health.v1 import health_pb2, health_pb2_grpc

from . import _channel, _requests
from ._channel import Tls
from .custom import Custom
from .enums import Clock, Law, RunState, SwitchingKind
from .errors import CkcmError, Unavailable, error_for, from_rpc_error
from .jobs import Jobs
from .keepalive import KeepAlive
from .lease import Lease
from .recording import Recording
from .run import Run
from .setpoints import Streamed
from .v1 import ckcm_pb2 as pb
from .v1 import ckcm_pb2_grpc as rpc

_Reply = TypeVar("_Reply")


class Stubs:
    """The generated stubs on the client's channel, for calls the helpers do not wrap."""

    def __init__(self, channel: grpc.Channel) -> None:
        self.rigs = rpc.RigServiceStub(channel)
        self.safety = rpc.SafetyServiceStub(channel)
        self.controllers = rpc.ControllerServiceStub(channel)
        self.runs = rpc.RunServiceStub(channel)
        self.telemetry = rpc.TelemetryServiceStub(channel)
        self.recordings = rpc.RecordingServiceStub(channel)
        self.sweeps = rpc.SweepServiceStub(channel)
        self.tunings = rpc.TuningServiceStub(channel)
        self.health = health_pb2_grpc.HealthStub(channel)


def default_holder() -> str:
    """The lease holder recorded when none is given: `python:USER`."""
    try:
        return f"python:{getpass.getuser()}"
    except (KeyError, OSError):
        return "python"


def connect(
    url: str | None = None,
    token: str | None = None,
    *,
    tls: Tls | None = None,
    timeout_s: float = 10.0,
    connect_timeout_s: float = 5.0,
) -> Client:
    """Connects to a ckcmd and checks that it serves (its health service answers).

    `url`: `http://HOST:PORT` or `https://HOST:PORT` (None: env CKCM_SERVER, else
    http://127.0.0.1:50051). `token`: the bearer token (None: env CKCM_TOKEN, else none).
    `tls`: CA, client certificate and key, name override, for an `https://` url.
    `timeout_s` bounds every unary call (WaitRun and streams excepted);
    `connect_timeout_s` the first contact. Bad options: ValueError naming the option;
    nothing answering: `Unavailable`.
    """
    url, token = _channel.resolve(url, token)
    target = _channel.parse_url(url)
    channel = _channel.sync_channel(target, tls, token)
    client = Client(channel, url, timeout_s)
    try:
        client.health(timeout_s=connect_timeout_s)
    except CkcmError as e:
        client.close()
        if isinstance(e, Unavailable):
            raise Unavailable(e.code, f"cannot reach {url}: {e.message}") from None
        raise
    return client


class Client(Jobs):
    """A connection to one ckcmd (its sweeps, tunings and presets: `Jobs`). Use it as a context manager, or call `close()`: that
    stops every heartbeat and lease retention this client started, then the channel."""

    def __init__(self, channel: grpc.Channel, url: str, timeout_s: float = 10.0) -> None:
        #: The URL connected to.
        self.url = url
        #: The bound of unary calls, s.
        self.timeout_s = timeout_s
        #: The channel (thread-safe; shared by the heartbeat threads).
        self.channel = channel
        #: The raw generated stubs on the same channel (the token is added to their calls too).
        self.stubs = Stubs(channel)
        self._keepalives: set[KeepAlive] = set()
        self._lock = threading.Lock()
        self._closed = False

    # -- plumbing --------------------------------------------------------------------

    def call(self, method: Callable[..., _Reply], request: Any, timeout_s: float | None = None) -> _Reply:
        """One unary call of a stub method, bounded by `timeout_s` (default the client's);
        a refusal is raised as the `CkcmError` of its code."""
        try:
            return method(request, timeout=self.timeout_s if timeout_s is None else timeout_s)
        except grpc.RpcError as e:
            raise from_rpc_error(e) from None

    def keep_alive(self, name: str, send: Callable[[], grpc.Future], interval_s: float) -> KeepAlive:
        """Starts a KeepAlive thread that `close()` stops."""
        keepalive = KeepAlive(name, send, interval_s, on_end=self._forget)
        with self._lock:
            if self._closed:
                raise ValueError("the client is closed")
            self._keepalives.add(keepalive)
        return keepalive.start()

    def _forget(self, keepalive: KeepAlive) -> None:
        with self._lock:
            self._keepalives.discard(keepalive)

    def close(self) -> None:
        """Stops this client's heartbeats and lease retention, then closes the channel.

        A REALTIME run started here that is still going halts HEARTBEAT_LOST one window
        later: a closed client cannot keep it alive.
        """
        with self._lock:
            self._closed = True
            keepalives = list(self._keepalives)
        for keepalive in keepalives:
            keepalive.stop()
        self.channel.close()

    def __enter__(self) -> Client:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- health ----------------------------------------------------------------------

    def health(self, service: str = "", timeout_s: float | None = None) -> str:
        """The daemon's health status (`SERVING`, `NOT_SERVING`) for `service` ("" = all)."""
        reply = self.call(self.stubs.health.Check, health_pb2.HealthCheckRequest(service=service), timeout_s)
        return str(health_pb2.HealthCheckResponse.ServingStatus.Name(reply.status))

    # -- rigs and safety -------------------------------------------------------------

    def list_rigs(self) -> list[pb.Rig]:
        """Every configured rig, in configuration order."""
        return list(self.call(self.stubs.rigs.ListRigs, pb.ListRigsRequest()).rigs)

    def get_rig(self, rig_id: str) -> pb.Rig:
        """One rig: state, limits, e-stop, latch, lease, link (NotFound if none)."""
        return self.call(self.stubs.rigs.GetRig, pb.GetRigRequest(rig_id=rig_id))

    def estop(self, rig_id: str | None = None, by: str = "") -> list[pb.Rig]:
        """Latches the e-stop on one rig (None: every rig); returns once the going run
        applied zero force. Needs no lease."""
        reply = self.call(self.stubs.safety.EStop, pb.EStopRequest(rig_id=rig_id or "", by=by))
        return list(reply.rigs)

    def reset_rig(self, rig_id: str, by: str = "") -> pb.Rig:
        """Clears the e-stop and the latched fault of a rig with no run going."""
        return self.call(self.stubs.safety.ResetRig, pb.ResetRigRequest(rig_id=rig_id, by=by))

    def acquire_lease(
        self,
        rig_id: str,
        holder: str | None = None,
        timeout_s: float = 0.0,
        take_over: bool = False,
        keep_alive: bool = True,
    ) -> Lease:
        """Acquires a rig's lease (FailedPrecondition naming the holder if someone holds
        it, unless `take_over`). `timeout_s` 0: the daemon's `safety.lease_timeout_s`.

        With `keep_alive` (the default) a thread retains it every quarter of its timeout
        until `release()`, the end of a `with` block or `close()`.
        """
        request = _requests.acquire_lease(rig_id, holder or default_holder(), timeout_s, take_over)
        info = self.call(self.stubs.safety.AcquireLease, request)
        lease = Lease(self, info)
        if keep_alive:
            lease.start_keep_alive()
        return lease

    # -- controllers -----------------------------------------------------------------

    def create_controller(
        self,
        rig_id: str,
        preset: Law | str | Custom | None = None,
        *,
        spec: pb.ControllerSpec | None = None,
        switching: pb.Switching | SwitchingKind | str | None = None,
        tuned_preset: str | None = None,
    ) -> pb.Controller:
        """A controller on `rig_id`: from a law's Table 2 preset (`Law.SYN_TDE_NFTSMC` or
        `"syn-tde-nftsmc"`, with the sliding-mode `switching` if given), from a whole
        `spec` (`ckcm.gains.spec(ckcm.gains.linear(...))`), from a preset a tuning
        stored (`tuned_preset="NAME"`, `list_presets()`), or from a WebAssembly module
        of your own (`ckcm.Custom("law.wasm", params={...})`, compiled and dry-run by
        the daemon first): exactly one of them."""
        request = _requests.create_controller(rig_id, preset, spec, switching, tuned_preset)
        return self.call(self.stubs.controllers.CreateController, request)

    def get_controller(self, controller_id: str) -> pb.Controller:
        """One controller with its spec and active run."""
        return self.call(self.stubs.controllers.GetController, pb.GetControllerRequest(controller_id=controller_id))

    def list_controllers(self, rig_id: str | None = None) -> list[pb.Controller]:
        """Every controller (of `rig_id`, if given)."""
        reply = self.call(self.stubs.controllers.ListControllers, pb.ListControllersRequest(rig_id=rig_id or ""))
        return list(reply.controllers)

    def update_controller(
        self, controller: _requests.ControllerRef, spec: pb.ControllerSpec, lease: _requests.LeaseRef = None
    ) -> pb.UpdateControllerResponse:
        """Replaces all gains at once; while it runs, from the tick the reply names."""
        request = pb.UpdateControllerRequest(
            controller_id=_requests.controller_id(controller), spec=spec, lease_id=_requests.lease_id(lease)
        )
        return self.call(self.stubs.controllers.UpdateController, request)

    def delete_controller(self, controller: _requests.ControllerRef) -> None:
        """Deletes a controller that is not running."""
        request = pb.DeleteControllerRequest(controller_id=_requests.controller_id(controller))
        self.call(self.stubs.controllers.DeleteController, request)

    # -- runs ------------------------------------------------------------------------

    def start_run(
        self,
        controller: _requests.ControllerRef,
        trajectory: pb.Trajectory | Streamed | None = None,
        duration_s: float = 20.0,
        clock: Clock | str = Clock.ACCELERATED,
        *,
        simulation: pb.SimulationOptions | None = None,
        heartbeat_window_s: float = 0.0,
        lease: _requests.LeaseRef = None,
        heartbeat: bool = True,
    ) -> Run:
        """Starts a run of `controller` along `trajectory` (default: the paper's (52)).

        A run with a heartbeat window (every REALTIME run; `heartbeat_window_s` 0: the
        daemon's `safety.heartbeat_window_s`) gets a heartbeat thread at once, beating
        every quarter of the window until the run ends, `Run.stop()`, the end of a `with`
        block or `close()`. `heartbeat=False` leaves that to the caller (without one the
        run halts HEARTBEAT_LOST after its window).
        """
        request = _requests.start_run(controller, trajectory, duration_s, clock, simulation, heartbeat_window_s, lease)
        info = self.call(self.stubs.runs.StartRun, request)
        run = Run(self, info)
        if heartbeat and info.heartbeat_window_s > 0 and RunState(info.state) is RunState.RUNNING:
            run.start_heartbeat()
        return run

    def run(self, run_id: str) -> Run:
        """A handle on an existing run (no heartbeat: `Run.start_heartbeat()` adds one)."""
        return Run(self, self.get_run(run_id))

    def get_run(self, run_id: str) -> pb.Run:
        """One run: going, ended or INTERRUPTED."""
        return self.call(self.stubs.runs.GetRun, pb.GetRunRequest(run_id=run_id))

    def wait_run(self, run_id: str, timeout_s: float | None = None) -> pb.Run:
        """The run once it has ended (`DeadlineExceeded`, a TimeoutError, after `timeout_s`)."""
        try:
            return self.stubs.runs.WaitRun(pb.WaitRunRequest(run_id=run_id), timeout=timeout_s)
        except grpc.RpcError as e:
            raise from_rpc_error(e) from None

    def stop_run(self, run_id: str, lease: _requests.LeaseRef = None) -> pb.Run:
        """Asks a run to stop (zero force at its next tick; it ends STOPPED)."""
        request = pb.StopRunRequest(run_id=run_id, lease_id=_requests.lease_id(lease))
        return self.call(self.stubs.runs.StopRun, request)

    def list_runs(
        self,
        rig_id: str | None = None,
        states: Iterable[RunState | str] | None = None,
        newest_first: bool = False,
        limit: int | None = None,
        page_size: int = 100,
    ) -> Iterator[pb.Run]:
        """Every run the filter matches (at most `limit`), page after page, lazily."""
        request = _requests.list_runs(rig_id, states, newest_first, page_size)
        given = 0
        while True:
            if limit is not None:
                if given >= limit:
                    return
                request.page_size = min(page_size, limit - given)
            page = self.call(self.stubs.runs.ListRuns, request)
            for r in page.runs:
                given += 1
                yield r
            if not page.next_page_token:
                return
            request.page_token = page.next_page_token

    def latest_run(self) -> pb.Run:
        """The newest run the daemon lists (NotFound if none), as ckcmctl's `latest`."""
        for r in self.list_runs(newest_first=True, limit=1):
            return r
        raise error_for(grpc.StatusCode.NOT_FOUND, "the daemon lists no run yet")

    def delete_run(self, run_id: str) -> int:
        """Deletes an ended run's recording and catalog entry; returns the bytes freed."""
        return int(self.call(self.stubs.runs.DeleteRun, pb.DeleteRunRequest(run_id=run_id)).bytes_freed)

    def recording(self, run_id: str) -> Recording:
        """The recording of an ended (or INTERRUPTED) run, read through the daemon."""
        return Recording(self, run_id)
