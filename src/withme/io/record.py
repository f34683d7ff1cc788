"""``session.json``: the record of the run that made an output folder.

Written (atomically) at the start of ``withme track`` and ``withme attend`` with
``"ended": null`` (:func:`write_running`: a record that stays so is that of a run cut off),
and last into the folder of ``withme track``, ``withme attend`` and
``withme analyze`` (and ``withme batch``'s session folders, whose resume stamp is the same
file, :mod:`withme.io.stamps`)::

    {"withme": "0.1.0", "command": ["withme", "track", "clip.mp4", ...],
     "settings": {"fov": 40.0, ...},
     "inputs": {"source": {"what": "clip.mp4", "size": 613928, "mtime_ns": ...,
                           "sha256": "..."}, "scene": {...}, ...},
     "started": "2026-12-23T17:01:02.123456+00:00", "ended": "...",
     "frames": 275, "t_first": 0.0, "t_last": 9.1424,
     "persons": {"person_1": {"name": "person_1", "seconds_in_view": 7.2}, ...}}

``settings`` are the options the outputs depend on; ``inputs`` each input file (or folder)
with its size and SHA-256, a built-in scene or preset by name with the hash of its text;
``t_first``/``t_last`` the times (s) of the first and last frame; per person (by key
``person_<id>``), the name the logs give them and the seconds they were in view (each frame
counts until the next one; the last one for the mean frame period).
"""

from __future__ import annotations

import json
import sys
from collections.abc import Mapping
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

#: The record's file name in an output folder.
RECORD = "session.json"


def now() -> str:
    """The current time, UTC, ISO 8601."""
    return datetime.now(timezone.utc).isoformat()


def command_line() -> list[str]:
    """The command line of this process (``withme`` and its arguments)."""
    argv = list(sys.argv)
    if argv and Path(argv[0]).name in ("withme", "__main__.py"):
        argv[0] = "withme"
    return argv


def input_entry(path: str | Path) -> dict[str, Any]:
    """An input file or folder: ``what`` (its path), ``size``, ``mtime_ns``, ``sha256``."""
    from withme.io.stamps import InputRecord, _stat, hash_path

    p = Path(path)
    size, mtime = _stat(p)
    return InputRecord(str(p), size, mtime, hash_path(p)).to_dict()


def builtin_entry(kind: str, name: str) -> dict[str, Any]:
    """A built-in scene (``kind`` ``scene``) or preset (``config``) by name."""
    from withme.io.stamps import InputRecord, _builtin

    package = "withme.scenes" if kind == "scene" else "withme.presets"
    what = f"built-in {name}" if kind == "scene" else f"preset {name}"
    return InputRecord(what, 0, 0, _builtin(package, name)).to_dict()


def inputs_of(**named: Any) -> dict[str, dict[str, Any]]:
    """The ``inputs`` of a record: each named input that is a path to an existing file or
    folder (hashed), or the name of a built-in scene or preset; others are left out."""
    from withme.data.config import PRESETS
    from withme.io.scenefile import BUILTIN_SCENES

    out: dict[str, dict[str, Any]] = {}
    for role, value in named.items():
        source = getattr(value, "source", None)  # a loaded Scene or StudyConfig
        if isinstance(source, str):
            quoted = source.split("'")
            value = quoted[1] if len(quoted) == 3 and quoted[0].endswith(("scene ", "preset ")) \
                else source
        if isinstance(value, (str, Path)) and Path(value).exists():
            out[role] = input_entry(value)
        elif role == "scene" and isinstance(value, str) and value in BUILTIN_SCENES:
            out[role] = builtin_entry("scene", value)
        elif role == "config" and isinstance(value, str) and value in PRESETS:
            out[role] = builtin_entry("config", value)
    return out


def person_entry(key: str, role: tuple[str, float] | None, seconds: float) -> dict[str, Any]:
    """A person of a record's ``persons`` (under their key ``person_<id>``): ``name`` (the
    role, else the key: the name the analyses give them, as withme wrote it before the
    ``role`` column), ``role`` (``None``: none), ``role_from`` (the time of the first row with
    the role, s; ``None`` without one) and ``seconds_in_view``."""
    return {"name": key if role is None else role[0],
            "role": None if role is None else role[0],
            "role_from": None if role is None else role[1],
            "seconds_in_view": round(float(seconds), 4)}


