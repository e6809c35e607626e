"""Streamed setpoints (docs/setpoints.md): the `Streamed` trajectory of a run whose path
the client sends while it goes, the `Setpoint` it sends, and the machinery behind
`Run.stream()` / `AsyncRun.stream()`: batching what the source has produced into
`SetpointMessage`s, and folding the daemon's acks into a `StreamSummary`.

A source is any iterable (a list, a generator that sleeps between points, a file's
rows) of `Setpoint`s or `(t, x, y)` tuples, times on the run's clock (0 at its tick 0),
strictly increasing. Points are sent as the source produces them: a batch is whatever
has been produced since the last message, at most `batch_size` points. The end of the
source closes the stream cleanly (the run completes at its last point); an exception in
the source, or `close()` of the call, cuts it (the run goes on to SETPOINTS_STARVED).
"""

from __future__ import annotations

import queue
import threading
import time
from collections import deque
from collections.abc import AsyncIterable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

from .v1 import ckcm_pb2 as pb

#: The daemon's bound on points per message.
MAX_BATCH_POINTS = 1024

_INTERPOLATION = {
    "cubic": pb.Trajectory.INTERPOLATION_CUBIC,
    "linear": pb.Trajectory.INTERPOLATION_LINEAR,
}


@dataclass(frozen=True)
class Streamed:
    """A run's trajectory made of the client's own setpoints, for
    `client.start_run(..., trajectory=ckcm.Streamed(...))`.

    `lookahead_s`: the playback runs this far behind the run's clock (default 0.02 s;
    one control period to 1 s); `max_gap_s`: how long the buffer may run dry before the
    run ends SETPOINTS_STARVED (default 0.1 s; one period to 10 s); `interpolation`:
    `"cubic"` (Hermite, the default) or `"linear"`; `start`: where the end-effector
    waits at rest for the first point (default (0.3683, -0.4683)); `first_point_timeout_s`:
    how long it waits there (default 5 s). `None` leaves a value to the daemon.
    """

    lookahead_s: float | None = None
    max_gap_s: float | None = None
    interpolation: str = "cubic"
    start: Sequence[float] | None = None
    first_point_timeout_s: float | None = None

    def to_proto(self) -> pb.Trajectory:
        """The `ckcm.v1.Trajectory`."""
        try:
            interpolation = _INTERPOLATION[self.interpolation]
        except KeyError:
            raise ValueError(
                f"interpolation: expected one of {sorted(_INTERPOLATION)}, got {self.interpolation!r}"
            ) from None
        streamed = pb.Trajectory.Streamed(
            lookahead_s=self.lookahead_s or 0.0,
            max_gap_s=self.max_gap_s or 0.0,
            interpolation=interpolation,
        )
        if self.start is not None:
            if len(self.start) != 2:
                raise ValueError(f"start: expected (x, y) in metres, got {self.start!r}")
            streamed.start.CopyFrom(pb.Point(x_m=float(self.start[0]), y_m=float(self.start[1])))
        if self.first_point_timeout_s is not None:
            streamed.first_point_timeout_s = self.first_point_timeout_s
        return pb.Trajectory(streamed=streamed)


@dataclass(frozen=True)
class Setpoint:
    """One point: where the end-effector is to be at `t_s` (run clock, s), `position`
    (x, y) m, with optional `velocity` (m/s) and `acceleration` (m/s²)."""

    t_s: float
    position: Sequence[float]
    velocity: Sequence[float] | None = None
    acceleration: Sequence[float] | None = None

    def to_proto(self) -> pb.Setpoint:
        """The `ckcm.v1.Setpoint`."""
        return pb.Setpoint(
            t_s=float(self.t_s),
            position_m=[float(v) for v in self.position],
            velocity_m_s=[float(v) for v in self.velocity or ()],
            acceleration_m_s2=[float(v) for v in self.acceleration or ()],
        )


PointLike = Setpoint | Sequence[float]


def to_setpoint(point: PointLike) -> pb.Setpoint:
    """A `Setpoint` or a `(t, x, y)` tuple as the proto message."""
    if isinstance(point, Setpoint):
        return point.to_proto()
    if isinstance(point, pb.Setpoint):
        return point
    if len(point) != 3:
        raise ValueError(f"a setpoint is a Setpoint or (t, x, y), got {point!r}")
    t, x, y = point
    return pb.Setpoint(t_s=float(t), position_m=[float(x), float(y)])


@dataclass(frozen=True)
class Refusal:
    """A point the daemon refused (never applied): its index in the whole stream (from
    0), its time, the field and the rule."""

    index: int
    t_s: float
    field: str
    rule: str


@dataclass
class StreamSummary:
    """What a stream did: points `accepted`, the `refused` ones, the acks received, and
    the last ack (buffer depth, newest time, playback time)."""

    accepted: int = 0
    refused: list[Refusal] = field(default_factory=list)
    acks: int = 0
    last_ack: pb.SetpointAck | None = None


