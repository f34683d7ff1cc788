"""Fixtures of the browser-page tests: the two-person demo video as files, and one run of
``withme track`` on it without a page server (the reference logs)."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from web.livesession import DemoFiles, child_env, track_command, write_demo_files


@pytest.fixture(scope="session")
def demo(tmp_path_factory: pytest.TempPathFactory) -> DemoFiles:
    return write_demo_files(tmp_path_factory.mktemp("demo"))


@pytest.fixture(scope="session")
def reference_run(demo: DemoFiles, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The session folder of ``withme track`` on the demo video with its phases (a file),
    no ``--serve``."""
    out = tmp_path_factory.mktemp("reference") / "run"
    subprocess.run(track_command(demo, out, "--phases", demo.phases, "--quiet"), check=True,
                   env=child_env(), timeout=600)
    return out


@pytest.fixture(scope="session")
def long_reference_run(demo: DemoFiles, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The same on the video played twice (32 s), no ``--serve``."""
    out = tmp_path_factory.mktemp("long-reference") / "run"
    subprocess.run(track_command(demo, out, "--phases", demo.phases, "--quiet",
                                 video=demo.twice), check=True, env=child_env(), timeout=900)
    return out
