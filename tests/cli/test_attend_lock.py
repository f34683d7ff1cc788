"""``withme attend`` locks its ``--out`` as ``withme track`` does: two runs on one folder do
not interleave. The second is refused at once (a clear error naming the folder and the
first run's pid, exit 2) and the first's outputs stay whole; the lock of a run that was
killed is taken over, with a warning. Every run is a real process; the first is held in
place (SIGSTOP) while it holds the lock, so that the second surely meets it.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from withme.io.lock import LOCK_NAME

pytestmark = pytest.mark.skipif(not hasattr(signal, "SIGSTOP"), reason="needs POSIX signals")

TABLES = ("focus.csv", "withmeness.csv")


def _poses(path: Path, rows: int) -> Path:
    """A pose table of two people turning their heads, 10 Hz."""
    lines = ["source,frame,t,face,yaw,pitch,roll,x,y,z,quality,person"]
    for i in range(rows):
        for person, x in ((0, -0.2), (1, 0.2)):
            yaw = ((i * 7 + person * 31) % 90) - 45
            lines.append(f"v.mp4,{i},{i / 10:.4f},{person},{yaw},-5.0,2.0,{x},0.0,0.9,0.9,"
                         f"{person}")
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def _argv(poses: Path, out: Path) -> list[str]:
    return [sys.executable, "-m", "withme", "attend", str(poses), "--scene", "hri2016",
            "--preset", "hri2016", "--out", str(out), "--quiet"]


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}


def _stopped_holding_the_lock(poses: Path, out: Path) -> subprocess.Popen[str]:
    """A run of attend on ``out``, stopped (SIGSTOP) once it holds the folder's lock."""
    proc = subprocess.Popen(_argv(poses, out), env=_env(), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        try:
            if (out / LOCK_NAME).read_text(encoding="utf-8").split("\n")[0] == str(proc.pid):
                os.kill(proc.pid, signal.SIGSTOP)
                return proc
        except OSError:
            pass
        time.sleep(0.01)
    proc.kill()
    raise AssertionError(f"attend never held the lock of {out} ({proc.communicate()})")


def _tables(out: Path) -> dict[str, bytes]:
    return {name: (out / name).read_bytes() for name in TABLES}


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, bytes]]:
    """The pose table and the tables of one attend run alone."""
    root = tmp_path_factory.mktemp("attend-lock")
    poses = _poses(root / "poses.csv", 3000)
    done = subprocess.run(_argv(poses, root / "alone"), env=_env(), capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    return poses, _tables(root / "alone")


def test_a_second_attend_on_one_out_is_refused_and_the_first_completes(
        reference: tuple[Path, dict[str, bytes]], tmp_path: Path) -> None:
    poses, tables = reference
    out = tmp_path / "out"
    first = _stopped_holding_the_lock(poses, out)
    try:
        second = subprocess.run(_argv(poses, out), env=_env(), capture_output=True, text=True,
                                timeout=300)
    finally:
        os.kill(first.pid, signal.SIGCONT)
    _, first_err = first.communicate(timeout=300)
    assert second.returncode == 2, second.stderr
    assert "Traceback" not in second.stderr
    assert f"error: {out}: the output folder is in use by pid {first.pid} (withme attend" \
        in second.stderr, second.stderr
    assert first.returncode == 0, first_err
    assert _tables(out) == tables  # the first run's outputs, whole and its own
    record = json.loads((out / "session.json").read_text(encoding="utf-8"))
    assert record["ended"] is not None
    assert not (out / LOCK_NAME).exists()  # released at the end


def test_the_lock_of_a_killed_attend_is_taken_over(reference: tuple[Path, dict[str, bytes]],
                                                   tmp_path: Path) -> None:
    poses, tables = reference
    out = tmp_path / "out"
    killed = _stopped_holding_the_lock(poses, out)
    killed.kill()  # SIGKILL: the lock file stays, naming a pid that is gone
    killed.communicate(timeout=60)
    assert (out / LOCK_NAME).read_text(encoding="utf-8").startswith(f"{killed.pid}\n")
    again = subprocess.run(_argv(poses, out), env=_env(), capture_output=True, text=True,
                           timeout=300)
    assert again.returncode == 0, again.stderr
    assert (f"{out}: the run of pid {killed.pid} ended without closing this folder "
            "(killed?); this run takes it over") in again.stderr, again.stderr
    assert _tables(out) == tables
    assert not (out / LOCK_NAME).exists()


def test_an_attend_refused_for_its_input_leaves_no_empty_folder(tmp_path: Path) -> None:
    bad = tmp_path / "poses.csv"
    bad.write_text("source,frame,t\n", encoding="utf-8")  # not a pose table
    out = tmp_path / "new" / "out"
    done = subprocess.run(_argv(bad, out), env=_env(), capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 2 and "error:" in done.stderr, done.stderr
    assert not out.exists()
