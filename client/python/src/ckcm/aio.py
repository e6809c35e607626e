"""The same client on grpc.aio, for asyncio programs: `await ckcm.aio.connect(url)`.

Methods have the sync client's names and arguments and are coroutines; a run's
`follow()` and `follow_arrays()` are async iterators, `stream()` takes an async or plain
iterable of setpoints; the heartbeat of a REALTIME run and
the retention of a lease are asyncio tasks (on the running loop) instead of threads,
stopped when the run ends, on `stop()`/`release()`, and on `close()`. Requests are built
by the same code as the sync client's (`ckcm._requests`), errors are the same classes.
"""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import AsyncIterable, AsyncIterator, Awaitable, Callable, Iterable
from typing import Any, TypeVar

import grpc
import grpc.aio
from grpc_health.v1 import health_pb2, health_pb2_grpc

from . import _channel, _requests
from ._channel import Tls
from .custom import Custom
from .client import default_holder
from .enums import Clock, EndReason, Law, RunState, SampleField, SwitchingKind
from .errors import CkcmError, Unavailable, from_rpc_error
from .keepalive import _FINAL
from .samples import SampleArrays
from .setpoints import PointLike, Streamed, StreamSummary, _Batches, _Cut, async_requests
from .v1 import ckcm_pb2 as pb
from .v1 import ckcm_pb2_grpc as rpc

_Reply = TypeVar("_Reply")


class AsyncKeepAlive:
    """An asyncio task repeating one call every `interval_s` until `stop()` or a final
    refusal; `beats`, `failures`, `last_error`, `ended_by` as `ckcm.KeepAlive`."""

    def __init__(self, name: str, send: Callable[[], Awaitable[Any]], interval_s: float) -> None:
        self.name = name
        self.interval_s = interval_s
        self.beats = 0
        self.failures = 0
        self.last_error: CkcmError | None = None
        self.ended_by: str | CkcmError | None = None
        self._send = send
        self._task = asyncio.get_running_loop().create_task(self._loop(), name=name)

    def is_alive(self) -> bool:
        """Whether the task is still running."""
        return not self._task.done()

    async def stop(self) -> None:
        """Cancels the task and waits for it."""
        if not self._task.done():
            self._task.cancel()
            self.ended_by = "stopped"
        with contextlib.suppress(asyncio.CancelledError):
            await self._task

    async def _loop(self) -> None:
        while True:
            # The interval is the pacing of the calls, not a wait for a condition.
            await asyncio.sleep(self.interval_s)
            try:
                await self._send()
                self.beats += 1
            except grpc.RpcError as e:
                error = from_rpc_error(e)
                self.failures += 1
                self.last_error = error
                if error.code in _FINAL:
                    self.ended_by = error
                    return


async def connect(
    url: str | None = None,
    token: str | None = None,
    *,
    tls: Tls | None = None,
    timeout_s: float = 10.0,
    connect_timeout_s: float = 5.0,
) -> AsyncClient:
    """As `ckcm.connect`, on grpc.aio (call it from a running event loop)."""
    url, token = _channel.resolve(url, token)
    channel = _channel.aio_channel(_channel.parse_url(url), tls, token)
    client = AsyncClient(channel, url, timeout_s)
    try:
        await client.health(timeout_s=connect_timeout_s)
    except CkcmError as e:
        await client.close()
        if isinstance(e, Unavailable):
            raise Unavailable(e.code, f"cannot reach {url}: {e.message}") from None
        raise
    return client


