"""A recorded session on one time line under its video: ``withme review DIR``.

:func:`review_data` reads the session folder (``focus.csv``, ``withmeness.csv``,
``phases.csv``: :mod:`withme.io.tracklogs`) and, when given, a manual coding (an ELAN
``.eaf`` file, a BORIS export, or a per-frame ``frame,t,person,vfoa`` CSV: the readers of
``withme agree`` and ``withme evaluate-focus``), into a JSON-ready dict: per person the
runs of the estimated focus, the coding's intervals, W and the disagreements (the times
where the estimate and the coding, both known, name different targets: through the study
configuration's labels when one is given, else by name without regard to case). Times are
seconds of the session, which are the video's seconds.

:func:`review_page` makes the page: ``static/review.html`` with the style, the script and
the data inlined, and the video referenced by a URL (a relative path beside a written
page, ``video`` when served): :func:`write_review_page` writes it as one file that opens
without a server; :func:`review_app` serves it (with the video and the session's files).
"""

from __future__ import annotations

import csv
import io
import itertools
import json
import math
import os
from collections import defaultdict
from pathlib import Path
from typing import TYPE_CHECKING, Any
from urllib.parse import quote

from withme.data.cells import read_role_cell, subject_name
from withme.errors import InputFileError

if TYPE_CHECKING:
    from withme.data.config import StudyConfig

#: Video files looked for in the session folder when no ``--video`` is given.
VIDEO_SUFFIXES = (".mp4", ".webm", ".mkv", ".mov", ".m4v", ".ogv")
#: Most points of a person's W curve sent to the page (evenly thinned beyond).
MAX_W_POINTS = 4000

Interval = tuple[float, float, str]


def _label(targets: tuple[str, ...] | None) -> str | None:
    """The label shown for a focus (``None``: unknown)."""
    if targets is None:
        return None
    return "+".join(targets) if targets else "other"


def _runs(points: list[tuple[float, str | None]], end: float,
          longest: float = math.inf) -> list[Interval]:
    """Runs of equal labels ``(start, end, label)`` from points ``(t, label)`` in time
    order, each lasting until the next point (the last until ``end``), at most ``longest``
    seconds; ``None`` (unknown) makes no run."""
    out: list[Interval] = []
    for k, (t, label) in enumerate(points):
        stop = min(points[k + 1][0] if k + 1 < len(points) else end, t + longest)
        if label is None or stop <= t:
            continue
        if out and out[-1][2] == label and abs(out[-1][1] - t) < 1e-9:
            out[-1] = (out[-1][0], stop, label)
        else:
            out.append((t, stop, label))
    return out


