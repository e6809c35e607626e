#!/usr/bin/env python3
"""Runs every command of README.md's ```sh blocks, in order, from the repository root.

Skipped: `scripts/test` and the `cargo test` it runs (.ci/run has just run it) and `cargo bench` (minutes of
measurement, no pass or fail). A line ending in `&` starts in the background and the
next command waits until the daemon's health service says SERVING (readiness, not a
fixed sleep); `kill %1` sends that process SIGTERM and requires exit status 0. Every
other command must exit 0. Afterwards the files the quickstart promises are checked.
"""

import json
import pathlib
import re
import shlex
import shutil
import signal
import subprocess
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parent.parent
CTL = "./target/release/ckcmctl"


def commands():
    text = (ROOT / "README.md").read_text()
    for block in re.findall(r"```sh\n(.*?)```", text, flags=re.S):
        for line in block.splitlines():
            # Comments start with "  #" in these blocks; no command contains one.
            line = re.sub(r"\s+#.*$", "", line).strip()
            if line:
                yield line


def wait_serving(process):
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if process.poll() is not None:
            sys.exit(f"background command exited {process.returncode} before serving")
        out = subprocess.run(
            [CTL, "--output", "json", "--timeout", "1", "health"],
            cwd=ROOT, capture_output=True, text=True,
        )
        if out.returncode == 0 and json.loads(out.stdout)["status"] == "SERVING":
            return
        time.sleep(0.05)
    sys.exit("the daemon never reported SERVING")


def main():
    created = [ROOT / "ckcm-data", ROOT / "latest.csv", ROOT / "latest.mcap", ROOT / "figures"]
    for path in created:
        if path.exists():
            sys.exit(f"{path} exists already; run this on a clean clone")
    background = None
    ran = 0
    log = open(ROOT / "target" / "readme-ckcmd.log", "w")
    for command in commands():
        if command.startswith(("scripts/test", "cargo test", "cargo bench")):
            print(f"-- skipped: {command}")
            continue
        print(f"-- {command}", flush=True)
        ran += 1
        if command.endswith("&"):
            # No shell in between, so SIGTERM reaches the daemon itself.
            background = subprocess.Popen(shlex.split(command[:-1]), cwd=ROOT,
                                          stdout=subprocess.DEVNULL, stderr=log)
            wait_serving(background)
        elif command == "kill %1":
            if background is None:
                sys.exit("kill %1 without a background command")
            background.send_signal(signal.SIGTERM)
            code = background.wait(timeout=60)
            if code != 0:
                log.flush()
                print((ROOT / "target" / "readme-ckcmd.log").read_text()[-3000:])
                sys.exit(f"the daemon exited {code} on SIGTERM")
            background = None
        else:
            out = subprocess.run(command, shell=True, cwd=ROOT, capture_output=True, text=True)
            shown = (out.stdout + out.stderr).strip().splitlines()
            for line in shown[:6]:
                print(f"   {line}")
            if len(shown) > 6:
                print(f"   … {len(shown) - 6} more lines")
            if out.returncode != 0:
                sys.exit(f"exit {out.returncode}: {command}")
    if background is not None:
        background.kill()
        sys.exit("a background command was left running")
    csv = (ROOT / "latest.csv").read_text().splitlines()
    assert csv[0].startswith("tick,t_s,") and len(csv) == 1 + 5001, (csv[0], len(csv))
    for figures in ("figures/latest", "figures/paper"):
        files = sorted(p.name for p in (ROOT / figures).iterdir())
        assert len(files) == 10 and all((ROOT / figures / f).stat().st_size > 0 for f in files), files
    recordings = sorted((ROOT / "ckcm-data" / "runs").glob("*.mcap"))
    assert len(recordings) == 6, recordings
    # The download is the quickstart run's file byte for byte (ids sort by start time).
    assert (ROOT / "latest.mcap").read_bytes() == recordings[0].read_bytes(), recordings[0]
    for path in created:
        shutil.rmtree(path) if path.is_dir() else path.unlink()
    print(f"README commands ok: {ran} run")


if __name__ == "__main__":
    main()
