"""examples/ray_tune.py: Ray Tune with Optuna's CMA-ES sampler tuning gains on real ckcmd
replicas; its search space against the daemon's validation, one trial's scoring (a halt
included), the replicas it spawns, and a whole search on a local Ray with two workers."""

from __future__ import annotations

import importlib.util
import json
import math
import os
import pathlib
import random
import re
import subprocess
import sys
import types
from typing import Any

import pytest
from google.protobuf import json_format

import ckcm

from .conftest import Daemon, ckcmd_binary, start_daemon

EXAMPLE = pathlib.Path(__file__).resolve().parents[1] / "examples" / "ray_tune.py"
# Every odd (p, q) with q <= 21 and 1 < p/q < 2: what the exponent sampling must cover.
ODD_PAIRS = {(p, q) for q in range(3, 22, 2) for p in range(q + 2, 2 * q, 2)}


@pytest.fixture(scope="module")
def example() -> types.ModuleType:
    spec = importlib.util.spec_from_file_location("ray_tune_example", EXAMPLE)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    # Registered first: its dataclasses look their module up while being made.
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def settings(example: types.ModuleType, law: str = "LINEAR", switching: str = "sign", duration_s: float = 1.0) -> Any:
    return example.Settings(
        law=law,
        switching=switching,
        duration_s=duration_s,
        seed=1,
        chattering_weight=0.1,
        saturation_weight=10.0,
        halt_objective=1000.0,
        token=None,
    )


def expected_objective(trial: dict, weights: dict) -> float:
    """The objective the docstring of the example defines, recomputed from a trial's metrics."""
    if trial["halted"]:
        return weights["halt_objective"] * (2.0 - trial["ticks"] / trial["total_ticks"])
    aate = sum(trial["aate_mm"]) / len(trial["aate_mm"])
    chattering = sum(trial["chattering_n"]) / len(trial["chattering_n"])
    return aate + weights["chattering_weight"] * chattering + weights["saturation_weight"] * trial["saturated_fraction"]


def test_the_exponent_sampling_gives_every_valid_odd_pair_and_nothing_else(example: types.ModuleType) -> None:
    seen = set()
    for q_index in range(1, example.MAX_Q_INDEX + 1):
        # The bins' edges, their middles, and both ends of [0, 1].
        for k in range(0, 2 * q_index + 1):
            seen.add(example.nftsmc_exponent(q_index, k / (2 * q_index)))
    assert seen == ODD_PAIRS
    for p, q in ODD_PAIRS:
        assert example.nftsmc_exponent(*example.nftsmc_sample(p, q)) == (p, q)


def test_every_law_starts_from_its_preset_and_samples_only_valid_gains(
    example: types.ModuleType, client: ckcm.Client
) -> None:
    rng = random.Random(7)
    for law in ckcm.Law.paper():
        for switching in ("sign", "sat") if law in example.SLIDING else ("sign",):
            preset = client.create_controller("sim0", law)
            client.delete_controller(preset)
            # The first trial's point maps back to exactly the daemon's preset gains.
            params = example.preset_params(preset.spec, law, switching)
            gains = json_format.ParseDict(example.gains_of(law, params, 2, switching), ckcm.pb.LawGains())
            field = example.LAW_FIELD[law]
            expected = getattr(preset.spec.gains, field)
            got = getattr(gains, field)
            if switching == "sign":
                assert got == expected, (law, got, expected)
            else:
                assert got.switching.phi == 0.01 and got.switching.kind == ckcm.SwitchingKind.SAT
                got.ClearField("switching")
                expected.ClearField("switching")
                assert got == expected, (law, got, expected)
            # Random points of the whole space, the ends of every range included: the
            # daemon accepts every one.
            for n in range(12):
                point = {}
                for name, (lo, hi) in example.SPACES[law].items():
                    edge = {0: lo, 1: hi}.get(n)
                    point[name] = edge if edge is not None else math.exp(rng.uniform(math.log(lo), math.log(hi)))
                for i in ("1", "2"):
                    point[f"q{i}_index"] = rng.randint(1, example.MAX_Q_INDEX)
                    point[f"p{i}_fraction"] = {0: 0.0, 1: 1.0}.get(n, rng.random())
                point["phi"] = {0: example.PHI_RANGE[0], 1: example.PHI_RANGE[1]}.get(n, 0.05)
                spec = ckcm.gains.spec(
                    json_format.ParseDict(example.gains_of(law, point, 2, switching), ckcm.pb.LawGains())
                )
                controller = client.create_controller("sim0", spec=spec)
                client.delete_controller(controller)


