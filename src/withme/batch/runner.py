"""``withme batch``: every session of a manifest, resumable, in parallel, then the study.

:func:`run_batch` checks everything it can before any work (the manifest, the output folder,
the Dask scheduler), skips the sessions that are complete with unchanged inputs and settings
(see :mod:`withme.io.stamps`), runs the others on an engine
(:mod:`withme.batch.engines`), and analyses the study (:mod:`withme.batch.study`).

Layout of the output folder ``OUT``:

* ``withme-batch.json``: which manifest this folder belongs to;
* ``sessions/<session>/``: what ``withme track`` writes, the coding, and the stamp;
* ``analysis/``: what ``withme analyze`` writes over the sessions (``summary.csv`` with the
  free columns, ``report.html`` with a "Batch" section, ...; one folder per configuration
  when the manifest uses several); ``failures.csv``: the sessions that failed;
* ``batch.log``: one line per event (flushed as written); ``.progress/``: the workers'
  progress files.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import sys
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import IO, Any, Literal

from withme.batch.engines import SESSION_TIMEOUT, DaskEngine, Engine, LocalEngine
from withme.batch.session import BatchSettings, SessionOutcome, SessionTask
from withme.batch.study import Failure, SessionCheck, analyze_study, check_session
from withme.errors import WithmeError
from withme.io.manifest import Manifest, SessionSpec, read_manifest
from withme.io.stamps import input_records, is_complete, read_stamp, session_key

#: The file that marks an output folder as a batch's, and names its manifest.
MARKER = "withme-batch.json"
_ANALYSIS_KEY = ".analysis-key"

#: on_progress(session, frames of video done, frames in all, worker pid)
ProgressCallback = Callable[[str, int, int, int], None]


@dataclass
class BatchResult:
    """What a batch did: sessions done, skipped (complete) and failed, files written."""

    out: Path
    done: list[str] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    failures: list[Failure] = field(default_factory=list)
    written: list[Path] = field(default_factory=list)
    analysis_skipped: bool = False
    frames: int = 0
    seconds: float = 0.0

    @property
    def ok(self) -> bool:
        return not self.failures


class _Log:
    """``OUT/batch.log`` (a line per event, flushed) and the console (stderr)."""

    def __init__(self, path: Path, console: IO[str] | None) -> None:
        self.file = path.open("a", encoding="utf-8")
        self.console = console
        self.bar: Any = None

    def __call__(self, message: str) -> None:
        stamp = datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
        self.file.write(f"{stamp} {message}\n")
        self.file.flush()
        if self.console is not None:
            if self.bar is not None:
                self.bar.write(message, file=self.console)
            else:
                print(message, file=self.console, flush=True)

    def close(self) -> None:
        self.file.close()


def check_out_dir(out: Path, manifest: Path) -> str | None:
    """None if ``out`` may hold the batch of ``manifest``, else the problem."""
    if out.exists() and not out.is_dir():
        return f"{out}: the output folder exists and is not a folder"
    from withme.io.files import check_output_folder

    try:
        check_output_folder(out)
    except WithmeError as exc:
        return str(exc)
    marker = out / MARKER
    if marker.is_file():
        try:
            owner = json.loads(marker.read_text(encoding="utf-8")).get("manifest")
        except (OSError, ValueError, AttributeError):
            owner = None
        if owner != str(manifest.resolve()):
            return (f"{out} holds the batch of another study (manifest {owner}); choose another "
                    "--out, or delete that folder")
        return None
    from withme.io.lock import LOCK_NAME

    if out.is_dir() and any(p.name != LOCK_NAME for p in out.iterdir()):
        return (f"{out} is not empty and holds no withme batch ({MARKER} is missing); choose "
                "another --out")
    return None


def _engine(workers: int | None, dask: str | None, timeout: float,
            session_timeout: float | None = SESSION_TIMEOUT) -> Engine:
    n = workers if workers is not None else max(1, os.cpu_count() or 1)
    if dask is not None:
        return DaskEngine(dask, n, timeout, session_timeout)
    return LocalEngine(n, session_timeout)


def _frame_count(spec: SessionSpec) -> int:
    from withme.io.video import open_source

    try:
        return open_source(spec.video, spec.fps).frame_count or 0
    except WithmeError:
        return 0  # its worker says what is wrong


def import_opencv() -> None:
    """Import OpenCV in the calling thread, before a thread that may be the first to import
    it starts: OpenCV's loader puts its own folder on ``sys.path`` while it imports, and a
    worker process spawned in that moment (``multiprocessing``'s spawn, Dask's nanny) gets
    that ``sys.path``, where ``typing`` is ``cv2/typing``: the worker dies on its first
    import (seen once in a test of the ``run_batch`` example of the documentation's batch page)."""
    try:
        import cv2  # noqa: F401
    except ImportError:  # pragma: no cover - the pose extra is needed to track anyway
        pass


class _FrameCounts:
    """The frame count of each task's video, for the progress bar: counted in a background
    thread while the sessions run (opening every video first took about 8 ms each, 1 s for
    137 short sessions during which the workers had nothing to do); a count needed sooner
    is taken at once."""

    def __init__(self, tasks: Sequence[SessionTask]) -> None:
        import_opencv()
        self._specs = {t.spec.name: t.spec for t in tasks}
        self._counts: dict[str, int] = {}
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._count_all, name="withme-frame-counts",
                                        daemon=True)
        self._thread.start()

    def _count_all(self) -> None:
        for name in self._specs:
            if self._stop.is_set():
                return
            self.get(name)

    def get(self, name: str) -> int:
        """The video's frames (0 when unknown)."""
        with self._lock:
            if name in self._counts:
                return self._counts[name]
        n = _frame_count(self._specs[name])
        with self._lock:
            return self._counts.setdefault(name, n)

    def total(self) -> int | None:
        """All the videos' frames, once every one is counted (else None)."""
        with self._lock:
            if len(self._counts) < len(self._specs):
                return None
            return sum(self._counts.values())

    def close(self) -> None:
        self._stop.set()
        self._thread.join()


