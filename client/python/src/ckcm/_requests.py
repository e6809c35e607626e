"""The request messages of the helpers, built from Python arguments; shared by the sync
client and the grpc.aio one so both send exactly the same thing."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Protocol

from . import trajectory as trajectories
from .custom import Custom
from .enums import Clock, Law, RunOrder, RunState, SampleField, SwitchingKind
from .setpoints import Streamed
from .v1 import ckcm_pb2 as pb


class _HasLeaseId(Protocol):
    @property
    def lease_id(self) -> str: ...


class _HasId(Protocol):
    @property
    def id(self) -> str: ...


LeaseRef = str | _HasLeaseId | None
ControllerRef = str | _HasId


def lease_id(lease: LeaseRef) -> str:
    """The id of a lease given as a `Lease`, a `pb.Lease` or its id (None: no lease)."""
    if lease is None:
        return ""
    return lease if isinstance(lease, str) else lease.lease_id


def controller_id(controller: ControllerRef) -> str:
    """The id of a controller given as a `pb.Controller` or its id."""
    return controller if isinstance(controller, str) else controller.id


def create_controller(
    rig_id: str,
    preset: Law | str | int | Custom | None,
    spec: pb.ControllerSpec | None,
    switching: pb.Switching | SwitchingKind | str | None,
    tuned_preset: str | None = None,
) -> pb.CreateControllerRequest:
    """CreateController from a law's preset (with its switching function), a custom law
    (`ckcm.Custom`), a whole spec, or a preset a tuning stored."""
    if isinstance(preset, Custom):
        if spec is not None or tuned_preset is not None or switching is not None:
            raise ValueError("create_controller: a ckcm.Custom law takes no spec, tuned_preset or switching")
        return pb.CreateControllerRequest(rig_id=rig_id, spec=preset.spec())
    given = [preset is not None, spec is not None, tuned_preset is not None]
    if sum(given) != 1:
        raise ValueError(
            "create_controller: give exactly one of preset (a law), spec (gains and options) "
            "or tuned_preset (a tuning's preset name)"
        )
    if tuned_preset is not None:
        if switching is not None:
            raise ValueError("switching: applies to a law's preset; a tuned preset has its own")
        return pb.CreateControllerRequest(rig_id=rig_id, tuned_preset=tuned_preset)
    if preset is None:
        assert spec is not None
        if switching is not None:
            raise ValueError("switching: applies to a preset; put it in the spec's gains instead")
        return pb.CreateControllerRequest(rig_id=rig_id, spec=spec)
    request = pb.CreateControllerRequest(rig_id=rig_id, preset=Law.parse(preset).proto_value)
    if switching is not None:
        if not isinstance(switching, pb.Switching):
            switching = pb.Switching(kind=SwitchingKind.parse(switching).proto_value)
        request.preset_switching.CopyFrom(switching)
    return request


def _trajectory(trajectory: pb.Trajectory | Streamed | None) -> pb.Trajectory:
    """The request's trajectory: a message as it is, a `Streamed` as its message, none
    as the paper's (52)."""
    if trajectory is None:
        return trajectories.paper()
    if isinstance(trajectory, Streamed):
        return trajectory.to_proto()
    return trajectory


def start_run(
    controller: ControllerRef,
    trajectory: pb.Trajectory | Streamed | None,
    duration_s: float,
    clock: Clock | str | int,
    simulation: pb.SimulationOptions | None,
    heartbeat_window_s: float,
    lease: LeaseRef,
) -> pb.StartRunRequest:
    """StartRun; the trajectory defaults to the paper's (52)."""
    return pb.StartRunRequest(
        controller_id=controller_id(controller),
        trajectory=_trajectory(trajectory),
        duration_s=duration_s,
        clock=Clock.parse(clock).proto_value,
        simulation=simulation,
        heartbeat_window_s=heartbeat_window_s,
        lease_id=lease_id(lease),
    )


def subscribe(
    run_id: str, decimation: int, fields: Iterable[SampleField | str] | None, from_start: bool
) -> pb.SubscribeRequest:
    """Subscribe to a run's samples (`fields` None or empty: all)."""
    return pb.SubscribeRequest(
        run_id=run_id,
        decimation=decimation,
        fields=[SampleField.parse(f).proto_value for f in fields or ()],
        from_start=from_start,
    )


def list_runs(
    rig_id: str | None,
    states: Iterable[RunState | str] | None,
    newest_first: bool,
    page_size: int,
) -> pb.ListRunsRequest:
    """The first page's ListRuns."""
    return pb.ListRunsRequest(
        page_size=page_size,
        rig_id=rig_id or "",
        states=[RunState.parse(s).proto_value for s in states or ()],
        order=(RunOrder.NEWEST_FIRST if newest_first else RunOrder.OLDEST_FIRST).proto_value,
    )


def acquire_lease(rig_id: str, holder: str, timeout_s: float, take_over: bool) -> pb.AcquireLeaseRequest:
    """AcquireLease."""
    return pb.AcquireLeaseRequest(rig_id=rig_id, holder=holder, timeout_s=timeout_s, take_over=take_over)


#: The interval of heartbeats and lease retention: a quarter of the window, as ckcmctl.
def keepalive_interval_s(window_s: float) -> float:
    """A quarter of the window (at least 2 ms)."""
    return max(window_s / 4.0, 0.002)
