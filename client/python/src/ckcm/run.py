"""A run as an object: its state (`info`), its telemetry (`follow()`, `follow_arrays()`),
`wait()`, `stop()`, its recording, and the heartbeat thread a run with a heartbeat
window needs."""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from typing import TYPE_CHECKING, Any

import grpc

from . import _requests
from .enums import Clock, EndReason, RunState, SampleField
from .errors import CkcmError, from_rpc_error
from .keepalive import KeepAlive
from .samples import SampleArrays
from .setpoints import PointLike, StreamSummary, _Batches, _Cut, requests
from .v1 import ckcm_pb2 as pb

if TYPE_CHECKING:
    from .client import Client
    from .recording import Recording


class Follow:
    """An iterator over a run's samples (`ckcm.v1.Sample`), live or from tick 0.

    While it goes, `lost_total` counts the samples dropped because this reader was too
    slow (each batch's `lost_before` says where); once the run has ended and every
    sample was read, `end` holds the `RunEnd` (the run as it ended, `delivered`,
    `lost_total`) and the iteration stops. `close()` (or leaving a `with` block) cancels
    the stream. The daemon's buffering is bounded; this object holds one batch at a time.
    """

    def __init__(self, run: Run, call: Any) -> None:
        self._run = run
        self._call = call
        #: The stream's last message, once the run has ended.
        self.end: pb.RunEnd | None = None
        #: Samples lost so far in this subscription.
        self.lost_total = 0
        #: Batches received.
        self.batches = 0

    def iter_batches(self) -> Iterator[pb.SampleBatch]:
        """The stream's batches (each with `first_sequence`, `lost_before`, `samples`)."""
        try:
            for message in self._call:
                kind = message.WhichOneof("message")
                if kind == "batch":
                    self.batches += 1
                    self.lost_total = message.batch.lost_total
                    yield message.batch
                elif kind == "end":
                    self.end = message.end
                    self.lost_total = message.end.lost_total
                    self._run._ended(message.end.run)
                    return
        except grpc.RpcError as e:
            if e.code() == grpc.StatusCode.CANCELLED and self._cancelled:
                return
            raise from_rpc_error(e) from None
        raise CkcmError(grpc.StatusCode.UNKNOWN, f"the stream of {self._run.id} ended before the run did")

    _cancelled = False

    def __iter__(self) -> Iterator[pb.Sample]:
        for batch in self.iter_batches():
            yield from batch.samples

    def close(self) -> None:
        """Cancels the stream."""
        self._cancelled = True
        self._call.cancel()

    def __enter__(self) -> Follow:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class ArrayFollow:
    """An iterator over a run's telemetry as `SampleArrays`, one per batch (numpy).

    `end`, `lost_total` and `close()` as for `Follow`.
    """

    def __init__(self, follow: Follow) -> None:
        self._follow = follow

    def __iter__(self) -> Iterator[SampleArrays]:
        for batch in self._follow.iter_batches():
            yield SampleArrays.from_batch(batch)

    @property
    def end(self) -> pb.RunEnd | None:
        """The stream's RunEnd, once the run has ended."""
        return self._follow.end

    @property
    def lost_total(self) -> int:
        """Samples lost so far in this subscription."""
        return self._follow.lost_total

    def close(self) -> None:
        """Cancels the stream."""
        self._follow.close()

    def __enter__(self) -> ArrayFollow:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class Run:
    """A run on the daemon. `info` is its last known state (`ckcm.v1.Run`), refreshed by
    `refresh()`, `wait()`, `stop()` and the end of a `follow()`.

    As a context manager, leaving the block stops a run that is still going and its
    heartbeat.
    """

    def __init__(self, client: Client, info: pb.Run) -> None:
        self._client = client
        #: The run's last known state.
        self.info = info
        #: The heartbeat thread, if one was started (`start_run` starts it for a run with
        #: a heartbeat window).
        self.heartbeat: KeepAlive | None = None

    @property
    def id(self) -> str:
        """The run's id."""
        return self.info.id

    @property
    def state(self) -> RunState:
        """RUNNING, ENDED or INTERRUPTED, as last known."""
        return RunState(self.info.state)

    @property
    def end_reason(self) -> EndReason:
        """Why it ended (UNSPECIFIED while running), as last known."""
        return EndReason(self.info.end_reason)

    @property
    def clock(self) -> Clock:
        """REALTIME or ACCELERATED."""
        return Clock(self.info.clock)

    def __repr__(self) -> str:
        return f"<Run {self.id} {self.state.name} {self.info.ticks_done}/{self.info.total_ticks} ticks>"

    def start_heartbeat(self) -> KeepAlive:
        """Starts the heartbeat thread (every quarter of the run's window) if there is
        none; `start_run` does so for every run that needs one."""
        if self.heartbeat is not None and self.heartbeat.is_alive():
            return self.heartbeat
        window_s = self.info.heartbeat_window_s
        if window_s <= 0:
            raise ValueError(f"heartbeat: run {self.id} has no heartbeat window")
        stub = self._client.stubs.runs
        request = pb.HeartbeatRequest(run_id=self.id)

        def send() -> grpc.Future:
            return stub.Heartbeat.future(request, timeout=window_s)

        self.heartbeat = self._client.keep_alive(
            f"ckcm-heartbeat-{self.id}", send, _requests.keepalive_interval_s(window_s)
        )
        return self.heartbeat

    def stop_heartbeat(self) -> None:
        """Stops the heartbeat thread (the run then halts HEARTBEAT_LOST after its window,
        unless it ends first)."""
        if self.heartbeat is not None:
            self.heartbeat.stop()

    def _ended(self, info: pb.Run) -> None:
        self.info = info
        if RunState(info.state) is not RunState.RUNNING:
            self.stop_heartbeat()

    def refresh(self) -> pb.Run:
        """GetRun: the run now."""
        self._ended(self._client.get_run(self.id))
        return self.info

    def wait(self, timeout_s: float | None = None) -> pb.Run:
        """Blocks until the run has ended and returns it (`DeadlineExceeded`, a
        TimeoutError, after `timeout_s`; the run goes on)."""
        self._ended(self._client.wait_run(self.id, timeout_s))
        return self.info

    def stop(self) -> pb.Run:
        """Stops the run (zero force at its next tick, end STOPPED, under the lease it was
        started with) and waits until it has ended; stops the heartbeat."""
        try:
            self._client.stop_run(self.id, self.info.lease_id or None)
        except CkcmError as e:
            # An ended run cannot be stopped; what it ended with is the answer.
            if e.code != grpc.StatusCode.FAILED_PRECONDITION:
                raise
        return self.wait()

    def follow(
        self,
        decimation: int = 1,
        fields: Iterable[SampleField | str] | None = None,
        from_start: bool = False,
    ) -> Follow:
        """The run's samples as they come (`from_start`: from tick 0, the recorded part
        first). `decimation` k gives ticks 0, k, 2k, …; `fields` selects sample fields
        (`tick` and `t_s` always)."""
        request = _requests.subscribe(self.id, decimation, fields, from_start)
        return Follow(self, self._client.stubs.telemetry.Subscribe(request))

    def follow_arrays(
        self,
        decimation: int = 1,
        fields: Iterable[SampleField | str] | None = None,
        from_start: bool = False,
    ) -> ArrayFollow:
        """As `follow()`, one `SampleArrays` (numpy) per batch."""
        return ArrayFollow(self.follow(decimation, fields, from_start))

    def stream(
        self, points: Iterable[PointLike], batch_size: int = 256, lease: _requests.LeaseRef = None
    ) -> StreamSummary:
        """Feeds a `streamed` run its setpoints (StreamSetpoints): `points` is any
        iterable of `ckcm.Setpoint` or `(t, x, y)` (a list, or a generator producing them
        live), times on the run's clock, strictly increasing. Each batch is what the
        source has produced since the last one (at most `batch_size`). Returns when the
        source is exhausted and every batch is acknowledged: the stream is then closed
        and the run completes at its last point (`wait()` for it). Refused points are
        listed in the summary (they were never applied; the run went on). An exception
        in the source cuts the stream without closing it (re-raised here): the run then
        ends SETPOINTS_STARVED. The lease defaults to the run's."""
        lease_id = _requests.lease_id(lease) or self.info.lease_id
        batches = _Batches(self.id, lease_id)
        summary = StreamSummary()
        cut = _Cut()
        call = self._client.stubs.runs.StreamSetpoints(requests(batches, points, batch_size, cut))
        cut.attach(call)
        try:
            for ack in call:
                batches.fold(summary, ack)
        except grpc.RpcError as e:
            if cut.error is not None:
                raise cut.error from None
            raise from_rpc_error(e) from None
        if cut.error is not None:
            raise cut.error
        return summary

    def recording(self) -> Recording:
        """The run's recording (readable once the run has ended)."""
        return self._client.recording(self.id)

    def __enter__(self) -> Run:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, *exc: object) -> None:
        try:
            if self.state is RunState.RUNNING:
                self.refresh()
                if self.state is RunState.RUNNING:
                    self.stop()
        except CkcmError:
            # The block's own exception says more than a failed stop after it.
            if exc_type is None:
                raise
        finally:
            self.stop_heartbeat()
