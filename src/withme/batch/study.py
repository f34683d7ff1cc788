"""The study analysis of a batch: ``withme analyze`` over its session folders, with the
manifest's free columns in ``summary.csv`` and the failures in ``failures.csv`` and the report.

It calls the analysis' public functions (:func:`~withme.io.session.load_session`,
:func:`~withme.evaluation.study.analyze_session`, :func:`~withme.evaluation.study.summarize`, the
table and
report writers) and adds to their files in separate post-steps: the free columns are inserted
after ``session`` in the summary that :func:`~withme.io.tables.write_summary` wrote, and a
"Batch" section (sessions, free columns, failures) is inserted into the report.
"""

from __future__ import annotations

import csv
import re
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from withme.errors import WithmeError, WithmeWarning
from withme.io.manifest import SessionSpec

FAILURES_COLUMNS = ("session", "stage", "error", "kind")


@dataclass(frozen=True)
class Failure:
    """A session that failed: at which ``stage`` (``track`` or ``analysis``), why (the
    message), and the ``kind`` of error (:func:`withme.errors.error_kind`: ``input``,
    ``configuration``, ``backend``, ``output``, ``error``, or ``crash`` for a bug), so that a
    study can tell a bad recording from a missing package without reading the message."""

    session: str
    stage: str
    error: str
    kind: str = "error"


def write_failures(path: Path, failures: Sequence[Failure]) -> Path:
    """``failures.csv``: ``session,stage,error,kind`` (a header only when nothing failed)."""
    from withme.io.files import atomic_open

    with atomic_open(path, "failure table") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(FAILURES_COLUMNS)
        for x in failures:
            w.writerow((x.session, x.stage, x.error, x.kind))
    return path


def read_failures(path: Path) -> list[Failure]:
    """The rows of a ``failures.csv`` written by :func:`write_failures` (none when it is
    missing or unreadable)."""
    try:
        with path.open(encoding="utf-8", newline="") as f:
            rows = list(csv.reader(f))
    except (OSError, UnicodeDecodeError, csv.Error):
        return []
    return [Failure(*row[:4]) for row in rows[1:] if len(row) >= 3]  # (0.1: no kind)


def add_free_columns(path: Path, free: Sequence[str],
                     values: Mapping[str, Mapping[str, str]]) -> None:
    """Insert the free columns after the first (``session``) column of a summary CSV: a
    session's values from ``values[session]``, empty on the ``mean``/``sd`` rows."""
    with path.open(encoding="utf-8", newline="") as f:
        rows = list(csv.reader(f))
    if not rows or not free:
        return
    out = [[rows[0][0], *free, *rows[0][1:]]]
    for row in rows[1:]:
        extra = values.get(row[0], {}) if row else {}
        out.append([row[0], *(extra.get(c, "") for c in free), *row[1:]])
    from withme.io.files import atomic_open

    with atomic_open(path, "summary table") as f:
        csv.writer(f, lineterminator="\n").writerows(out)


def _config_of(spec: SessionSpec) -> Any:
    from withme.data.config import load_preset
    from withme.io.configfile import check_config
    from withme.io.scenefile import load_scene
    from withme.pipeline.online import default_config

    if spec.preset is not None:
        return load_preset(spec.preset)
    if spec.config is not None:
        return check_config(spec.config)
    return default_config(load_scene(spec.scene))


def batch_section(specs: Sequence[SessionSpec], status: Mapping[str, str],
                  free: Sequence[str], failures: Sequence[Failure]) -> str:
    """The report's "Batch" section: every session with its free columns and status, then
    the failures with their messages."""
    from withme.report.html import batch_section as render

    columns = ("session", *free, "status")
    rows = [(s.name, *(s.extra.get(c, "") for c in free), status.get(s.name, ""))
            for s in specs]
    return render(columns, rows, failures)


def _insert_section(report: Path, section: str) -> None:
    text = report.read_text(encoding="utf-8")
    at = text.find("</h1>")
    at = text.find("\n", at) + 1 if at >= 0 else text.rfind("</body>")
    from withme.io.files import write_text_atomic

    write_text_atomic(report, text[:at] + section + "\n" + text[at:], "report")


