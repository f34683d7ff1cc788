"""One self-contained HTML report of an analysis: tables, correlations and figures.

:func:`write_report` writes ``out_dir/report.html`` (figures embedded as inline SVG, no
external file, style or script) and every figure as PNG and SVG under
``out_dir/figures/`` (drawn by :mod:`withme.report.sessionfigure`, without matplotlib).

The markup is in Jinja templates, package data under ``withme/report/templates/``
(``report.html`` the page, ``session.html`` a session's section, ``how.html`` the
conventions, ``provenance.html``, ``macros.html``, ``report.css``); this module computes what
they show. The templates are autoescaped: all text from the data (session, person, target and
phase names, paths, settings) is HTML-escaped; the one value written as markup is each
session's inline SVG figure, marked safe where it is made (``_session``).
"""

from __future__ import annotations

import functools
import html
import math
import re
from collections.abc import Callable, Sequence
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, NamedTuple

from jinja2 import Environment, PackageLoader, StrictUndefined
from markupsafe import Markup

from withme._version import __version__
from withme.data.cells import NO_ROLE_TEXT
from withme.data.config import StudyConfig
from withme.defaults import DEFAULT_STEP, DEFAULT_TICK, DEFAULT_WINDOW
from withme.evaluation.agreement import Correlation
from withme.evaluation.study import MEASURE_COLUMNS, SessionResult, StudySummary, summary_row

#: Column headers of the summary table.
COLUMN_TITLES: dict[str, str] = {
    "session": "session",
    "agreement_pct": "agreement (%)",
    "kappa": "Cohen's κ",
    "withmeness_truth_pct": "W coding (%)",
    "withmeness_robot_pct": "W robot (%)",
    "withmeness_robot_no_other_pct": "W robot, ignoring Other (%)",
    "sliding_r": "sliding r",
}

def format_value(column: str, value: float) -> str:
    """A summary number as shown: percent with 1 decimal, kappa and r with 2; NaN as n/a."""
    if not math.isfinite(value):
        return "n/a"
    if column.endswith("_pct"):
        return f"{value:.1f}"
    return f"{value:.2f}"


def format_correlation(c: Correlation) -> str:
    """Pearson r with df and p, e.g. ``r(973) = 0.58, p < .001``."""
    return str(c)


#: Longest stem of a file named after a session (characters, ASCII): suffixes such as
#: ``_ticks.csv`` must keep the name under the file systems' 255 bytes.
MAX_STEM = 120


def figure_stem(name: str, used: set[str] | None = None) -> str:
    """A file-name-safe stem for a session name, made unique within ``used`` ignoring case
    (``s 1`` and ``s_1``, ``S1`` and ``s1`` get two files, also where the file system
    ignores case); a long name is cut, with a hash of the whole name to keep it unique."""
    stem = re.sub(r"[^A-Za-z0-9._-]+", "_", name).strip("._") or "session"
    if len(stem) > MAX_STEM:
        import hashlib

        digest = hashlib.sha256(name.encode("utf-8", "surrogateescape")).hexdigest()[:10]
        stem = f"{stem[:MAX_STEM - 11]}_{digest}"
    if used is not None:
        base, k = stem, 2
        while stem.casefold() in used:
            stem, k = f"{base}_{k}", k + 1
        used.add(stem.casefold())
    return stem


def result_name(r: SessionResult, several: bool) -> str:
    """What the files of a session's result are named after (before :func:`figure_stem`
    makes it safe): the session, and when it has ``several`` persons the person's key and
    their role when they have one (``track_person_1_Child``; a log without keys: the
    analysis' name, ``track_Child``)."""
    if not several:
        return r.name
    person, role = r.cells()
    return f"{r.name}_{person}" + (f"_{role}" if r.role and role != person else "")


def shown_person(person: str, role: str) -> str:
    """A person as the report shows them: the role first when they have one, with their key
    (``Child (person_1)``), else the key; ``person`` and ``role`` the tables' cells."""
    return person if role == NO_ROLE_TEXT or role == person else f"{role} ({person})"


