#!/usr/bin/env python3
"""Regenerates the gRPC stubs of `proto/ckcm/v1/*.proto` with grpcio-tools.

Writes `ckcm/v1/NAME_pb2.py`, `NAME_pb2.pyi` and `NAME_pb2_grpc.py` for every file of
the package (one a service, and `ckcm.proto`) under OUT (default: this package's `src/`,
where they are checked in). The proto package is `ckcm.v1`, so the stubs land in this
package's `ckcm.v1` subpackage and their own imports (`from ckcm.v1 import rigs_pb2`)
resolve without rewriting. `ckcm.proto` imports every file publicly, so `ckcm_pb2` holds
every message and enum; protoc's `ckcm_pb2_grpc.py` for it has no services, so the
generator appends the other files' service stubs to it (`ckcm_pb2_grpc` holds them all,
as it did when the package was one file).

Usage: python tools/generate_stubs.py [--out DIR]   (or `make stubs`)
Needs the grpcio-tools of pyproject's `test` extra (the version pinned there).
"""

from __future__ import annotations

import argparse
import pathlib
import sys

PACKAGE_ROOT = pathlib.Path(__file__).resolve().parents[1]
REPO_ROOT = PACKAGE_ROOT.parents[1]
PROTO_ROOT = REPO_ROOT / "proto"
# The package's files, relative to PROTO_ROOT; ckcm.proto imports the others publicly.
PROTOS = tuple(sorted(p.relative_to(PROTO_ROOT).as_posix() for p in (PROTO_ROOT / "ckcm" / "v1").glob("*.proto")))
# The files protoc writes for PROTOS, relative to OUT.
GENERATED = tuple(
    f"{proto[: -len('.proto')]}{suffix}" for proto in PROTOS for suffix in ("_pb2.py", "_pb2.pyi", "_pb2_grpc.py")
)
UMBRELLA_GRPC = "ckcm/v1/ckcm_pb2_grpc.py"


def services_of_every_file() -> str:
    """What `ckcm_pb2_grpc.py` gets appended: every other file's service stubs."""
    lines = ["", "# Every file's services (appended by tools/generate_stubs.py): the package's stubs in one module."]
    for proto in PROTOS:
        module = proto[: -len(".proto")].replace("/", ".") + "_pb2_grpc"
        if module != "ckcm.v1.ckcm_pb2_grpc":
            lines.append(f"from {module} import *  # noqa: E402,F401,F403")
    return "\n".join(lines) + "\n"


def generate(out: pathlib.Path) -> list[pathlib.Path]:
    """Runs protoc (grpcio-tools') on PROTOS into `out`; returns the files written."""
    from grpc_tools import protoc

    out.mkdir(parents=True, exist_ok=True)
    code = protoc.main(
        [
            "grpc_tools.protoc",
            f"-I{PROTO_ROOT}",
            f"--python_out={out}",
            f"--pyi_out={out}",
            f"--grpc_python_out={out}",
            *(str(PROTO_ROOT / proto) for proto in PROTOS),
        ]
    )
    if code != 0:
        raise RuntimeError(f"protoc failed on {PROTO_ROOT}/ckcm/v1 with exit code {code}")
    umbrella = out / UMBRELLA_GRPC
    umbrella.write_text(umbrella.read_text() + services_of_every_file())
    return [out / name for name in GENERATED]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=pathlib.Path, default=PACKAGE_ROOT / "src")
    args = parser.parse_args()
    for path in generate(args.out):
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