def _frame_step(times: list[float]) -> float:
    steps = sorted(b - a for a, b in itertools.pairwise(times) if b > a)
    return steps[len(steps) // 2] if steps else 0.1


def find_video(folder: Path) -> Path | None:
    """A video of the session: the first video file of the folder (by name), else the
    ``source`` of ``pose.csv`` when it is a file that exists."""
    for path in sorted(folder.iterdir()):
        if path.suffix.lower() in VIDEO_SUFFIXES and path.is_file():
            return path
    pose = folder / "pose.csv"
    if pose.is_file():
        with pose.open(encoding="utf-8", newline="") as f:
            row = next(csv.DictReader(f), None)
        source = None if row is None else row.get("source")
        if source and Path(source).is_file():
            return Path(source)
    return None


def _read_w(path: Path) -> dict[str, list[tuple[float, float | None]]]:
    out: dict[str, list[tuple[float, float | None]]] = defaultdict(list)
    if not path.is_file():
        return out
    from withme.io.tracklogs import read_log_text

    with io.StringIO(read_log_text(path, "With-me-ness log"), newline="") as f:
        reader = csv.DictReader(f)
        if reader.fieldnames is None or not {"t", "person", "w"} <= set(reader.fieldnames):
            raise InputFileError(f"{path}:1: expected the header 't,person,phase,w,...'.")
        for line, row in enumerate(reader, start=2):
            try:
                t = float(row["t"])
                w = float(row["w"]) if row["w"] not in ("", None) else math.nan
            except (TypeError, ValueError):
                raise InputFileError(
                    f"{path}:{line}: expected numbers in t and w, got "
                    f"{row.get('t')!r}, {row.get('w')!r}."
                ) from None
            out[subject_name(row["person"] or "", read_role_cell(row.get("role") or ""))
                ].append((t, None if math.isnan(w) else round(w, 4)))
    return out


def _thin(points: list[tuple[float, float | None]]) -> list[tuple[float, float | None]]:
    if len(points) <= MAX_W_POINTS:
        return points
    step = len(points) / MAX_W_POINTS
    return [points[int(k * step)] for k in range(MAX_W_POINTS)]


def read_coding(path: Path, persons: list[str], config: StudyConfig | None,
                tier: str | None = None, person: str | None = None) -> dict[str, list[Interval]]:
    """The coding of ``path`` per person of the session: intervals ``(start, end, label)``.

    ``.eaf``: the tier named like each person, else ``tier`` (default: the configuration's
    focus tier, ``Attention focus``) for ``person`` or the session's only person; a
    ``.csv``/``.tsv`` with the header ``frame,t,person,vfoa``: a per-frame coding (each
    label lasts until the person's next coded frame); any other ``.csv``/``.tsv``: a BORIS
    export (one subject per person)."""
    suffix = path.suffix.lower()
    if not path.is_file():
        raise InputFileError(f"{path}: no such coding file.")
    if suffix == ".eaf":
        from withme.io.elan import elan_tier_names, read_elan

        names = elan_tier_names(path)
        by_person = {p: p for p in persons if p in names}
        if config is not None:
            by_person.update({p: t for p, t in config.coding_tiers.items()
                              if p in persons and t in names})
        if not by_person:
            name = tier or (config.focus_tier if config is not None else "Attention focus")
            who = person or (persons[0] if len(persons) == 1 else None)
            if who is None:
                raise InputFileError(
                    f"{path}: no tier named like a person of the session "
                    f"({', '.join(persons)}): say which person tier {name!r} "
                    "codes with --person."
                )
            by_person = {who: name}
        data = read_elan(path, sorted(set(by_person.values())))
        return {p: [(a, b, str(lab)) for a, b, lab in data[t]] for p, t in by_person.items()}
    if suffix not in (".csv", ".tsv"):
        raise InputFileError(
            f"{path}: expected an ELAN .eaf file, a BORIS export or a frame,t,person,vfoa CSV."
        )
    with path.open(encoding="utf-8", newline="") as f:
        head = f.readline().strip().lstrip("\ufeff")
    if head.split(",")[:4] == ["frame", "t", "person", "vfoa"]:
        from withme.io.focustable import read_frame_coding

        grouped: dict[str, list[tuple[float, str | None]]] = defaultdict(list)
        for row in read_frame_coding(path):
            grouped[row.person].append((row.t, row.label))
        out: dict[str, list[Interval]] = {}
        for coded, points in grouped.items():
            who = next((n for n in (coded, f"person_{coded}") if n in persons), coded)
            times = sorted(t for t, _ in points)
            step = _frame_step(times)  # a frame not coded is not known
            out[who] = _runs(sorted(points, key=lambda p: p[0]), times[-1] + step, step)
        return out
    from withme.io.boris import read_boris

    return {subject: [(a, b, str(lab)) for a, b, lab in items]
            for subject, items in read_boris(path).items()}


def _same(estimate: tuple[str, ...], coded: str, config: StudyConfig | None) -> bool | None:
    """Whether an estimate and a coded label agree (``None``: the label means unknown)."""
    if config is not None:
        from withme.data.timeline import UNKNOWN
        from withme.evaluation.frames import code_of

        try:
            ref = code_of(config, [coded])
            est = code_of(config, estimate)
        except KeyError:
            pass
        else:
            return None if ref == UNKNOWN else ref == est
    names = {n.strip().casefold() for n in coded.split("+") if n.strip()}
    if names <= {"other", "none", ""}:
        names = set()
    return names == {n.casefold() for n in estimate}


def review_data(folder: str | Path, coding: str | Path | None = None,
                config: StudyConfig | None = None, *, tier: str | None = None,
                person: str | None = None) -> dict[str, Any]:
    """The session of ``folder`` (and its ``coding``) as the page's data (see the module
    docstring): ``{"session", "duration", "phases": [[start, end, phase]], "persons":
    [{"name", "focus", "coding", "w", "disagreements"}]}``, times in seconds."""
    from withme.io.focustable import read_focus_table

    root = Path(folder)
    focus_path = root / "focus.csv"
    if not focus_path.is_file():
        raise InputFileError(f"{root}: not a session folder (no focus.csv).")
    rows = read_focus_table(focus_path)
    if not rows:
        raise InputFileError(f"{focus_path}: the focus table has no rows.")
    times = sorted({r.t for r in rows})
    duration = times[-1] + _frame_step(times)
    estimates: dict[str, list[tuple[float, tuple[str, ...] | None]]] = defaultdict(list)
    for r in rows:
        estimates[r.subject].append((r.t, r.targets))  # a person with a role: the role
    persons = sorted(estimates)
    phases: list[Interval] = []
    if (root / "phases.csv").is_file():
        from withme.io.phases import read_phases_csv

        phases = read_phases_csv(root / "phases.csv")
    w = _read_w(root / "withmeness.csv")
    coded = {} if coding is None else read_coding(Path(coding), persons, config, tier, person)
    unknown = sorted(set(coded) - set(persons))
    if unknown:
        raise InputFileError(
            f"{coding}: persons {', '.join(unknown)} are not in the session "
            f"(persons: {', '.join(persons)})."
        )
    out_persons = []
    for name in persons:
        points = estimates[name]
        intervals = coded.get(name)
        disagree: list[tuple[float, float]] = []
        if intervals:
            starts = [a for a, _, _ in intervals]
            import bisect

            for k, (t, targets) in enumerate(points):
                stop = points[k + 1][0] if k + 1 < len(points) else duration
                i = bisect.bisect_right(starts, t) - 1
                if targets is None or i < 0 or t >= intervals[i][1]:
                    continue
                same = _same(targets, intervals[i][2], config)
                if same is False:
                    if disagree and abs(disagree[-1][1] - t) < 1e-9:
                        disagree[-1] = (disagree[-1][0], stop)
                    else:
                        disagree.append((t, stop))
        out_persons.append({
            "name": name,
            "focus": _runs([(t, _label(ts)) for t, ts in points], duration),
            "coding": intervals,
            "w": _thin(w.get(name, [])),
            "disagreements": disagree,
        })
    return {"session": root.name, "duration": round(duration, 4),
            "phases": [list(p) for p in phases], "persons": out_persons,
            "coded": coding is not None}


def review_page(data: dict[str, Any], video_url: str | None) -> str:
    """The review page as one HTML text: style, script and ``data`` inlined; the video at
    ``video_url`` (``None``: no video)."""
    from withme.web.pages import inline_page

    return inline_page("review.html", json.dumps({**data, "video": video_url}))


def write_review_page(data: dict[str, Any], out: str | Path, video: Path | None) -> Path:
    """Write the page to ``out`` (one file, no server needed), the video referenced by its
    path relative to the page's folder."""
    from withme.io.files import check_output_file

    path = Path(out)
    check_output_file(path, "review page")
    path.parent.mkdir(parents=True, exist_ok=True)
    url = None
    if video is not None:
        rel = os.path.relpath(video.resolve(), path.resolve().parent)
        url = quote(Path(rel).as_posix())
    path.write_text(review_page(data, url), encoding="utf-8")
    return path


def review_app(data: dict[str, Any], folder: Path, video: Path | None) -> Any:
    """The Starlette app of a served review: ``/`` the page, ``/video`` the video (range
    requests, for seeking), ``/files/NAME`` the session's files."""
    from starlette.applications import Starlette
    from starlette.requests import Request
    from starlette.responses import FileResponse, HTMLResponse, PlainTextResponse
    from starlette.routing import Route

    from withme.web.liveapp import folder_file_response

    html = review_page(data, "video" if video is not None else None)

    async def page(request: Request) -> Any:
        return HTMLResponse(html)

    async def video_file(request: Request) -> Any:
        if video is None:
            return PlainTextResponse("no video\n", status_code=404)
        return FileResponse(video)

    async def files(request: Request) -> Any:
        return folder_file_response(folder, request.path_params["name"])

    return Starlette(routes=[Route("/", page), Route("/video", video_file),
                             Route("/files/{name:path}", files)])