class Shown(NamedTuple):
    """A number as the report shows it, with its 95 % interval (``lo``, ``hi``) or None."""

    value: str
    ci: tuple[str, str] | None = None


def _shown(column: str, row: dict[str, float], interval: bool = True) -> Shown:
    """``row[column]`` formatted, with its bootstrap interval when both ends are defined."""
    value = format_value(column, row.get(column, math.nan))
    lo, hi = row.get(f"{column}_lo", math.nan), row.get(f"{column}_hi", math.nan)
    if not (interval and math.isfinite(lo) and math.isfinite(hi)):
        return Shown(value)
    return Shown(value, (format_value(column, lo), format_value(column, hi)))


def _shown_columns(results: Sequence[SessionResult]) -> list[str]:
    """The summary's point columns that are defined for at least one session (a study
    without coding shows no coding columns rather than a page of n/a)."""
    rows = [summary_row(r) for r in results]
    return [c for c in MEASURE_COLUMNS
            if not c.endswith(("_lo", "_hi", "_p_overlap"))
            and any(math.isfinite(row[c]) for row in rows)]


def _summary(results: Sequence[SessionResult], summary: StudySummary) -> dict[str, Any]:
    """The summary table: a row per session (and person), then the mean and SD rows."""
    cols = _shown_columns(results)
    several = len({p[1:] for p in summary.people.values()}) > 1
    rows = [{"name": summary.people[k][0], "person": shown_person(*summary.people[k][1:]),
             "stat": False, "cells": [_shown(c, row) for c in cols]}
            for k, row in summary.rows.items()]
    if len(rows) > 1:
        rows += [{"name": name, "person": "", "stat": True,
                  "cells": [_shown(c, row, interval=False) for c in cols]}
                 for name, row in (("mean", summary.mean), ("SD", summary.sd))]
    return {"several_people": several, "summary_rows": rows,
            "summary_columns": [COLUMN_TITLES.get(c, c) for c in cols]}


def time_shares(r: SessionResult) -> dict[str, float]:
    """The share (%) of a session's ticks with each target in the robot's focus (filtered),
    then *other* and *unknown*: the targets' shares add up to more than the focus's when
    several targets are in focus at once."""
    from withme.data.timeline import OTHER, UNKNOWN

    codes = r.robot.codes
    n = max(1, len(codes))
    out = {name: 100.0 * float(((codes >= 0) & ((codes >> k) & 1 == 1)).sum()) / n
           for k, name in enumerate(r.robot.targets)}
    out["other"] = 100.0 * float((codes == OTHER).sum()) / n
    out["unknown"] = 100.0 * float((codes == UNKNOWN).sum()) / n
    return out


def _share_colours(names: Sequence[str]) -> dict[str, str]:
    """The bar colour of each column of the time-share table (Okabe-Ito; other and unknown
    grey)."""
    from withme.report.sessionfigure import OKABE_ITO

    palette = [c for k, c in OKABE_ITO.items() if k != "black"]
    colour = {n: palette[k % len(palette)] for k, n in enumerate(names[:-2])}
    colour.update({"other": "#999999", "unknown": "#dddddd"})
    return colour


def _shares(r: SessionResult, colour: dict[str, str]) -> list[tuple[str, str, str]]:
    """The time-share cells of a session, one per column of ``colour``: bar width (px, 0.9
    per percent), colour, share (%)."""
    shares = time_shares(r)
    return [(f"{shares[n] * 0.9:.1f}", c, f"{shares[n]:.1f}") for n, c in colour.items()]


def _gaze_shift(config: StudyConfig | None, dt: float) -> dict[str, Any] | None:
    """The gaze-shift rule as the report states it: threshold (s), rule and the longest run
    it fills (ticks of ``dt`` s); None without a configuration (the default is stated)."""
    if config is None:
        return None
    thr = config.gaze_shift_threshold
    return {"threshold": thr, "rule": config.gaze_shift_rule,
            "longest": math.ceil(thr / dt - 1e-6) - 1}


