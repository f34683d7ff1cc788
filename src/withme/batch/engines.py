"""Where the sessions run: worker processes on this machine, or a Dask distributed cluster.

Both engines take the same :class:`~withme.batch.session.SessionTask` objects and call
:func:`~withme.batch.session.run_session` in a worker process, one session per worker at a
time (one thread each). Workers read the inputs and write the session folders through the
paths of the manifest and of ``--out``: every worker must see them under the same names
(one machine, or storage shared by all the machines of a cluster).

A worker process that dies mid-session (killed, out of memory, a crash in native code) has
its session run again from the start on another worker, at most :data:`MAX_ATTEMPTS` times
in all: the local engine starts a new pool for the sessions that were cut off; on Dask the
scheduler reassigns the task (its ``allowed-failures``, 3 by default, then ``KilledWorker``).

A worker that hangs on a session (no progress for ``session_timeout`` s, by the session's
progress file as this process sees it change: no clock of another machine is compared;
:class:`HangWatch`, the one check of both engines) fails that session, named, with the time
it waited (kind :data:`HUNG_KIND` in ``failures.csv``); its worker process is ended and the
batch goes on with the others. On Dask the worker's nanny starts a new process; locally the
pool is replaced, and the other sessions it was running at that moment start again (their
worker did not die: this is not counted against their :data:`MAX_ATTEMPTS`).
"""

from __future__ import annotations

import json
import logging
import multiprocessing
import sys
import time
import uuid
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

from withme.batch.session import SessionOutcome, SessionTask, run_session
from withme.errors import BackendUnavailable, ConfigurationError, require_module

#: A session whose worker died this many times fails (local engine).
MAX_ATTEMPTS = 3
#: How often (s) the engines call back to update the progress bar.
POLL = 0.2
#: Seconds a worker may go without progress on a session before the session fails (a
#: session writes its progress at least at every frame, and at its start).
SESSION_TIMEOUT = 600.0
#: The kind (``failures.csv``) of a session stopped because its worker hung.
HUNG_KIND = "hung"

Done = Callable[[SessionOutcome], None]
Poll = Callable[[], None]


class Engine(Protocol):
    """Runs tasks; calls ``on_done`` once per task, and ``poll`` every :data:`POLL` s."""

    workers: int
    description: str

    def check_paths(self, paths: Sequence[Path]) -> None: ...

    def run(self, tasks: Sequence[SessionTask], on_done: Done, poll: Poll) -> None: ...

    def close(self) -> None: ...


#: How often (s) a local worker checks that the batch that started it is still alive.
WATCH_PARENT = 0.5


def watch_parent(parent: int, every: float = WATCH_PARENT) -> None:
    """Initializer of a local worker: a daemon thread that ends the worker at once
    (``os._exit``) when the process that started it (pid ``parent``) is gone, however it
    ended (SIGKILL included: nothing runs in a killed process), so that no worker is left
    running, holding memory and the caller's stdout (``| tee`` would wait forever). The
    worker is then re-parented, which :func:`os.getppid` shows."""
    import os
    import threading

    def watch() -> None:
        while True:
            time.sleep(every)
            if os.getppid() != parent:
                os._exit(3)

    threading.Thread(target=watch, name="withme-watch-parent", daemon=True).start()


def _running(task: SessionTask) -> bool:
    """Whether the task's worker had started it (its progress file says not done)."""
    try:
        return not json.loads(task.progress.read_text(encoding="utf-8")).get("done", False)
    except (OSError, ValueError, AttributeError):
        return False


@dataclass(frozen=True)
class Hang:
    """A session whose worker seems to hang: why (the message of its failure), and the pid
    and host of the worker process running it (its progress file's; 0 and "" unknown)."""

    why: str
    pid: int
    host: str

    def outcome(self, name: str, note: str = "") -> SessionOutcome:
        """The failed outcome of session ``name`` (``note``: how stopping it went wrong)."""
        return SessionOutcome(name, self.why + note, host=self.host, pid=self.pid,
                              kind=HUNG_KIND)


