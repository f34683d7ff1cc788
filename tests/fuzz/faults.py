"""What the process-fault fuzz (``test_faults.py``: SIGKILL; ``test_fault_kinds.py``: the
other faults) shares: the commands it runs under a fault, each as a :class:`Recipe` (its
inputs and its command line, written once here), running ``withme`` in a process of its
own, and the checks that hold after any fault (:func:`check_folder`)."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import hardening as h

#: The logs written row by row (the others are written whole, atomically).
ROW_LOGS = ("pose.csv", "focus.csv", "withmeness.csv", "probabilities.csv")

#: Frame rate of the synthetic face video and of the pose table of the recipes (Hz).
FPS = 10.0


def child_env() -> dict[str, str]:
    """The environment of a ``withme`` process run by the fuzz: this process's, with its
    import path (the worktree's sources and the tests folder) and one OpenMP thread."""
    return {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path), "OMP_NUM_THREADS": "1"}


def digest(files: list[Path]) -> dict[str, str]:
    """The SHA-256 of each file, by path: equal before and after a run when it left its
    inputs as they were."""
    return {str(p): hashlib.sha256(p.read_bytes()).hexdigest() for p in files}


def live_group(pgid: int) -> list[int]:
    """The live (not zombie) processes of process group ``pgid`` (Linux /proc)."""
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


def whole_run(argv: list[str]) -> tuple[float, subprocess.CompletedProcess[str]]:
    """Run ``withme ARGV`` to its end (at most 600 s): how long it took (s, from the start
    of the process) and how it ended (stdout and stderr captured)."""
    start = time.monotonic()
    done = subprocess.run([sys.executable, "-m", "withme", *argv], capture_output=True,
                          text=True, env=child_env(), timeout=600)
    return time.monotonic() - start, done


def assert_result(done: subprocess.CompletedProcess[str], codes: tuple[int, ...]) -> None:
    """The run ended in a result: one of the exit statuses ``codes``, no traceback."""
    assert done.returncode in codes and "Traceback" not in done.stderr, \
        (done.returncode, done.stderr[-2000:])


def check_folder(root: Path) -> None:
    """Nothing half-written presented as whole under ``root``: a table or record is whole
    (it is written atomically: a JSON document parses, a CSV, text or TOML file ends with
    its line end); a log written row by row (:data:`ROW_LOGS`) that does not end with its
    line end belongs to a folder whose ``session.json`` says the run did not end, and its
    readers leave the torn line out; ``session.json`` says whether its run ended
    (``"ended": null`` for a run cut off), and when it did, its logs are whole. Hidden files
    (temporary files, the lock, the batch's progress files) are not looked at."""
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


def face_video(path: Path, frames: int) -> Path:
    """A synthetic video of one moving face (``frames`` frames at :data:`FPS`, 320x240,
    MPEG-4) written at ``path``."""
    import cv2

    from withme.synthetic.session import demo_frames

    path.parent.mkdir(parents=True, exist_ok=True)
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"mp4v"), FPS, (320, 240))
    for _, _, img in demo_frames(frames, FPS, (320, 240)):
        writer.write(img)
    writer.release()
    return path


@dataclass(frozen=True)
class Recipe:
    """How to make the inputs of one command in a folder (returning the input files) and
    its command line writing into ``out``; the exit statuses it may end with."""

    make: Callable[[Path], list[Path]]
    argv: Callable[[Path, Path], list[str]]
    codes: tuple[int, ...] = (0,)


#: Frames of the face video of ``track`` and ``batch`` (3 s at :data:`FPS`), rows of the
#: pose table of ``attend`` (300 s).
VIDEO_FRAMES = 30
POSE_ROWS = 3000


def recipes(root: Path, video_frames: int = VIDEO_FRAMES,
            pose_rows: int = POSE_ROWS) -> dict[str, Recipe]:
    """The commands the fault fuzz runs, by name: ``track`` (a face video of
    ``video_frames`` frames and its phases),
    ``attend`` (a pose table of ``pose_rows`` rows, a scene with a moving tablet, a study
    configuration),
    ``analyze`` and ``export-elan`` (a recorded session with its ELAN coding) and ``batch``
    (two sessions of the face video on two workers; exit 1 when one failed). The face video
    is written once, at ``root/face.mp4``, when a recipe first needs it, and hard-linked
    into each folder."""
    video = root / "face.mp4"
    poses = "source,frame,t,face,yaw,pitch,roll,x,y,z,quality,person\n" + "".join(
        f"v.mp4,{i},{i / FPS:.4f},0,{(i % 60) - 30},-5.0,2.0,0.01,0.02,0.6,0.9,0\n"
        for i in range(pose_rows))

    def video_inputs(run: Path) -> list[Path]:
        if not video.exists():
            face_video(video, video_frames)
        run.mkdir(parents=True, exist_ok=True)
        os.link(video, run / "v.mp4")
        h.write(run / "p.csv", "start,end,phase\n0,2,Presentation\n2,3,Break\n")
        return [run / "v.mp4", run / "p.csv"]

    def batch_inputs(run: Path) -> list[Path]:
        files = video_inputs(run)
        return [*files, h.write(run / "study.csv", "session,video,scene,preset,phases\n"
                                "a,v.mp4,hri2016,hri2016,p.csv\nb,v.mp4,hri2016,hri2016,p.csv\n")]

    def attend_inputs(run: Path) -> list[Path]:
        return [h.write(run / "poses.csv", poses), h.write(run / "scene.toml", h.SCENE),
                h.write(run / "tablet.csv", h.TRAJECTORY), h.write(run / "study.toml", h.CONFIG)]

    def session_inputs(run: Path) -> list[Path]:
        h.session(run / "s")
        h.write(run / "v.mp4", b"linked by the ELAN file, not read")
        return [run / "s" / "capturedFoA.csv", run / "s" / "coding.eaf", run / "v.mp4"]

    return {
        "track": Recipe(video_inputs, lambda run, out: [
            "track", str(run / "v.mp4"), "--scene", "hri2016", "--preset", "hri2016",
            "--phases", str(run / "p.csv"), "--out", str(out), "--no-progress", "--no-show",
            "--quiet"]),
        "attend": Recipe(attend_inputs, lambda run, out: [
            "attend", str(run / "poses.csv"), "--scene", str(run / "scene.toml"),
            "--config", str(run / "study.toml"), "--out", str(out), "--quiet"]),
        "analyze": Recipe(session_inputs, lambda run, out: [
            "analyze", str(run / "s"), "--preset", "hri2016", "--out", str(out), "--quiet"]),
        "export-elan": Recipe(session_inputs, lambda run, out: [
            "export-elan", str(run / "s"), "--preset", "hri2016", "--video", str(run / "v.mp4"),
            "--out", str(out / "s.eaf")]),
        "batch": Recipe(batch_inputs, lambda run, out: [
            "batch", str(run / "study.csv"), "--out", str(out), "--workers", "2", "--quiet",
            "--no-report"], codes=(0, 1)),
    }
