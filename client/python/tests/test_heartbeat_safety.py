"""REALTIME runs and their automatic heartbeat, the e-stop, reset and leases, against a
real ckcmd. No test times anything: each waits on the run's end (WaitRun) and asserts
states, end reasons and halt records."""

from __future__ import annotations

import pytest

import ckcm


def realtime(client: ckcm.Client, duration_s: float, **kwargs: object) -> ckcm.Run:
    controller = client.create_controller("sim0", ckcm.Law.SYN_TDE_NFTSMC)
    return client.start_run(controller, duration_s=duration_s, clock=ckcm.Clock.REALTIME, **kwargs)  # type: ignore[arg-type]


def test_a_realtime_run_lives_3_s_on_the_automatic_heartbeat(client: ckcm.Client) -> None:
    run = realtime(client, 3.0)
    assert run.info.heartbeat_window_s == 1.0, "the daemon's default window"
    assert run.heartbeat is not None and run.heartbeat.is_alive()
    assert run.heartbeat.interval_s == 0.25
    ended = run.wait()
    assert ckcm.EndReason(ended.end_reason) is ckcm.EndReason.COMPLETED, ended.halt.description
    assert ended.ticks_done == ended.total_ticks == 3000
    # Three seconds with a one-second window take at least two beats; wait() ended it.
    assert run.heartbeat.beats >= 2 and run.heartbeat.failures == 0
    assert not run.heartbeat.is_alive() and run.heartbeat.ended_by == "stopped"


def test_the_same_run_without_the_heartbeat_is_lost(client: ckcm.Client) -> None:
    run = realtime(client, 3.0, heartbeat=False)
    assert run.heartbeat is None
    ended = run.wait()
    assert ckcm.EndReason(ended.end_reason) is ckcm.EndReason.HEARTBEAT_LOST
    assert ckcm.HaltRule(ended.halt.rule) is ckcm.HaltRule.HEARTBEAT_LOST
    assert ended.halt.bound == 1.0, "the bound is the window"
    assert ended.ticks_done < ended.total_ticks
    # A lapse latches the rig until ResetRig.
    assert ckcm.RigState(client.get_rig("sim0").state) is ckcm.RigState.FAULTED
    assert ckcm.RigState(client.reset_rig("sim0").state) is ckcm.RigState.IDLE


def test_stop_ends_the_run_and_its_heartbeat(client: ckcm.Client) -> None:
    run = realtime(client, 60.0)
    ended = run.stop()
    assert ckcm.EndReason(ended.end_reason) is ckcm.EndReason.STOPPED
    assert ckcm.HaltRule(ended.halt.rule) is ckcm.HaltRule.STOPPED
    assert run.heartbeat is not None and not run.heartbeat.is_alive()
    # Stopping an ended run answers with how it ended.
    assert ckcm.EndReason(run.stop().end_reason) is ckcm.EndReason.STOPPED


def test_leaving_the_with_block_stops_the_run(client: ckcm.Client) -> None:
    with realtime(client, 60.0) as run:
        assert run.state is ckcm.RunState.RUNNING
    assert run.end_reason is ckcm.EndReason.STOPPED
    assert run.heartbeat is not None and not run.heartbeat.is_alive()


def test_closing_the_client_stops_the_heartbeat(daemon) -> None:
    with ckcm.connect(daemon.url) as watcher:
        owner = ckcm.connect(daemon.url)
        run = realtime(owner, 60.0)
        assert run.heartbeat is not None and run.heartbeat.is_alive()
        owner.close()
        assert not run.heartbeat.is_alive()
        ended = watcher.wait_run(run.id, timeout_s=30.0)
        assert ckcm.EndReason(ended.end_reason) is ckcm.EndReason.HEARTBEAT_LOST


def test_estop_halts_latches_and_reset_clears(client: ckcm.Client) -> None:
    run = realtime(client, 60.0)
    rigs = client.estop("sim0", by="pytest")
    assert [(r.id, ckcm.RigState(r.state)) for r in rigs] == [("sim0", ckcm.RigState.ESTOPPED)]
    assert rigs[0].estop.by == "pytest" and rigs[0].estop.run_id == run.id
    ended = run.wait()
    assert ckcm.EndReason(ended.end_reason) is ckcm.EndReason.ESTOP
    assert ended.halt.tick == ended.halt.trigger_tick
    assert run.heartbeat is not None and not run.heartbeat.is_alive()
    controller = client.create_controller("sim0", ckcm.Law.LINEAR)
    with pytest.raises(ckcm.FailedPrecondition, match="is e-stopped"):
        client.start_run(controller, duration_s=0.1)
    assert ckcm.RigState(client.reset_rig("sim0", by="pytest").state) is ckcm.RigState.IDLE
    again = client.start_run(controller, duration_s=0.1)
    assert ckcm.EndReason(again.wait().end_reason) is ckcm.EndReason.COMPLETED


def test_a_leased_rig_takes_commands_only_under_its_lease(client: ckcm.Client) -> None:
    controller = client.create_controller("sim0", ckcm.Law.SYN_TDE_NFTSMC)
    with client.acquire_lease("sim0", holder="pytest", timeout_s=0.5) as lease:
        assert lease.lease_id and lease.info.holder == "pytest" and lease.info.timeout_s == 0.5
        assert client.get_rig("sim0").lease.lease_id == lease.lease_id
        with pytest.raises(ckcm.FailedPrecondition, match="pytest"):
            client.start_run(controller, duration_s=0.1)
        # 2 s under a 0.5 s lease: it lives because the lease is retained meanwhile.
        run = client.start_run(controller, duration_s=2.0, clock="realtime", lease=lease)
        assert run.info.lease_id == lease.lease_id
        ended = run.wait()
        assert ckcm.EndReason(ended.end_reason) is ckcm.EndReason.COMPLETED, ended.halt.description
        assert lease.keepalive is not None and lease.keepalive.beats >= 3
    assert lease.keepalive is not None and not lease.keepalive.is_alive()
    assert not client.get_rig("sim0").HasField("lease")
    with pytest.raises(ckcm.NotFound, match=f"lease `{lease.lease_id}` not found"):
        lease.retain()


def test_a_lease_not_retained_goes_stale_and_its_run_halts(client: ckcm.Client) -> None:
    controller = client.create_controller("sim0", ckcm.Law.SYN_TDE_NFTSMC)
    lease = client.acquire_lease("sim0", timeout_s=0.2, keep_alive=False)
    assert lease.keepalive is None and lease.info.holder.startswith("python")
    run = client.start_run(controller, duration_s=30.0, clock=ckcm.Clock.REALTIME, lease=lease)
    ended = run.wait()
    assert ckcm.EndReason(ended.end_reason) is ckcm.EndReason.LEASE_LOST
    with pytest.raises(ckcm.FailedPrecondition):
        lease.retain()
