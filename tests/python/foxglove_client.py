#!/usr/bin/env python3
"""A Foxglove WebSocket protocol client written for the test (websockets + protobuf, not
the Foxglove SDK), driven by tests/foxglove (server/Cargo.toml `[[test]] foxglove`).

It connects to ckcmd's live view with the specification's subprotocol
`foxglove.websocket.v1` (ckcmd's front renames it for the SDK, which knows the protocol as
`foxglove.sdk.v1`; that name is checked to negotiate too, and an unknown one alone to be
refused with HTTP 400), checks the server info (read-only: no capabilities),
the advertised channels and their schemas, that publishing is refused, subscribes to a
rig's samples, events and scene, then prints `ready` and reads until it has seen the
`delivery` event of `--runs` runs. For every run it checks, and exits non-zero naming
what broke:

- each sample decodes as `ckcm.v1.Sample` with the advertised descriptor set
  (descriptor_pool + message_factory), its tick a multiple of the run's decimation,
  strictly increasing, t_s = tick · period, the message's log time = the run's start +
  t_s; gaps in the ticks add up to the samples the server counted lost;
- every scene decodes as `foxglove.SceneUpdate` with its advertised descriptor set,
  has the base, both legs, the end effector and the desired point, its end effector
  where the sample of the same tick says (x_m), the path with the first;
- the events are manifest, [update …], [halt], end, delivery, the same on the rig's
  prefixed and unprefixed topics.

It then prints `summary {json}` (ticks, the samples' payloads, events) for the Rust side
to compare with the run's recording.

Usage: foxglove_client.py --url ws://127.0.0.1:PORT [--rig sim0] [--runs 1] [--timeout 120]
"""

import argparse
import asyncio
import base64
import json
import struct
import sys

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from websockets.asyncio.client import connect
from websockets.exceptions import InvalidStatus

SUBPROTOCOL = "foxglove.websocket.v1"
OP_MESSAGE_DATA = 0x01


def fail(message):
    print(f"foxglove_client: {message}", file=sys.stderr, flush=True)
    sys.exit(1)


def check(condition, message):
    if not condition:
        fail(message)


def message_class(schema_b64, name):
    """The message class `name` of a base64 FileDescriptorSet, files added dependencies
    first."""
    fds = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(schema_b64))
    pool = descriptor_pool.DescriptorPool()
    pending = list(fds.file)
    added = set()
    while pending:
        ready = [f for f in pending if all(d in added for d in f.dependency)]
        check(ready, f"descriptor set of {name}: unresolvable imports {[f.name for f in pending]}")
        for f in ready:
            pool.Add(f)
            added.add(f.name)
            pending.remove(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(name))


class Run:
    def __init__(self, manifest, log_time):
        self.manifest = manifest
        self.run_id = manifest["run_id"]
        self.period_s = manifest["period_s"]
        self.start_ns = manifest["started_unix_s"] * 1e9
        self.manifest_log_time = log_time
        self.ticks = []
        self.payloads = []
        self.x = {}
        self.scenes = []
        self.events = {}
        self.delivery = None


