"""Builders of the desired end-effector path (`ckcm.v1.Trajectory`), in metres and
seconds, with the defaults of `ckcmctl runs start`."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

from .v1 import ckcm_pb2 as pb

Point = Sequence[float]


def _point(p: Point, name: str) -> pb.Point:
    if len(p) != 2:
        raise ValueError(f"{name}: expected (x, y) in metres, got {p!r}")
    return pb.Point(x_m=float(p[0]), y_m=float(p[1]))


def paper() -> pb.Trajectory:
    """The path (52) of the paper, exactly as printed."""
    return pb.Trajectory(paper=pb.Trajectory.Paper())


def circle(
    center: Point = (0.3683, -0.4183),
    radius_m: float = 0.05,
    angular_velocity_rad_s: float = -math.pi,
    phase_rad: float = -math.pi / 2,
) -> pb.Trajectory:
    """p = c + r (cos θ, sin θ), θ = θ0 + ω t (negative ω: clockwise, as (52))."""
    return pb.Trajectory(
        circle=pb.Trajectory.Circle(
            center=_point(center, "center"),
            radius_m=radius_m,
            angular_velocity_rad_s=angular_velocity_rad_s,
            phase_rad=phase_rad,
        )
    )


def line(start: Point, end: Point, duration_s: float = 2.0) -> pb.Trajectory:
    """Constant speed from `start` to `end` over `duration_s`, then hold."""
    return pb.Trajectory(
        line=pb.Trajectory.Line(start=_point(start, "start"), end=_point(end, "end"), duration_s=duration_s)
    )


def minimum_jerk(start: Point, end: Point, duration_s: float = 2.0) -> pb.Trajectory:
    """Minimum-jerk, rest to rest, from `start` to `end` over `duration_s`, then hold."""
    return pb.Trajectory(
        minimum_jerk=pb.Trajectory.MinimumJerk(
            start=_point(start, "start"), end=_point(end, "end"), duration_s=duration_s
        )
    )


def waypoints(points: Iterable[tuple[float, Point]]) -> pb.Trajectory:
    """Minimum-jerk segments through `(time_s, (x, y))` points, the first at 0 s."""
    return pb.Trajectory(
        waypoints=pb.Trajectory.Waypoints(
            points=[pb.Waypoint(time_s=t, position=_point(p, f"points[{i}]")) for i, (t, p) in enumerate(points)]
        )
    )
