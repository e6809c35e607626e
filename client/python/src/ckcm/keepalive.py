"""A background thread that repeats one call at a fixed interval until it is stopped or
the daemon refuses for good: the heartbeat of a run (RunService.Heartbeat) and the
retention of a lease (SafetyService.RetainLease).

It never outlives its reason: the run's handle stops it when the run ends or is
stopped, the client stops every one on close, and it stops itself when the daemon
answers that there is nothing left to keep alive (FAILED_PRECONDITION: the run ended,
its heartbeat lapsed, the lease went stale; NOT_FOUND). It is a daemon thread, so a
script that exits without closing takes it along, and the run then halts
HEARTBEAT_LOST as it should. Transient failures (UNAVAILABLE, a late answer) are counted
and retried at the next interval.
"""

from __future__ import annotations

import threading
from collections.abc import Callable

import grpc

from .errors import CkcmError, from_rpc_error

# Answers after which another call cannot succeed.
_FINAL = {
    grpc.StatusCode.FAILED_PRECONDITION,
    grpc.StatusCode.NOT_FOUND,
    grpc.StatusCode.PERMISSION_DENIED,
    grpc.StatusCode.UNAUTHENTICATED,
    grpc.StatusCode.INVALID_ARGUMENT,
}


class KeepAlive:
    """Calls `send()` (which starts one RPC and returns its grpc future) every
    `interval_s` on a daemon thread, each call bounded by `timeout_s` (inside `send`).

    `beats` counts the calls answered, `failures` the others; `last_error` is the last
    failure; `ended_by` says why the thread ended (`"stopped"`, or the refusal that
    ended it) and is None while it runs.
    """

    def __init__(
        self,
        name: str,
        send: Callable[[], grpc.Future],
        interval_s: float,
        on_end: Callable[[KeepAlive], None] | None = None,
    ) -> None:
        self.name = name
        self.interval_s = interval_s
        self.beats = 0
        self.failures = 0
        self.last_error: CkcmError | None = None
        self.ended_by: str | CkcmError | None = None
        self._send = send
        self._on_end = on_end
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._in_flight: grpc.Future | None = None
        self._thread = threading.Thread(target=self._loop, name=name, daemon=True)

    def start(self) -> KeepAlive:
        """Starts the thread; returns self."""
        self._thread.start()
        return self

    def is_alive(self) -> bool:
        """Whether the thread is still running."""
        return self._thread.is_alive()

    def stop(self, timeout_s: float | None = 5.0) -> None:
        """Stops the thread (cancelling a call in flight) and waits for it to end."""
        self._stop.set()
        with self._lock:
            if self._in_flight is not None:
                self._in_flight.cancel()
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join(timeout_s)

    def _loop(self) -> None:
        try:
            # The interval is the pacing of the calls, not a wait for a condition.
            while not self._stop.wait(self.interval_s):
                with self._lock:
                    if self._stop.is_set():
                        break
                    future = self._in_flight = self._send()
                try:
                    future.result()
                    self.beats += 1
                except grpc.FutureCancelledError:
                    break
                except grpc.RpcError as e:
                    error = from_rpc_error(e)
                    if self._stop.is_set() and error.code == grpc.StatusCode.CANCELLED:
                        break
                    self.failures += 1
                    self.last_error = error
                    if error.code in _FINAL:
                        self.ended_by = error
                        return
                except ValueError as e:  # the channel was closed under the thread
                    self.ended_by = CkcmError(grpc.StatusCode.CANCELLED, str(e))
                    return
                finally:
                    with self._lock:
                        self._in_flight = None
            self.ended_by = "stopped"
        finally:
            if self._on_end is not None:
                self._on_end(self)
