"""Building sweeps and tunings from Python values: axes (`values`, `linear`, `log`,
`integers`, `random`), the sweep spec, tuned parameters and the StartTuning request. The
daemon checks every range and names the field of what it refuses (docs/tuning.md)."""

from __future__ import annotations

from collections.abc import Iterable, Sequence

from . import trajectory as trajectories
from ._requests import ControllerRef, controller_id
from .v1 import ckcm_pb2 as pb

Value = float | int | str


def value(v: Value | pb.SweepValue) -> pb.SweepValue:
    """One axis value: a number, or a word (`sign`, `sat:0.01`, `difference`)."""
    if isinstance(v, pb.SweepValue):
        return v
    if isinstance(v, bool):
        raise TypeError("a sweep value is a number or a word, not a bool")
    if isinstance(v, str):
        return pb.SweepValue(text=v)
    return pb.SweepValue(number=float(v))


def values(target: str, items: Iterable[Value]) -> pb.SweepAxis:
    """An axis over the values listed, in order."""
    return pb.SweepAxis(target=target, list=pb.SweepValueList(values=[value(v) for v in items]))


def linear(target: str, first: float, last: float, count: int) -> pb.SweepAxis:
    """`count` values evenly spaced from `first` to `last`, both included."""
    return pb.SweepAxis(target=target, linear=pb.SweepRange(first=first, last=last, count=count))


def log(target: str, first: float, last: float, count: int) -> pb.SweepAxis:
    """`count` values evenly spaced in log from `first` to `last` (both > 0), included."""
    return pb.SweepAxis(target=target, log=pb.SweepRange(first=first, last=last, count=count))


def integers(target: str, first: int, last: int, step: int = 1) -> pb.SweepAxis:
    """The integers `first`, `first + step`, … up to `last`."""
    return pb.SweepAxis(target=target, integers=pb.SweepIntegers(first=first, last=last, step=step))


def random(target: str, low: float, high: float, count: int, seed: int = 0, log: bool = False) -> pb.SweepAxis:
    """`count` samples uniform in [low, high) (in log when `log`), seeded."""
    return pb.SweepAxis(
        target=target, random=pb.SweepRandom(low=low, high=high, count=count, seed=seed, log=log)
    )


def spec(
    controller: ControllerRef,
    axes: Sequence[pb.SweepAxis] = (),
    *,
    duration_s: float = 20.0,
    trajectory: pb.Trajectory | None = None,
    simulation: pb.SimulationOptions | None = None,
    zip_axes: bool = False,
    points: Sequence[Sequence[Value]] | None = None,
    targets: Sequence[str] | None = None,
) -> pb.SweepSpec:
    """A sweep over the base `controller` (its rig's simulation twin): the product of
    `axes` (the last varying fastest; `zip_axes`: value i of every axis together), or
    the `points` listed one by one with their `targets` (axes without values). The
    trajectory defaults to the paper's (52)."""
    axis_list = list(axes)
    if points is not None:
        if axis_list:
            raise ValueError("spec: give axes with values, or points with their targets, not both")
        if not targets:
            raise ValueError("targets: required with points (one per value of a point)")
        axis_list = [pb.SweepAxis(target=t) for t in targets]
    return pb.SweepSpec(
        controller_id=controller_id(controller),
        trajectory=trajectory if trajectory is not None else trajectories.paper(),
        duration_s=duration_s,
        simulation=simulation,
        axes=axis_list,
        combine=pb.SWEEP_COMBINE_ZIP if zip_axes else pb.SWEEP_COMBINE_PRODUCT,
        points=[pb.SweepPoint(values=[value(v) for v in p]) for p in points or ()],
    )


#: The kinds of a tuned value, by name.
TUNE_KINDS = {"real": pb.TUNE_KIND_REAL, "integer": pb.TUNE_KIND_INTEGER, "odd": pb.TUNE_KIND_ODD}


def param(target: str, low: float, high: float, *, log: bool = False, kind: str = "real") -> pb.TuneParam:
    """One tuned value: its target (as an axis's, `gains.k1`) and range; `kind` `real`,
    `integer` or `odd` (the NFTSMC exponents)."""
    if kind not in TUNE_KINDS:
        raise ValueError(f"kind: must be one of {', '.join(TUNE_KINDS)}, got {kind!r}")
    return pb.TuneParam(target=target, low=low, high=high, log=log, kind=TUNE_KINDS[kind])


def tuning(
    controller: ControllerRef,
    params: Sequence[pb.TuneParam],
    preset_name: str,
    budget: int,
    *,
    duration_s: float = 20.0,
    trajectory: pb.Trajectory | None = None,
    simulation: pb.SimulationOptions | None = None,
    scenario_targets: Sequence[str] = (),
    scenarios: Sequence[Sequence[Value]] = (),
    objective: pb.TuneObjective | None = None,
    polish_share: float | None = None,
    population: int = 0,
    seed: int = 0,
    workers: int = 0,
) -> pb.StartTuningRequest:
    """StartTuning: `params` of the base `controller` searched with at most `budget`
    runs, the best stored as the preset `preset_name`."""
    request = pb.StartTuningRequest(
        controller_id=controller_id(controller),
        trajectory=trajectory if trajectory is not None else trajectories.paper(),
        duration_s=duration_s,
        simulation=simulation,
        params=list(params),
        scenario_targets=list(scenario_targets),
        scenarios=[pb.SweepPoint(values=[value(v) for v in s]) for s in scenarios],
        objective=objective,
        budget=budget,
        population=population,
        seed=seed,
        preset_name=preset_name,
        workers=workers,
    )
    if polish_share is not None:
        request.polish_share = polish_share
    return request
