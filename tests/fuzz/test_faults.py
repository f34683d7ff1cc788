"""Process faults: ``withme track``, ``attend`` and ``batch`` killed (SIGKILL) at a random
moment of a run, then checked.

After each kill: every input is as it was (hashes); no file is presented as whole while it is
half-written (a table or record is whole, as it is written atomically; a log written row by
row that does not end with its line end belongs to a folder whose ``session.json`` says the
run did not end, and its readers leave the torn line out); ``session.json`` is absent or
says what happened (``"ended": null`` for a run cut off); no process of the killed run is
left (the batch's workers die with it). Then the same command runs again and must end in a
result or a clean error (``batch``: exit 0 or 1, no traceback), resuming or redoing what the
killed run left: the new folder's record is whole, the killed run's folder (moved aside by
``track``) keeps its data and says it was killed, and no temporary file of an atomic write
that the kill cut off is left anywhere.

The kill time is drawn uniformly over the length of a whole run of the same command,
measured first (from the start of the process: an early kill lands in the imports, a late
one after the end, as in life). Each run is a real process; reruns are real processes too.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest

import hardening as h
from fuzz.engine import TALLY, Tally, assert_no_findings, count, rng_for, run_one

pytestmark = pytest.mark.filterwarnings("ignore::withme.errors.WithmeWarning")

#: The logs written row by row (the others are written whole, atomically).
ROW_LOGS = ("pose.csv", "focus.csv", "withmeness.csv", "probabilities.csv")
FPS = 10.0


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path), "OMP_NUM_THREADS": "1"}


def _digest(files: list[Path]) -> dict[str, str]:
    return {str(p): hashlib.sha256(p.read_bytes()).hexdigest() for p in files}


def _group(pgid: int) -> list[int]:
    """The live processes of process group ``pgid`` (Linux /proc)."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) == pgid and fields[0] != "Z":
            found.append(int(entry.name))
    return found


def _whole_run(argv: list[str]) -> tuple[float, subprocess.CompletedProcess[str]]:
    start = time.monotonic()
    done = subprocess.run([sys.executable, "-m", "withme", *argv], capture_output=True,
                          text=True, env=_env(), timeout=600)
    return time.monotonic() - start, done


def _killed_run(argv: list[str], after: float) -> str:
    """Start ``withme ARGV`` in a process group of its own, SIGKILL its first process
    ``after`` s later; check that the group is empty within 10 s (its workers die with it);
    its stderr."""
    proc = subprocess.Popen([sys.executable, "-m", "withme", *argv], env=_env(),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        try:
            proc.wait(after)
        except subprocess.TimeoutExpired:
            proc.send_signal(signal.SIGKILL)
            proc.wait(30)
        deadline = time.monotonic() + 10
        while _group(proc.pid) and time.monotonic() < deadline:
            time.sleep(0.2)
        left = _group(proc.pid)
        assert not left, f"processes {left} of the killed run outlived it"
        return proc.stderr.read() if proc.stderr else ""
    finally:
        for pid in _group(proc.pid):  # the run's own group only (it was started here)
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        if proc.stderr is not None:
            proc.stderr.close()


def check_folder(root: Path) -> None:
    """Nothing half-written presented as whole under ``root`` (see the module docstring)."""
    from withme.io.tracklogs import drop_torn_line, run_ended

    for path in sorted(root.rglob("*")):
        if not path.is_file() or any(part.startswith(".")
                                     for part in path.relative_to(root).parts):
            continue  # hidden: temporary files, the lock, the batch's progress files
        data = path.read_bytes()
        if path.name == "session.json":
            record = json.loads(data)  # whole: written atomically
            assert isinstance(record, dict) and "ended" in record, path
            if record["ended"] is not None:
                for log in ROW_LOGS:
                    q = path.parent / log
                    assert not q.exists() or q.read_bytes().endswith(b"\n"), \
                        f"{q} is torn, but {path} says its run ended"
        elif path.name in ROW_LOGS:
            if data and not data.endswith(b"\n"):
                assert run_ended(path.parent) is False, \
                    f"{path} is torn and nothing says its run did not end"
                text = drop_torn_line(data.decode("utf-8"), path)
                assert text.endswith("\n") and len(text) < len(data)
        elif path.suffix == ".json":
            json.loads(data)  # whole: a cut-off JSON document does not parse
        elif path.suffix in (".csv", ".txt", ".toml") and data:
            assert data.endswith(b"\n"), f"{path} is presented whole but is cut off"


def _temporaries(root: Path) -> list[Path]:
    """The temporary files of withme's atomic writes under ``root`` (hidden, by name)."""
    from withme.io.files import temporary_owner

    return sorted(p for p in root.rglob(".*") if temporary_owner(p.name) is not None)


def fault_target(name: str, n: int, folder: Path, make: Callable[[Path], list[Path]],
                 argv: Callable[[Path], list[str]], check: Callable[[Path, str], None],
                 codes: tuple[int, ...] = (0,)) -> Tally:
    """``n`` kills of ``withme ARGV`` at random moments, each on fresh inputs ``make``
    writes (it returns the input files), checked, then rerun and checked with ``check``
    (given the folder and the rerun's stderr)."""
    tally = TALLY.setdefault(name, Tally())
    rng = rng_for(name)
    make(folder / "calibrate")
    took, done = _whole_run(argv(folder / "calibrate"))
    assert done.returncode in codes and "Traceback" not in done.stderr, done.stderr[-2000:]
    for k in range(n):
        run = folder / f"run{k}"
        inputs = make(run)
        before = _digest(inputs)
        after = rng.uniform(0.0, took)

        def one(run: Path = run, after: float = after, before: dict[str, str] = before,
                inputs: list[Path] = inputs) -> None:
            err = _killed_run(argv(run), after)
            assert "Traceback" not in err, err[-2000:]
            assert _digest(inputs) == before, "an input changed"
            check_folder(run)
            _, again = _whole_run(argv(run))
            assert again.returncode in codes and "Traceback" not in again.stderr, \
                (again.returncode, again.stderr[-2000:])
            assert _digest(inputs) == before, "an input changed on the rerun"
            check_folder(run)
            left = _temporaries(run)
            assert not left, f"temporary files of atomic writes outlived the rerun: {left}"
            check(run, again.stderr)

        found = len(tally.findings)
        run_one(tally, f"{name} #{k} (SIGKILL after {after:.2f} s of {took:.2f}; folder "
                f"{run})", one, limit=300)
        if len(tally.findings) == found:
            shutil.rmtree(run, ignore_errors=True)  # a finding keeps its folder
    return tally


def _face_video(path: Path, frames: int) -> Path:
    import cv2

    from withme.synthetic.session import demo_frames

    path.parent.mkdir(parents=True, exist_ok=True)
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"mp4v"), FPS, (320, 240))
    for _, _, img in demo_frames(frames, FPS, (320, 240)):
        writer.write(img)
    writer.release()
    return path


