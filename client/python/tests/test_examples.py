"""The examples and README's Python example, run as a user runs them, against a real
ckcmd."""

from __future__ import annotations

import os
import pathlib
import re
import subprocess
import sys

import ckcm

from .conftest import REPO

EXAMPLES = pathlib.Path(__file__).resolve().parents[1] / "examples"
PNG = b"\x89PNG\r\n\x1a\n"


def run_script(args: list[str], cwd: pathlib.Path, server: str) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "MPLBACKEND": "Agg", "CKCM_SERVER": server}
    env.pop("CKCM_TOKEN", None)
    out = subprocess.run([sys.executable, *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=240)
    assert out.returncode == 0, f"{args}: exit {out.returncode}\n{out.stdout}\n{out.stderr}"
    return out


def test_the_paper_comparison_example(daemon, tmp_path: pathlib.Path) -> None:
    out = run_script(
        [str(EXAMPLES / "paper_comparison.py"), "--duration", "2", "--out", "fig.png"], tmp_path, daemon.url
    )
    labels = re.findall(r"^(\S+)\s+AATE (\S+) mm, (\S+) mm$", out.stdout, flags=re.M)
    assert [label for label, _, _ in labels] == [
        "LINEAR",
        "TDE-LINEAR",
        "Syn-TDE-LINEAR",
        "Syn-TDE-SMC",
        "Syn-TDE-NFTSMC",
    ]
    aate = {label: float(a) for label, a, _ in labels}
    # The paper's point: every TDE law tracks far better than LINEAR.
    assert all(aate[law] < aate["LINEAR"] / 10 for law in aate if law != "LINEAR"), aate
    assert (tmp_path / "fig.png").read_bytes()[:8] == PNG


def test_the_live_plot_example(daemon, tmp_path: pathlib.Path) -> None:
    out = run_script([str(EXAMPLES / "live_plot.py"), "--duration", "2", "--out", "live.png"], tmp_path, daemon.url)
    match = re.search(r"^(run-\S+) ended COMPLETED: (\d+) samples shown, (\d+) lost$", out.stdout, flags=re.M)
    assert match, out.stdout
    assert int(match.group(2)) == 200, "2 s at 1 kHz, one tick in 10"
    assert (tmp_path / "live.png").read_bytes()[:8] == PNG


def test_the_live_plot_example_keeps_a_run_it_follows_alive(daemon, tmp_path: pathlib.Path) -> None:
    # A run started without a heartbeat, with a window the example's start-up fits in: it
    # lives its 10 s only if the example, attached with --run, sends the heartbeat.
    with ckcm.connect(daemon.url) as client:
        controller = client.create_controller("sim0", ckcm.Law.SYN_TDE_NFTSMC)
        run = client.start_run(
            controller, duration_s=10.0, clock=ckcm.Clock.REALTIME, heartbeat_window_s=6.0, heartbeat=False
        )
        out = run_script([str(EXAMPLES / "live_plot.py"), "--run", run.id, "--out", "live.png"], tmp_path, daemon.url)
        ended = run.wait()
    assert ckcm.EndReason(ended.end_reason) is ckcm.EndReason.COMPLETED, ended.halt.description
    match = re.search(rf"^{run.id} ended COMPLETED: (\d+) samples shown, \d+ lost$", out.stdout, flags=re.M)
    assert match, out.stdout
    # The last 5 s (the default --window) at one tick in 10.
    assert 0 < int(match.group(1)) <= 500


def test_the_readme_example(daemon, tmp_path: pathlib.Path) -> None:
    readme = (REPO / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", readme, flags=re.S)
    example = next(b for b in blocks if "import ckcm" in b)
    script = tmp_path / "readme_example.py"
    # The example names ckcmd's default address; this test's daemon is on its own port.
    assert '"http://127.0.0.1:50051"' in example
    script.write_text(example.replace('"http://127.0.0.1:50051"', f'"{daemon.url}"'))
    out = run_script([str(script)], tmp_path, daemon.url)
    match = re.fullmatch(r"COMPLETED max \|e1\| (\S+) mm over 2000 ticks\n", out.stdout)
    assert match, out.stdout
    # The max over one tick in 10 is at most the run's own max over every tick.
    with ckcm.connect(daemon.url) as client:
        run = client.latest_run()
    shown_mm, metric_mm = float(match.group(1)), run.metrics.max_abs_e_mm[0]
    assert 0 < shown_mm <= metric_mm * (1 + 1e-3) and shown_mm > metric_mm / 2, (shown_mm, metric_mm)