def _how_computed(
    results: Sequence[SessionResult], config_name: str | None, config: StudyConfig | None
) -> dict[str, Any]:
    """What "How it is computed" states: the tick (s), window and step (s), targets, the
    gaze-shift rule and the phases' expected targets."""
    dt = results[0].robot.dt if results else DEFAULT_TICK
    phases = {} if config is None else {
        p: ", ".join(ts) if ts else "(nothing)" for p, ts in config.phases.items()}
    return {
        "config_name": config_name, "dt": dt,
        "window": results[0].sliding_robot.window if results else DEFAULT_WINDOW,
        "step": results[0].sliding_robot.step if results else DEFAULT_STEP,
        "targets": ", ".join(results[0].robot.targets) if results else "",
        "gaze": _gaze_shift(config, dt), "phases": phases,
    }


def _session(r: SessionResult, several: bool, stem: str, svg: str,
             shares: list[tuple[str, str, str]]) -> dict[str, Any]:
    """One session's row in the tables and its section (``svg``: its figure, inline)."""
    row = summary_row(r)
    coded = r.coding is not None
    total = round(r.duration)
    person = shown_person(*r.cells())
    label = f"{r.name} — {person}" if several else r.name
    per_phase = []
    for p in r.per_phase:
        cells = [f"{p.seconds:.1f}", format_value("x_pct", 100 * p.withmeness_robot)]
        if coded:
            cells += [format_value("x_pct", 100 * p.withmeness_truth),
                      format_value("x_pct", 100 * p.agreement)]
        per_phase.append((p.phase, cells))
    confusion = [] if not coded or not r.confusion_labels else [
        (a, int(r.confusion[i].sum()), [int(r.confusion[i, j])
                                        for j in range(len(r.confusion_labels))])
        for i, a in enumerate(r.confusion_labels)]
    if not svg.startswith("<svg "):
        raise ValueError("a session figure's SVG must start with '<svg '")
    return {
        "name": r.name, "person": person, "several": several, "label": label, "stem": stem,
        "coded": coded, "duration": f"{total // 60}:{total % 60:02d}",
        "tracking": "n/a" if math.isnan(r.tracking) else f"{100 * r.tracking:.1f}",
        "sliding_r": format_correlation(r.sliding_r) if coded else "no coding",
        "sliding_test": str(r.sliding_test) if coded else "",
        "n": {c: _shown(c, row) for c in COLUMN_TITLES if c in row},
        "w_robot_defined": not math.isnan(r.withmeness_robot),
        "too_short": len(r.sliding_robot) == 0, "seconds": f"{r.duration:.0f}",
        "window": r.sliding_robot.window, "resamples": r.resamples,
        "block_ticks": r.block_ticks, "block_seconds": r.block_ticks * r.robot.dt,
        # said while reading the session (load_people): a warning; else partial coverage
        "notes": [(True, n.removeprefix("warning: ")) if n.startswith("warning: ")
                  else (False, n) for n in r.notes],
        "per_phase": per_phase, "confusion_labels": r.confusion_labels,
        "confusion": confusion, "shares": shares,
        # the figure's own markup, after the "<svg " the template writes with its label
        "svg": Markup(svg.removeprefix("<svg ")),
    }


def _provenance(inputs: Sequence[Path], config: StudyConfig | None) -> dict[str, Any]:
    """Inputs with their sizes (bytes) and SHA-256, and the configuration's settings."""
    import hashlib

    rows = []
    for path in inputs:
        data = path.read_bytes()
        rows.append((str(path), len(data), hashlib.sha256(data).hexdigest()))
    settings: dict[str, object] = {}
    if config is not None:
        settings = {
            "source": config.source, "tick (s)": config.tick,
            "gaze shift": f"{config.gaze_shift_threshold:g} s, rule {config.gaze_shift_rule}",
            "sliding": f"{config.window:g} s window, {config.step:g} s step",
            "tiers": f"focus {config.focus_tier!r}, phases {config.phase_tier!r}"
                     + (f", roles {dict(config.coding_tiers)}" if config.coding_tiers else ""),
            "robot log": f"{config.robot_log!r}, stamp {config.robot_log_stamp}, before the "
                         f"first line {config.before_first_line}",
            "coverage": f"tolerance {config.coverage_tolerance:g} s, allow_partial "
                        f"{str(config.allow_partial).lower()}",
            "targets": ", ".join(config.targets),
        }
    return {"inputs": rows, "settings": settings}