class AsyncClient:
    """A grpc.aio connection to one ckcmd (`async with`, or `await close()`)."""

    def __init__(self, channel: grpc.aio.Channel, url: str, timeout_s: float = 10.0) -> None:
        self.url = url
        self.timeout_s = timeout_s
        self.channel = channel
        self.rigs = rpc.RigServiceStub(channel)
        self.safety = rpc.SafetyServiceStub(channel)
        self.controllers = rpc.ControllerServiceStub(channel)
        self.runs = rpc.RunServiceStub(channel)
        self.telemetry = rpc.TelemetryServiceStub(channel)
        self.recordings = rpc.RecordingServiceStub(channel)
        self.health_stub = health_pb2_grpc.HealthStub(channel)
        self._keepalives: set[AsyncKeepAlive] = set()

    async def call(self, method: Callable[..., Any], request: Any, timeout_s: float | None = None) -> Any:
        """One unary call, bounded by `timeout_s` (default the client's); refusals raised."""
        try:
            return await method(request, timeout=self.timeout_s if timeout_s is None else timeout_s)
        except grpc.RpcError as e:
            raise from_rpc_error(e) from None

    def keep_alive(self, name: str, send: Callable[[], Awaitable[Any]], interval_s: float) -> AsyncKeepAlive:
        """Starts a keep-alive task that `close()` stops."""
        keepalive = AsyncKeepAlive(name, send, interval_s)
        self._keepalives.add(keepalive)
        return keepalive

    async def close(self) -> None:
        """Stops this client's heartbeats and lease retention, then closes the channel."""
        for keepalive in list(self._keepalives):
            await keepalive.stop()
        self._keepalives.clear()
        await self.channel.close()

    async def __aenter__(self) -> AsyncClient:
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.close()

    async def health(self, service: str = "", timeout_s: float | None = None) -> str:
        """The daemon's health status (`SERVING`, …)."""
        reply = await self.call(self.health_stub.Check, health_pb2.HealthCheckRequest(service=service), timeout_s)
        return str(health_pb2.HealthCheckResponse.ServingStatus.Name(reply.status))

    async def list_rigs(self) -> list[pb.Rig]:
        """Every configured rig."""
        return list((await self.call(self.rigs.ListRigs, pb.ListRigsRequest())).rigs)

    async def get_rig(self, rig_id: str) -> pb.Rig:
        """One rig (NotFound if none)."""
        return await self.call(self.rigs.GetRig, pb.GetRigRequest(rig_id=rig_id))

    async def estop(self, rig_id: str | None = None, by: str = "") -> list[pb.Rig]:
        """Latches the e-stop on one rig (None: all)."""
        return list((await self.call(self.safety.EStop, pb.EStopRequest(rig_id=rig_id or "", by=by))).rigs)

    async def reset_rig(self, rig_id: str, by: str = "") -> pb.Rig:
        """Clears a rig's e-stop and latched fault."""
        return await self.call(self.safety.ResetRig, pb.ResetRigRequest(rig_id=rig_id, by=by))

    async def acquire_lease(
        self,
        rig_id: str,
        holder: str | None = None,
        timeout_s: float = 0.0,
        take_over: bool = False,
        keep_alive: bool = True,
    ) -> AsyncLease:
        """Acquires a rig's lease, retained by a task unless `keep_alive` is False."""
        request = _requests.acquire_lease(rig_id, holder or default_holder(), timeout_s, take_over)
        lease = AsyncLease(self, await self.call(self.safety.AcquireLease, request))
        if keep_alive:
            lease.start_keep_alive()
        return lease

    async def create_controller(
        self,
        rig_id: str,
        preset: Law | str | Custom | None = None,
        *,
        spec: pb.ControllerSpec | None = None,
        switching: pb.Switching | SwitchingKind | str | None = None,
        tuned_preset: str | None = None,
    ) -> pb.Controller:
        """A controller from a law's preset, a custom law (`ckcm.Custom`), a spec or a
        tuning's preset (`tuned_preset`)."""
        request = _requests.create_controller(rig_id, preset, spec, switching, tuned_preset)
        return await self.call(self.controllers.CreateController, request)

    async def get_controller(self, controller_id: str) -> pb.Controller:
        """One controller."""
        request = pb.GetControllerRequest(controller_id=controller_id)
        return await self.call(self.controllers.GetController, request)

    async def delete_controller(self, controller: _requests.ControllerRef) -> None:
        """Deletes a controller that is not running."""
        request = pb.DeleteControllerRequest(controller_id=_requests.controller_id(controller))
        await self.call(self.controllers.DeleteController, request)

    async def start_run(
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
    ) -> AsyncRun:
        """Starts a run; a run with a heartbeat window gets a heartbeat task at once."""
        request = _requests.start_run(controller, trajectory, duration_s, clock, simulation, heartbeat_window_s, lease)
        run = AsyncRun(self, await self.call(self.runs.StartRun, request))
        if heartbeat and run.info.heartbeat_window_s > 0 and RunState(run.info.state) is RunState.RUNNING:
            run.start_heartbeat()
        return run

    async def get_run(self, run_id: str) -> pb.Run:
        """One run."""
        return await self.call(self.runs.GetRun, pb.GetRunRequest(run_id=run_id))

    async def wait_run(self, run_id: str, timeout_s: float | None = None) -> pb.Run:
        """The run once it has ended (DeadlineExceeded after `timeout_s`)."""
        try:
            return await self.runs.WaitRun(pb.WaitRunRequest(run_id=run_id), timeout=timeout_s)
        except grpc.RpcError as e:
            raise from_rpc_error(e) from None

    async def stop_run(self, run_id: str, lease: _requests.LeaseRef = None) -> pb.Run:
        """Asks a run to stop."""
        request = pb.StopRunRequest(run_id=run_id, lease_id=_requests.lease_id(lease))
        return await self.call(self.runs.StopRun, request)

    async def read_recording(self, run_id: str) -> AsyncIterator[pb.SampleBatch]:
        """The recorded samples of an ended run, in batches."""
        try:
            async for batch in self.recordings.ReadRecording(pb.ReadRecordingRequest(run_id=run_id)):
                yield batch
        except grpc.RpcError as e:
            raise from_rpc_error(e) from None

    async def recording_arrays(self, run_id: str) -> SampleArrays:
        """Every recorded sample as numpy arrays."""
        return SampleArrays.concatenate([SampleArrays.from_batch(b) async for b in self.read_recording(run_id)])