async def session(args):
    rig = args.rig
    prefixed = {leaf: f"/rigs/{rig}/{leaf}" for leaf in ("samples", "events", "scene")}
    unprefixed = {leaf: f"/{leaf}" for leaf in ("samples", "events", "scene")}
    # The SDK's own name negotiates as itself; a subprotocol nobody speaks is refused.
    async with connect(args.url, subprotocols=["foxglove.sdk.v1"]) as sdk:
        check(sdk.subprotocol == "foxglove.sdk.v1", f"negotiated {sdk.subprotocol!r} for foxglove.sdk.v1")
        check(json.loads(await sdk.recv()).get("op") == "serverInfo", "serverInfo over foxglove.sdk.v1")
    try:
        async with connect(args.url, subprotocols=["no.such.protocol"]):
            fail("a client offering only an unknown subprotocol was accepted")
    except InvalidStatus as refused:
        check(refused.response.status_code == 400, f"unknown subprotocol: HTTP {refused.response.status_code}")
    async with connect(args.url, subprotocols=[SUBPROTOCOL], max_size=None) as ws:
        check(ws.subprotocol == SUBPROTOCOL, f"negotiated subprotocol {ws.subprotocol!r}")
        info = json.loads(await ws.recv())
        check(info.get("op") == "serverInfo", f"first message is not serverInfo: {info}")
        check(info["name"].startswith("ckcmd "), f"server name {info['name']!r}")
        check(info.get("capabilities") == [], f"a read-only server has no capabilities: {info.get('capabilities')}")

        channels = {}
        # The advertisements of every channel come right after the server info.
        while not all(t in channels for t in list(prefixed.values()) + list(unprefixed.values())):
            message = json.loads(await asyncio.wait_for(ws.recv(), 10))
            if message.get("op") == "advertise":
                for c in message["channels"]:
                    channels[c["topic"]] = c
        for topics in (prefixed, unprefixed):
            s, e, sc = (channels[topics[k]] for k in ("samples", "events", "scene"))
            check((s["encoding"], s["schemaName"], s["schemaEncoding"]) == ("protobuf", "ckcm.v1.Sample", "protobuf"), f"samples channel {s['topic']}: {s['encoding']}, {s['schemaName']}")
            check((e["encoding"], e["schemaName"], e["schemaEncoding"]) == ("json", "ckcm.v1.RecordingEvent", "jsonschema"), f"events channel {e['topic']}")
            check(json.loads(e["schema"])["title"] == "ckcm.v1.RecordingEvent", "events schema title")
            check((sc["encoding"], sc["schemaName"]) == ("protobuf", "foxglove.SceneUpdate"), f"scene channel {sc['topic']}")
        sample_cls = message_class(channels[unprefixed["samples"]]["schema"], "ckcm.v1.Sample")
        scene_cls = message_class(channels[unprefixed["scene"]]["schema"], "foxglove.SceneUpdate")
        check([f.name for f in sample_cls.DESCRIPTOR.fields][:3] == ["tick", "t_s", "q_d_m"], "Sample fields")

        # Read-only: advertising a client channel is refused with a status message.
        await ws.send(json.dumps({"op": "advertise", "channels": [{"id": 1, "topic": "/cmd", "encoding": "json", "schemaName": "x"}]}))
        while True:
            message = json.loads(await asyncio.wait_for(ws.recv(), 10))
            if message.get("op") == "status":
                check("clientPublish" in message["message"], f"status: {message}")
                break

        wanted = [unprefixed["samples"], unprefixed["events"], unprefixed["scene"], prefixed["events"]]
        subscriptions = {i + 1: channels[t] for i, t in enumerate(wanted)}
        await ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": i, "channelId": c["id"]} for i, c in subscriptions.items()]}))
        print("ready " + json.dumps({"topics": sorted(channels)}), flush=True)

        runs = {}
        order = []
        done = 0
        while done < args.runs:
            frame = await ws.recv()
            if isinstance(frame, str):
                message = json.loads(frame)
                check(message.get("op") != "status" or message.get("level", 0) < 2, f"error status: {message}")
                continue
            check(frame[0] == OP_MESSAGE_DATA, f"binary opcode {frame[0]}")
            sub_id, log_time = struct.unpack_from("<IQ", frame, 1)
            payload = frame[13:]
            topic = subscriptions[sub_id]["topic"]
            if topic in (unprefixed["events"], prefixed["events"]):
                event = json.loads(payload)
                if event["kind"] == "manifest":
                    run_id = event["manifest"]["run_id"]
                    if run_id not in runs:
                        runs[run_id] = Run(event["manifest"], log_time)
                        order.append(run_id)
                    run = runs[run_id]
                else:
                    check(order, f"event {event['kind']} before any manifest")
                    run = runs[order[-1]]
                run.events.setdefault(topic, []).append((event, log_time))
                if event["kind"] == "delivery" and topic == unprefixed["events"]:
                    check(event["run_id"] == run.run_id, "delivery of another run")
                    run.delivery = event
                    done += 1
                continue
            check(order, f"{topic} message before any manifest")
            run = runs[order[-1]]
            if topic == unprefixed["samples"]:
                sample = sample_cls.FromString(payload)
                check(len(sample.e_m) == 2 and len(sample.x_m) == 2, f"tick {sample.tick}: e_m, x_m")
                check(abs(sample.t_s - sample.tick * run.period_s) <= 1e-12 * max(1.0, sample.t_s), f"tick {sample.tick}: t_s {sample.t_s}")
                expect_ns = run.start_ns + sample.t_s * 1e9
                check(abs(log_time - expect_ns) <= 1e3, f"tick {sample.tick}: log time {log_time} vs {expect_ns:.0f}")
                run.ticks.append(sample.tick)
                run.payloads.append(payload.hex())
                run.x[log_time] = tuple(sample.x_m)
            elif topic == unprefixed["scene"]:
                scene = scene_cls.FromString(payload)
                run.scenes.append((log_time, scene))
    return info, channels, [runs[r] for r in order]