def _escape(value: object) -> Markup:
    """Autoescaping's escape (every value a template writes goes through it), spelled as
    :func:`html.escape` spells quotes (``&quot;``, ``&#x27;``; MarkupSafe writes ``&#34;``,
    ``&#39;``) so that reports stay byte for byte those of withme 0.1. Markup (``__html__``)
    is written as it is."""
    if hasattr(value, "__html__"):
        return Markup(value.__html__())
    return Markup(html.escape(str(value), quote=True))


@functools.cache
def _environment() -> Environment:
    """The report's templates (package data ``withme/report/templates``), autoescaped."""
    env = Environment(loader=PackageLoader("withme.report", "templates"), autoescape=True,
                      trim_blocks=True, lstrip_blocks=True, keep_trailing_newline=True,
                      undefined=StrictUndefined, finalize=_escape)
    env.filters["g"] = lambda x: f"{x:g}"
    return env


def batch_section(columns: Sequence[str], rows: Sequence[Sequence[str]],
                  failures: Sequence[Any]) -> str:
    """The "Batch" section of a study's report (``withme batch``): a table of every session
    (``columns`` and one row of cells per session), then the failures (objects with
    ``session``, ``stage``, ``kind`` and ``error``) when there are any; from the template
    ``batch.html``, autoescaped."""
    text = _environment().get_template("batch.html").render(
        columns=columns, rows=rows, failures=failures)
    return text.rstrip("\n")


def write_report(
    results: Sequence[SessionResult],
    summary: StudySummary,
    out_dir: str | Path,
    title: str = "withme analysis",
    config_name: str | None = None,
    progress: Callable[[SessionResult], None] | None = None,
    config: StudyConfig | None = None,
    inputs: Sequence[Path] | None = None,
) -> Path:
    """Write ``out_dir/report.html`` and the figures; returns the report's path.

    For every session (and person), :func:`~withme.report.sessionfigure.session_canvas` (the
    paper's Fig. 7 and Fig. 8 on one time axis) is written to
    ``out_dir/figures/<session>.{png,svg}`` and embedded in the HTML as inline SVG.
    ``progress``, if given, is called with each result once its figures are done (e.g. to
    advance a progress bar). ``config``, if
    given, makes the "how computed" section state its gaze-shift rule and phase mapping,
    and the provenance header list its settings; ``inputs`` are the files analysed, listed
    there with their sizes and SHA-256.
    """
    from withme.report.sessionfigure import write_session_figure

    out = Path(out_dir)
    fig_dir = out / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    used: set[str] = set()
    sessions: list[dict[str, Any]] = []
    counts: dict[str, int] = {}
    for r in results:
        counts[r.name] = counts.get(r.name, 0) + 1
    share_names = list(time_shares(results[0])) if results else []
    colour = _share_colours(share_names)
    for r in results:
        several = counts[r.name] > 1
        stem = figure_stem(result_name(r, several), used)
        canvas, _files = write_session_figure(r, fig_dir / stem)
        sessions.append(_session(r, several, stem, canvas.svg(standalone=False),
                                 _shares(r, colour)))
        if progress is not None:
            progress(r)
    coded = any(r.coding is not None for r in results)
    contents = [("summary", "Summary")] + ([("correlations", "Study correlations")]
                                           if coded else [])
    contents += [("shares", "Time share per target"), ("how", "How it is computed"),
                 ("sessions", "Sessions")]
    doc = _environment().get_template("report.html").render(
        title=title, config_name=config_name, version=__version__,
        stamp=datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        sessions=sessions, coded=coded, contents=contents, share_names=share_names,
        truth_vs_robot=format_correlation(summary.truth_vs_robot),
        how=_how_computed(results, config_name or (config.name if config else None), config),
        **_summary(results, summary), **_provenance(inputs or [], config),
    )
    from withme.io.files import write_text_atomic

    return write_text_atomic(out / "report.html", doc, "report")
