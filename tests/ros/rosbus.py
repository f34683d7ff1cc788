"""The ROS tests' bus: a rosmaster of their own, the node, the driver, and their records.

:class:`Ros` starts a ``rosmaster`` on a free loopback port and the processes of one test
(each in a session of its own) and stops them all at the end, also on failure; ``ros`` and
``clip`` fixtures of the ROS test modules come from :func:`fixtures`.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from conftest import shared_path
from rosfixtures import sigint_default, write_study

HERE = Path(__file__).resolve().parent


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Ros:
    """A rosmaster and the processes of one test; :meth:`stop` ends them all."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.port = free_port()
        self.uri = f"http://127.0.0.1:{self.port}/"
        self.env = {**os.environ, "ROS_MASTER_URI": self.uri, "ROS_IP": "127.0.0.1",
                    "ROS_HOME": str(folder / "ros_home"), "ROS_LOG_DIR": str(folder / "log"),
                    "PYTHONUNBUFFERED": "1"}
        self.procs: dict[str, subprocess.Popen[bytes]] = {}
        self.master: subprocess.Popen[bytes] | None = None

    def start_master(self) -> None:
        import rosgraph

        self.master = subprocess.Popen(
            ["rosmaster", "--core", "-p", str(self.port)], env=self.env,
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
        end = time.monotonic() + 20
        while not rosgraph.is_master_online(self.uri):
            if time.monotonic() > end or self.master.poll() is not None:
                raise RuntimeError("rosmaster did not start")
            time.sleep(0.05)

    def stop_master(self) -> None:
        if self.master is not None and self.master.poll() is None:
            os.killpg(self.master.pid, signal.SIGTERM)
            self.master.wait(10)
        self.master = None

    def start(self, name: str, args: list[str]) -> subprocess.Popen[bytes]:
        out = (self.folder / f"{name}.out").open("wb")
        err = (self.folder / f"{name}.err").open("wb")
        proc = subprocess.Popen(args, env=self.env, stdout=out, stderr=err,
                                start_new_session=True, cwd=self.folder,
                                preexec_fn=sigint_default)
        self.procs[name] = proc
        return proc

    def stderr(self, name: str) -> str:
        return (self.folder / f"{name}.err").read_text(errors="replace")

    def interrupt(self, name: str, timeout: float = 20) -> int:
        proc = self.procs[name]
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGINT)
        return proc.wait(timeout)

    def stop(self) -> None:
        for proc in self.procs.values():
            if proc.poll() is None:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(proc.pid, signal.SIGINT)
        for proc in self.procs.values():
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait(5)
        self.stop_master()


def fixtures() -> tuple[Any, Any]:
    """The ``ros`` (a master of its own, every process stopped at the end) and ``clip``
    fixtures of a ROS test module: ``ros, clip = fixtures()``."""

    @pytest.fixture
    def ros(tmp_path: Path) -> Iterator[Ros]:
        yield from running(tmp_path)

    @pytest.fixture(scope="module")
    def clip() -> Path:
        return single_face_clip()

    return ros, clip


def running(folder: Path) -> Iterator[Ros]:
    """The body of the ``ros`` fixtures: a master, and every process stopped at the end."""
    r = Ros(folder)
    r.start_master()
    try:
        yield r
    finally:
        r.stop()


def single_face_clip() -> Path:
    """The shared clip of the study (skips when the shared data are absent)."""
    return shared_path("videos", "pyfeat_single_face.mp4")


def start_node(ros: Ros, folder: Path, *extra: str, name: str = "node") -> None:
    """``withme ros`` on the study of :func:`rosfixtures.write_study`, writing the session
    folder ``folder/session``; ``extra``: more arguments (ROS remappings too)."""
    scene, config, _ = write_study(folder, tf=True)
    ros.start(name, [sys.executable, "-m", "withme", "ros", "--scene", str(scene),
                       "--config", str(config), "--attention", "paper",  # the toy: tf_frame
                       "--out", str(folder / "session"), *extra])


def drive(ros: Ros, folder: Path, clip: Path, timeout: float = 120, **plan: Any) -> list[dict]:
    plan_path = folder / "plan.json"
    plan_path.write_text(json.dumps({"clip": str(clip), **plan}))
    out = folder / "got.jsonl"
    driver = ros.start("driver", [sys.executable, str(HERE / "ros_driver.py"), str(plan_path),
                                  str(out)])
    try:
        rc = driver.wait(timeout)
    except subprocess.TimeoutExpired:
        rc = None
    assert rc == 0, (rc, ros.stderr("driver")[-2000:], ros.stderr("node")[-3000:])
    return [json.loads(line) for line in out.read_text().splitlines()]


def by(records: list[dict], kind: str) -> list[dict]:
    return [r for r in records if r["kind"] == kind]


PHASES = ['{"t": 0.0, "phase": "Talk"}', '{"t": 1.2, "phase": "Show"}']
