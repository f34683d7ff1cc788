"""One self-contained HTML report of an analysis: tables, correlations and figures.

:func:`write_report` writes ``out_dir/report.html`` (figures embedded as base64 PNG, no
external file, style or script) and every figure as PNG and SVG under
``out_dir/figures/``. All text from the data (session, target and phase names) is
HTML-escaped.
"""

from __future__ import annotations

import base64
import html
import math
import re
from collections.abc import Callable, Sequence
from datetime import datetime, timezone
from pathlib import Path

from withme.analysis import SUMMARY_COLUMNS, SessionResult, StudySummary, summary_row
from withme.config import StudyConfig
from withme.evaluation import Correlation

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

_STYLE = """
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; margin: 2em auto;
       max-width: 1250px; color: #222; line-height: 1.45; padding: 0 1em; }
h1 { font-size: 1.6em; } h2 { margin-top: 2em; border-bottom: 1px solid #ddd; }
table { border-collapse: collapse; margin: 0.8em 0; }
th, td { padding: 0.25em 0.7em; border-bottom: 1px solid #e4e4e4; }
th { background: #f4f4f4; text-align: left; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
tr.stat td { font-style: italic; background: #fafafa; }
figure { margin: 1em 0 2em 0; } figure img { max-width: 100%; height: auto; }
figcaption { color: #555; font-size: 0.9em; }
.meta { color: #666; font-size: 0.9em; }
"""


def esc(text: object) -> str:
    """HTML-escape any value's text (quotes included)."""
    return html.escape(str(text), quote=True)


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


def figure_stem(name: str, used: set[str] | None = None) -> str:
    """A file-name-safe stem for a session name, made unique within ``used``."""
    stem = re.sub(r"[^A-Za-z0-9._-]+", "_", name).strip("._") or "session"
    if used is not None:
        base, k = stem, 2
        while stem in used:
            stem, k = f"{base}_{k}", k + 1
        used.add(stem)
    return stem


def _summary_table(results: Sequence[SessionResult], summary: StudySummary) -> str:
    cols = SUMMARY_COLUMNS
    head = "".join(f"<th>{esc(COLUMN_TITLES.get(c, c))}</th>" for c in cols)
    lines = [f"<table class=\"summary\"><thead><tr>{head}</tr></thead><tbody>"]
    rows: list[tuple[str, dict[str, float], str]] = [
        (r.name, summary.rows.get(r.name, {}), "") for r in results
    ]
    rows += [("mean", summary.mean, "stat"), ("SD", summary.sd, "stat")]
    for name, row, cls in rows:
        cells = [f"<td>{esc(name)}</td>"]
        cells += [
            f"<td class=\"num\">{esc(format_value(c, row.get(c, math.nan)))}</td>"
            for c in cols[1:]
        ]
        attr = f' class="{cls}"' if cls else ""
        lines.append(f"<tr{attr}>{''.join(cells)}</tr>")
    lines.append("</tbody></table>")
    return "\n".join(lines)


def _session_table(results: Sequence[SessionResult]) -> str:
    lines = [
        "<table class=\"sessions\"><thead><tr><th>session</th><th>duration (min:s)</th>"
        "<th>tracking (%)</th><th>coding</th>"
        "<th>sliding W, coding vs robot (Pearson)</th></tr></thead><tbody>"
    ]
    for r in results:
        total = round(r.duration)
        tracking = "n/a" if math.isnan(r.tracking) else f"{100 * r.tracking:.1f}"
        coded = "yes" if r.coding is not None else "no"
        sliding = format_correlation(r.sliding_r) if r.coding is not None else "n/a"
        lines.append(
            f"<tr><td>{esc(r.name)}</td><td class=\"num\">{total // 60}:{total % 60:02d}</td>"
            f"<td class=\"num\">{tracking}</td><td>{coded}</td><td>{esc(sliding)}</td></tr>"
        )
    lines.append("</tbody></table>")
    return "\n".join(lines)


def _gaze_shift_text(config: StudyConfig | None, dt: float) -> str:
    if config is None:
        return (
            "Gaze-shift filter, on the robot's estimate only: a run of <i>Other</i> shorter "
            "than the configured threshold (0.5 s by default, as in the paper) whose "
            "neighbours on both sides are targets takes the target before it."
        )
    thr = config.gaze_shift_threshold
    longest = math.ceil(thr / dt - 1e-6) - 1
    what = "of <i>Other</i>" if config.gaze_shift_rule == "other" else (
        "(of <i>Other</i> or of another target, never Unknown)")
    ticks = f" (runs of 1 to {longest} ticks)" if longest >= 1 else " (no run is short enough)"
    return (
        f"Gaze-shift filter, on the robot's estimate only: a run {what} shorter than "
        f"{thr:g} s{ticks} whose neighbours on both sides are targets takes the target "
        "before it."
    )