class _Batches:
    """The outbound side: the messages to send and, for each, the stream index and
    times of its points, so an ack's refusals can be named by stream index."""

    def __init__(self, run_id: str, lease_id: str) -> None:
        self.first = pb.SetpointMessage(run_id=run_id, lease_id=lease_id)
        # (first stream index, times) per message sent and not yet acked.
        self.sent: deque[tuple[int, list[float]]] = deque()
        self.lock = threading.Lock()
        self.next_index = 0

    def message(self, points: list[pb.Setpoint], end: bool = False) -> pb.SetpointMessage:
        """The next message; `end` marks the last (the daemon then closes the feed: a
        stream that just stops is a break, and the run starves)."""
        with self.lock:
            self.sent.append((self.next_index, [p.t_s for p in points]))
            self.next_index += len(points)
        return pb.SetpointMessage(points=points, end=end)

    def opening(self) -> pb.SetpointMessage:
        with self.lock:
            self.sent.append((0, []))
        return self.first

    def fold(self, summary: StreamSummary, ack: pb.SetpointAck) -> None:
        with self.lock:
            first, times = self.sent.popleft() if self.sent else (0, [])
        summary.acks += 1
        summary.last_ack = ack
        summary.accepted += ack.accepted
        for r in ack.refused:
            t = times[r.index] if r.index < len(times) else float("nan")
            summary.refused.append(Refusal(first + r.index, t, r.field, r.rule))


_END = object()

# How long a cut stream's request iterator waits for its cancelled call to be over.
_CUT_WAIT_S = 5.0


class _Cut:
    """How a failing source cuts its stream: gRPC would end (half-close) the request
    stream after an exception in the request iterator, which the daemon takes for the
    clean close; so the iterator cancels the call itself first (the daemon then sees a
    broken stream, and the run starves) and the caller re-raises the source's error."""

    def __init__(self) -> None:
        self.call: Any = None
        self.ready = threading.Event()
        self.error: BaseException | None = None

    def attach(self, call: Any) -> None:
        self.call = call
        self.ready.set()

    def cut(self, error: BaseException) -> None:
        self.error = error
        self.ready.wait()
        self.call.cancel()
        # Returning from the request iterator now could still half-close the request
        # stream before the cancel reaches the daemon, which would take it for the clean
        # close; so the iterator waits for the call to be over first (bounded).
        deadline = time.monotonic() + _CUT_WAIT_S
        while not self.call.done() and time.monotonic() < deadline:
            time.sleep(0.005)


def _check_batch_size(batch_size: int) -> None:
    if not 1 <= batch_size <= MAX_BATCH_POINTS:
        raise ValueError(f"batch_size: must be between 1 and {MAX_BATCH_POINTS}, got {batch_size}")


def requests(
    batches: _Batches, source: Iterable[PointLike], batch_size: int, cut: _Cut
) -> Iterator[pb.SetpointMessage]:
    """The request iterator: the opening message, then batches of what a reader thread
    has pulled from `source` (it blocks for the first point of a batch, then takes every
    point already produced). An exception in the source cancels the call (`cut`): the
    stream is cut, not closed."""
    _check_batch_size(batch_size)
    produced: queue.Queue[Any] = queue.Queue(maxsize=4 * batch_size)
    stop = threading.Event()

    def read() -> None:
        try:
            for point in source:
                if stop.is_set():
                    return
                produced.put(to_setpoint(point))
            produced.put(_END)
        except BaseException as e:  # handed to the request iterator
            produced.put(e)

    reader = threading.Thread(target=read, name="ckcm-setpoints-source", daemon=True)
    yield batches.opening()
    reader.start()
    try:
        while True:
            item = produced.get()
            batch: list[pb.Setpoint] = []
            while True:
                if item is _END:
                    yield batches.message(batch, end=True)
                    return
                if isinstance(item, BaseException):
                    cut.cut(item)
                    return
                batch.append(item)
                if len(batch) >= batch_size:
                    break
                try:
                    item = produced.get_nowait()
                except queue.Empty:
                    break
            yield batches.message(batch)
    finally:
        stop.set()


async def async_requests(
    batches: _Batches, source: Iterable[PointLike] | AsyncIterable[PointLike], batch_size: int, cut: _Cut
) -> Any:
    """As `requests`, for grpc.aio: a point of an async source is sent as soon as it
    is yielded (one message each: an async source paces itself), a plain iterable in
    batches of `batch_size`."""
    _check_batch_size(batch_size)
    yield batches.opening()
    try:
        if isinstance(source, AsyncIterable):
            async for point in source:
                yield batches.message([to_setpoint(point)])
            yield batches.message([], end=True)
            return
        batch: list[pb.Setpoint] = []
        for point in source:
            batch.append(to_setpoint(point))
            if len(batch) >= batch_size:
                yield batches.message(batch)
                batch = []
        yield batches.message(batch, end=True)
    except Exception as e:  # the source's: cut the stream instead of closing it
        cut.error = e
        cut.call.cancel()