def analysis_folder(out: Path, config: Any, several: bool) -> Path:
    """Where the study analysis of one configuration goes: ``OUT/analysis`` (or
    ``OUT/analysis/<configuration name>`` when the manifest uses several)."""
    if not several:
        return out / "analysis"
    return out / "analysis" / (re.sub(r"[^A-Za-z0-9._-]+", "_", config.name).strip("._")
                               or "config")


@dataclass(frozen=True)
class SessionCheck:
    """A session analysed alone: its configuration and the warnings, or why it cannot be
    analysed (``error``)."""

    config: Any = None
    error: str | None = None
    warnings: tuple[warnings.WarningMessage, ...] = ()


def check_session(spec: SessionSpec, folder: Path, strict: bool = False) -> SessionCheck:
    """Analyse one session folder alone, as ``withme analyze`` would (into a scratch
    folder): whether the study can include it. The batch checks each session as soon as
    its worker is done, while the others run, so that only the study's own analysis is
    left for the end."""
    import tempfile

    from withme.pipeline.analyze import analyze_folders

    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", WithmeWarning)
            config = _config_of(spec)
            with tempfile.TemporaryDirectory() as scratch:
                analyze_folders([folder], config, Path(scratch), strict=strict,
                                report=False, progress=False)
    except WithmeError as exc:
        return SessionCheck(error=str(exc))
    except OSError as exc:  # one session's folder never stops the study
        return SessionCheck(error=f"{exc.filename or folder}: {exc.strerror or exc}")
    return SessionCheck(config, None, tuple(caught))


def analyze_study(
    specs: Sequence[SessionSpec],
    folders: Mapping[str, Path],
    out: Path,
    free: Sequence[str],
    failures: list[Failure],
    status: dict[str, str],
    strict: bool = False,
    report: bool = True,
    checked: Mapping[str, SessionCheck] | None = None,
) -> list[Path]:
    """``withme analyze`` over the session folders ``folders`` (name -> folder, in manifest
    order) into ``OUT/analysis/`` (see :func:`analysis_folder`), with the free columns added
    to its ``summary.csv`` and a "Batch" section to its report; ``OUT/failures.csv``.

    Each session is first analysed alone (:func:`check_session`; ``checked`` holds those
    already done, by session name), so that one that cannot be analysed is appended to
    ``failures`` (stage ``analysis``) and left out instead of stopping the study; the
    warnings of each are then given in manifest order. Returns the files written.
    """
    from withme.pipeline.analyze import analyze_folders

    checked = checked or {}
    groups: dict[str, tuple[Any, list[Path]]] = {}
    for spec in specs:
        folder = folders.get(spec.name)
        if folder is None:
            continue
        check = checked.get(spec.name) or check_session(spec, folder, strict)
        if check.error is not None:
            failures.append(Failure(spec.name, "analysis", check.error))
            status[spec.name] = "failed (analysis)"
            continue
        for w in check.warnings:
            warnings.warn_explicit(f"{spec.name}: {w.message}", w.category, w.filename,
                                   w.lineno)
        config = check.config
        groups.setdefault(config.source, (config, []))[1].append(folder)
    order = {s.name: i for i, s in enumerate(specs)}
    failures.sort(key=lambda x: (order.get(x.session, len(order)), x.stage))
    written = [write_failures(out / "failures.csv", failures)]
    extra = {s.name: s.extra for s in specs}
    for config, group in groups.values():
        target = analysis_folder(out, config, len(groups) > 1)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", WithmeWarning)  # said once, per session, above
            _, files = analyze_folders(group, config, target, strict=strict, report=report,
                                       progress=False)
        summary = target / "summary.csv"
        add_free_columns(summary, free, extra)
        page = target / "report.html"
        if report and page.is_file():
            _insert_section(page, batch_section(specs, status, free, failures))
        written += files
    return written
