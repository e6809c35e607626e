"""Runs, their telemetry, their recordings and the run catalog, against a real ckcmd."""

from __future__ import annotations

import csv
import io
import json
import pathlib

import numpy as np
import pytest

import ckcm
from ckcm.samples import ALL_FIELDS


def accelerated(client: ckcm.Client, law: ckcm.Law = ckcm.Law.SYN_TDE_NFTSMC, duration_s: float = 0.5) -> ckcm.Run:
    controller = client.create_controller("sim0", law)
    return client.start_run(controller, ckcm.trajectory.paper(), duration_s=duration_s, clock=ckcm.Clock.ACCELERATED)


def test_an_accelerated_run_followed_from_tick_0(client: ckcm.Client) -> None:
    run = accelerated(client)
    assert run.heartbeat is None, "an ACCELERATED run on sim0 needs no heartbeat"
    assert run.info.total_ticks == 500
    follow = run.follow(from_start=True)
    ticks = [s.tick for s in follow]
    assert ticks == list(range(500))
    assert follow.end is not None and follow.lost_total == 0 and follow.end.delivered == 500
    assert run.state is ckcm.RunState.ENDED and run.end_reason is ckcm.EndReason.COMPLETED
    ended = run.wait()
    assert ended.ticks_done == 500 and len(ended.metrics.aate_mm) == 2
    assert all(0 < v < 1 for v in ended.metrics.aate_mm), list(ended.metrics.aate_mm)


def test_follow_arrays_decimated_with_selected_fields(client: ckcm.Client) -> None:
    run = accelerated(client)
    follow = run.follow_arrays(decimation=10, fields=[ckcm.SampleField.E, "force"], from_start=True)
    parts = list(follow)
    assert parts and follow.end is not None
    arrays = ckcm.SampleArrays.concatenate(parts)
    assert arrays.tick.tolist() == list(range(0, 500, 10))
    assert np.allclose(arrays.t_s, arrays.tick * run.info.period_s, rtol=0, atol=1e-12)
    assert arrays.e_m.shape == (50, 2) and arrays.force_n.shape == (50, 2)
    assert arrays.q_m.shape == (50, 0), "a field not selected is empty"
    assert np.isnan(arrays.rtt_s).all() and not arrays.state_missing.any()


def test_a_recording_read_into_numpy_equals_the_live_stream(client: ckcm.Client) -> None:
    controller = client.create_controller("sim0", ckcm.Law.SYN_TDE_NFTSMC)
    run = client.start_run(controller, duration_s=1.0, clock=ckcm.Clock.REALTIME)
    follow = run.follow_arrays(from_start=True)
    streamed = ckcm.SampleArrays.concatenate(follow)
    assert follow.end is not None and follow.lost_total == 0
    assert run.end_reason is ckcm.EndReason.COMPLETED
    recorded = run.recording().to_numpy()
    assert len(recorded) == len(streamed) == run.info.total_ticks == 1000
    for field in ALL_FIELDS:
        a, b = recorded[field], streamed[field]
        assert a.dtype == b.dtype and a.shape == b.shape, field
        assert np.array_equal(a, b, equal_nan=a.dtype.kind == "f"), field
    assert recorded.h_hat_n.shape == (1000, 2) and np.isfinite(recorded.h_hat_n).all()


def test_pandas_and_the_csv_export_agree_exactly(client: ckcm.Client, tmp_path: pathlib.Path) -> None:
    run = accelerated(client, ckcm.Law.LINEAR)
    run.wait()
    recording = run.recording()
    frame = recording.to_pandas()
    buffer = io.BytesIO()
    written = recording.export_csv(buffer)
    assert written == len(buffer.getvalue()) > 0
    rows = list(csv.reader(io.StringIO(buffer.getvalue().decode())))
    header, body = rows[0], rows[1:]
    assert list(frame.columns) == header
    assert len(frame) == len(body) == 500
    for j, name in enumerate(header):
        column = frame[name].to_numpy()
        if name == "tick":
            assert column.tolist() == [int(r[j]) for r in body]
            continue
        # LINEAR computes neither s nor Ĥ: empty in the CSV, NaN in the frame.
        expected = np.array([float(r[j]) if r[j] else np.nan for r in body])
        assert np.array_equal(column, expected, equal_nan=True), name
    assert frame["h_hat1_n"].isna().all() and frame["e1_m"].notna().all()
    # A path works as well as a file object.
    assert recording.export_csv(tmp_path / "run.csv") == written


