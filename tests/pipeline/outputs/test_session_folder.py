"""Protected session folders: ``withme track`` killed (SIGKILL, SIGTERM) at random times, two
runs on one ``--out``, a reader of ``--json-lines`` that goes away, ``--phases -`` with stdin
closed, and every output path checked before any work. Real processes, a generated video."""

from __future__ import annotations

import csv
import json
import os
import random
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

import hardening as h
from withme.cli import main
from withme.errors import WithmeError, WithmeWarning
from withme.io.lock import LOCK_NAME, FolderLock

FPS = 10.0


@pytest.fixture(scope="module")
def video(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """60 s of the demo video (a real photo, moved) at 10 fps, 320x240."""
    import cv2

    from withme.synthetic.session import demo_frames

    path = tmp_path_factory.mktemp("video") / "face.mp4"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"mp4v"), FPS, (320, 240))
    for _, _, img in demo_frames(600, FPS, (320, 240)):
        writer.write(img)
    writer.release()
    return path


def track_cmd(video: Path, out: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "withme", "track", str(video), "--scene", "hri2016",
            "--preset", "hri2016", "--out", str(out), "--no-progress", *extra]


ENV = {**os.environ, "OMP_NUM_THREADS": "1"}


class Reader(threading.Thread):
    """Reads the JSON lines of a run, stamping each with its arrival (monotonic s)."""

    def __init__(self, proc: subprocess.Popen[str]) -> None:
        super().__init__(daemon=True)
        self.proc = proc
        self.records: list[tuple[float, dict]] = []
        self.first = threading.Event()

    def run(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            if line.endswith("}\n"):
                self.records.append((time.monotonic(), json.loads(line)))
                self.first.set()


def focus_times(path: Path) -> list[float]:
    with path.open(encoding="utf-8") as f:
        rows = list(csv.reader(f))
    assert rows[0][:4] == ["t", "person", "role", "targets"]
    return [float(r[0]) for r in rows[1:] if len(r) == len(rows[0])]


@pytest.mark.parametrize("signum", [signal.SIGKILL, signal.SIGTERM], ids=["SIGKILL", "SIGTERM"])
def test_killed_at_a_random_time(tmp_path: Path, video: Path, signum: int) -> None:
    """The logs hold every frame reported up to 1 s before the kill, and the annotated video
    plays up to within 1 s of it (fragmented MP4); SIGTERM ends the run like Ctrl-C."""
    seed = random.randrange(10**6)
    # a random frame, not a random time: the 600 frames now take about 3.4 s here, so a
    # kill 2-4.5 s after the first frame (as this test had it) could come after the end
    target = random.Random(seed).randint(150, 450)
    out = tmp_path / "out"
    proc = subprocess.Popen(track_cmd(video, out, "--json-lines", "--phases", "-", "--annotate",
                                      str(out / "annotated.mp4")),
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=ENV)
    assert proc.stdin is not None
    proc.stdin.write("phase Presentation\n")
    proc.stdin.flush()
    reader = Reader(proc)
    reader.start()
    assert reader.first.wait(120), proc.stderr.read() if proc.stderr else ""
    first_at = reader.records[0][0]
    # at least 1.2 s after the first frame, so that some frames are reported over 1 s before
    while (len(reader.records) < target or time.monotonic() - first_at < 1.2) \
            and proc.poll() is None:
        time.sleep(0.005)
    killed_at = time.monotonic()
    proc.send_signal(signum)
    proc.wait(60)
    reader.join(10)
    err = proc.stderr.read() if proc.stderr else ""
    context = (f"seed {seed}, kill at frame {target}, {killed_at - first_at:.2f} s after the "
               f"first, {len(reader.records)} frames reported")
    assert proc.returncode == (-signal.SIGKILL if signum == signal.SIGKILL else 128 + signum), \
        (context, err[-2000:])
    assert "Traceback" not in err
    early = [rec for at, rec in reader.records if at <= killed_at - 1.0]
    assert len(early) >= 3, context
    assert reader.records[-1][1]["frame"] < 599, context  # killed mid-video
    logged = set(focus_times(out / "focus.csv"))
    assert {round(rec["t"], 4) for rec in early} <= logged, context
    with (out / "withmeness.csv").open(encoding="utf-8") as f:
        w_times = {float(r["t"]) for r in csv.DictReader(f)}
    assert {round(rec["t"], 4) for rec in early} <= w_times, context
    played = h.count_frames(out / "annotated.mp4")
    assert played >= len(early), (context, played)
    if signum == signal.SIGTERM:  # closed properly: every frame, no lock left behind
        assert "terminated (SIGTERM)" in err
        assert played >= len(reader.records) - 1, (context, played)
        assert not (out / LOCK_NAME).exists()
    else:  # the lock of the killed run is stale: the next run takes it over
        assert (out / LOCK_NAME).exists()
        from withme.pipeline.track import run_tracker
        from withme.synthetic.session import demo_frames

        killed_rows = (out / "focus.csv").read_text(encoding="utf-8")
        with pytest.warns(WithmeWarning, match=rf"the run of pid {proc.pid} ended without "
                                                r"closing this folder \(killed\?\); its "
                                                r"files were moved to .*\.killed-"):
            summary = run_tracker(demo_frames(3, FPS, (320, 240)), "hri2016", "hri2016", out,
                                  progress=False)
        assert summary.frames == 3 and len(set(focus_times(out / "focus.csv"))) == 3
        kept = out.with_name(f"{out.name}.killed-{proc.pid}")  # the killed run's data, intact
        assert (kept / "focus.csv").read_text(encoding="utf-8") == killed_rows
        assert not (kept / LOCK_NAME).exists() and not (out / LOCK_NAME).exists()


def test_two_runs_on_one_folder(tmp_path: Path, video: Path, capsys) -> None:
    """The second refuses at once, naming the first's pid; the first is unharmed."""
    out = tmp_path / "out"
    short = tmp_path / "short.mp4"
    h.write_video(short, frames=1, size=(8, 8))  # replaced below by 120 frames of the face
    import cv2

    cap = cv2.VideoCapture(str(video))
    writer = cv2.VideoWriter(str(short), cv2.VideoWriter.fourcc(*"mp4v"), FPS, (320, 240))
    for _ in range(120):
        writer.write(cap.read()[1])
    writer.release()
    cap.release()
    first = subprocess.Popen(track_cmd(short, out, "--json-lines"), stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True, env=ENV)
    reader = Reader(first)
    reader.start()
    assert reader.first.wait(120)
    start = time.monotonic()
    code = main(["track", str(short), "--scene", "hri2016", "--preset", "hri2016", "--out",
                 str(out), "--no-progress"])
    took = time.monotonic() - start
    h.clean_error(code, capsys.readouterr().err,
                  rf"out: the output folder is in use by pid {first.pid} \(.*withme track")
    assert took < 2.0
    first.wait(120)
    reader.join(10)
    assert first.returncode == 0, first.stderr.read() if first.stderr else ""
    times = focus_times(out / "focus.csv")
    assert len(times) == len(reader.records) == 120  # one row per frame, none torn or doubled
    assert times == sorted(times)
    assert not (out / LOCK_NAME).exists()


def test_folder_lock_in_process(tmp_path: Path) -> None:
    with FolderLock(tmp_path) as lock:
        assert lock.held and (tmp_path / LOCK_NAME).read_text().startswith(f"{os.getpid()}\n")
        with pytest.raises(WithmeError, match=rf"in use by pid {os.getpid()}"):
            FolderLock(tmp_path).acquire()
    assert not (tmp_path / LOCK_NAME).exists()
    (tmp_path / LOCK_NAME).write_text("999999999\nwithme track dead\n")  # no such process
    with FolderLock(tmp_path) as lock:
        assert lock.stale_pid == 999999999


def test_broken_pipe_on_json_lines(tmp_path: Path, video: Path) -> None:
    """``withme track --json-lines | head -3``: the run stops cleanly, logs closed."""
    out = tmp_path / "out"
    proc = subprocess.Popen(track_cmd(video, out, "--json-lines"), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=ENV)
    assert proc.stdout is not None
    lines = [proc.stdout.readline() for _ in range(3)]
    proc.stdout.close()
    proc.wait(120)
    err = proc.stderr.read() if proc.stderr else ""
    assert all(line.startswith("{") for line in lines)
    assert proc.returncode == 0, err
    assert "Traceback" not in err and "BrokenPipeError" not in err
    assert "the reader of the JSON lines went away" in err
    times = focus_times(out / "focus.csv")
    assert 3 <= len(times) < 600  # stopped early, every row complete
    assert not (out / LOCK_NAME).exists()


def test_phases_from_a_closed_stdin(tmp_path: Path, video: Path) -> None:
    cmd = " ".join(f"'{c}'" for c in track_cmd(video, tmp_path / "out", "--phases", "-"))
    proc = subprocess.run(["bash", "-c", f"exec {cmd} <&-"], capture_output=True, text=True,
                          timeout=120, env=ENV)
    h.clean_error(proc.returncode, proc.stderr, r"--phases -: standard input is closed")


def test_fps_zero(tmp_path: Path, capsys) -> None:
    folder = tmp_path / "imgs"
    h.write(folder / "a.png", h.png_bytes())
    code = main(["track", str(folder), "--scene", "hri2016", "--out", str(tmp_path / "o"),
                 "--fps", "0", "--no-progress"])
    h.clean_error(code, capsys.readouterr().err, r"frame rate above 0 and at most 1000 fps, but "
                                                 r"got 0.0")


@pytest.mark.parametrize(
    ("make", "annotate", "match"),
    [
        (lambda out: (out / "focus.csv").mkdir(parents=True), None,
         r"focus.csv: the session file focus.csv must be a file, but a folder"),
        (lambda out: (out / "withmeness.csv").mkdir(parents=True), None,
         r"withmeness.csv: the session file withmeness.csv must be a file"),
        (lambda out: (out / "phases.csv").mkdir(parents=True), None,
         r"phases.csv: the session file phases.csv must be a file"),
        (lambda out: (out / "pose.csv").mkdir(parents=True), None,
         r"pose.csv: the session file pose.csv must be a file"),
        (lambda out: h.write(out, "x"), None, r"out: the output folder exists and is not a folder"),
        (lambda out: (out.parent / "a.mp4").mkdir(parents=True), "a.mp4",
         r"a.mp4: the annotated video must be a file, but a folder"),
        (lambda out: h.write(out.parent / "ro", "x"), "ro/a.mp4",
         r"ro/a.mp4: cannot create the annotated video: .*ro is a file, not a folder"),
        (lambda out: None, "a.gif", r"a.gif: cannot write a video with the suffix '.gif'"),
    ],
    ids=["focus-dir", "withmeness-dir", "phases-dir", "pose-dir", "out-file", "annotate-dir",
         "annotate-under-file", "annotate-suffix"],
)
def test_track_outputs_that_collide(tmp_path: Path, capsys, make, annotate: str | None,
                                    match: str) -> None:
    """Checked before any work (the estimator is not even loaded)."""
    folder = tmp_path / "imgs"
    h.write(folder / "a.png", h.png_bytes())
    out = tmp_path / "out"
    make(out)
    argv = ["track", str(folder), "--scene", "hri2016", "--out", str(out), "--no-progress"]
    if annotate is not None:
        argv += ["--annotate", str(tmp_path / annotate)]
    h.clean_error(main(argv), capsys.readouterr().err, match)
    if out.is_dir():
        assert not (out / LOCK_NAME).exists()


def test_an_error_after_the_lock_leaves_the_folder_free(tmp_path: Path) -> None:
    """A run that fails after taking the lock (here: a source that is not a video) leaves
    no lock behind: the next run on the folder goes ahead."""
    from withme.pipeline.track import run_tracker
    from withme.synthetic.session import demo_frames

    out = tmp_path / "out"
    with pytest.raises(WithmeError, match=r"nothing.mp4: file not found"):
        run_tracker(tmp_path / "nothing.mp4", "hri2016", "hri2016", out, progress=False)
    summary = run_tracker(demo_frames(2, FPS, (320, 240)), "hri2016", "hri2016", out,
                          progress=False)
    assert summary.frames == 2 and not (out / LOCK_NAME).exists()
