"""One writer per session folder: a lock file that names the process holding it.

``with FolderLock(out_dir):`` makes ``out_dir/.withme.lock`` and holds an exclusive
``flock`` on it for as long as the block runs; the file holds the holder's pid and command.
A second run on the same folder fails at once with a :class:`~withme.errors.WithmeError`
naming that pid. The operating system drops the ``flock`` of a process that dies, however
it dies (SIGKILL included), so a lock file left behind by a dead process is stale and the
next run takes it over (it says so in :attr:`FolderLock.stale_pid`). Where ``fcntl`` does
not exist (Windows) the pid in the file is checked instead.
"""

from __future__ import annotations

import contextlib
import os
import sys
from pathlib import Path
from types import TracebackType

from withme.errors import OutputError

LOCK_NAME = ".withme.lock"


def pid_alive(pid: int) -> bool:
    """Whether a process with this pid exists (signal 0 probes without sending)."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # it exists, it is someone else's
        return True
    except OSError:
        return False
    return True


def _read_holder(fd: int) -> tuple[int, str]:
    """(pid, command) written in an open lock file; (0, "") when unreadable."""
    try:
        os.lseek(fd, 0, os.SEEK_SET)
        text = os.read(fd, 4096).decode("utf-8", "replace")
    except OSError:
        return 0, ""
    head, _, command = text.partition("\n")
    try:
        return int(head.strip()), command.strip()
    except ValueError:
        return 0, ""


class FolderLock:
    """An exclusive lock on a folder for one process (see the module docstring).

    ``what`` names the folder in messages (``"output folder"``). The folder must exist.
    """

    def __init__(self, folder: str | Path, what: str = "output folder") -> None:
        self.folder = Path(folder)
        self.path = self.folder / LOCK_NAME
        self.what = what
        self.stale_pid: int | None = None  # the dead holder whose lock was taken over
        self._fd: int | None = None

    def acquire(self) -> FolderLock:
        """Take the lock, or raise WithmeError naming the process that holds it."""
        if self._fd is not None:
            return self
        while True:
            fd = self._open()
            try:
                held = self._try_lock(fd)
            except BaseException:
                os.close(fd)
                raise
            if held is not None:
                os.close(fd)
                pid, command = held
                who = f"pid {pid}" if pid else "another process"
                cmd = f" ({command})" if command else ""
                raise OutputError(
                    f"{self.folder}: the {self.what} is in use by {who}{cmd}; wait for that "
                    f"run to end, or give another folder (lock file {self.path})."
                )
            # the file we locked may have been unlinked by its previous holder meanwhile
            try:
                same = os.fstat(fd).st_ino == os.stat(self.path).st_ino
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)
        old_pid, _ = _read_holder(fd)
        if old_pid and old_pid != os.getpid():
            self.stale_pid = old_pid
        prog = os.path.basename(sys.argv[0]) if sys.argv and sys.argv[0] else "python"
        prog = "withme" if prog == "__main__.py" else prog  # python -m withme
        command = " ".join([prog, *sys.argv[1:]])
        os.ftruncate(fd, 0)
        os.lseek(fd, 0, os.SEEK_SET)
        os.write(fd, f"{os.getpid()}\n{command[:500]}\n".encode())
        self._fd = fd
        return self

    def _open(self) -> int:
        try:
            return os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise OutputError(
                f"{self.path}: cannot create the lock file of the {self.what} "
                f"({exc.strerror or exc})."
            ) from None

    def _try_lock(self, fd: int) -> tuple[int, str] | None:
        """None when locked; else (pid, command) of the holder."""
        try:
            import fcntl
        except ImportError:  # pragma: no cover - Windows: the pid in the file decides
            pid, command = _read_holder(fd)
            if pid and pid != os.getpid() and pid_alive(pid):
                return pid, command
            return None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            return _read_holder(fd)
        return None

    def release(self) -> None:
        """Drop the lock and remove the lock file."""
        if self._fd is None:
            return
        with contextlib.suppress(OSError):
            os.unlink(self.path)  # before unlocking: a waiter then sees a new inode
        with contextlib.suppress(OSError):
            os.close(self._fd)  # closing drops the flock
        self._fd = None

    @property
    def held(self) -> bool:
        return self._fd is not None

    def __del__(self) -> None:  # a lock dropped by an error before its owner took it
        self.release()

    def __enter__(self) -> FolderLock:
        return self.acquire()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.release()