class HangWatch:
    """Which running sessions made no progress for ``timeout`` s of this process's clock:
    their progress files (written at a session's start and at its frames) have kept the same
    (mtime, size) that long. A session not started (no progress file) or done is not hung."""

    def __init__(self, timeout: float) -> None:
        self.timeout = float(timeout)
        self._seen: dict[str, tuple[tuple[int, int], float]] = {}

    def hung(self, task: SessionTask) -> Hang | None:
        """The hang of ``task``'s worker, or None while it progresses (or has not started)."""
        name = task.spec.name
        try:
            st = task.progress.stat()
        except OSError:
            return None  # queued: not started
        mark, now = (st.st_mtime_ns, st.st_size), time.monotonic()
        last = self._seen.get(name)
        if last is None or last[0] != mark:
            self._seen[name] = (mark, now)
            return None
        if now - last[1] < self.timeout or not _running(task):
            return None
        try:
            info = json.loads(task.progress.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            info = {}
        info = info if isinstance(info, dict) else {}
        pid, host = info.get("pid"), info.get("host")
        pid = pid if isinstance(pid, int) else 0
        host = host if isinstance(host, str) else ""
        return Hang(f"no progress for {self.timeout:g} s (worker pid {pid or '?'} on "
                    f"{host or '?'}, at frame {info.get('frames', '?')}): the worker hung; the "
                    "session was stopped and its worker process ended", pid, host)

    def forget(self, name: str) -> None:
        """Session ``name`` starts again (a new progress file): its clock starts again."""
        self._seen.pop(name, None)


def _no_worker_started() -> str:
    """Why no worker process could start a session (the pool broke before any began)."""
    main = getattr(sys.modules.get("__main__"), "__file__", None)
    hint = (f" A worker process starts by importing the main script ({main}): call run_batch "
            "under `if __name__ == \"__main__\":` there, or each worker runs the batch "
            "again (Python's multiprocessing, 'spawn').") if main else ""
    return ("The batch's worker processes died before starting any session (out of memory, "
            "a native crash, or a script that starts the batch again when imported)." + hint)


class LocalEngine:
    """``workers`` processes on this machine (``spawn``: a clean interpreter each); a session
    with no progress for ``session_timeout`` s (None: no limit) fails and its worker process
    is ended (:class:`HangWatch`)."""

    def __init__(self, workers: int, session_timeout: float | None = SESSION_TIMEOUT) -> None:
        if workers < 1:
            raise ConfigurationError(f"Expected at least 1 worker, but got {workers}.")
        self.workers = int(workers)
        self.session_timeout = session_timeout
        self.description = f"{self.workers} local worker process(es)"

    def check_paths(self, paths: Sequence[Path]) -> None:
        """Local workers see what this process sees."""

    def run(self, tasks: Sequence[SessionTask], on_done: Done, poll: Poll) -> None:
        import os

        pending = {t.spec.name: t for t in tasks}
        deaths: dict[str, int] = {}
        ctx = multiprocessing.get_context("spawn")
        watch = None if self.session_timeout is None else HangWatch(self.session_timeout)
        while pending:
            broken = stopped = False
            n = min(self.workers, len(pending))
            with ProcessPoolExecutor(max_workers=n, mp_context=ctx, initializer=watch_parent,
                                     initargs=(os.getpid(),)) as pool:
                futures: dict[Future[SessionOutcome], str] = {
                    pool.submit(run_session, t): name for name, t in pending.items()
                }
                while futures and not broken:
                    time.sleep(POLL)
                    poll()
                    for f, name in list(futures.items()):
                        hang = None if watch is None else watch.hung(pending[name])
                        if hang is not None and not f.done():
                            futures.pop(f)
                            pending.pop(name)
                            on_done(hang.outcome(name, _end_local_worker(hang.pid)))
                            stopped = True  # the pool breaks: the others start again
                    for f in [f for f in futures if f.done()]:
                        name = futures.pop(f)
                        try:
                            outcome = f.result()
                        except BrokenProcessPool:
                            broken = True
                            continue
                        pending.pop(name)
                        on_done(outcome)
                if broken and not stopped:
                    if not any(t.progress.exists() for t in tasks):
                        raise BackendUnavailable(_no_worker_started())
                    cut = [name for name, t in pending.items() if _running(t)]
                    for name in cut or list(pending):
                        deaths[name] = deaths.get(name, 0) + 1
                        if deaths[name] >= MAX_ATTEMPTS:
                            pending.pop(name)
                            on_done(SessionOutcome(
                                name, f"the worker process died {deaths[name]} times during "
                                "this session (killed, out of memory or a native crash)"))
            for name, t in pending.items():  # the pool's processes are gone: start afresh
                t.progress.unlink(missing_ok=True)
                if watch is not None:
                    watch.forget(name)

    def close(self) -> None:
        pass


def _end_local_worker(pid: int) -> str:
    """End (SIGKILL) the worker process ``pid`` of this batch's pool; if no child process
    of this one has that pid, end every child (the pool's workers: the hung one among
    them) so that the pool does not wait for it forever. Returns a note for the failure
    message ("" when the worker was ended)."""
    children = {p.pid: p for p in multiprocessing.active_children()}
    if pid in children:
        children[pid].kill()
        return ""
    for child in children.values():
        child.kill()
    return f" (pid {pid or '?'} is not a worker of this batch: every worker was ended)"


class DaskEngine:
    """A Dask distributed cluster: ``address`` of a running scheduler, or ``"local"`` for a
    :class:`distributed.LocalCluster` of ``workers`` processes with one thread each."""

    def __init__(self, address: str, workers: int, timeout: float = 10.0,
                 session_timeout: float | None = SESSION_TIMEOUT) -> None:
        require_module("distributed", "batch")
        self.session_timeout = session_timeout
        from distributed import Client, LocalCluster

        self.cluster: Any = None
        if address == "local":
            self.cluster = LocalCluster(
                n_workers=workers, threads_per_worker=1, processes=True,
                dashboard_address=None, silence_logs=logging.ERROR,
            )
            self.client = Client(self.cluster)
        else:
            try:
                self.client = Client(address, timeout=timeout)
            except ValueError as exc:  # not an address at all ("nonsense")
                raise ConfigurationError(
                    f"--dask {address!r} is not a scheduler address (tcp://host:8786) nor "
                    f"'local' ({exc})."
                ) from None
            except (OSError, TimeoutError) as exc:
                raise BackendUnavailable(
                    f"Cannot reach the Dask scheduler at {address!r} within {timeout:g} s "
                    f"({type(exc).__name__}: {exc}). Start one with `dask scheduler` and "
                    "workers with `dask worker ADDRESS --nthreads 1`."
                ) from None
        info = self.client.scheduler_info()
        self.workers = max(1, len(info.get("workers", {})))
        self.address = str(info.get("address", address))
        where = "a local Dask cluster" if self.cluster is not None else "the Dask scheduler"
        self.description = f"{where} at {self.address} ({len(info.get('workers', {}))} workers)"

    def check_paths(self, paths: Sequence[Path]) -> None:
        """Every worker must see ``paths`` (shared storage); a clear error if one does not."""
        import os

        names = [str(p) for p in paths]
        seen = self.client.run(lambda: [os.path.exists(n) for n in names])
        problems = [
            f"worker {worker} does not see {name}"
            for worker, flags in sorted(seen.items())
            for name, ok in zip(names, flags, strict=True) if not ok
        ]
        if problems:
            from withme.errors import BackendUnavailable, collect

            problems.append("the workers need the inputs and the output folder under the same "
                            "paths (shared storage)")
            raise collect(problems, f"Dask cluster {self.address}", kind=BackendUnavailable)

    def run(self, tasks: Sequence[SessionTask], on_done: Done, poll: Poll) -> None:
        from distributed import KilledWorker

        nonce = uuid.uuid4().hex[:8]
        futures = {
            self.client.submit(run_session, t, key=f"withme-{t.spec.name}-{nonce}", pure=False):
            t.spec.name
            for t in tasks
        }
        by_name = {t.spec.name: t for t in tasks}
        watch = None if self.session_timeout is None else HangWatch(self.session_timeout)
        while futures:
            time.sleep(POLL)
            poll()
            for f, name in list(futures.items()):
                hang = None if watch is None else watch.hung(by_name[name])
                if hang is not None and not f.done():
                    futures.pop(f)
                    on_done(self._stop(f, name, hang))
            for f in [f for f in futures if f.done()]:
                name = futures.pop(f)
                try:
                    outcome = f.result()
                except KilledWorker:
                    outcome = SessionOutcome(
                        name, "the Dask workers died several times during this session "
                        "(killed, out of memory or a native crash)")
                except Exception as exc:  # the task could not even run: record it
                    outcome = SessionOutcome(name, f"{type(exc).__name__}: {exc}")
                on_done(outcome)

    def _stop(self, future: Any, name: str, hang: Hang) -> SessionOutcome:
        """Cancel a hung session and end the worker process running it (by the pid and host
        of its progress file; its nanny starts a new one); the outcome says why."""
        note = ""
        try:
            self.client.cancel(future)
            if hang.pid:
                self.client.run(_end_worker, hang.pid, hang.host, wait=False,
                                on_error="ignore")
        except Exception as exc:  # the cluster went away: the session fails all the same
            note = f" (stopping it failed: {type(exc).__name__}: {exc})"
        return hang.outcome(name, note)

    def close(self) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


async def _end_worker(pid: int, host: str) -> None:
    """Run in every Dask worker, in its event loop (which runs while a task hangs; a
    coroutine, so that the client need not wait for the replies): the one whose process is
    ``pid`` on ``host`` ends at once."""
    import os
    import socket

    if os.getpid() == pid and socket.gethostname() == host:
        os._exit(3)
