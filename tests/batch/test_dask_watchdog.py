"""``withme batch --dask``: a worker that hangs on a session. The session fails after the
session timeout, named, with the worker's pid; that worker process is ended (its nanny
starts another) and the other sessions complete."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

pytest.importorskip("distributed")
cv2 = pytest.importorskip("cv2")


def _face_video(path: Path, frames: int) -> Path:
    from withme.synthetic.session import demo_frames

    writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"mp4v"), 10.0, (320, 240))
    for _, _, img in demo_frames(frames, 10.0, (320, 240)):
        writer.write(img)
    writer.release()
    return path


def _hang_in(name: str) -> None:
    """Run in each worker: the session ``name`` hangs (forever) once it has started."""

    def patch() -> None:
        import withme.batch.session as session

        if getattr(session, "_patched", False):
            return
        real = session._run

        def run(task, progress):  # type: ignore[no-untyped-def]
            if task.spec.name == name:
                time.sleep(3600)
            return real(task, progress)

        session._run = run
        session._patched = True

    return patch  # type: ignore[return-value]


def test_a_hung_dask_worker_fails_its_session_and_the_batch_goes_on(tmp_path: Path) -> None:
    from distributed import Client, LocalCluster

    from withme.batch import run_batch

    _face_video(tmp_path / "v.mp4", 20)
    (tmp_path / "p.csv").write_text("start,end,phase\n0,2,Presentation\n", encoding="utf-8")
    (tmp_path / "study.csv").write_text("session,video,scene,preset,phases\n"
                                        "a,v.mp4,hri2016,hri2016,p.csv\n"
                                        "stuck,v.mp4,hri2016,hri2016,p.csv\n", encoding="utf-8")
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        client.run(_hang_in("stuck"))
        pids = set(client.run(lambda: __import__("os").getpid()).values())
        start = time.monotonic()
        result = run_batch(tmp_path / "study.csv", tmp_path / "out", dask=cluster.scheduler_address,
                           report=False, progress=False, console=None, session_timeout=20.0)
        took = time.monotonic() - start
        failed = {f.session: f for f in result.failures if f.stage == "track"}
        assert "stuck" in failed, result.failures
        message = str(failed["stuck"].error)
        assert "no progress for 20 s (worker pid" in message and "the worker hung" in message
        assert failed["stuck"].kind == "hung"
        assert "a" in result.done, (result.done, result.failures)
        assert took < 120
        deadline = time.monotonic() + 60  # the hung worker's process was ended: a new one
        while time.monotonic() < deadline:
            now = set(client.run(lambda: __import__("os").getpid()).values())
            if len(now) == 2 and now != pids:
                break
            time.sleep(0.5)
        assert now != pids and len(pids & now) == 1
    failures = (tmp_path / "out" / "failures.csv").read_text(encoding="utf-8")
    assert "stuck" in failures and "no progress for 20 s" in failures
