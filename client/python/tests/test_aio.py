"""The grpc.aio client against a real ckcmd (each test runs its own event loop)."""

from __future__ import annotations

import asyncio

import numpy as np
import pytest

import ckcm
import ckcm.aio


def test_async_rigs_runs_and_errors(daemon) -> None:
    async def main() -> None:
        async with await ckcm.aio.connect(daemon.url) as client:
            assert await client.health() == "SERVING"
            assert [r.id for r in await client.list_rigs()] == ["sim0"]
            with pytest.raises(ckcm.NotFound, match="rig `nope` not found"):
                await client.get_rig("nope")
            controller = await client.create_controller("sim0", ckcm.Law.SYN_TDE_NFTSMC)
            with pytest.raises(ckcm.InvalidArgument) as caught:
                await client.start_run(controller, duration_s=0.0)
            assert caught.value.field == "duration_s"
            run = await client.start_run(controller, duration_s=0.5)
            assert run.heartbeat is None
            ticks = [s.tick async for s in run.follow(from_start=True)]
            assert ticks == list(range(500))
            assert run.end is not None and run.end_reason is ckcm.EndReason.COMPLETED
            streamed = ckcm.SampleArrays.concatenate([a async for a in run.follow_arrays(from_start=True)])
            recorded = await client.recording_arrays(run.id)
            assert np.array_equal(streamed.e_m, recorded.e_m) and np.array_equal(streamed.tick, recorded.tick)

    asyncio.run(main())


def test_async_heartbeat_keeps_a_realtime_run_and_stops_with_it(daemon) -> None:
    async def main() -> None:
        async with await ckcm.aio.connect(daemon.url) as client:
            controller = await client.create_controller("sim0", "syn-tde-nftsmc")
            run = await client.start_run(controller, duration_s=2.0, clock=ckcm.Clock.REALTIME)
            assert run.heartbeat is not None and run.heartbeat.is_alive()
            ended = await run.wait()
            assert ckcm.EndReason(ended.end_reason) is ckcm.EndReason.COMPLETED, ended.halt.description
            assert run.heartbeat.beats >= 1 and not run.heartbeat.is_alive()
            async with await client.acquire_lease("sim0", holder="aio", timeout_s=0.5) as lease:
                stopped_run = await client.start_run(controller, duration_s=60.0, clock="realtime", lease=lease)
                ended = await stopped_run.stop()
                assert ckcm.EndReason(ended.end_reason) is ckcm.EndReason.STOPPED
            assert lease.keepalive is not None and not lease.keepalive.is_alive()
            # Without the heartbeat task the run is lost after its window.
            lost = await client.start_run(
                controller, duration_s=30.0, clock=ckcm.Clock.REALTIME, heartbeat_window_s=0.2, heartbeat=False
            )
            ended = await lost.wait()
            assert ckcm.EndReason(ended.end_reason) is ckcm.EndReason.HEARTBEAT_LOST

    asyncio.run(main())