def check_run(run):
    d = run.delivery
    decimation = d["decimation"]
    ticks = run.ticks
    check(ticks, f"{run.run_id}: no samples")
    check(all(t % decimation == 0 for t in ticks), f"{run.run_id}: a tick not a multiple of {decimation}")
    check(all(b > a for a, b in zip(ticks, ticks[1:])), f"{run.run_id}: ticks not strictly increasing")
    gaps = sum((b - a) // decimation - 1 for a, b in zip(ticks, ticks[1:]))
    check(ticks[0] == 0 or d["samples_lost"] > 0, f"{run.run_id}: first tick {ticks[0]} with nothing lost")
    owed = (d["tick"] - 1) // decimation + 1 if d["tick"] > 0 else 0
    missing = owed - len(ticks)
    check(missing == d["samples_lost"], f"{run.run_id}: {missing} samples missing, the server counted {d['samples_lost']} lost (gaps {gaps})")
    check(len(ticks) == d["samples_sent"], f"{run.run_id}: received {len(ticks)}, the server sent {d['samples_sent']}")
    check(d["samples_unwatched"] == 0, f"{run.run_id}: samples unwatched while subscribed")

    check(run.scenes, f"{run.run_id}: no scene")
    for i, (log_time, scene) in enumerate(run.scenes):
        ids = [e.id for e in scene.entities]
        for part in ("base", "leg_1", "leg_2", "end_effector", "desired_point"):
            check(part in ids, f"{run.run_id}: scene {i} has no {part}: {ids}")
        check(all(e.frame_id == "ckcm_base" for e in scene.entities), "scene frame")
        ee = next(e for e in scene.entities if e.id == "end_effector").spheres[0].pose.position
        x = run.x.get(log_time)
        check(x is not None, f"{run.run_id}: scene {i} at {log_time} has no sample of its tick")
        check(abs(ee.x - x[0]) < 1e-9 and abs(ee.z - x[1]) < 1e-9 and ee.y == 0.0, f"{run.run_id}: scene {i} end effector ({ee.x}, {ee.z}) vs x_m {x}")
        legs = [e for e in scene.entities if e.id.startswith("leg_")]
        check(all(len(leg.lines) == 2 for leg in legs), f"{run.run_id}: a leg is not two links")
    check("desired_path" in [e.id for e in run.scenes[0][1].entities], f"{run.run_id}: the first scene has no path")

    events = run.events
    kinds = [e["kind"] for e, _ in events["/events"]]
    check(kinds[0] == "manifest" and kinds[-2:] == ["end", "delivery"], f"{run.run_id}: events {kinds}")
    prefixed = [k for k in events if k != "/events"]
    check(len(prefixed) == 1 and events[prefixed[0]] == events["/events"], f"{run.run_id}: the rig's own events topic differs")
    end = next(e for e, _ in events["/events"] if e["kind"] == "end")
    check(end["tick"] == d["tick"] == end["end"]["ticks"], f"{run.run_id}: end tick")
    return {
        "run_id": run.run_id,
        "decimation": decimation,
        "scene_every": d["scene_every"],
        "ticks": ticks,
        "payloads": run.payloads,
        "scenes": len(run.scenes),
        "events": [e for e, _ in events["/events"]],
        "event_log_times": [t for _, t in events["/events"]],
        "delivery": d,
    }


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--url", required=True)
    parser.add_argument("--rig", default="sim0")
    parser.add_argument("--runs", type=int, default=1)
    parser.add_argument("--timeout", type=float, default=120.0)
    args = parser.parse_args()
    try:
        info, channels, runs = asyncio.run(asyncio.wait_for(session(args), args.timeout))
    except TimeoutError:
        fail(f"no {args.runs} run deliveries within {args.timeout} s")
    summary = {
        "server": info["name"],
        "topics": sorted(channels),
        "runs": [check_run(r) for r in runs],
    }
    print("summary " + json.dumps(summary), flush=True)


if __name__ == "__main__":
    main()