def test_jsonl_export_and_mcap_download(client: ckcm.Client, tmp_path: pathlib.Path) -> None:
    run = accelerated(client)
    ended = run.wait()
    recording = run.recording()
    jsonl = io.BytesIO()
    recording.export_jsonl(jsonl)
    lines = [json.loads(line) for line in jsonl.getvalue().splitlines()]
    assert lines[0]["kind"] == "manifest" and lines[-1]["kind"] == "end"
    samples = [line for line in lines if line["kind"] == "sample"]
    assert [s["tick"] for s in samples] == list(range(500))
    first = next(recording.samples())
    assert samples[0]["e_m"] == list(first.e_m)
    path = tmp_path / "run.mcap"
    size = recording.download(path)
    data = path.read_bytes()
    assert size == len(data) == ended.recording_bytes
    assert data[:8] == b"\x89MCAP0\r\n" and data[-8:] == b"\x89MCAP0\r\n"
    assert not (tmp_path / "run.mcap.part").exists()
    with pytest.raises(FileExistsError, match="exists; choose a new file name"):
        recording.download(path)


def test_a_going_runs_recording_is_refused(client: ckcm.Client) -> None:
    controller = client.create_controller("sim0", ckcm.Law.LINEAR)
    with client.start_run(controller, duration_s=30.0, clock=ckcm.Clock.REALTIME) as run:
        with pytest.raises(ckcm.FailedPrecondition):
            run.recording().to_numpy()
    assert run.end_reason is ckcm.EndReason.STOPPED


def test_start_run_errors_name_the_field(client: ckcm.Client) -> None:
    controller = client.create_controller("sim0", ckcm.Law.LINEAR)
    with pytest.raises(ckcm.InvalidArgument) as caught:
        client.start_run(controller, duration_s=-1.0)
    assert caught.value.field == "duration_s"
    assert caught.value.violations[0].rule.startswith("must be finite, > 0")
    with pytest.raises(ckcm.InvalidArgument) as caught:
        client.start_run(controller, ckcm.trajectory.circle(radius_m=5.0), duration_s=1.0)
    assert caught.value.field == "trajectory", caught.value.message
    with pytest.raises(ckcm.NotFound, match="controller `ctl-99` not found"):
        client.start_run("ctl-99", duration_s=1.0)
    assert list(client.list_runs()) == [], "a refused start changes nothing"


def test_the_run_catalog(client: ckcm.Client) -> None:
    ids = []
    for _ in range(3):
        run = accelerated(client, ckcm.Law.LINEAR, 0.1)
        run.wait()
        ids.append(run.id)
    assert [r.id for r in client.list_runs(page_size=2)] == ids
    assert [r.id for r in client.list_runs(newest_first=True)] == ids[::-1]
    assert [r.id for r in client.list_runs(limit=2, page_size=1)] == ids[:2]
    assert [r.id for r in client.list_runs(states=["running"])] == []
    assert [r.id for r in client.list_runs(rig_id="sim0", states=[ckcm.RunState.ENDED])] == ids
    assert client.latest_run().id == ids[-1]
    recorded = client.get_run(ids[0]).recording_bytes
    assert client.delete_run(ids[0]) == recorded > 0
    with pytest.raises(ckcm.NotFound):
        client.get_run(ids[0])
    assert client.run(ids[1]).end_reason is ckcm.EndReason.COMPLETED