def _phase_table(config: StudyConfig | None) -> str:
    if config is None or not config.phases:
        return ""
    rows = "".join(
        f"<tr><td>{esc(p)}</td><td>{esc(', '.join(ts)) if ts else '(nothing)'}</td></tr>"
        for p, ts in config.phases.items()
    )
    return (
        "<p>Expected targets per phase (phases not listed expect nothing):</p>"
        f"<table class=\"phases\"><thead><tr><th>phase</th><th>expected targets</th></tr>"
        f"</thead><tbody>{rows}</tbody></table>"
    )


def _how_computed(
    results: Sequence[SessionResult], config_name: str | None, config: StudyConfig | None
) -> str:
    dt = results[0].robot.dt if results else 0.1
    window = results[0].sliding_robot.window if results else 30.0
    step = results[0].sliding_robot.step if results else 1.0
    targets = results[0].robot.targets if results else ()
    named = f" (configuration <code>{esc(config_name)}</code>)" if config_name else ""
    items = [
        f"Every stream{named} is sampled on one grid of {dt:g} s ticks; tick <i>i</i> "
        "stands for the half-open interval [<i>t<sub>i</sub></i>, <i>t<sub>i</sub></i> + "
        f"{dt:g} s). An annotation [a, b) covers the ticks with a ≤ t<sub>i</sub> &lt; b.",
        "Per tick the focus is a set of targets"
        + (f" ({esc(', '.join(targets))})" if targets else "")
        + "; <i>Other</i> is an estimate with no target (the empty set) and <i>Unknown</i> "
        "is no estimate at all (lost track, or not coded). Several targets may be in focus "
        "at once.",
        _gaze_shift_text(config, dt)
        + " The robot rows and all robot measures use the filtered estimate.",
        "With-me-ness (the paper's Algorithm 1): a tick counts in d<sub>e</sub> when the "
        "active phase expects a non-empty set of targets and the focus is known (Unknown "
        "ticks and ticks in phases that expect nothing are excluded); it counts in "
        "d<sub>w</sub> when, in addition, a target in focus is one of the expected targets "
        "(one is enough). W = d<sub>w</sub> / d<sub>e</sub>; n/a when d<sub>e</sub> = 0. "
        "<i>Ignoring Other</i> also leaves ticks measured as Other out of d<sub>e</sub>.",
        "Agreement and Cohen's κ (scikit-learn) compare robot and coding per tick, over the "
        "ticks where both are known; two ticks agree when they hold exactly the same set of "
        "targets. Tracking is the fraction of ticks where the robot has an estimate (before "
        "the filter).",
        f"Sliding with-me-ness: W over windows [t, t + {window:g} s) every {step:g} s that "
        "fit in the session; the figures plot each value at its window centre. Pearson r "
        "(SciPy) between the coding-based and robot-based series uses the windows where "
        "both are defined, df = n − 2.",
        "Across sessions: mean and sample SD (ddof = 1) of each column over the sessions "
        "where it is defined; Pearson r between the coding-based and robot-based W, "
        "df = sessions − 2.",
    ]
    listing = "<ul>\n" + "\n".join(f"<li>{item}</li>" for item in items) + "\n</ul>"
    return listing + _phase_table(config)


def _session_numbers(r: SessionResult) -> str:
    row = summary_row(r)

    def f(col: str) -> str:
        return format_value(col, row[col])

    robot = (f"W robot {f('withmeness_robot_pct')} % (ignoring Other "
             f"{f('withmeness_robot_no_other_pct')} %)")
    if r.coding is None:
        return f"No manual coding; {robot}."
    return (
        f"Agreement {f('agreement_pct')} %, κ = {f('kappa')}; W coding "
        f"{f('withmeness_truth_pct')} %, {robot}; sliding "
        f"{esc(format_correlation(r.sliding_r))}."
    )