def test_a_trial_scores_a_completed_run_and_a_halted_one(
    example: types.ModuleType, daemon: Daemon, client: ckcm.Client
) -> None:
    slot = example.Slot(daemon.url, "sim0", 2)
    weights = {"chattering_weight": 0.1, "saturation_weight": 10.0, "halt_objective": 1000.0}
    good = example.evaluate(slot, {"mbar_kg": 1.0, "kp": 1e6, "kd": 1e3}, settings(example))
    assert good["end_reason"] == "COMPLETED" and not good["halted"]
    assert good["ticks"] == good["total_ticks"] == 1000
    assert math.isclose(good["objective"], expected_objective(good, weights), rel_tol=1e-12)
    # The run's own metrics, as the daemon keeps them.
    run = client.get_run(good["run_id"])
    assert list(run.metrics.aate_mm) == good["aate_mm"] and list(run.metrics.chattering_n) == good["chattering_n"]
    assert 0 < good["objective"] < 1.0, good

    # Gains far too low: |e| passes the rig's tracking limit within a fraction of a second.
    bad = example.evaluate(slot, {"mbar_kg": 0.01, "kp": 10.0, "kd": 1.0}, settings(example))
    assert bad["end_reason"] == "LIMIT_TRIP" and bad["halted"], bad
    assert "tracking_error_max_m" in bad["halt"], bad["halt"]
    assert 0 < bad["ticks"] < bad["total_ticks"]
    assert math.isclose(bad["objective"], expected_objective(bad, weights), rel_tol=1e-12)
    assert 1000.0 < bad["objective"] < 2000.0
    # The latch that halt left is reset, and no controller is left behind.
    assert ckcm.RigState(client.get_rig("sim0").state) is ckcm.RigState.IDLE
    assert list(client.list_controllers()) == []


def test_an_e_stop_is_not_reset_by_a_trial(example: types.ModuleType, daemon: Daemon, client: ckcm.Client) -> None:
    client.estop("sim0", by="test")
    with pytest.raises(ckcm.FailedPrecondition, match="e-stopped"):
        example.evaluate(example.Slot(daemon.url, "sim0", 2), {"mbar_kg": 1.0, "kp": 1e6, "kd": 1e3}, settings(example))
    assert ckcm.RigState(client.get_rig("sim0").state) is ckcm.RigState.ESTOPPED
    assert list(client.list_controllers()) == []


def test_spawned_replicas_serve_and_stop(example: types.ModuleType, tmp_path: pathlib.Path) -> None:
    with example.spawned(2, str(ckcmd_binary()), tmp_path) as replicas:
        urls = [r.url for r in replicas]
        assert len(set(urls)) == 2
        for url in urls:
            with ckcm.connect(url) as client:
                assert client.health() == "SERVING"
                assert [r.id for r in client.list_rigs()] == ["sim0"]
        slots = example.discover_slots(urls, None, None)
        assert [(s.url, s.rig_id, s.dof) for s in slots] == [(url, "sim0", 2) for url in urls]
        assert example.discover_slots(urls, None, "sim0") == slots
        with pytest.raises(SystemExit, match=f"--ckcmd {urls[0]}: the replica has no simulated rig 'lab'"):
            example.discover_slots(urls, None, "lab")
    assert [r.process.returncode for r in replicas] == [0, 0]
    assert all((tmp_path / f"replica-{i}" / "data").is_dir() for i in range(2))


def test_bad_arguments_are_refused_before_anything_starts() -> None:
    for args, message in (
        (["--spawn", "2", "--samples", "0"], "--samples: must be at least 1, got 0"),
        (["--spawn", "2", "--law", "pid"], "--law: Law: expected one of"),
        (["--spawn", "2", "--duration", "nan"], "--duration: must be finite and > 0"),
        (["--samples", "4"], "no replicas: give --ckcmd URL (repeatable), --spawn N, or both"),
    ):
        out = subprocess.run([sys.executable, str(EXAMPLE), *args], capture_output=True, text=True, timeout=60)
        assert out.returncode == 2 and message in out.stderr, (args, out.stderr)


