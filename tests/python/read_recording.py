#!/usr/bin/env python3
"""Reads a ckcmd recording with the stock Python MCAP packages (`mcap`,
`mcap-protobuf-support`), as docs/recordings.md tells a user to, and checks every
sample against what the daemon itself serves for that run.

It starts the real `ckcmd` on an ephemeral port and a scratch data dir, runs a 2 s
accelerated paper run with `ckcmctl`, exports the run's CSV through the daemon
(ExportCsv: the daemon's own reader of the file, the one ReadRecording uses; its
floats are shortest round-trip text, so they parse back to the same doubles), then opens
`runs/RUN.mcap` and compares tick by tick, value by value, exactly.

Usage: python3 tests/python/read_recording.py [--bin-dir target/release]
"""

import argparse
import csv
import json
import math
import os
import pathlib
import subprocess
import sys
import tempfile

from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

ROOT = pathlib.Path(__file__).resolve().parents[2]
# CSV columns of each ckcm.v1.Sample field (pairs), in CSV order.
PAIRS = [
    ("q_d_m", "q_d1_m", "q_d2_m"),
    ("q_m", "q1_m", "q2_m"),
    ("e_m", "e1_m", "e2_m"),
    ("e_s_m", "e_s1_m", "e_s2_m"),
    ("e_c_m", "e_c1_m", "e_c2_m"),
    ("s", "s1", "s2"),
    ("force_n", "force1_n", "force2_n"),
    ("h_hat_n", "h_hat1_n", "h_hat2_n"),
    ("estimation_error_n", "estimation_error1_n", "estimation_error2_n"),
    ("x_m", "x_m", "y_m"),
    ("x_d_m", "x_d_m", "y_d_m"),
]


def ctl(bin_dir, server, *args):
    out = subprocess.run(
        [str(bin_dir / "ckcmctl"), "--server", server, "--output", "json", *args],
        capture_output=True, text=True, timeout=120,
    )
    if out.returncode != 0:
        sys.exit(f"ckcmctl {' '.join(args)}: exit {out.returncode}\n{out.stderr}")
    return out.stdout


def same(a, b):
    """Exact equality of two doubles, NaN equal to NaN."""
    return a == b or (math.isnan(a) and math.isnan(b))


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--bin-dir", default=str(ROOT / "target" / "release"))
    bin_dir = pathlib.Path(parser.parse_args().bin_dir)
    with tempfile.TemporaryDirectory(prefix="ckcm-python-mcap-") as scratch:
        scratch = pathlib.Path(scratch)
        # The side listeners (metrics, Foxglove) on ephemeral ports too, so nothing else
        # on the machine can make their default ports taken.
        env = {**os.environ, "CKCM__METRICS__LISTEN": "127.0.0.1:0", "CKCM__FOXGLOVE__LISTEN": "127.0.0.1:0"}
        daemon = subprocess.Popen(
            [str(bin_dir / "ckcmd"), "--listen", "127.0.0.1:0", "--data-dir", str(scratch / "data"),
             "--exit-on-stdin-eof"],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, env=env,
        )
        try:
            # `ckcmd metrics on …` and `ckcmd foxglove on …` come before the readiness line.
            for line in daemon.stdout:
                if line.startswith("ckcmd listening on "):
                    break
            else:
                sys.exit("ckcmd exited without reporting its address")
            server = "http://" + line.rsplit("listening on ", 1)[1].split()[0]
            controller = json.loads(ctl(bin_dir, server, "controllers", "create", "--law", "syn-tde-nftsmc"))["id"]
            run = json.loads(ctl(bin_dir, server, "runs", "start", "--controller", controller,
                                 "--clock", "accelerated", "--duration", "2"))
            run_id = run["id"]
            ctl(bin_dir, server, "runs", "wait", run_id)
            csv_path = scratch / "run.csv"
            ctl(bin_dir, server, "recordings", "export", run_id, "--out", str(csv_path))
        finally:
            daemon.stdin.close()
            daemon.wait(timeout=30)
        with open(csv_path, newline="") as f:
            served = list(csv.DictReader(f))
        recording = scratch / "data" / "runs" / f"{run_id}.mcap"
        samples, events, manifest = [], [], None
        with open(recording, "rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            summary = reader.get_summary()
            schemas = {s.name: s.encoding for s in summary.schemas.values()}
            assert schemas == {"ckcm.v1.Sample": "protobuf", "ckcm.v1.RecordingEvent": "jsonschema"}, schemas
            for record in reader.iter_metadata():
                if record.name == "ckcm.manifest":
                    manifest = json.loads(record.metadata["manifest_json"])
            for schema, channel, message, decoded in reader.iter_decoded_messages(topics=["/samples"]):
                assert schema.name == "ckcm.v1.Sample" and channel.message_encoding == "protobuf"
                samples.append((message, decoded))
            for _, channel, message in reader.iter_messages(topics=["/events"]):
                assert channel.message_encoding == "json"
                events.append(json.loads(message.data))
        assert manifest is not None and manifest["run_id"] == run_id, manifest
        assert [e["kind"] for e in events] == ["manifest", "end"], events
        assert events[0]["manifest"] == manifest
        assert events[1]["end"]["reason"] == "completed" and events[1]["end"]["ticks"] == len(served), events[1]
        assert len(samples) == len(served) == run["total_ticks"], (len(samples), len(served), run["total_ticks"])
        values = 0
        for k, ((message, sample), row) in enumerate(zip(samples, served)):
            assert sample.tick == int(row["tick"]) == k, (k, sample.tick, row["tick"])
            assert message.sequence == k
            assert same(sample.t_s, float(row["t_s"])), (k, sample.t_s, row["t_s"])
            for field, first, second in PAIRS:
                got = list(getattr(sample, field))
                want = [float(row[first]), float(row[second])] if row[first] != "" else []
                assert len(got) == len(want) and all(map(same, got, want)), (k, field, got, want)
                values += len(got)
        print(f"python mcap reader ok: {len(samples)} samples of {run_id}, {values} values equal to ExportCsv's, "
              f"{recording.stat().st_size / len(samples):.1f} B a sample on disk")


if __name__ == "__main__":
    main()
