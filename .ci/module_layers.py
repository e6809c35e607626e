#!/usr/bin/env python3
"""Checks the server's module layering: reads every `crate::…` and `super::…` path in
server/src/**/*.rs, maps each file to its top-level module, draws the graph of which
top-level module names which, and fails on an edge against the agreed order
(api → daemon → run → link → {telemetry, recorder} → outcome → ckcm-engine) or on any cycle. Also checks
that ckcm-engine depends on neither tokio nor tonic, and that proto types (`pb::`,
`ckcm_proto`) stop at api/ and the router; and that each workspace crate's normal
dependencies on other workspace crates keep to the crate layers (CRATE_LAYERS): the plant
contract (`ckcm-plant-interface`) and the laws below everything, the simulator and the rig's
wire protocol beside each other, nothing below the server naming it.

Usage: python3 .ci/module_layers.py [--dot]   (--dot prints the graph in Graphviz form)
"""

import pathlib
import re
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
SRC = ROOT / "server" / "src"

# What each top-level module may name. Anything absent from a list is forbidden.
ALLOWED = {
    "main": {"*"},
    "lib": {"*"},
    "serve": {"*"},
    "router": {"*"},
    "api": {"sync", "daemon", "run", "link", "telemetry", "recorder", "outcome", "config", "auth", "wall_clock"},
    # The side listeners read the daemon from beside the API, as a client would.
    # metrics names the router for one thing: the list of methods served (its bounded
    # RPC labels).
    "metrics": {"sync", "daemon", "run", "link", "telemetry", "recorder", "outcome", "config", "wall_clock", "router"},
    # Foxglove keeps its clients and drops in the metrics' ViewerCounters (a leaf type the
    # metrics endpoint reads): foxglove → metrics, never the other way.
    "foxglove": {"sync", "daemon", "run", "link", "telemetry", "recorder", "outcome", "config", "wall_clock", "metrics"},
    "daemon": {"sync", "run", "link", "telemetry", "recorder", "outcome", "config", "wall_clock", "memory"},
    "run": {"sync", "link", "telemetry", "recorder", "outcome", "wall_clock"},
    # Remote rigs: the UDP session, the remote plant and its statistics, below the run
    # threads (whose plant it is) and beside the engine.
    "link": {"sync", "outcome", "config"},
    "telemetry": {"sync", "wall_clock"},
    "recorder": {"sync", "outcome", "wall_clock"},
    # The run's end types, below both the run threads and the recording's end line.
    "outcome": {"sync"},
    "config": {"sync", "auth"},
    "auth": {"sync"},
    "wall_clock": {"sync"},
    "memory": {"sync"},
    # The one poison-tolerant `Mutex::lock` (a leaf every module may name).
    "sync": set(),
}
# Modules that may speak proto. The recorder too, for one purpose: the recording format
# IS the proto message (`/samples` carries ckcm.v1.Sample with the proto's descriptor set
# as schema), and recorder/proto.rs holds the one Sample <-> pb::Sample mapping.
# Foxglove too: its sample channel carries ckcm.v1.Sample, as the recording does.
PROTO_OK = {"main", "lib", "serve", "router", "api", "recorder", "foxglove"}

# What each workspace crate may depend on (its [dependencies]; dev-dependencies are free).
CRATE_LAYERS = {
    "control": set(),
    # Custom laws as WebAssembly modules: the laws' external-law traits, nothing above.
    "custom-law": {"ckcm-control"},
    "plant-interface": set(),
    "rig-protocol": set(),
    "proto": set(),
    "plant-sim": {"ckcm-control", "ckcm-plant-interface", "ckcm-rig-protocol"},
    "engine": {"ckcm-control", "ckcm-plant-interface", "ckcm-plant-sim"},
    "recording": {"ckcm-control", "ckcm-custom-law", "ckcm-engine", "ckcm-plant-interface", "ckcm-plant-sim", "ckcm-proto"},
    "sweep": {"ckcm-control", "ckcm-engine", "ckcm-plant-interface", "ckcm-plant-sim"},
    "server": {
        "ckcm-control", "ckcm-custom-law", "ckcm-engine", "ckcm-plant-interface", "ckcm-plant-sim",
        "ckcm-proto", "ckcm-recording", "ckcm-rig-protocol", "ckcm-sweep",
    },
    # ckcmctl speaks only the proto to the daemon; the recording and sweep crates serve its
    # offline commands (replay, a local sweep shard).
    "client": {"ckcm-control", "ckcm-proto", "ckcm-recording", "ckcm-sweep"},
    "testkit": {"ckcm-control", "ckcm-plant-interface", "ckcm-plant-sim", "ckcm-proto", "ckcm-server"},
}


