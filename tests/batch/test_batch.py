"""``withme batch`` over the shared clips: failure isolation, resuming, Dask, a killed worker.

The manifest has three good clips (516 frames in all) and a corrupt copy of a fourth made
here (its first 60 kB: no index, no frame). Each run is a few seconds on two workers.
"""

from __future__ import annotations

import csv
import json
import math
import os
import re
import shutil
import signal
import socket
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from conftest import shared_path
from withme.batch import BatchSettings, run_batch
from withme.cli import main
from withme.errors import WithmeError
from withme.io.stamps import STAMP

pytest.importorskip("cv2")

CLIPS = {  # session -> (clip, frames)
    "single": ("pyfeat_single_face.mp4", 72),
    "hamilton": ("face_recognition_short_hamilton_clip.mp4", 275),
    "noface": ("pyfeat_face_noface.mov", 169),
}
FREE = {"single": ("P01", "robot"), "hamilton": ("P02", "tablet"), "noface": ("P03", "robot"),
        "broken": ("P04", "tablet")}


def _manifest(root: Path) -> Path:
    videos = shared_path("videos")
    root.mkdir(parents=True, exist_ok=True)
    data = (videos / "pyfeat_single_face.mp4").read_bytes()
    (root / "broken.mp4").write_bytes(data[:60_000])  # a truncated copy: no moov, no frame
    for name in CLIPS:
        (root / f"{name}_phases.csv").write_text(
            "start,end,phase\n0,3,Presentation\n3,12,Story telling\n")
    (root / "broken_phases.csv").write_text("start,end,phase\n0,3,Presentation\n")
    lines = ["session,video,scene,preset,phases,participant,condition"]
    for name, (clip, _) in CLIPS.items():
        lines.append(f"{name},{videos / clip},hri2016,hri2016,{name}_phases.csv,"
                     + ",".join(FREE[name]))
    lines.append("broken,broken.mp4,hri2016,hri2016,broken_phases.csv," + ",".join(FREE["broken"]))
    path = root / "study.csv"
    path.write_text("\n".join(lines) + "\n")
    return path


def _read(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def _files(out: Path) -> dict[str, bytes]:
    """Every file the batch writes that must not depend on the engine (not the log, the
    timestamped report or the figures), the output folder's own path written as OUT; of
    the session records, all but when the run started and ended."""
    keep = [*out.glob("sessions/*/*"), *out.glob("analysis/sessions/*"),
            *out.glob("analysis/*.csv"), out / "failures.csv"]
    name = str(out.resolve()).encode()

    def content(p: Path) -> bytes:
        data = p.read_bytes()
        if p.name == "session.json":
            record = json.loads(data)
            data = json.dumps({k: v for k, v in record.items()
                               if k not in ("started", "ended")}, sort_keys=True).encode()
        return data.replace(name, b"OUT")

    return {str(p.relative_to(out)): content(p) for p in sorted(keep)}


def _analyze_error(folder: Path) -> str | None:
    """What ``withme analyze`` itself says of one session folder: None when it analyses it,
    else its error (the batch's analysis stage must agree, session by session)."""
    import tempfile

    from withme.data.config import load_preset
    from withme.pipeline.analyze import analyze_folders

    with tempfile.TemporaryDirectory() as scratch:
        try:
            analyze_folders([folder], load_preset("hri2016"), Path(scratch), report=False,
                            progress=False)
        except WithmeError as exc:
            return str(exc)
    return None


@pytest.fixture(scope="module")
def first_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, float]:
    root = tmp_path_factory.mktemp("batch")
    manifest = _manifest(root / "in")
    out = root / "out"
    t0 = time.perf_counter()
    result = run_batch(manifest, out, workers=2, progress=False, console=None)
    seconds = time.perf_counter() - t0
    assert sorted(result.done) == sorted(CLIPS) and not result.skipped
    return manifest, out, seconds


