"""The manifest of a study: one row per session, for ``withme batch``.

A CSV file with a header (or a TOML file with one ``[[session]]`` table per session) holding
at least the columns ``session,video,scene``, optionally ``preset``, ``config``, ``phases``,
``coding``, ``camera`` and ``fps``; every other column is *free* (participant, condition, ...)
and is carried into the study summary (so it may not be named like a column of
``summary.csv``, or ``status``). Paths are relative to the manifest's folder.

* ``session``: the name of the session (its folder under ``OUT/sessions/``);
* ``video``: a video file or a folder of images;
* ``scene``: a scene TOML file or a built-in scene name (``hri2016``);
* ``preset`` or ``config``: the study configuration (default: the one named like the scene);
* ``phases``: phases as ``start,end,phase`` CSV; ``coding``: a manual coding (ELAN ``.eaf``);
* ``camera``: an OpenCV or ROS camera calibration; ``fps``: the frame rate of an image folder.

:func:`read_manifest` checks the manifest itself (columns, names, that every path exists,
known presets) and reports every problem at once; what the files hold (a corrupt video, an
invalid scene) is checked when the session runs, and fails that session only.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

from withme.errors import ConfigurationError, collect, shorten
from withme.io.files import parse_csv, read_text

REQUIRED_COLUMNS: tuple[str, ...] = ("session", "video", "scene")
OPTIONAL_COLUMNS: tuple[str, ...] = ("preset", "config", "phases", "coding", "camera", "fps")
#: Columns that name files (relative to the manifest).
PATH_COLUMNS: tuple[str, ...] = ("video", "config", "phases", "coding", "camera")

_BAD_NAME = re.compile(r"[/\\:*?\"<>|\x00-\x1f]")

#: Longest session name (UTF-8 bytes): it names a folder, and files with suffixes added
#: (``<name>_<person>_ticks.csv``) must stay under the file systems' 255.
MAX_NAME_BYTES = 160

#: Names of the aggregate rows of ``summary.csv``, which no session may take.
RESERVED_NAMES = ("mean", "sd")


@dataclass(frozen=True)
class SessionSpec:
    """One row of a manifest, with paths resolved against the manifest's folder.

    ``scene`` is a path or a built-in scene name; ``preset`` a built-in configuration name
    or None; ``extra`` the free columns in the manifest's order (strings); ``where`` the row's
    place in the manifest (``file:line``).
    """

    name: str
    video: Path
    scene: Path | str
    preset: str | None = None
    config: Path | None = None
    phases: Path | None = None
    coding: Path | None = None
    camera: Path | None = None
    fps: float | None = None
    extra: dict[str, str] = field(default_factory=dict)
    where: str = ""


@dataclass(frozen=True)
class Manifest:
    """A checked manifest: its file, its sessions in order, and its free columns."""

    path: Path
    sessions: tuple[SessionSpec, ...]
    free_columns: tuple[str, ...]


def _rows_csv(path: Path) -> tuple[list[str], list[tuple[int, list[str]]]]:
    parsed = parse_csv(read_text(path, "Manifest"), path)
    rows = [(n, r) for n, r in enumerate(parsed, start=1) if any(c.strip() for c in r)]
    if not rows:
        raise ConfigurationError(
            f"{path}: the manifest is empty (expected a header '{','.join(REQUIRED_COLUMNS)},...')."
        )
    header = [c.strip() for c in rows[0][1]]
    return header, rows[1:]


def _rows_toml(path: Path) -> tuple[list[str], list[tuple[int, list[str]]], list[str]]:
    from withme.data.config import tomllib

    try:
        data = tomllib.loads(read_text(path, "Manifest"))
    except tomllib.TOMLDecodeError as exc:
        raise ConfigurationError(f"{path}: invalid TOML: {exc}") from None
    tables = data.get("session")
    if not isinstance(tables, list) or not all(isinstance(t, dict) for t in tables):
        raise ConfigurationError(f"{path}: expected one [[session]] table per session.")
    header: list[str] = []
    problems: list[str] = []
    for k, table in enumerate(tables, start=1):
        for key, value in table.items():
            if key not in header:
                header.append(key)
            if isinstance(value, (dict, list)):
                problems.append(f"{path}: session #{k}: {key!r} must be a single value")
    rows = [
        (k, ["" if t.get(c) is None else str(t.get(c)) for c in header])
        for k, t in enumerate(tables, start=1)
    ]
    return header, rows, problems


def _exists(path: Path) -> bool:
    """Whether ``path`` exists; False for a name the file system refuses (too long, NUL)."""
    try:
        return path.exists()
    except (OSError, ValueError):
        return False


def _expanded(value: str, base: Path, place: str, problems: list[str]) -> Path | None:
    """The path ``value`` of a manifest cell, ``~`` expanded, relative to ``base``; None
    when it names a ``~user`` this machine does not have, which is then one of the
    ``problems``, named by ``place`` (the row and the column: ``study.csv:3: video``)."""
    try:
        full = Path(value).expanduser()
    except RuntimeError:  # pathlib: "Could not determine home directory."
        problems.append(f"{place} {shorten(value)}: no such user for '~'")
        return None
    return full if full.is_absolute() else base / full


def _readable_kind(path: Path) -> bool:
    """Whether ``path`` is a regular file or a folder (a pipe, a socket or a device would
    block the batch's input hashes, which read every input whole before any work)."""
    try:
        return path.is_file() or path.is_dir()
    except OSError:
        return False


def _taken_columns(free: list[str]) -> list[str]:
    """The free columns named like a column of the tables they are copied into: those of
    ``summary.csv`` (:data:`withme.evaluation.study.SUMMARY_COLUMNS`) and ``status``, the
    last column of the report's Batch table (a duplicate column would make the tables
    ambiguous to every reader)."""
    from withme.evaluation.study import SUMMARY_COLUMNS

    return [c for c in free if c in (*SUMMARY_COLUMNS, "status")]


def read_manifest(path: str | Path) -> Manifest:
    """Read and check a manifest (``.csv``, or ``.toml``); every problem in one WithmeError."""
    from withme.data.config import PRESETS
    from withme.io.scenefile import BUILTIN_SCENES as SCENES

    p = Path(path)
    problems: list[str] = []
    toml = p.suffix.lower() == ".toml"
    if toml:
        header, rows, problems = _rows_toml(p)
    else:
        header, rows = _rows_csv(p)
    missing = [c for c in REQUIRED_COLUMNS if c not in header]
    if missing:
        raise collect(
            [f"missing column {c!r}" for c in missing]
            + [f"the columns are: {', '.join(header) or '(none)'}"],
            f"{p}:1", kind=ConfigurationError)
    dupes = sorted({c for c in header if header.count(c) > 1})
    if dupes:
        raise ConfigurationError(f"{p}:1: columns given twice: {', '.join(dupes)}.")
    taken = _taken_columns([c for c in header if c not in (*REQUIRED_COLUMNS, *OPTIONAL_COLUMNS)])
    if taken:
        raise ConfigurationError(
            f"{p if toml else f'{p}:1'}: the free column{'s' if len(taken) > 1 else ''} "
            f"{', '.join(map(repr, taken))} would duplicate a column of the batch's tables "
            "(summary.csv's person, role and measures, the report's status): rename "
            f"{'them' if len(taken) > 1 else 'it'} (e.g. 'participant_{taken[0]}')."
        )
    base = p.resolve().parent
    known = set(REQUIRED_COLUMNS) | set(OPTIONAL_COLUMNS)
    free = tuple(c for c in header if c not in known)
    seen: dict[str, str] = {}
    specs: list[SessionSpec] = []
    for lineno, raw in rows:
        where = f"{p}: session #{lineno}" if toml else f"{p}:{lineno}"
        if len(raw) != len(header):
            problems.append(f"{where}: expected {len(header)} fields, got {len(raw)}")
            continue
        row = {c: v.strip() for c, v in zip(header, raw, strict=True)}
        name = row["session"]
        if not name:
            problems.append(f"{where}: empty session name")
        elif name in (".", "..") or _BAD_NAME.search(name):
            problems.append(f"{where}: session name {name!r} cannot be a folder name")
        elif len(name.encode("utf-8", "surrogateescape")) > MAX_NAME_BYTES:
            problems.append(f"{where}: session name {shorten(name)} is longer than "
                            f"{MAX_NAME_BYTES} bytes (it names a folder and files)")
        elif name.casefold() in RESERVED_NAMES:
            problems.append(f"{where}: session name {name!r} is the name of an aggregate row "
                            "of summary.csv (mean, sd): rename the session")
        elif name.casefold() in seen:
            problems.append(
                f"{where}: duplicate session name {name!r} (first at {seen[name.casefold()]}; "
                "names are compared ignoring case, as folders are on macOS and Windows)"
            )
        else:
            seen[name.casefold()] = where
        paths: dict[str, Path | None] = {}
        for col in PATH_COLUMNS:
            value = row.get(col, "")
            if not value:
                paths[col] = None
                if col == "video":
                    problems.append(f"{where}: empty 'video'")
                continue
            full = paths[col] = _expanded(value, base, f"{where}: {col}", problems)
            if full is None:
                continue  # a ~user this machine lacks: reported
            if not _exists(full):
                problems.append(f"{where}: {col} {shorten(value)}: {shorten(str(full), 200)} "
                                "does not exist")
            elif not _readable_kind(full):
                problems.append(f"{where}: {col} {shorten(value)}: {shorten(str(full), 200)} "
                                "is neither a file nor a folder (a pipe or a device?)")
        scene_value = row["scene"]
        scene: Path | str = scene_value
        if not scene_value:
            problems.append(f"{where}: empty 'scene'")
        else:
            scene_path = _expanded(scene_value, base, f"{where}: scene", problems)
            if scene_path is None:
                pass  # a ~user this machine lacks (never a built-in name): reported
            elif _exists(scene_path):
                scene = scene_path
            elif scene_value not in SCENES:
                problems.append(
                    f"{where}: scene {shorten(scene_value)}: {shorten(str(scene_path), 200)} "
                    f"does not exist and it is not a built-in scene ({', '.join(sorted(SCENES))})"
                )
        preset = row.get("preset", "") or None
        if preset is not None and preset not in PRESETS:
            problems.append(
                f"{where}: unknown preset {preset!r} (built in: {', '.join(sorted(PRESETS))})"
            )
        if preset is not None and paths.get("config") is not None:
            problems.append(f"{where}: give 'preset' or 'config', not both")
        fps: float | None = None
        if row.get("fps"):
            try:
                fps = float(row["fps"])
            except ValueError:
                fps = math.nan
            if not (math.isfinite(fps) and fps > 0):
                problems.append(f"{where}: 'fps' must be a number above 0, got {row['fps']!r}")
        video = paths["video"]
        if video is None:
            continue  # reported; the other rows are still checked
        specs.append(
            SessionSpec(
                name=name,
                video=video,
                scene=scene,
                preset=preset,
                config=paths["config"],
                phases=paths["phases"],
                coding=paths["coding"],
                camera=paths["camera"],
                fps=fps,
                extra={c: row[c] for c in free},
                where=where,
            )
        )
    if not rows:
        problems.append(f"{p}: the manifest has a header but no session")
    if problems:
        raise collect(problems, f"Manifest {p}", kind=ConfigurationError)
    return Manifest(p, tuple(specs), free)