def persons_in_view(t: Any, person: Any, role: Any, in_view: Any) -> dict[str, dict[str, Any]]:
    """The ``persons`` of a record from rows (one per frame and person, in time order):
    ``t`` (s), ``person`` ids, their ``role`` (``None``: none), and whether each row is in view;
    a frame's rows count until the next frame's time, at most the median frame period (the
    table may leave out frames without a face), the last frame's for that period."""
    import numpy as np

    from withme.data.cells import person_key

    t = np.asarray(t, dtype=np.float64)
    frames, index = np.unique(t, return_inverse=True)
    if frames.size == 0:
        return {}
    steps = np.diff(frames)
    period = float(np.median(steps)) if steps.size else 0.0
    span = np.minimum(np.append(steps, period), period)[index]
    out: dict[str, dict[str, Any]] = {}
    for pid in sorted({int(p) for p in person}):
        rows = (np.asarray(person) == pid)
        seen = rows & np.asarray(in_view, dtype=bool)
        with_role = [k for k in np.flatnonzero(rows).tolist() if role[k] is not None]
        first = (str(role[with_role[0]]), float(t[with_role[0]])) if with_role else None
        out[person_key(pid)] = person_entry(person_key(pid), first, float(span[seen].sum()))
    return out


def plain(value: Any) -> Any:
    """A setting as JSON: paths as text, tuples as lists, other objects by their repr."""
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, Mapping):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    return repr(value)


def write_record(folder: str | Path, record: Mapping[str, Any]) -> Path:
    """Write ``folder/session.json`` atomically (a kill leaves the old file or the new),
    with withme's version first; returns its path."""
    from withme._version import __version__
    from withme.io.files import write_text_atomic

    path = Path(folder) / RECORD
    data = {"withme": __version__, **{k: plain(v) for k, v in record.items()}}
    return write_text_atomic(path, json.dumps(data, indent=1) + "\n", "record of the run")


def write_running(folder: str | Path, record: Mapping[str, Any]) -> Path:
    """Write ``folder/session.json`` at the start of a run: ``record`` (the command,
    settings, inputs and ``started``) with ``"ended": null``, ``"status": "running"`` and the
    run's ``pid``. The run replaces it with its whole record when it ends; a record that
    still says ``"ended": null`` is that of a run that was cut off (killed, the machine
    stopped), and readers of the folder's logs say so (:func:`withme.io.tracklogs.run_ended`)."""
    import os

    return write_record(folder, {**record, "ended": None, "status": "running",
                                 "pid": os.getpid()})


def mark_killed(folder: str | Path, pid: int) -> None:
    """A run found that the run of ``pid`` in ``folder`` was killed (its lock was stale):
    its record, if it says it did not end, now says ``"status": "killed"`` and when that was
    found (``killed_found``). Nothing else of the folder changes."""
    record = read_record(folder)
    if record is None or record.get("ended", "") is not None:
        return
    from withme.errors import WithmeError

    record.pop("withme", None)
    try:
        write_record(folder, {**record, "status": "killed", "killed_found": now(),
                              "pid": record.get("pid", pid)})
    except WithmeError:
        pass  # a read-only folder: the record still says the run did not end


def keys_of_names(record: Mapping[str, Any] | None) -> dict[str, str]:
    """Each person's ``name`` in a record's ``persons`` -> their key ``person_<id>`` (the
    tables written before the ``role`` column named a person so); empty without a record."""
    persons = (record or {}).get("persons")
    if not isinstance(persons, dict):
        return {}
    return {str(v["name"]): str(k) for k, v in persons.items()
            if isinstance(v, dict) and "name" in v}


def read_record(folder: str | Path) -> dict[str, Any] | None:
    """The record of a folder, or ``None`` (absent or unreadable)."""
    try:
        data = json.loads((Path(folder) / RECORD).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None