def run_batch(
    manifest: str | Path | Manifest,
    out: str | Path,
    settings: BatchSettings | None = None,
    *,
    workers: int | None = None,
    dask: str | None = None,
    force: bool = False,
    report: bool = True,
    progress: bool | None = None,
    console: IO[str] | Literal["stderr"] | None = "stderr",
    on_progress: ProgressCallback | None = None,
    connect_timeout: float = 10.0,
    session_timeout: float | None = SESSION_TIMEOUT,
) -> BatchResult:
    """Run every session of ``manifest`` into ``out``, then the study analysis.

    ``workers``: processes on this machine (default: one per core), or the size of the local
    Dask cluster with ``dask="local"``; ``dask``: the address of a running Dask scheduler
    (``tcp://host:8786``) or ``"local"``. ``force``: redo every session. Problems of the
    manifest and of the output folder are one WithmeError before any work; so is an
    unreachable scheduler (``connect_timeout`` s). A session whose worker makes no progress
    for ``session_timeout`` s fails and its worker process is ended (None: no limit;
    :mod:`withme.batch.engines`). Failures of sessions are in the result
    (and ``failures.csv``). ``on_progress(session, frames, frames in all, worker pid)`` is
    called about every 0.2 s for each running session. ``console``: where the events go
    besides ``OUT/batch.log`` (default: stderr at the time of the call; None: nowhere).
    """
    settings = settings or BatchSettings()
    out = Path(out)
    problems: list[str] = []
    mpath = manifest.path if isinstance(manifest, Manifest) else Path(manifest)
    try:
        man = manifest if isinstance(manifest, Manifest) else read_manifest(manifest)
    except WithmeError as exc:
        problems.append(str(exc))
    out_problem = check_out_dir(out, mpath)
    if out_problem:
        problems.append(out_problem)
    if problems:
        raise WithmeError("\n".join(problems))
    start = time.perf_counter()
    out = out.resolve()  # workers elsewhere see the same absolute paths (shared storage)
    engine = _engine(workers, dask, connect_timeout, session_timeout)
    from withme.io.files import make_folder, write_text_atomic
    from withme.io.lock import FolderLock

    try:
        make_folder(out)
        # one batch per folder: a second one on it would delete this one's session folders
        with FolderLock(out, "batch output folder"):
            engine.check_paths([out, *(s.video for s in man.sessions)])
            write_text_atomic(out / MARKER, json.dumps({"manifest": str(mpath.resolve())})
                              + "\n", "batch marker")
            log = _Log(out / "batch.log", sys.stderr if console == "stderr" else console)
            try:
                result = _run(man, out, settings, engine, force, report, progress, log,
                              on_progress)
            finally:
                log.close()
    finally:
        engine.close()
    result.seconds = time.perf_counter() - start
    return result


