"""``withme batch`` on local workers: a worker that hangs on a session. The session fails
after ``--session-timeout`` (kind ``hung``, with the worker's pid), that worker process is
ended and the other sessions complete; the batch exits 1 as for any failure.

The hang is real: the worker process of one session is stopped (SIGSTOP, as a debugger, a
job-control signal or a frozen file system would leave it) once its progress file names it,
and never continued; nothing of withme is replaced.
"""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from withme.batch.engines import HUNG_KIND, SESSION_TIMEOUT

cv2 = pytest.importorskip("cv2")

#: The timeout of the test (s): short, but far above a session's longest pause between two
#: progress writes (its start: the scene and the pose model load).
TIMEOUT = 12


def _gray_video(path: Path, frames: int) -> Path:
    import numpy as np

    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 10, (160, 120))
    for i in range(frames):
        writer.write(np.full((120, 160, 3), 40 + i % 100, np.uint8))
    writer.release()
    return path


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _stop_when_started(progress: Path, batch: subprocess.Popen[bytes], within: float) -> int:
    """SIGSTOP the worker named by the progress file ``progress`` once it exists; its pid."""
    deadline = time.monotonic() + within
    while time.monotonic() < deadline and batch.poll() is None:
        try:
            pid = json.loads(progress.read_text(encoding="utf-8"))["pid"]
        except (OSError, ValueError, KeyError):
            time.sleep(0.05)
            continue
        os.kill(pid, signal.SIGSTOP)
        return int(pid)
    raise AssertionError(f"no worker started the session ({progress} never appeared)")


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux's /proc")
def test_a_hung_local_worker_fails_its_session_and_the_batch_goes_on(tmp_path: Path) -> None:
    _gray_video(tmp_path / "short.mp4", 20)
    _gray_video(tmp_path / "long.mp4", 600)  # a minute of tracking: stopped long before
    (tmp_path / "p.csv").write_text("start,end,phase\n0,2,Presentation\n", encoding="utf-8")
    (tmp_path / "study.csv").write_text("session,video,scene,preset,phases\n"
                                        "stuck,long.mp4,hri2016,hri2016,p.csv\n"
                                        "a,short.mp4,hri2016,hri2016,p.csv\n", encoding="utf-8")
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    batch = subprocess.Popen([sys.executable, "-m", "withme", "batch", str(tmp_path / "study.csv"),
                              "--out", str(out), "--workers", "2", "--session-timeout",
                              str(TIMEOUT)], env=env, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE)
    pid = 0
    try:
        pid = _stop_when_started(out / ".progress" / "stuck.json", batch, 240)
        _, stderr = batch.communicate(timeout=180)  # without the watchdog: forever
    finally:
        if batch.poll() is None:
            batch.kill()
        if pid and _alive(pid):
            os.kill(pid, signal.SIGKILL)
    text = stderr.decode("utf-8")
    assert batch.returncode == 1, text
    assert "Traceback" not in text
    rows = {r["session"]: r for r in csv.DictReader(
        (out / "failures.csv").open(encoding="utf-8")) if r["stage"] == "track"}
    assert set(rows) == {"stuck"}, rows  # the other session tracked
    assert rows["stuck"]["kind"] == HUNG_KIND
    error = rows["stuck"]["error"]
    assert error.startswith(f"no progress for {TIMEOUT} s (worker pid {pid} on "), error
    assert "the worker hung; the session was stopped and its worker process ended" in error
    assert f"failed stuck (track): no progress for {TIMEOUT} s" in text
    assert (out / "sessions" / "a" / "session.json").is_file()
    assert not (out / "sessions" / "stuck" / "session.json").exists()
    deadline = time.monotonic() + 10  # ended (SIGKILL): gone, or a zombie until reaped
    while _alive(pid) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not _alive(pid), f"the hung worker {pid} is still alive"


def test_the_local_engine_has_the_dask_engines_default_timeout() -> None:
    from withme.batch.engines import LocalEngine
    from withme.batch.runner import _engine

    engine = _engine(1, None, 10.0)
    assert isinstance(engine, LocalEngine)
    assert engine.session_timeout == SESSION_TIMEOUT == 600
    assert _engine(1, None, 10.0, None).session_timeout is None  # type: ignore[attr-defined]
