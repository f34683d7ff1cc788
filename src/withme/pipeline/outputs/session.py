"""The session folder of a run, written frame by frame (each frame's rows flushed).

``pose.csv``, ``focus.csv`` and ``withmeness.csv`` (formats in :mod:`withme.io.tracklogs`)
and ``phases.csv`` (``start,end,phase``): the phases given up front, or the live ones as
they come (rewritten atomically at every change and at least every 0.5 s of frames or 1 s
of wall time, the open interval running to the last frame written). The time from the
first frame to the last without a phase (before the first live phase, between phases,
after the last; outside the phases given up front, rewritten as often as the live ones) is
written as rows with an empty phase: known to have no phase, so that the file covers the
run like ``focus.csv`` does and the analysis's coverage check passes. Without any phase,
no ``phases.csv`` is written. Rows are written in time order and never back-dated: a
person first seen after the run's first frame has no row before that, and the readers take
their focus as unknown from the run's first frame (``session.json``'s ``t_first``, else
``focus.csv``'s first row) to their first row.
"""

from __future__ import annotations

import math
import os
import time
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from withme.data.cells import person_key
from withme.errors import OutputError, WithmeWarning
from withme.io.files import ClosingWriter, make_folder

if TYPE_CHECKING:
    from withme.io.lock import FolderLock
    from withme.pipeline.online import TrackFrame

#: The files a session folder always holds.
SESSION_FILES = ("pose.csv", "focus.csv", "withmeness.csv")


def lock_session_folder(out_dir: str | Path, write_pose: bool = True) -> FolderLock:
    """Check every file of a session folder can be written, make the folder and lock it
    (:class:`withme.io.lock.FolderLock`): a second run on the same folder fails here, at
    once, naming the first run's pid. The folder of a run that was killed (its lock is
    stale) is renamed ``<out>.killed-<pid>``, with a warning, and a new one made: the killed
    run's data are kept."""
    from withme.io.files import check_output_file, check_output_folder, remove_stale_temporaries
    from withme.io.lock import FolderLock

    out = check_output_folder(out_dir)
    for name in (*SESSION_FILES, "probabilities.csv", "phases.csv", "session.json"):
        if name != "pose.csv" or write_pose:
            check_output_file(out / name, f"session file {name}")
    lock = FolderLock(make_folder(out)).acquire()
    if lock.stale_pid is not None:
        from withme.io.record import mark_killed

        kept = _keep_killed_run(out, lock)
        mark_killed(kept, lock.stale_pid)
        remove_stale_temporaries(kept)  # the killed run's half-written files, if any
        warnings.warn(
            f"{out}: the run of pid {lock.stale_pid} ended without closing this folder "
            f"(killed?); its files were moved to {kept}",
            WithmeWarning,
            stacklevel=2,
        )
        stale, lock = lock.stale_pid, FolderLock(make_folder(out)).acquire()
        lock.stale_pid = stale
    return lock


def _keep_killed_run(out: Path, lock: FolderLock) -> Path:
    """Rename the folder of a killed run (whose stale lock ``lock`` has just taken over) to
    ``<out>.killed-<pid>`` (``-2``, ``-3``... if taken) and release that lock there; the
    caller makes ``out`` again. Its files are the killed run's data, never overwritten."""

    base = out.with_name(f"{out.name}.killed-{lock.stale_pid}")
    kept, n = base, 1
    while kept.exists():
        n += 1
        kept = base.with_name(f"{base.name}-{n}")
    try:
        os.rename(out, kept)
    except OSError as exc:
        lock.release()
        raise OutputError(
            f"{out}: the run of pid {lock.stale_pid} was killed and left its "
            f"files here; they cannot be moved to {kept} "
            f"({exc.strerror or exc}): move them, or give another folder."
        ) from None
    lock.path = kept / lock.path.name  # the lock file moved with its folder
    lock.release()
    return kept