def test_good_sessions_complete_and_the_corrupt_one_fails(first_run: tuple[Path, Path, float]
                                                          ) -> None:
    _, out, _ = first_run
    for name, (_, frames) in CLIPS.items():
        folder = out / "sessions" / name
        assert {p.name for p in folder.iterdir()} == {
            "pose.csv", "focus.csv", "probabilities.csv", "withmeness.csv", "phases.csv", STAMP}
        stamp = json.loads((folder / STAMP).read_text())
        assert stamp["complete"] and stamp["frames"] == frames  # every frame tracked
        assert set(stamp["outputs"]) == {"pose.csv", "focus.csv", "probabilities.csv",
                                         "withmeness.csv", "phases.csv"}
        assert stamp["track_settings"]["fov"] == 40.0  # the run's record, completed
        assert "persons" in stamp and stamp["t_first"] == 0.0
    assert not (out / "sessions" / "broken").exists()
    failures = _read(out / "failures.csv")
    track = [f for f in failures if f["stage"] == "track"]
    assert [f["session"] for f in track] == ["broken"]
    assert "broken.mp4" in track[0]["error"] and "not a readable video" in track[0]["error"]
    assert track[0]["kind"] == "input"  # a bad recording, told from a setting or a package
    said = {name: _analyze_error(out / "sessions" / name) for name in CLIPS}
    analysis = {f["session"]: f["error"] for f in failures if f["stage"] == "analysis"}
    assert analysis == {name: e for name, e in said.items() if e is not None}
    assert [f["session"] for f in failures] == [
        *(n for n in CLIPS if said[n] is not None), "broken"]  # in the manifest's order
    good = [n for n in CLIPS if said[n] is None]
    if not good:  # this build's analysis cannot read these logs: each session failed alone
        assert not (out / "analysis" / "summary.csv").exists()
        return
    rows = _read(out / "analysis" / "summary.csv")
    sessions = [r["session"] for r in rows]
    assert set(sessions) == set(good)  # the study's mean and SD: in study.csv
    assert [r["statistic"] for r in _read(out / "analysis" / "study.csv")] == ["mean", "sd"]
    for r in rows:
        assert (r["participant"], r["condition"]) == FREE[r["session"]]
    assert any(r["withmeness_robot_pct"] for r in rows if r["session"] in good)
    page = (out / "analysis" / "report.html").read_text()
    assert 'id="failures"' in page and "broken.mp4: not a readable video" in page
    assert "P02" in page  # the free columns in the batch section


def test_rerun_skips_complete_sessions_then_redoes_only_the_touched_one(
        first_run: tuple[Path, Path, float], capsys: pytest.CaptureFixture[str]) -> None:
    manifest, out, first = first_run
    before = _files(out)
    t0 = time.perf_counter()
    assert main(["batch", str(manifest), "--out", str(out), "--workers", "2",
                 "--no-progress"]) == 1  # the corrupt video still fails
    again = time.perf_counter() - t0
    err = capsys.readouterr().err
    for name in CLIPS:
        assert f"skipped {name}: complete, inputs and settings unchanged" in err
    assert "0 done, 3 skipped (complete), 1 failed" in err
    assert "skipped the study analysis" in err
    assert again < 0.35 * first, (again, first)
    assert _files(out) == before
    # a new modification time alone, same content: still complete (content hashes)
    os.utime(manifest.parent / "single_phases.csv")
    result = run_batch(manifest, out, workers=2, progress=False, console=None)
    assert result.done == [] and sorted(result.skipped) == sorted(CLIPS)
    # new content in one input: that session only is redone
    (manifest.parent / "single_phases.csv").write_text(
        "start,end,phase\n0,1,Presentation\n1,12,Story telling\n")
    result = run_batch(manifest, out, workers=2, progress=False, console=None)
    assert result.done == ["single"] and sorted(result.skipped) == ["hamilton", "noface"]
    assert (out / "sessions/single/phases.csv").read_text().splitlines()[1].startswith("0")
    after = _files(out)
    changed = {k for k in after if after[k] != before.get(k)}
    assert {k.split("/")[1] for k in changed if k.startswith("sessions/")} == {"single"}
    assert "sessions/single/phases.csv" in changed
    # put the first phases back for the tests that follow
    (manifest.parent / "single_phases.csv").write_text(
        "start,end,phase\n0,3,Presentation\n3,12,Story telling\n")


def test_a_session_cut_off_midway_is_redone(first_run: tuple[Path, Path, float]) -> None:
    manifest, out, _ = first_run
    # back to complete
    run_batch(manifest, out, workers=2, progress=False, console=None, report=False)
    folder = out / "sessions" / "noface"
    (folder / STAMP).unlink()  # as if killed before the stamp (written last)
    with (folder / "focus.csv").open("r+") as f:
        f.truncate(200)
    result = run_batch(manifest, out, workers=1, progress=False, console=None, report=False)
    assert result.done == ["noface"]
    assert json.loads((folder / STAMP).read_text())["frames"] == CLIPS["noface"][1]


