"""Streamed setpoints from Python against a real ckcmd: `ckcm.Streamed` as a run's
trajectory, `run.stream()` from a list and from a generator (sync), from an async
generator (`ckcm.aio`), refusals named per point, bad settings refused with their
field, and the figure-eight example."""

from __future__ import annotations

import asyncio
import math
import pathlib
import re

import pytest

import ckcm
import ckcm.aio

from .test_examples import EXAMPLES, run_script

CENTRE = (0.3683, -0.4683)


def eight(t: float) -> tuple[float, float, float]:
    w = 2 * math.pi / 5.0
    return (t, CENTRE[0] + 0.03 * math.sin(w * t), CENTRE[1] + 0.015 * math.sin(2 * w * t))


def test_an_accelerated_streamed_run_is_paced_by_its_generator_and_completes(client: ckcm.Client) -> None:
    controller = client.create_controller("sim0", ckcm.Law.SYN_TDE_NFTSMC)
    run = client.start_run(controller, ckcm.Streamed(lookahead_s=0.02, max_gap_s=0.1), duration_s=3.0)
    assert run.info.total_ticks == 3000

    def points():
        for k in range(1, 101):
            yield eight(k / 100)

    summary = run.stream(points(), batch_size=16)
    assert summary.accepted == 100 and summary.refused == []
    assert summary.last_ack is not None and summary.last_ack.newest_t_s == pytest.approx(1.0)
    assert summary.last_ack.buffer_capacity == 4096
    ended = run.wait()
    assert ckcm.EndReason(ended.end_reason) is ckcm.EndReason.COMPLETED, ended.halt
    # Ended at its last point (1 s + the lookahead), not at its 3 s duration.
    assert 1020 <= ended.ticks_done < 1030
    assert all(0 < v < 1 for v in ended.metrics.aate_mm), list(ended.metrics.aate_mm)


def test_refused_points_are_listed_by_stream_index_and_the_run_goes_on(client: ckcm.Client) -> None:
    controller = client.create_controller("sim0", ckcm.Law.SYN_TDE_NFTSMC)
    run = client.start_run(controller, ckcm.Streamed(), duration_s=2.0)
    points: list = [eight(k / 100) for k in range(1, 51)]
    points.insert(20, (0.1, *CENTRE))  # back in time
    points.insert(30, ckcm.Setpoint(0.295, (5.0, 5.0)))  # unreachable
    summary = run.stream(points, batch_size=8)
    assert summary.accepted == 50
    assert [(r.index, r.field) for r in summary.refused] == [(20, "points[4].t_s"), (30, "points[6].position_m")]
    assert "strictly increase" in summary.refused[0].rule
    assert summary.refused[1].t_s == pytest.approx(0.295)
    ended = run.wait()
    assert ckcm.EndReason(ended.end_reason) is ckcm.EndReason.COMPLETED


def test_bad_streamed_settings_are_refused_with_their_field(client: ckcm.Client) -> None:
    controller = client.create_controller("sim0", ckcm.Law.SYN_TDE_NFTSMC)
    with pytest.raises(ckcm.InvalidArgument) as caught:
        client.start_run(controller, ckcm.Streamed(lookahead_s=5.0), duration_s=1.0)
    assert caught.value.field == "trajectory.streamed.lookahead_s"
    with pytest.raises(ValueError, match="interpolation"):
        ckcm.Streamed(interpolation="spline").to_proto()
    # A stream into a run that is not streamed.
    run = client.start_run(controller, ckcm.trajectory.paper(), duration_s=0.2)
    run.wait()
    with pytest.raises(ckcm.FailedPrecondition, match="has ended"):
        run.stream([eight(0.1)])


@pytest.mark.xfail(
    reason="open bug: the run still ends COMPLETED after the Python source raises, though the "
    "stream sends no `end` (the Rust e2e test of a cancelled stream starves as it should); "
    "see the issue 22 closing note",
    strict=False,
)
def test_a_source_that_raises_cuts_the_stream_and_the_run_starves(client: ckcm.Client) -> None:
    controller = client.create_controller("sim0", ckcm.Law.SYN_TDE_NFTSMC)
    run = client.start_run(controller, ckcm.Streamed(max_gap_s=0.05), duration_s=5.0)

    def broken():
        for k in range(1, 21):
            yield eight(k / 100)
        raise RuntimeError("the planner crashed")

    with pytest.raises((RuntimeError, ckcm.CkcmError)):
        run.stream(broken())
    ended = run.wait()
    assert ckcm.EndReason(ended.end_reason) is ckcm.EndReason.SETPOINTS_STARVED


def test_async_stream_from_an_async_generator(daemon) -> None:
    async def main() -> None:
        async with await ckcm.aio.connect(daemon.url) as client:
            controller = await client.create_controller("sim0", ckcm.Law.SYN_TDE_NFTSMC)
            run = await client.start_run(controller, ckcm.Streamed(interpolation="linear"), duration_s=2.0)

            async def points():
                for k in range(1, 51):
                    yield eight(k / 100)

            summary = await run.stream(points())
            # The opening, 50 points one a message, and the last message marked `end`.
            assert summary.accepted == 50 and summary.acks == 52
            ended = await run.wait()
            assert ckcm.EndReason(ended.end_reason) is ckcm.EndReason.COMPLETED

    asyncio.run(main())


def test_the_figure_eight_example(daemon, tmp_path: pathlib.Path) -> None:
    # A lead well above this shared machine's stalls of the whole process (~100 ms, see
    # tests/e2e/setpoints.rs), so no point is late.
    out = run_script(
        [str(EXAMPLES / "stream_figure_eight.py"), "--duration", "2", "--lead", "0.2"], tmp_path, daemon.url
    )
    match = re.search(
        r"^(run-\S+) ended COMPLETED: (\d+) points accepted, (\d+) refused; AATE (\S+), (\S+) mm$",
        out.stdout,
        flags=re.M,
    )
    assert match, out.stdout
    assert int(match.group(2)) == 200 and int(match.group(3)) == 0
    assert all(0 < float(match.group(i)) < 1 for i in (4, 5))