def _check_session_done(folder: Path) -> None:
    record = json.loads((folder / "session.json").read_text(encoding="utf-8"))
    assert record["ended"] is not None and "status" not in record, folder


def test_track_killed(tmp_path: Path) -> None:
    video = _face_video(tmp_path / "face.mp4", 40)

    def make(run: Path) -> list[Path]:
        run.mkdir(parents=True)
        h.write(run / "phases.csv", "start,end,phase\n0,4,Presentation\n4,8,Break\n")
        os.link(video, run / "v.mp4")
        return [run / "v.mp4", run / "phases.csv"]

    def argv(run: Path) -> list[str]:
        return ["track", str(run / "v.mp4"), "--scene", "hri2016", "--preset", "hri2016",
                "--phases", str(run / "phases.csv"), "--out", str(run / "out"),
                "--no-progress", "--no-show", "--quiet"]

    def check(run: Path, err: str) -> None:
        _check_session_done(run / "out")
        for kept in run.glob("out.killed-*"):  # the killed run's folder, moved aside
            if (kept / "session.json").exists():
                record = json.loads((kept / "session.json").read_text(encoding="utf-8"))
                assert record["ended"] is None and record["status"] == "killed", kept
            assert "ended without closing this folder" in err

    assert_no_findings(fault_target("fault track", count(1), tmp_path, make, argv, check))


def test_attend_killed(tmp_path: Path) -> None:
    rows = "".join(f"v.mp4,{i},{i / 10:.4f},0,{(i % 60) - 30},-5.0,2.0,0.01,0.02,0.6,0.9,0\n"
                   for i in range(10000))
    poses = "source,frame,t,face,yaw,pitch,roll,x,y,z,quality,person\n" + rows

    def make(run: Path) -> list[Path]:
        files = [h.write(run / "poses.csv", poses), h.write(run / "scene.toml", h.SCENE),
                 h.write(run / "tablet.csv", h.TRAJECTORY), h.write(run / "study.toml", h.CONFIG)]
        return files

    def argv(run: Path) -> list[str]:
        return ["attend", str(run / "poses.csv"), "--scene", str(run / "scene.toml"),
                "--config", str(run / "study.toml"), "--out", str(run / "out"), "--quiet"]

    def check(run: Path, err: str) -> None:
        _check_session_done(run / "out")

    assert_no_findings(fault_target("fault attend", count(1), tmp_path, make, argv, check))


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux's /proc")
def test_batch_killed(tmp_path: Path) -> None:
    video = _face_video(tmp_path / "face.mp4", 20)

    def make(run: Path) -> list[Path]:
        run.mkdir(parents=True)
        os.link(video, run / "v.mp4")
        h.write(run / "p.csv", "start,end,phase\n0,4,Presentation\n")
        h.write(run / "study.csv", "session,video,scene,preset,phases\n"
                "a,v.mp4,hri2016,hri2016,p.csv\nb,v.mp4,hri2016,hri2016,p.csv\n")
        return [run / "v.mp4", run / "p.csv", run / "study.csv"]

    def argv(run: Path) -> list[str]:
        return ["batch", str(run / "study.csv"), "--out", str(run / "out"), "--workers", "2",
                "--quiet", "--no-report"]

    def check(run: Path, err: str) -> None:
        from withme.io.stamps import read_stamp

        for name in ("a", "b"):
            stamp = read_stamp(run / "out" / "sessions" / name)
            assert stamp is not None and stamp.get("complete") is True, (name, err[-2000:])

    assert_no_findings(fault_target("fault batch", count(1), tmp_path, make, argv, check,
                                    codes=(0, 1)))