class SessionWriter(ClosingWriter):
    """A :class:`~withme.pipeline.outputs.FrameSink` writing the session folder ``out_dir``.

    ``source_name`` fills the ``source`` column of ``pose.csv``; ``phases``: intervals
    given up front (copied to ``phases.csv``; live changes are then not logged), else the
    changes the frames carry are logged. ``write_pose=False`` leaves ``pose.csv`` out (for
    ``withme attend``, whose input is the pose table). The folder is locked for the
    writer's life (:func:`lock_session_folder`; ``lock``: one taken already, released here).
    At the start it writes ``session.json`` saying the run has not ended (``"ended": null``,
    :func:`withme.io.record.write_running`); at :meth:`close` the whole record: ``record``
    (the command, settings and inputs the caller gives) with the start and end times, the
    frames, the first and last frame times, and each person's seconds in view.
    """

    def __init__(
        self,
        out_dir: str | Path,
        source_name: str = "",
        phases: Sequence[tuple[float, float, str]] | None = None,
        write_pose: bool = True,
        lock: FolderLock | None = None,
        record: dict[str, object] | None = None,
    ) -> None:
        from withme.io.posecsv import PoseCsvWriter
        from withme.io.record import now, write_running
        from withme.io.tracklogs import PersonFocusWriter, PersonWithmenessWriter

        self.lock = lock if lock is not None else lock_session_folder(out_dir, write_pose)
        try:
            self.out = make_folder(out_dir)
            self.source_name = source_name
            self.pose = PoseCsvWriter(self.out / "pose.csv", persons=True) if write_pose else None
            self.focus = PersonFocusWriter(self.out / "focus.csv")
            self.withmeness = PersonWithmenessWriter(self.out / "withmeness.csv")
            self.record: dict[str, object] = dict(record or {})
            self._started = now()
            write_running(self.out, {**self.record, "started": self._started})
        except BaseException:
            self.lock.release()
            raise
        #: live phases: (start, end or None while open, phase or "" for no phase)
        self._phases: list[tuple[float, float | None, str]] = []
        self._named = False  # a phase was given: phases.csv is written
        self._given = sorted(phases) if phases is not None else []
        self._live_phases = phases is None
        self._phases_written = -math.inf  # monotonic time of the last phases.csv write
        self._phases_t = -math.inf  # the frame time it was written at
        self._first_t: float | None = None
        self._last_t: float | None = None
        self.frames = 0
        self._seconds: dict[str, float] = {}  # person key -> seconds in view
        self._roles: dict[str, tuple[str, float]] = {}  # person key -> role, from when
        self._in_view: list[str] = []  # the person keys of the last frame
        self._given_on_disk: list[tuple[float, float, str]] = list(self._given)
        if self._given:
            self._write_rows(self._given)

    @property
    def files(self) -> list[Path]:
        """The files written so far."""
        names = [n for n in SESSION_FILES if n != "pose.csv" or self.pose is not None]
        for extra in ("probabilities.csv", "phases.csv", "session.json"):
            if (self.out / extra).exists():
                names.append(extra)
        return [self.out / n for n in names]

    def write(self, frame: TrackFrame) -> None:
        """All the rows of one frame, then a flush."""
        if self.pose is not None:
            seen = [(p.pose, p.person) for p in frame.persons if p.pose is not None]
            self.pose.write(self.source_name, frame.index, frame.t, [pose for pose, _ in seen],
                            [person for _, person in seen])
        if self._last_t is not None:
            for key in self._in_view:
                self._seconds[key] += frame.t - self._last_t
        self._in_view = []
        for p in frame.persons:
            if p.pose is not None:
                key = person_key(p.person)
                self._in_view.append(key)
                self._seconds.setdefault(key, 0.0)
        for p in frame.persons:
            key = person_key(p.person)
            if p.role is not None and key not in self._roles:
                self._roles[key] = (p.role, frame.t)
            self.focus.write(frame.t, key, p.role, p.targets, p.probabilities)
            w_expected = p.expected.w if p.expected is not None else math.nan
            self.withmeness.write(frame.t, key, p.role, p.update.phase, p.update.w, w_expected)
        self.focus.flush()
        self.withmeness.flush()
        if self._first_t is None:
            self._first_t = frame.t
            if self._live_phases:
                self._phases.append((frame.t, None, ""))  # no phase yet
        stale = frame.t - self._phases_t >= 0.5 or time.monotonic() - self._phases_written >= 1
        if self._live_phases:
            for when, phase in frame.phase_changes:
                self._track_phase(when, phase or "")
            if self._named and stale:
                self._write_phases(frame.t)  # the open interval lasts until now, on disk too
        elif self._given and stale:
            self._write_given(frame.t)  # the time without a given phase up to now
        self._last_t = frame.t
        self.frames += 1

    def _track_phase(self, t: float, phase: str) -> None:
        """A change to ``phase`` (``""``: no phase) at ``t``; the open interval ends there."""
        current = self._phases[-1] if self._phases and self._phases[-1][1] is None else None
        if current is not None and current[2] == phase:
            return
        if current is not None:
            if t > current[0]:
                self._phases[-1] = (current[0], t, current[2])
            else:  # replaced at the same instant (or before it began): drop it
                self._phases.pop()
        self._phases.append((t, None, phase))
        self._named = self._named or bool(phase)
        if self._named:
            self._write_phases(t)

    def _write_phases(self, t: float) -> None:
        """Rewrite phases.csv (atomically: a kill leaves the old or the new file); the open
        phase ends just after ``t``, so that it covers every frame written so far."""
        rows = [(s, e if e is not None else max(t, s) + 1e-3, p) for s, e, p in self._phases]
        self._write_rows(rows)
        self._phases_written, self._phases_t = time.monotonic(), t

    def _write_given(self, t: float) -> None:
        """Rewrite phases.csv: the phases given, with the time without a phase from the
        first frame to ``t`` (only when that changes what is on disk)."""
        assert self._first_t is not None
        rows = without_phase(self._given, self._first_t, t)
        if rows != self._given_on_disk:
            self._write_rows(rows)
            self._given_on_disk = rows
        self._phases_written, self._phases_t = time.monotonic(), t

    def _write_rows(self, rows: Sequence[tuple[float, float, str]]) -> None:
        from withme.io.phases import write_phases_csv

        write_phases_csv(self.out / "phases.csv", rows)  # atomically

    def close(self) -> None:
        t0, t = self._first_t, self._last_t
        if t is not None and self._named and self._phases[-1][1] is None:
            s, _, p = self._phases[-1]
            self._phases[-1] = (s, max(t, s + 1e-3), p)
            self._write_phases(t)
        try:
            if t0 is not None and t is not None and self._given:
                self._write_given(t)
            if self.pose is not None:
                self.pose.close()
            self.focus.close()
            self.withmeness.close()
            self._write_record()
        finally:
            self.lock.release()

    def _write_record(self) -> None:
        """``session.json``: the caller's record and what this writer saw."""
        from withme.io.record import now, write_record

        t0, t = self._first_t, self._last_t
        if t0 is not None and t is not None:
            period = (t - t0) / (self.frames - 1) if self.frames > 1 else 0.0
            for key in self._in_view:
                self._seconds[key] += period
        from withme.io.record import person_entry

        persons = {k: person_entry(k, self._roles.get(k), self._seconds[k])
                   for k in sorted(self._seconds, key=lambda k: int(k.rpartition("_")[2]))}
        write_record(self.out, {**self.record, "started": self._started, "ended": now(),
                                "frames": self.frames, "t_first": t0, "t_last": t,
                                "persons": persons})


def without_phase(
    phases: Sequence[tuple[float, float, str]], t0: float, t1: float
) -> list[tuple[float, float, str]]:
    """``phases`` (sorted, not overlapping) with the gaps of ``[t0, t1]`` they leave as
    rows of phase ``""`` (known time without a phase), in time order."""
    out: list[tuple[float, float, str]] = []
    at = t0
    for s, e, p in phases:
        if s > at:
            out.append((at, s, ""))
        out.append((s, e, p))
        at = max(at, e)
    if t1 > at:
        out.append((at, t1, ""))
    return out