def test_force_redoes_everything_and_rate_decimates(first_run: tuple[Path, Path, float],
                                                    tmp_path: Path) -> None:
    manifest, _, _ = first_run
    out = tmp_path / "rate"
    result = run_batch(manifest, out, BatchSettings(rate=10.0), workers=2, progress=False,
                       console=None, report=False)
    assert sorted(result.done) == sorted(CLIPS)
    # the frame at or just before each 0.1 s tick: the sample the tick grid takes (the
    # noface clip has a variable frame rate: 30 and 24 fps, its times its timestamps)
    from withme.io.video import open_source

    for name, kept in (("single", 24), ("noface", 65)):
        times = sorted({float(r["t"]) for r in _read(out / f"sessions/{name}/focus.csv")})
        assert len(times) == kept
        every = [t for _, t, _ in open_source(shared_path("videos", CLIPS[name][0]))]
        end = every[-1] + (every[-1] - every[-2])  # the last frame lasts one more gap
        latest = [max(t for t in every if t <= k / 10 + 1e-9)
                  for k in range(math.ceil(end * 10 - 1e-9))]
        assert times == sorted({round(t, 4) for t in latest})
    assert json.loads((out / "sessions/hamilton" / STAMP).read_text())["frames"] == 92
    result = run_batch(manifest, out, BatchSettings(rate=10.0), workers=2, force=True,
                       progress=False, console=None, report=False)
    assert sorted(result.done) == sorted(CLIPS) and not result.skipped


def test_output_folder_of_another_study(first_run: tuple[Path, Path, float],
                                        tmp_path: Path) -> None:
    _, out, _ = first_run
    other = _manifest(tmp_path / "other")
    with pytest.raises(WithmeError, match=r"holds the batch of another study \(manifest .*"
                       r"study.csv\); choose another --out"):
        run_batch(other, out, progress=False, console=None, report=False)
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "notes.txt").write_text("mine")
    with pytest.raises(WithmeError, match="is not empty and holds no withme batch"):
        run_batch(other, tmp_path / "full", progress=False, console=None, report=False)


def test_unreachable_dask_scheduler(first_run: tuple[Path, Path, float], tmp_path: Path) -> None:
    pytest.importorskip("distributed")
    manifest, _, _ = first_run
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]  # free, nobody listens once closed
    with pytest.raises(WithmeError, match=rf"Cannot reach the Dask scheduler at "
                       rf"'tcp://127.0.0.1:{port}' within 1 s"):
        run_batch(manifest, tmp_path / "o", dask=f"tcp://127.0.0.1:{port}", progress=False,
                  console=None, connect_timeout=1.0)
    assert not (tmp_path / "o").exists()


def _killer(killed: list[int]) -> Callable[[str, int, int, int], None]:
    """A progress callback that SIGKILLs the worker of the longest clip once, caught between
    10 % and 70 % of its frames, and notes its pid in ``killed``."""

    def kill_midway(name: str, frames: int, total: int, pid: int) -> None:
        if name == "hamilton" and not killed and 0.1 * total < frames < 0.7 * total:
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)

    return kill_midway


def test_dask_local_cluster_matches_workers_and_retries_a_killed_worker(
        first_run: tuple[Path, Path, float], tmp_path: Path) -> None:
    pytest.importorskip("distributed")
    manifest, out, _ = first_run
    # complete again, with the first phases
    run_batch(manifest, out, workers=2, progress=False, console=None, report=False)
    killed: list[int] = []
    dask_out = tmp_path / "dask"
    result = run_batch(manifest, dask_out, dask="local", workers=2, progress=False,
                       console=None, report=False, on_progress=_killer(killed))
    assert killed, "the session was not caught midway"
    assert sorted(result.done) == sorted(CLIPS)
    log = (dask_out / "batch.log").read_text()
    assert f"restarted hamilton: its worker (pid {killed[0]}) died" in log
    assert "on a local Dask cluster" in log and "(2 workers)" in log
    ours, theirs = _files(dask_out), _files(out)
    assert ours.keys() == theirs.keys()
    different = [k for k in ours if ours[k] != theirs[k]]
    assert different == []
    shutil.rmtree(dask_out)


def test_local_worker_killed_midway_is_redone(first_run: tuple[Path, Path, float],
                                              tmp_path: Path) -> None:
    manifest, out, _ = first_run
    # complete again, with the first phases
    run_batch(manifest, out, workers=2, progress=False, console=None, report=False)
    killed: list[int] = []
    local = tmp_path / "local"
    result = run_batch(manifest, local, workers=2, progress=False, console=None, report=False,
                       on_progress=_killer(killed))
    assert killed, "the session was not caught midway"
    assert sorted(result.done) == sorted(CLIPS)
    assert f"restarted hamilton: its worker (pid {killed[0]}) died" in (
        local / "batch.log").read_text()
    assert _files(local) == _files(out)


