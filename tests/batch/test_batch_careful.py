"""``withme batch`` as careful as ``track`` (cases of the fuzz report): a lock on --out,
exit 1 whenever failures.csv lists a failure (a rerun too), workers that die with their
parent, a worker that hangs stopped (kind ``hung``; the hang is real: the worker process of
one session is stopped by SIGSTOP, as a debugger, a job-control signal or a frozen file
system would leave it, and never continued), session names safe and unique, a read-only
--out, a nonsense --dask.

The videos are generated: gray frames without a face, so that every session tracks fast
and then fails its analysis (a focus log without samples) the same way each time.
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

from withme.batch import run_batch
from withme.batch.engines import HUNG_KIND, SESSION_TIMEOUT
from withme.cli import main
from withme.errors import WithmeError
from withme.io.lock import FolderLock
from withme.synthetic.session import make_session

cv2 = pytest.importorskip("cv2")


def _gray_video(path: Path, frames: int) -> Path:
    import numpy as np

    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 10, (160, 120))
    for i in range(frames):
        writer.write(np.full((120, 160, 3), 40 + i % 100, np.uint8))
    writer.release()
    return path


def _manifest(root: Path, names: list[str], frames: int = 20) -> Path:
    root.mkdir(parents=True, exist_ok=True)
    _gray_video(root / "g.mp4", frames)
    (root / "p.csv").write_text("start,end,phase\n0,2,Presentation\n", encoding="utf-8")
    lines = ["session,video,scene,preset,phases"]
    lines += [f"{name},g.mp4,hri2016,hri2016,p.csv" for name in names]
    path = root / "study.csv"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}


def test_a_rerun_exits_1_while_failures_csv_lists_a_failure(tmp_path: Path) -> None:
    manifest = _manifest(tmp_path / "in", ["a"])
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "withme", "batch", str(manifest), "--out", str(out),
           "--workers", "1", "--quiet"]
    first = subprocess.run(cmd, capture_output=True, text=True, env=_env(), timeout=600)
    assert first.returncode == 1, first.stderr
    assert "failed a (analysis)" in first.stderr
    rerun = subprocess.run(cmd, capture_output=True, text=True, env=_env(), timeout=600)
    assert rerun.returncode == 1, rerun.stderr  # nothing was redone, the failure stands
    assert "failed a (analysis)" in rerun.stderr
    assert (out / "failures.csv").read_text(encoding="utf-8").count("\n") == 2


def test_a_second_batch_on_one_out_is_refused(tmp_path: Path) -> None:
    manifest = _manifest(tmp_path / "in", ["a"])
    out = tmp_path / "out"
    out.mkdir()
    with FolderLock(out, "batch output folder"), \
            pytest.raises(WithmeError, match=f"in use by pid {os.getpid()}"):
        run_batch(manifest, out, workers=1, progress=False, console=None)
    assert not (out / "sessions").exists()  # refused before any work


def _children(pid: int) -> set[int]:
    found = set()
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                found.add(int(entry.name))
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux's /proc")
def test_workers_die_with_a_killed_batch(tmp_path: Path) -> None:
    manifest = _manifest(tmp_path / "in", ["a", "b", "c", "d"], frames=3000)
    out = tmp_path / "out"
    batch = subprocess.Popen([sys.executable, "-m", "withme", "batch", str(manifest), "--out",
                              str(out), "--workers", "2", "--quiet"], env=_env(),
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 240
        workers: set[int] = set()
        while time.monotonic() < deadline and len(workers) < 2:
            time.sleep(0.5)
            progress = out / ".progress"
            started = progress.is_dir() and any(progress.iterdir())
            workers = _children(batch.pid) if started else set()
        assert len(workers) >= 2, "the workers did not start"
        batch.send_signal(signal.SIGKILL)
        batch.wait(timeout=30)
        deadline = time.monotonic() + 30  # the watchdog looks every 0.5 s
        while time.monotonic() < deadline and any(_alive(p) for p in workers):
            time.sleep(0.5)
        assert not [p for p in workers if _alive(p)], "workers outlived their batch"
    finally:
        if batch.poll() is None:
            batch.kill()
        for p in _children(batch.pid):
            os.kill(p, signal.SIGKILL)


@pytest.mark.parametrize(("name", "what"), [("mean", "aggregate row"), ("SD", "aggregate row"),
                                            ("x" * 300, "longer than 160 bytes")])
def test_session_names_that_cannot_be_files_are_refused(tmp_path: Path, name: str,
                                                        what: str) -> None:
    manifest = _manifest(tmp_path / "in", ["ok", name])
    with pytest.raises(WithmeError, match=what):
        run_batch(manifest, tmp_path / "out", workers=1, progress=False, console=None)


def test_names_alike_get_their_own_tick_tables(tmp_path: Path) -> None:
    a, _ = make_session(tmp_path / "in", "s 1")
    b, _ = make_session(tmp_path / "in", "s_1")
    c, _ = make_session(tmp_path / "in", "S_1")
    out = tmp_path / "out"
    assert main(["analyze", str(a), str(b), str(c), "--preset", "hri2016", "--out", str(out),
                 "--quiet", "--no-report"]) == 0
    tables = sorted(p.name.casefold() for p in (out / "sessions").iterdir())
    assert len(tables) == 3 and len(set(tables)) == 3
    mean = make_session(tmp_path / "in", "mean")[0]
    assert main(["analyze", str(mean), "--preset", "hri2016", "--out", str(tmp_path / "o2"),
                 "--quiet"]) == 2


def test_a_read_only_out_is_a_clean_error(tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    manifest = _manifest(tmp_path / "in", ["a"])
    out = tmp_path / "ro"
    out.mkdir()
    mounted = False
    if os.geteuid() == 0:  # root writes anywhere but on a read-only file system
        mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "ro,size=64k", "tmpfs",
                                  str(out)], capture_output=True).returncode == 0
        if not mounted:
            pytest.skip("root cannot mount a read-only tmpfs here")
    else:
        out.chmod(0o555)
    try:
        assert main(["batch", str(manifest), "--out", str(out / "study"), "--quiet"]) == 2
        err = capsys.readouterr().err
        assert err.startswith("error: ") and "read-only" in err and "Traceback" not in err
    finally:
        if mounted:
            subprocess.run(["umount", str(out)], check=False)
        else:
            out.chmod(0o755)


def test_dask_nonsense_is_a_clean_error(tmp_path: Path,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("distributed")
    manifest = _manifest(tmp_path / "in", ["a"])
    assert main(["batch", str(manifest), "--out", str(tmp_path / "out"), "--dask",
                 "nonsense", "--quiet"]) == 2
    assert "--dask 'nonsense' is not a scheduler address" in capsys.readouterr().err


def test_the_batch_section_escapes_what_the_manifest_and_errors_say() -> None:
    from withme.batch.study import Failure, batch_section
    from withme.io.manifest import SessionSpec

    spec = SessionSpec("<b>s1</b>", Path("v.mp4"), "hri2016", extra={"group": "a&b"})
    text = batch_section([spec], {"<b>s1</b>": "failed"}, ["group"],
                         [Failure("<b>s1</b>", "track", "v.mp4: <script>x</script>", "input")])
    assert "<b>" not in text and "<script>" not in text
    assert "<td>&lt;b&gt;s1&lt;/b&gt;</td><td>a&amp;b</td><td>failed</td>" in text
    assert ("<td>&lt;b&gt;s1&lt;/b&gt;</td><td>track</td><td>input</td>"
            "<td><pre>v.mp4: &lt;script&gt;x&lt;/script&gt;</pre></td>") in text
    assert text.startswith('<h2 id="batch">Batch</h2>\n<p>1 session(s) in the manifest, 1 failed.')
    assert batch_section([spec], {}, ["group"], []).endswith("</tbody></table>")  # no failures


#: The hang timeout of the test below (s): short, but far above a session's longest pause
#: between two progress writes (its start: the scene and the pose model load).
HANG_TIMEOUT = 12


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
    batch = subprocess.Popen([sys.executable, "-m", "withme", "batch", str(tmp_path / "study.csv"),
                              "--out", str(out), "--workers", "2", "--session-timeout",
                              str(HANG_TIMEOUT)], env=_env(), stdout=subprocess.PIPE,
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
    assert error.startswith(f"no progress for {HANG_TIMEOUT} s (worker pid {pid} on "), error
    assert "the worker hung; the session was stopped and its worker process ended" in error
    assert f"failed stuck (track): no progress for {HANG_TIMEOUT} s" in text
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