def test_a_search_on_a_local_ray_with_two_workers_over_two_replicas(daemon: Daemon, tmp_path: pathlib.Path) -> None:
    # Two replicas: the test's daemon by its URL, and one the example spawns itself,
    # whose data dir it keeps for the test to read back.
    out_path, kept = tmp_path / "tuned.json", tmp_path / "spawned"
    args = [str(EXAMPLE), "--law", "linear", "--samples", "8", "--duration", "1", "--workers", "2", "--seed", "3"]
    args += ["--ckcmd", daemon.url, "--spawn", "1", "--ckcmd-binary", str(ckcmd_binary()), "--data-dir", str(kept)]
    args += ["--out", str(out_path)]
    env = {k: v for k, v in os.environ.items() if not k.startswith(("CKCM", "RAY_"))}
    out = subprocess.run([sys.executable, *args], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, f"exit {out.returncode}\n{out.stdout}\n{out.stderr}"

    text = out_path.read_text()
    report = json.loads(text)
    assert json.loads(json.dumps(report)) == report
    assert report["law"] == "LINEAR" and report["samples"] == 8 and report["workers"] == 2
    assert report["errors"] == []
    assert (
        0 < report["ray_start_s"]
        and 0 < report["fit_s"]
        and report["ray_start_s"] + report["fit_s"] <= report["wall_s"]
    )
    urls = report["replicas"]
    assert len(urls) == 2 and urls[0] == daemon.url and urls[1] != daemon.url
    trials = report["trials"]
    assert [t["index"] for t in trials] == list(range(8))
    assert len({t["trial_id"] for t in trials}) == 8

    best = report["best"]
    assert best == min(trials, key=lambda t: t["objective"])
    assert best["objective"] <= trials[0]["objective"]
    assert not best["halted"]
    match = re.search(r"^best: trial (\d+) objective (\S+) ", out.stdout, flags=re.M)
    assert match and int(match.group(1)) == best["index"], out.stdout
    assert math.isclose(float(match.group(2)), best["objective"], rel_tol=1e-5)
    assert re.search(r"^8 trials of LINEAR in \S+ s on 2 replicas \(2 workers\), 0 failed$", out.stdout, flags=re.M)
    # Quiet: the summary, the timing, the best and its AATE, the file; no tables of Ray's.
    assert len(out.stdout.splitlines()) == 5 and out.stdout.endswith(f"wrote {out_path}\n"), out.stdout

    # The spawned replica was stopped at the end; a daemon started on its data dir lists
    # the runs it served (the run catalog survives a restart).
    spawned = start_daemon(kept / "replica-0")
    try:
        served = {daemon.url: daemon.url, urls[1]: spawned.url}
        by_replica: dict[str, set[str]] = {url: set() for url in urls}
        with ckcm.connect(daemon.url) as client:
            preset = client.create_controller("sim0", ckcm.Law.LINEAR)
            client.delete_controller(preset)
        weights = report["settings"]
        for t in trials:
            # Each trial: its gains a valid LINEAR controller (one positive value per
            # joint), its objective the formula over its run's metrics, its run on the
            # replica it names, with the gains and metrics it reports.
            gains = json_format.ParseDict(t["gains"], ckcm.pb.LawGains())
            assert gains.WhichOneof("gains") == "linear"
            for values in (gains.linear.mbar_kg, gains.linear.kp, gains.linear.kd):
                assert len(values) == 2 and values[0] == values[1] and math.isfinite(values[0]) and values[0] > 0
            assert math.isclose(t["objective"], expected_objective(t, weights), rel_tol=1e-12), t
            assert t["end_reason"] in ("COMPLETED", "LIMIT_TRIP"), t
            with ckcm.connect(served[t["replica"]]) as client:
                run = client.get_run(t["run_id"])
                assert ckcm.EndReason(run.end_reason).name == t["end_reason"]
                assert list(run.metrics.aate_mm) == t["aate_mm"]
                assert run.spec.gains.linear == gains.linear
            by_replica[t["replica"]].add(t["run_id"])
        # The first trial is Table 2's preset, as the daemon gives it.
        assert json_format.ParseDict(trials[0]["gains"], ckcm.pb.LawGains()).linear == preset.spec.gains.linear

        for url in urls:
            with ckcm.connect(served[url]) as client:
                listed = {r.id for r in client.list_runs()}
                # Every run the replica holds is a trial's, and it served at least one.
                assert listed == by_replica[url] and len(listed) >= 1, (url, listed, by_replica)
                assert report["runs_per_replica"][url] == len(listed)
                assert list(client.list_controllers()) == []
                assert ckcm.RigState(client.get_rig("sim0").state) is ckcm.RigState.IDLE
    finally:
        assert spawned.stop() == 0, spawned.log_tail()