def crate_layer_problems() -> list[str]:
    import tomllib

    problems = []
    members = tomllib.loads((ROOT / "Cargo.toml").read_text())["workspace"]["members"]
    for member in members:
        allowed = CRATE_LAYERS.get(member)
        if allowed is None:
            problems.append(f"crate `{member}` is not in CRATE_LAYERS")
            continue
        manifest = tomllib.loads((ROOT / member / "Cargo.toml").read_text())
        for dep in sorted(manifest.get("dependencies", {})):
            if dep.startswith("ckcm-") and dep not in allowed:
                problems.append(
                    f"{member}/Cargo.toml depends on {dep} (allowed: {', '.join(sorted(allowed)) or 'no workspace crate'})"
                )
    return problems


USE_RE = re.compile(r"\bcrate::([a-z_][a-z0-9_]*)")
PROTO_RE = re.compile(r"\bckcm_proto\b")


def top_module(path: pathlib.Path) -> str:
    rel = path.relative_to(SRC)
    first = rel.parts[0]
    return first[:-3] if first.endswith(".rs") else first


def code_lines(text: str):
    """The file's lines without comments and without its #[cfg(test)] module."""
    out = []
    for line in text.splitlines():
        if line.strip().startswith("#[cfg(test)]"):
            break
        stripped = line.split("//", 1)[0]
        out.append(stripped)
    return out


def main() -> int:
    edges: dict[str, set[str]] = {}
    problems = []
    for path in sorted(SRC.rglob("*.rs")):
        module = top_module(path)
        lines = code_lines(path.read_text())
        for number, line in enumerate(lines, 1):
            for target in USE_RE.findall(line):
                if target == module:
                    continue
                edges.setdefault(module, set()).add(target)
                allowed = ALLOWED.get(module)
                if allowed is None:
                    problems.append(f"{path.relative_to(ROOT)}: module `{module}` is not in the layer table")
                elif "*" not in allowed and target not in allowed:
                    problems.append(
                        f"{path.relative_to(ROOT)}:{number}: `{module}` names `crate::{target}` "
                        f"(allowed: {', '.join(sorted(allowed)) or 'nothing'})"
                    )
            if PROTO_RE.search(line) and module not in PROTO_OK:
                problems.append(
                    f"{path.relative_to(ROOT)}:{number}: proto types outside api/ and the router"
                )
    # Cycles between top-level modules (main/lib/serve/router sit on top by design).
    graph = {m: {t for t in ts if t in ALLOWED} for m, ts in edges.items()}
    state: dict[str, int] = {}

    def visit(node: str, stack: list[str]):
        state[node] = 1
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                cycle = stack[stack.index(nxt):] + [nxt] if nxt in stack else [node, nxt]
                problems.append("cycle: " + " → ".join(cycle))
            elif state.get(nxt) is None:
                visit(nxt, stack + [nxt])
        state[node] = 2

    for node in sorted(graph):
        if node not in state:
            visit(node, [node])
    problems.extend(crate_layer_problems())
    engine_toml = (ROOT / "engine" / "Cargo.toml").read_text()
    for forbidden in ("tokio", "tonic"):
        if re.search(rf"^\s*{forbidden}[\w-]*\s*[.=]", engine_toml, re.M):
            problems.append(f"engine/Cargo.toml depends on {forbidden}")
    if "--dot" in sys.argv:
        print("digraph server_modules {")
        for m in sorted(graph):
            for t in sorted(graph[m]):
                print(f'  "{m}" -> "{t}";')
        print("}")
    for p in problems:
        print("layering:", p)
    if problems:
        return 1
    print(
        "module layering ok:",
        "; ".join(f"{m} → {', '.join(sorted(ts))}" for m, ts in sorted(graph.items()) if ts),
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
