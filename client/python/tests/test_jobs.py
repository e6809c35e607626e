"""Sweeps, tunings and presets through the Python client, against a real ckcmd: a sweep
watched to its end with its rows and results file, a tuning to its preset, and a
controller made from that preset."""

from __future__ import annotations

import pytest

import ckcm
from ckcm import sweeps


def test_a_sweep_runs_its_points_and_serves_its_rows(client: ckcm.Client) -> None:
    base = client.create_controller("sim0", ckcm.Law.SYN_TDE_SMC)
    spec = sweeps.spec(base, [sweeps.values("gains.ksw", [4, 6]), sweeps.linear("mass_scale", 1.0, 1.2, 2)], duration_s=0.2)
    started = client.start_sweep(spec, workers=1)
    assert started.points == 4 and list(started.axes) == ["gains.ksw", "mass_scale"]
    ended, rows = client.wait_sweep(started.sweep_id)
    assert ended.state == ckcm.pb.SWEEP_STATE_COMPLETED, ended
    assert (ended.done, ended.completed) == (4, 4)
    assert [r.index for r in rows] == [0, 1, 2, 3]
    # The product, the last axis varying fastest.
    got = [(r.values[0].number, round(r.values[1].number, 12)) for r in rows]
    assert got == [(4.0, 1.0), (4.0, 1.2), (6.0, 1.0), (6.0, 1.2)]
    for r in rows:
        assert r.outcome == ckcm.pb.SWEEP_OUTCOME_COMPLETED and r.ticks == 200
        assert len(r.metrics.aate_mm) == 2 and all(v > 0 for v in r.metrics.aate_mm)
    # Another ksw, another result; the results file holds the same rows.
    assert rows[0].metrics.aate_mm != rows[2].metrics.aate_mm
    assert list(client.sweep_results(started.sweep_id)) == rows
    assert client.get_sweep(started.sweep_id).state == ckcm.pb.SWEEP_STATE_COMPLETED
    assert [s.sweep_id for s in client.list_sweeps()] == [started.sweep_id]


def test_a_sweep_of_listed_points_and_its_refusals(client: ckcm.Client) -> None:
    base = client.create_controller("sim0", ckcm.Law.LINEAR)
    spec = sweeps.spec(base, points=[[1.0, 3], [1.1, 4]], targets=["mass_scale", "seed"], duration_s=0.1)
    ended, rows = client.wait_sweep(client.start_sweep(spec).sweep_id)
    assert ended.state == ckcm.pb.SWEEP_STATE_COMPLETED and len(rows) == 2
    assert [r.values[1].number for r in rows] == [3.0, 4.0]
    with pytest.raises(ckcm.InvalidArgument) as caught:
        client.start_sweep(sweeps.spec(base, [sweeps.linear("gains.kp", 1.0, 2.0, 0)], duration_s=0.1))
    assert caught.value.field == "spec.axes[0].values.count", caught.value
    assert caught.value.violations[0].rule == "must be between 1 and 1000000, got 0"
    # A refused sweep changed nothing.
    assert len(client.list_sweeps()) == 1
    with pytest.raises(ckcm.NotFound):
        client.get_sweep("sweep-999999")
    with pytest.raises(ValueError, match="targets: required with points"):
        sweeps.spec(base, points=[[1.0]])
    with pytest.raises(ValueError, match="kind: must be one of real, integer, odd"):
        sweeps.param("gains.kp", 1, 2, kind="float")


def test_a_tuning_stores_a_preset_a_controller_is_made_from(client: ckcm.Client) -> None:
    base = client.create_controller("sim0", ckcm.Law.TDE_LINEAR)
    request = sweeps.tuning(
        base,
        [sweeps.param("gains.kp", 1000.0, 100000.0, log=True)],
        "py-kp",
        16,
        duration_s=0.3,
        seed=4,
        objective=ckcm.pb.TuneObjective(aate_weight=1.0, chattering_weight=0.1),
    )
    started = client.start_tuning(request)
    assert started.preset_name == "py-kp" and list(started.targets) == ["gains.kp"]
    tuning = client.wait_tuning(started.tuning_id, timeout_s=300)
    assert tuning.state == ckcm.pb.TUNING_STATE_COMPLETED, tuning.error
    assert 0 < tuning.runs <= 16
    assert [t.tuning_id for t in client.list_tunings()] == [started.tuning_id]
    preset = client.get_preset("py-kp")
    assert [p.name for p in client.list_presets()] == ["py-kp"]
    assert preset.best.value < preset.start.value
    assert preset.history[0].phase == "start"
    kp = preset.values[0]
    controller = client.create_controller("sim0", tuned_preset="py-kp")
    assert ckcm.Law(controller.law) is ckcm.Law.TDE_LINEAR
    assert list(controller.spec.gains.tde_linear.kp) == [kp, kp]
    # The name is taken now; a missing preset is named; one source only.
    with pytest.raises(ckcm.CkcmError, match="preset `py-kp` exists"):
        client.start_tuning(request)
    with pytest.raises(ckcm.NotFound, match="preset `nope` not found"):
        client.create_controller("sim0", tuned_preset="nope")
    with pytest.raises(ValueError, match="exactly one of preset"):
        client.create_controller("sim0", ckcm.Law.LINEAR, tuned_preset="py-kp")
    client.delete_preset("py-kp")
    assert client.list_presets() == []
