#!/usr/bin/env python3
"""Runs the `buf curl` one-liners of docs/grpc-tools.md against a fresh ckcmd and checks
each reply for the text of the `# →` comment under it (`# → fails: TEXT`: the call must
fail and its stderr hold TEXT). The daemon listens on an ephemeral port; the address
`127.0.0.1:50051` in the page is replaced by it.

Usage: python3 .ci/grpc_tools.py --buf PATH --bin-dir target/release
"""

import argparse
import pathlib
import shlex
import subprocess
import sys
import tempfile

ROOT = pathlib.Path(__file__).resolve().parent.parent
PAGE = ROOT / "docs" / "grpc-tools.md"
MARK = "<!-- checked:"
DOC_ADDR = "127.0.0.1:50051"


def checked_commands(text: str):
    """(command, expected, must_fail) for each command of the checked block."""
    block = text.split(MARK, 1)[1].split("```sh", 1)[1].split("```", 1)[0]
    lines = [l.strip() for l in block.strip().splitlines() if l.strip()]
    out = []
    for command, expect in zip(lines[0::2], lines[1::2]):
        assert command.startswith("buf curl "), command
        assert expect.startswith("# → "), expect
        expect = expect[len("# → "):]
        fails = expect.startswith("fails: ")
        out.append((command, expect[len("fails: "):] if fails else expect, fails))
    assert len(out) >= 5, f"only {len(out)} checked commands in {PAGE}"
    return out


def start_ckcmd(bin_dir: pathlib.Path, data_dir: str):
    env = {"RUST_LOG": "warn", "CKCM__METRICS__LISTEN": "127.0.0.1:0", "CKCM__FOXGLOVE__LISTEN": "127.0.0.1:0"}
    child = subprocess.Popen(
        [str(bin_dir / "ckcmd"), "--listen", "127.0.0.1:0", "--data-dir", data_dir, "--exit-on-stdin-eof"],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=env,
    )
    for line in child.stdout:
        if line.startswith("ckcmd listening on "):
            return child, line.split()[-1]
    raise SystemExit("ckcmd exited before its readiness line")


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--buf", required=True)
    parser.add_argument("--bin-dir", required=True, type=pathlib.Path)
    args = parser.parse_args()
    commands = checked_commands(PAGE.read_text())
    with tempfile.TemporaryDirectory() as data_dir:
        child, addr = start_ckcmd(args.bin_dir, data_dir)
        failures = []
        try:
            for command, expect, must_fail in commands:
                argv = shlex.split(command.replace(DOC_ADDR, addr))
                argv[0] = args.buf
                done = subprocess.run(argv, capture_output=True, text=True, timeout=60)
                shown = done.stderr if must_fail else done.stdout
                ok = (done.returncode != 0) == must_fail and expect in shown
                print(("ok  " if ok else "FAIL"), command[:110])
                if not ok:
                    failures.append(f"{command}\n  exit {done.returncode}\n  stdout {done.stdout[:400]!r}\n  stderr {done.stderr[:400]!r}")
        finally:
            child.stdin.close()
            child.wait(timeout=30)
        for f in failures:
            print(f, file=sys.stderr)
        print(f"{len(commands) - len(failures)} of {len(commands)} documented buf curl calls answered as the page says")
        return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
