"""The package installs from a checkout nobody may write: a read-only copy of
client/python is built and installed into a scratch directory, the copy is left exactly
as it was (no egg-info, no build/), and the installed package has its typed stubs and its
README as the long description."""

from __future__ import annotations

import os
import pathlib
import shutil
import stat
import subprocess
import sys

import pytest

PACKAGE = pathlib.Path(__file__).resolve().parents[1]


def listing(root: pathlib.Path) -> dict[str, int]:
    return {str(p.relative_to(root)): p.stat().st_size for p in sorted(root.rglob("*"))}


def read_only(root: pathlib.Path) -> None:
    for p in [root, *root.rglob("*")]:
        mode = p.stat().st_mode
        p.chmod(mode & ~(stat.S_IWUSR | stat.S_IWGRP | stat.S_IWOTH))


def test_the_package_installs_from_a_read_only_checkout(tmp_path: pathlib.Path) -> None:
    try:
        import flit_core  # noqa: F401
    except ImportError:
        pytest.fail("flit_core is missing: install the package's `test` extra (pip install './client/python[test]')")
    source = tmp_path / "checkout"
    shutil.copytree(PACKAGE, source, ignore=shutil.ignore_patterns("__pycache__", "*.egg-info", "build"))
    read_only(source)
    try:
        before = listing(source)
        site = tmp_path / "site"
        out = subprocess.run(
            [sys.executable, "-m", "pip", "install", "--no-deps", "--no-build-isolation", "--no-index",
             "--target", str(site), str(source)],
            capture_output=True, text=True, env={**os.environ, "PIP_DISABLE_PIP_VERSION_CHECK": "1"},
        )
        assert out.returncode == 0, out.stdout + out.stderr
        # Nothing written into the checkout (as root the mode bits alone would not stop it).
        assert listing(source) == before
        for name in ("ckcm/__init__.py", "ckcm/py.typed", "ckcm/v1/ckcm_pb2.pyi", "ckcm/sweeps.py", "ckcm/jobs.py"):
            assert (site / name).is_file(), name
        (metadata,) = site.glob("ckcm-*.dist-info/METADATA")
        text = metadata.read_text()
        assert "License-Expression: MIT OR Apache-2.0" in text, text
        assert "# ckcm — the Python client of ckcmd" in text, text
    finally:
        # Writable again, so that pytest can remove the scratch directory.
        for p in [source, *source.rglob("*")]:
            p.chmod(p.stat().st_mode | stat.S_IWUSR)