def _run(man: Manifest, out: Path, settings: BatchSettings, engine: Engine, force: bool,
         report: bool, progress: bool | None, log: _Log,
         on_progress: ProgressCallback | None) -> BatchResult:
    result = BatchResult(out)
    sessions = out / "sessions"
    progress_dir = out / ".progress"
    shutil.rmtree(progress_dir, ignore_errors=True)
    progress_dir.mkdir(parents=True)
    log(f"batch {man.path}: {len(man.sessions)} session(s) on {engine.description}"
        + (f", {settings.rate:g} frames/s" if settings.rate else ", every frame"))
    tasks: list[SessionTask] = []
    keys: dict[str, str] = {}
    status: dict[str, str] = {}
    for spec in man.sessions:
        folder = sessions / spec.name
        old = read_stamp(folder) or {}
        try:
            inputs = input_records(spec, old.get("inputs"))
        except OSError as exc:
            result.failures.append(Failure(spec.name, "track", f"cannot read an input: {exc}",
                                           "input"))
            status[spec.name] = "failed"
            continue
        key = session_key(inputs, settings.key_items(), spec.fps)
        keys[spec.name] = key
        complete, why = is_complete(folder, key)
        if complete and not force:
            result.skipped.append(spec.name)
            status[spec.name] = "skipped (complete)"
            log(f"skipped {spec.name}: {why}")
            continue
        reason = "--force" if complete else why
        log(f"to run {spec.name}: {reason}")
        tasks.append(SessionTask(spec, settings, folder, progress_dir / f"{spec.name}.json",
                                 key, inputs))
    checked: dict[str, SessionCheck] = {}
    if tasks:
        _run_tasks(tasks, engine, progress, log, on_progress, result, status, checked)
    by_name = {s.name: s for s in man.sessions}
    good = {n: sessions / n for n in by_name if n in result.done or n in result.skipped}
    akey = hashlib.sha256(json.dumps({
        "sessions": [(n, keys[n]) for n in good],
        "extra": [(s.name, s.extra) for s in man.sessions],
        "failures": [(f.session, f.error) for f in result.failures],
        "strict": settings.strict,
        "report": report,
    }, sort_keys=True).encode("utf-8")).hexdigest()
    akey_path = out / _ANALYSIS_KEY
    written = _recorded(akey_path, akey)
    if not force and written is not None:
        result.analysis_skipped = True
        result.written = written
        log("skipped the study analysis: its sessions and the manifest are unchanged")
        _recorded_failures(out / "failures.csv", result)  # still failed: exit 1 again
    else:
        akey_path.unlink(missing_ok=True)
        shutil.rmtree(out / "analysis", ignore_errors=True)  # no stale table or figure
        result.written = analyze_study(
            man.sessions, good, out, man.free_columns, result.failures, status,
            strict=settings.strict, report=report, checked=checked,
        )
        akey_path.write_text(json.dumps({"key": akey, "written": [
            str(p.relative_to(out)) for p in result.written]}) + "\n", encoding="utf-8")
        log("wrote " + ", ".join(str(p) for p in result.written))
    shutil.rmtree(progress_dir, ignore_errors=True)
    return result


def _recorded_failures(path: Path, result: BatchResult) -> None:
    """Add the failures ``failures.csv`` records (the study analysis skipped as unchanged
    still has them) to ``result``, those it has not already."""
    from withme.batch.study import read_failures

    known = {(f.session, f.stage) for f in result.failures}
    for f in read_failures(path):
        if (f.session, f.stage) not in known:
            result.failures.append(f)


def _recorded(path: Path, key: str) -> list[Path] | None:
    """The files of the last study analysis if its key is ``key`` and they all exist."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        files = [path.parent / name for name in data["written"]]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    if data.get("key") != key or not all(p.is_file() for p in files):
        return None
    return files


def _run_tasks(tasks: Sequence[SessionTask], engine: Engine, progress: bool | None, log: _Log,
               on_progress: ProgressCallback | None, result: BatchResult,
               status: dict[str, str], checked: dict[str, SessionCheck]) -> None:
    """Run the tasks on the engine; each session done is analysed alone at once
    (:func:`~withme.batch.study.check_session`, into ``checked``) while the others run."""
    from withme.progress import bar as progress_bar

    counts = _FrameCounts(tasks)
    finished: set[str] = set()
    pids: dict[str, int] = {}
    bar = progress_bar(total=None, label="batch", unit="frame", show=progress,
                       dynamic_ncols=True, smoothing=0.1)
    log.bar = bar
    by_name = {t.spec.name: t for t in tasks}

    def frames_now() -> int:
        n = sum(counts.get(name) for name in finished)
        for name, t in by_name.items():
            if name in finished:
                continue
            try:
                data = json.loads(t.progress.read_text(encoding="utf-8"))
            except (OSError, ValueError):
                continue
            frames, pid = int(data.get("frames", 0)), int(data.get("pid", 0))
            old = pids.get(name)
            if old is not None and pid != old:
                log(f"restarted {name}: its worker (pid {old}) died; now on pid {pid}")
            pids[name] = pid
            n += min(frames, counts.get(name) or frames)
            if on_progress is not None and not data.get("done"):
                on_progress(name, frames, counts.get(name), pid)
        return n

    def poll() -> None:
        if bar.total is None:
            bar.total = counts.total() or None  # known once every video is counted
        bar.n = frames_now()
        bar.set_postfix_str(f"{len(finished)}/{len(tasks)} sessions"
                            + (f", {len(result.failures)} failed" if result.failures else ""),
                            refresh=False)
        bar.refresh()

    def on_done(o: SessionOutcome) -> None:
        t = by_name[o.name]
        finished.add(o.name)
        if o.ok:
            result.done.append(o.name)
            result.frames += o.frames
            status[o.name] = "done"
            rate = o.frames / o.seconds if o.seconds > 0 else 0.0
            log(f"done {o.name}: {o.frames} frames ({rate:.0f} frames/s) on {o.host} pid {o.pid}")
            checked[o.name] = check_session(t.spec, t.folder, t.settings.strict)
        else:
            assert o.error is not None
            result.failures.append(Failure(o.name, "track", o.error, o.kind or "error"))
            status[o.name] = "failed"
            shutil.rmtree(t.folder, ignore_errors=True)  # no half session folder is left
            first = o.error.splitlines()[0] if o.error else ""
            log(f"FAILED {o.name}: {first}")

    try:
        engine.run(tasks, on_done, poll)
        poll()
    finally:
        counts.close()
        bar.close()
        log.bar = None
