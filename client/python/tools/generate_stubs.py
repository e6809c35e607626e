#!/usr/bin/env python3
"""Regenerates the gRPC stubs of `proto/ckcm/v1/ckcm.proto` with grpcio-tools.

Writes `ckcm/v1/ckcm_pb2.py`, `ckcm_pb2.pyi` and `ckcm_pb2_grpc.py` under OUT (default:
this package's `src/`, where they are checked in). The proto package is `ckcm.v1`, so
the stubs land in this package's `ckcm.v1` subpackage and their own imports
(`from ckcm.v1 import ckcm_pb2`) resolve without rewriting.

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
PROTO = "ckcm/v1/ckcm.proto"
# The files protoc writes for PROTO, relative to OUT.
GENERATED = ("ckcm/v1/ckcm_pb2.py", "ckcm/v1/ckcm_pb2.pyi", "ckcm/v1/ckcm_pb2_grpc.py")


def generate(out: pathlib.Path) -> list[pathlib.Path]:
    """Runs protoc (grpcio-tools') on PROTO into `out`; returns the files written."""
    from grpc_tools import protoc

    out.mkdir(parents=True, exist_ok=True)
    code = protoc.main(
        [
            "grpc_tools.protoc",
            f"-I{PROTO_ROOT}",
            f"--python_out={out}",
            f"--pyi_out={out}",
            f"--grpc_python_out={out}",
            str(PROTO_ROOT / PROTO),
        ]
    )
    if code != 0:
        raise RuntimeError(f"protoc failed on {PROTO_ROOT / PROTO} with exit code {code}")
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
