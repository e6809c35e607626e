"""The sweeps, tunings and presets of the sync client (`Client` has these methods):
SweepService and TuningService, each call answering with the API's message and raising
`CkcmError` subclasses for refusals. Specs are built with `ckcm.sweeps`."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from typing import Any

import grpc

from .errors import error_for, from_rpc_error
from .v1 import ckcm_pb2 as pb


class Jobs:
    """Sweeps, tunings and presets; mixed into `Client`, which gives `call` and `stubs`."""

    stubs: Any
    call: Callable[..., Any]

    # -- sweeps ----------------------------------------------------------------------

    def start_sweep(self, spec: pb.SweepSpec, *, workers: int = 0, record_points: bool = False) -> pb.Sweep:
        """Starts a sweep (returns at once, RUNNING); `workers` 0: the daemon's
        `sweep.workers`; `record_points`: one MCAP recording per point."""
        request = pb.StartSweepRequest(spec=spec, workers=workers, record_points=record_points)
        return self.call(self.stubs.sweeps.StartSweep, request)

    def plan_sweep(self, spec: pb.SweepSpec, shards: int = 0) -> pb.SweepPlanFile:
        """The plan `ckcm-sweep --plan` runs in `shards` (no run starts)."""
        return self.call(self.stubs.sweeps.PlanSweep, pb.PlanSweepRequest(spec=spec, shards=shards))

    def get_sweep(self, sweep_id: str) -> pb.Sweep:
        """One sweep: state and counts."""
        return self.call(self.stubs.sweeps.GetSweep, pb.GetSweepRequest(sweep_id=sweep_id))

    def list_sweeps(self) -> list[pb.Sweep]:
        """Every sweep the daemon keeps."""
        return list(self.call(self.stubs.sweeps.ListSweeps, pb.ListSweepsRequest()).sweeps)

    def cancel_sweep(self, sweep_id: str) -> pb.Sweep:
        """Cancels a sweep (the rows done are kept)."""
        return self.call(self.stubs.sweeps.CancelSweep, pb.CancelSweepRequest(sweep_id=sweep_id))

    def watch_sweep(self, sweep_id: str, from_index: int = 0) -> Iterator[pb.SweepUpdate]:
        """The sweep's updates as they come (rows in point order), until it ends."""
        stream = self.stubs.sweeps.WatchSweep(pb.WatchSweepRequest(sweep_id=sweep_id, from_index=from_index))
        try:
            yield from stream
        except grpc.RpcError as e:
            raise from_rpc_error(e) from None
        finally:
            stream.cancel()

    def wait_sweep(self, sweep_id: str) -> tuple[pb.Sweep, list[pb.SweepRow]]:
        """Watches the sweep to its end: the ended sweep and every row, in point order."""
        rows: list[pb.SweepRow] = []
        last = None
        for update in self.watch_sweep(sweep_id):
            rows.extend(update.rows)
            last = update.sweep
        if last is None or last.state == pb.SWEEP_STATE_RUNNING:
            last = self.get_sweep(sweep_id)
        return last, rows

    def sweep_results(self, sweep_id: str) -> Iterator[pb.SweepRow]:
        """Every row of the sweep's results file, in point order."""
        stream = self.stubs.sweeps.ReadSweepResults(pb.ReadSweepResultsRequest(sweep_id=sweep_id))
        try:
            for batch in stream:
                yield from batch.rows
        except grpc.RpcError as e:
            raise from_rpc_error(e) from None
        finally:
            stream.cancel()

    # -- tunings ---------------------------------------------------------------------

    def start_tuning(self, request: pb.StartTuningRequest) -> pb.Tuning:
        """Starts a tuning (`ckcm.sweeps.tuning(...)` builds the request); returns at once."""
        return self.call(self.stubs.tunings.StartTuning, request)

    def get_tuning(self, tuning_id: str) -> pb.Tuning:
        """One tuning: state, runs, best score and values, history."""
        return self.call(self.stubs.tunings.GetTuning, pb.GetTuningRequest(tuning_id=tuning_id))

    def list_tunings(self) -> list[pb.Tuning]:
        """Every tuning, newest first."""
        return list(self.call(self.stubs.tunings.ListTunings, pb.ListTuningsRequest()).tunings)

    def cancel_tuning(self, tuning_id: str) -> pb.Tuning:
        """Stops a tuning after its generation going; no preset is stored."""
        return self.call(self.stubs.tunings.CancelTuning, pb.CancelTuningRequest(tuning_id=tuning_id))

    def wait_tuning(self, tuning_id: str, timeout_s: float | None = None, poll_s: float = 0.2) -> pb.Tuning:
        """The tuning once it is no longer RUNNING, asked every `poll_s` (the API has no
        stream of a tuning); `DeadlineExceeded` after `timeout_s`."""
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        while True:
            t = self.get_tuning(tuning_id)
            if t.state != pb.TUNING_STATE_RUNNING:
                return t
            if deadline is not None and time.monotonic() >= deadline:
                raise error_for(
                    grpc.StatusCode.DEADLINE_EXCEEDED, f"tuning {tuning_id} still running after {timeout_s} s"
                )
            time.sleep(poll_s)

    # -- presets ---------------------------------------------------------------------

    def get_preset(self, name: str) -> pb.Preset:
        """A preset a tuning stored: its law, spec, scores and history."""
        return self.call(self.stubs.tunings.GetPreset, pb.GetPresetRequest(name=name))

    def list_presets(self) -> list[pb.Preset]:
        """Every stored preset."""
        return list(self.call(self.stubs.tunings.ListPresets, pb.ListPresetsRequest()).presets)

    def delete_preset(self, name: str) -> None:
        """Deletes a preset."""
        self.call(self.stubs.tunings.DeletePreset, pb.DeletePresetRequest(name=name))