def _captions(r: SessionResult) -> tuple[str, str]:
    rows = "Focus of attention over time, one row per target (then Other and Unknown): "
    window = f"{r.sliding_robot.window:g} s"
    if r.coding is None:
        return (
            rows + "the robot's estimate after the gaze-shift filter.",
            "Top: the task phases. Middle: the same focus rows, shaded where the target is "
            f"expected. Bottom: with-me-ness from the robot over a sliding {window} window, "
            "plotted at the window centre.",
        )
    return (
        rows + "robot estimate after the gaze-shift filter (blue, upper bar) and manual "
        "coding (orange, lower bar); the strip below shows per tick whether they agree "
        "(green), disagree (red) or are not compared (grey: either unknown).",
        "Top: the task phases. Middle: the same focus rows, shaded where the target is "
        f"expected. Bottom: with-me-ness over a sliding {window} window, plotted at the "
        "window centre, from the coding (orange) and from the robot (blue).",
    )


def _img(png: Path, alt: str) -> str:
    data = base64.b64encode(png.read_bytes()).decode("ascii")
    return f'<img src="data:image/png;base64,{data}" alt="{esc(alt)}">'


def write_report(
    results: Sequence[SessionResult],
    summary: StudySummary,
    out_dir: str | Path,
    title: str = "withme analysis",
    config_name: str | None = None,
    progress: Callable[[SessionResult], None] | None = None,
    config: StudyConfig | None = None,
) -> Path:
    """Write ``out_dir/report.html`` and the figures; returns the report's path.

    For every session, :func:`~withme.plots.plot_focus_comparison` and
    :func:`~withme.plots.plot_withmeness_timeline` are written to
    ``out_dir/figures/<session>_focus.{png,svg}`` and ``<session>_withmeness.{png,svg}``
    and embedded in the HTML as base64 PNG. ``progress``, if given, is called with each
    result once its figures are done (e.g. to advance a progress bar). ``config``, if
    given, makes the "how computed" section state its gaze-shift rule and phase mapping.
    """
    from withme.plots import plot_focus_comparison, plot_withmeness_timeline, save_figure

    out = Path(out_dir)
    fig_dir = out / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    used: set[str] = set()
    sections: list[str] = []
    for r in results:
        stem = figure_stem(r.name, used)
        fig, _ = plot_focus_comparison(r)
        png_focus, _svg = save_figure(fig, fig_dir / f"{stem}_focus")
        fig, _ = plot_withmeness_timeline(r)
        png_w, _svg = save_figure(fig, fig_dir / f"{stem}_withmeness")
        name = esc(r.name)
        numbers = _session_numbers(r)
        cap_focus, cap_w = _captions(r)
        sections.append(
            f'<section class="session" id="session-{esc(stem)}">\n<h3>{name}</h3>\n'
            f"<p>{numbers}</p>\n"
            f"<figure>{_img(png_focus, f'{r.name}: focus comparison')}<figcaption>"
            f"{cap_focus}"
            f" Files: <code>figures/{esc(stem)}_focus.png</code>, <code>.svg</code>."
            "</figcaption></figure>\n"
            f"<figure>{_img(png_w, f'{r.name}: with-me-ness')}<figcaption>"
            f"{cap_w}"
            f" Files: <code>figures/{esc(stem)}_withmeness.png</code>, <code>.svg</code>."
            "</figcaption></figure>\n</section>"
        )
        if progress is not None:
            progress(r)
    stamp = datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    meta = f"{len(results)} session(s)"
    if config_name:
        meta += f" · configuration {esc(config_name)}"
    meta += f" · generated {stamp} by withme"
    body = [
        f"<h1>{esc(title)}</h1>",
        f'<p class="meta">{meta}</p>',
        "<h2>Summary</h2>",
        _summary_table(results, summary),
        "<h2>Study correlations</h2>",
        "<p>With-me-ness from the coding vs from the robot, across sessions (Pearson): "
        f"<b>{esc(format_correlation(summary.truth_vs_robot))}</b>.</p>",
        "<p>Per session: tracking rate and the Pearson r between the sliding with-me-ness "
        "series from the coding and from the robot.</p>",
        _session_table(results),
        "<h2>How it is computed</h2>",
        _how_computed(results, config_name or (config.name if config else None), config),
        "<h2>Sessions</h2>",
        *sections,
    ]
    doc = (
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
        f"<title>{esc(title)}</title>\n<style>{_STYLE}</style>\n</head>\n<body>\n"
        + "\n".join(body)
        + "\n</body>\n</html>\n"
    )
    path = out / "report.html"
    path.write_text(doc, encoding="utf-8")
    return path