class AsyncLease:
    """A lease held on a rig (`async with` releases it)."""

    def __init__(self, client: AsyncClient, info: pb.Lease) -> None:
        self._client = client
        self.info = info
        self.keepalive: AsyncKeepAlive | None = None

    @property
    def lease_id(self) -> str:
        """The credential commands on the rig carry."""
        return self.info.lease_id

    def start_keep_alive(self) -> AsyncKeepAlive:
        """Retains it every quarter of its timeout, until `release()`."""
        stub, request, timeout_s = (
            self._client.safety,
            pb.RetainLeaseRequest(lease_id=self.lease_id),
            self.info.timeout_s,
        )
        self.keepalive = self._client.keep_alive(
            f"ckcm-lease-{self.lease_id}",
            lambda: stub.RetainLease(request, timeout=timeout_s),
            _requests.keepalive_interval_s(timeout_s),
        )
        return self.keepalive

    async def release(self) -> None:
        """Gives the lease back, then stops its retention."""
        await self._client.call(self._client.safety.ReleaseLease, pb.ReleaseLeaseRequest(lease_id=self.lease_id))
        if self.keepalive is not None:
            await self.keepalive.stop()

    async def __aenter__(self) -> AsyncLease:
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.release()


class AsyncRun:
    """A run on the daemon (grpc.aio); `info`, `heartbeat`, `end` (after a follow) as for
    `ckcm.Run`."""

    def __init__(self, client: AsyncClient, info: pb.Run) -> None:
        self._client = client
        self.info = info
        self.heartbeat: AsyncKeepAlive | None = None
        #: The RunEnd of the last follow that reached it.
        self.end: pb.RunEnd | None = None

    @property
    def id(self) -> str:
        """The run's id."""
        return self.info.id

    @property
    def end_reason(self) -> EndReason:
        """Why it ended, as last known."""
        return EndReason(self.info.end_reason)

    def start_heartbeat(self) -> AsyncKeepAlive:
        """Starts the heartbeat task (every quarter of the run's window)."""
        window_s = self.info.heartbeat_window_s
        if window_s <= 0:
            raise ValueError(f"heartbeat: run {self.id} has no heartbeat window")
        stub, request = self._client.runs, pb.HeartbeatRequest(run_id=self.id)
        self.heartbeat = self._client.keep_alive(
            f"ckcm-heartbeat-{self.id}",
            lambda: stub.Heartbeat(request, timeout=window_s),
            _requests.keepalive_interval_s(window_s),
        )
        return self.heartbeat

    async def _ended(self, info: pb.Run) -> None:
        self.info = info
        if RunState(info.state) is not RunState.RUNNING and self.heartbeat is not None:
            await self.heartbeat.stop()

    async def wait(self, timeout_s: float | None = None) -> pb.Run:
        """The run once it has ended; stops the heartbeat."""
        await self._ended(await self._client.wait_run(self.id, timeout_s))
        return self.info

    async def stop(self) -> pb.Run:
        """Stops the run and waits until it has ended; stops the heartbeat."""
        try:
            await self._client.stop_run(self.id, self.info.lease_id or None)
        except CkcmError as e:
            if e.code != grpc.StatusCode.FAILED_PRECONDITION:
                raise
        return await self.wait()

    async def iter_batches(
        self, decimation: int = 1, fields: Iterable[SampleField | str] | None = None, from_start: bool = False
    ) -> AsyncIterator[pb.SampleBatch]:
        """The run's telemetry batches until its end (then `end` is set)."""
        call = self._client.telemetry.Subscribe(_requests.subscribe(self.id, decimation, fields, from_start))
        try:
            async for message in call:
                if message.WhichOneof("message") == "batch":
                    yield message.batch
                else:
                    self.end = message.end
                    await self._ended(message.end.run)
                    return
        except grpc.RpcError as e:
            raise from_rpc_error(e) from None
        finally:
            call.cancel()
        raise CkcmError(grpc.StatusCode.UNKNOWN, f"the stream of {self.id} ended before the run did")

    async def follow(
        self, decimation: int = 1, fields: Iterable[SampleField | str] | None = None, from_start: bool = False
    ) -> AsyncIterator[pb.Sample]:
        """The run's samples as they come (async iterator)."""
        async for batch in self.iter_batches(decimation, fields, from_start):
            for sample in batch.samples:
                yield sample

    async def stream(
        self,
        points: Iterable[PointLike] | AsyncIterable[PointLike],
        batch_size: int = 256,
        lease: _requests.LeaseRef = None,
    ) -> StreamSummary:
        """As `ckcm.Run.stream`: feeds a `streamed` run; `points` may be an async
        iterable (each point sent as it is yielded) or a plain one (in batches)."""
        lease_id = _requests.lease_id(lease) or self.info.lease_id
        batches = _Batches(self.id, lease_id)
        summary = StreamSummary()
        cut = _Cut()
        call = self._client.runs.StreamSetpoints(async_requests(batches, points, batch_size, cut))
        cut.attach(call)
        try:
            async for ack in call:
                batches.fold(summary, ack)
        except (grpc.RpcError, asyncio.CancelledError) as e:
            if cut.error is not None:
                raise cut.error from None
            if isinstance(e, grpc.RpcError):
                raise from_rpc_error(e) from None
            raise
        if cut.error is not None:
            raise cut.error
        return summary

    async def follow_arrays(
        self, decimation: int = 1, fields: Iterable[SampleField | str] | None = None, from_start: bool = False
    ) -> AsyncIterator[SampleArrays]:
        """The run's telemetry as one `SampleArrays` per batch (async iterator)."""
        async for batch in self.iter_batches(decimation, fields, from_start):
            yield SampleArrays.from_batch(batch)