def test_a_script_that_starts_the_batch_when_imported(first_run: tuple[Path, Path, float],
                                                      tmp_path: Path) -> None:
    """run_batch at the top of a script: each worker process imports the script and would
    start the batch again, so no session starts; one clear error says why (it was 'the
    worker process died 3 times' for every session), the guard fixes it."""
    import subprocess
    import sys

    manifest, _, _ = first_run
    body = (f"from withme.batch import run_batch\n"
            f"r = run_batch({str(manifest)!r}, {str(tmp_path / 'o')!r}, workers=1, "
            "progress=False, console=None, report=False)\n")
    script = tmp_path / "study.py"
    script.write_text(body, encoding="utf-8")
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode != 0
    assert "died before starting any session" in proc.stderr
    assert 'under `if __name__ == "__main__":`' in proc.stderr and str(script) in proc.stderr


def test_quiet_batch_prints_only_its_failures(first_run: tuple[Path, Path, float],
                                              capfd: pytest.CaptureFixture[str]) -> None:
    manifest, out, _ = first_run
    capfd.readouterr()
    assert main(["batch", str(manifest), "--out", str(out), "--quiet", "--no-report"]) == 1
    stdout, err = capfd.readouterr()
    # FFmpeg's own log line ('[mov,mp4,... @ 0x...] moov atom not found') shows when OpenCV's
    # FFmpeg started before withme quietened it (another test's cv2.VideoWriter first)
    lines = [ln for ln in err.splitlines() if not re.match(r"\[[^\]]+ @ 0x[0-9a-f]+\] ", ln)]
    assert stdout == "" and len(lines) == 1 and lines[0].startswith("failed broken (track): ")
    assert "skipped single" in (out / "batch.log").read_text()  # the events are in the log


def _fresh_python(code: str, *args: str) -> str:
    """The standard output of ``code`` run by a fresh interpreter (nothing imported yet),
    which must exit 0."""
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    return out.stdout


OPENCV_PATH_PROBE = r"""
import sys, types
from pathlib import Path

from withme.batch.runner import _FrameCounts

assert "cv2" not in sys.modules  # a fresh interpreter: the counts are the first to need it
spec = types.SimpleNamespace(name="s", video=Path(sys.argv[1]), fps=None)
counts = _FrameCounts([types.SimpleNamespace(spec=spec)])
inside = 0  # samples of sys.path, while the counting thread runs, holding OpenCV's folder
while counts._thread.is_alive():
    inside += any(p.rstrip("/").endswith("cv2") for p in list(sys.path))
counts.close()
print(inside, counts.get("s"))
"""


def test_a_worker_spawned_while_the_frames_are_counted_sees_a_clean_sys_path(
        tmp_path: Path) -> None:
    """OpenCV's loader puts its own folder on sys.path while it imports: were the counting
    thread the first to import it, a worker process spawned in that moment would get that
    sys.path, where ``typing`` is OpenCV's ``cv2/typing`` (the batch page's ``run_batch``
    example failed so once). The main thread samples sys.path as often as it can while the
    thread counts a real video's frames: without the import before the thread starts, about
    1 % of the samples held the folder."""

    import cv2
    import numpy as np

    video = tmp_path / "clip.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 10.0, (64, 48))
    for k in range(7):
        writer.write(np.full((48, 64, 3), 30 * k, dtype=np.uint8))
    writer.release()
    inside, frames = map(int, _fresh_python(OPENCV_PATH_PROBE, str(video)).split())
    assert frames == 7
    assert inside == 0


BLAS_PROBE = r"""
import sys

from withme.batch.session import limit_threads, run_session  # what a worker unpickles

assert "numpy" not in sys.modules, "the worker's module loaded numpy before limit_threads"
limit_threads()
import numpy  # noqa: E402,F401
from threadpoolctl import threadpool_info  # noqa: E402

print(sorted({p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas"}))
"""


def test_a_worker_runs_numpy_on_one_blas_thread() -> None:
    """A worker process imports the session module (to unpickle its task), then calls
    ``limit_threads`` before numpy's first import: numpy's OpenBLAS then starts one thread.
    Importing numpy with the module (as ``from withme.attention.cone import DEFAULT_FOV`` did
    for one commit) started one BLAS thread per core in every worker: the descriptors'
    matrix products then competed with the other worker, and a two-worker batch took
    about 20 % more CPU."""

    pytest.importorskip("threadpoolctl")
    assert _fresh_python(BLAS_PROBE).strip() == "[1]"
