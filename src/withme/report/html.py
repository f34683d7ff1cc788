"""One self-contained HTML report of an analysis: tables, correlations and figures.

:func:`write_report` writes ``out_dir/report.html`` (figures embedded as inline SVG, no
external file, style or script) and every figure as PNG and SVG under
``out_dir/figures/`` (drawn by :mod:`withme.report.sessionfigure`, without matplotlib). All text
from the data (session, target and phase names) is HTML-escaped.
"""

from __future__ import annotations

import html
import math
import re
from collections.abc import Callable, Sequence
from datetime import datetime, timezone
from pathlib import Path

from withme import __version__
from withme.data.config import StudyConfig
from withme.defaults import DEFAULT_STEP, DEFAULT_TICK, DEFAULT_WINDOW
from withme.evaluation.agreement import Correlation
from withme.evaluation.study import SUMMARY_COLUMNS, SessionResult, StudySummary, summary_row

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
span.ci { color: #777; font-size: 0.85em; white-space: nowrap; }
table.provenance td { font-size: 0.85em; } code { font-size: 0.95em; }
tr.stat td { font-style: italic; background: #fafafa; }
figure { margin: 1em 0 2em 0; } figure svg { max-width: 100%; height: auto; }
figcaption { color: #555; font-size: 0.9em; }
.meta { color: #666; font-size: 0.9em; }
nav.toc ul { columns: 2; margin: 0.3em 0; } nav.toc li { break-inside: avoid; }
details.session { border: 1px solid #e4e4e4; border-radius: 4px; margin: 0.5em 0;
                  padding: 0.3em 0.8em; }
details.session > summary { cursor: pointer; font-weight: 600; font-size: 1.1em; }
td.share { min-width: 6.5em; }
span.bar { display: inline-block; height: 0.7em; vertical-align: middle;
           margin-right: 0.3em; border-radius: 1px; }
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


def _ci_text(column: str, row: dict[str, float]) -> str:
    lo, hi = row.get(f"{column}_lo", math.nan), row.get(f"{column}_hi", math.nan)
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return ""
    return (f' <span class="ci">[{esc(format_value(column, lo))}, '
            f"{esc(format_value(column, hi))}]</span>")


def _shown_columns(results: Sequence[SessionResult]) -> list[str]:
    """The summary's point columns that are defined for at least one session (a study
    without coding shows no coding columns rather than a page of n/a)."""
    rows = [summary_row(r) for r in results]
    return [c for c in SUMMARY_COLUMNS[2:]
            if not c.endswith(("_lo", "_hi", "_p_overlap"))
            and any(math.isfinite(row[c]) for row in rows)]


def _summary_table(results: Sequence[SessionResult], summary: StudySummary) -> str:
    cols = _shown_columns(results)
    several = any(p[1] != results[0].person for p in summary.people.values()) if results \
        else False
    head = "<th>session</th>" + ("<th>person</th>" if several else "")
    head += "".join(f"<th>{esc(COLUMN_TITLES.get(c, c))}</th>" for c in cols)
    lines = [f"<table class=\"summary\"><thead><tr>{head}</tr></thead><tbody>"]
    rows: list[tuple[str, str, dict[str, float], str]] = [
        (summary.people[k][0], summary.people[k][1], row, "") for k, row in summary.rows.items()
    ]
    if len(rows) > 1:
        rows += [("mean", "", summary.mean, "stat"), ("SD", "", summary.sd, "stat")]
    for name, person, row, cls in rows:
        cells = [f"<td>{esc(name)}</td>"] + ([f"<td>{esc(person)}</td>"] if several else [])
        cells += [
            f"<td class=\"num\">{esc(format_value(c, row.get(c, math.nan)))}"
            f"{_ci_text(c, row) if not cls else ''}</td>"
            for c in cols
        ]
        attr = f' class="{cls}"' if cls else ""
        lines.append(f"<tr{attr}>{''.join(cells)}</tr>")
    lines.append("</tbody></table>")
    return "\n".join(lines)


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


def _share_table(results: Sequence[SessionResult]) -> str:
    """The time share per target, session and person, with a bar per cell (Okabe-Ito)."""
    from withme.report.sessionfigure import OKABE_ITO

    if not results:
        return ""
    names = list(time_shares(results[0]))
    palette = [c for k, c in OKABE_ITO.items() if k != "black"]
    colour = {n: palette[k % len(palette)] for k, n in enumerate(names[:-2])}
    colour.update({"other": "#999999", "unknown": "#dddddd"})
    head = "<th>session</th><th>person</th>" + "".join(
        f"<th>{esc(n)}</th>" for n in names)
    lines = [f'<table class="shares"><thead><tr>{head}</tr></thead><tbody>']
    for r in results:
        shares = time_shares(r)
        cells = "".join(
            f'<td class="num share"><span class="bar" style="width:{shares[n] * 0.9:.1f}px;'
            f'background:{colour[n]}"></span>{shares[n]:.1f}</td>' for n in names)
        lines.append(f"<tr><td>{esc(r.name)}</td><td>{esc(r.person)}</td>{cells}</tr>")
    lines.append("</tbody></table>")
    return "\n".join(lines)


def _session_table(results: Sequence[SessionResult]) -> str:
    """Duration and tracking per session and person; the coding columns (coded or not, the
    sliding-W correlation with its overlap-aware test) only when a session is coded."""
    coded_any = any(r.coding is not None for r in results)
    head = "<th>session</th><th>duration (min:s)</th><th>tracking (%)</th>"
    if coded_any:
        head += ("<th>coding</th><th>sliding W, coding vs robot (Pearson)</th>"
                 "<th>respecting the windows' overlap</th>")
    lines = [f'<table class="sessions"><thead><tr>{head}</tr></thead><tbody>']
    for r in results:
        total = round(r.duration)
        tracking = "n/a" if math.isnan(r.tracking) else f"{100 * r.tracking:.1f}"
        cells = (f"<td>{esc(r.name)}{' — ' + esc(r.person) if _several(results, r) else ''}"
                 f"</td><td class=\"num\">{total // 60}:{total % 60:02d}</td>"
                 f"<td class=\"num\">{tracking}</td>")
        if coded_any:
            coded = r.coding is not None
            sliding = format_correlation(r.sliding_r) if coded else "no coding"
            test = str(r.sliding_test) if coded else ""
            cells += (f"<td>{'yes' if coded else 'no'}</td><td>{esc(sliding)}</td>"
                      f"<td>{esc(test)}</td>")
        lines.append(f"<tr>{cells}</tr>")
    lines.append("</tbody></table>")
    return "\n".join(lines)


def _several(results: Sequence[SessionResult], r: SessionResult) -> bool:
    return sum(1 for x in results if x.name == r.name) > 1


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
    dt = results[0].robot.dt if results else DEFAULT_TICK
    window = results[0].sliding_robot.window if results else DEFAULT_WINDOW
    step = results[0].sliding_robot.step if results else DEFAULT_STEP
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
        "Agreement and Cohen's κ compare robot and coding per tick, over the "
        "ticks where both are known; two ticks agree when they hold exactly the same set of "
        "targets. Tracking is the fraction of ticks where the robot has an estimate (before "
        "the filter).",
        "Intervals: 95 % circular block bootstrap over time (Politis &amp; Romano 1992), "
        "1,000 resamples of blocks of consecutive ticks, the block length chosen per session "
        "by the rule of Politis &amp; White (2004) on the autocorrelation of the measures' "
        "per-tick series; percentile intervals.",
        f"Sliding with-me-ness: W over windows [t, t + {window:g} s) every {step:g} s that "
        "fit in the session; the figures plot each value at its window centre. Pearson r "
        "between the coding-based and robot-based series uses the windows where both are "
        "defined, df = n − 2, as if the windows were independent; overlapping windows are "
        "not, so the report also gives the test with the effective number of independent "
        "pairs N<sub>eff</sub> (Bartlett 1935; Pyper &amp; Peterman 1998: autocorrelations "
        "of both series up to lag N/5), df = N<sub>eff</sub> − 2.",
        "Across sessions: mean and sample SD (ddof = 1) of each column over the sessions "
        "where it is defined; Pearson r between the coding-based and robot-based W, "
        "df = sessions − 2.",
    ]
    listing = "<ul>\n" + "\n".join(f"<li>{item}</li>" for item in items) + "\n</ul>"
    return listing + _phase_table(config)


def _session_numbers(r: SessionResult) -> str:
    row = summary_row(r)

    def f(col: str) -> str:
        return esc(format_value(col, row[col])) + _ci_text(col, row)

    robot = (f"W robot {f('withmeness_robot_pct')} % (ignoring Other "
             f"{f('withmeness_robot_no_other_pct')} %)")
    if math.isnan(r.withmeness_robot):
        robot = "W robot undefined (no phase expects a target)"
    text = f"No manual coding; {robot}." if r.coding is None else (
        f"Agreement {f('agreement_pct')} %, κ = {f('kappa')}; W coding "
        f"{f('withmeness_truth_pct')} %, {robot}."
    )
    if len(r.sliding_robot) == 0:
        text += (f" The session ({r.duration:.0f} s) is shorter than one "
                 f"{r.sliding_robot.window:g} s window: no sliding with-me-ness.")
    elif r.coding is not None:
        text += (f" Sliding W, coding vs robot: {esc(format_correlation(r.sliding_r))} with the "
                 f"windows taken as independent; respecting their overlap, "
                 f"{esc(str(r.sliding_test))}.")
    if r.resamples:
        text += (f" Intervals: 95 % circular block bootstrap, {r.resamples} resamples of "
                 f"{r.block_ticks}-tick ({r.block_ticks * r.robot.dt:g} s) blocks.")
    for note in r.notes:
        if note.startswith("warning: "):  # said while reading the session (load_people)
            text += f"<br><b>Warning:</b> {esc(note.removeprefix('warning: '))}"
        else:
            text += f"<br><b>Partial coverage:</b> {esc(note)}."
    return text


def _phase_rows(r: SessionResult) -> str:
    if not r.per_phase:
        return ""
    coded = r.coding is not None
    head = "<th>phase</th><th>duration (s)</th><th>W robot (%)</th>"
    head += "<th>W coding (%)</th><th>agreement (%)</th>" if coded else ""
    rows = []
    for p in r.per_phase:
        cells = [esc(p.phase), f"{p.seconds:.1f}", format_value("x_pct", 100 * p.withmeness_robot)]
        if coded:
            cells += [format_value("x_pct", 100 * p.withmeness_truth),
                      format_value("x_pct", 100 * p.agreement)]
        rows.append("<tr>" + "".join(
            f"<td{' class=num' if k else ''}>{c}</td>" for k, c in enumerate(cells)) + "</tr>")
    return (f'<table class="per-phase"><thead><tr>{head}</tr></thead><tbody>'
            + "".join(rows) + "</tbody></table>")


def _confusion_table(r: SessionResult) -> str:
    if r.coding is None or not r.confusion_labels:
        return ""
    labels = r.confusion_labels
    head = "<th>robot \\ coding</th>" + "".join(f"<th>{esc(x)}</th>" for x in labels)
    rows = []
    for i, a in enumerate(labels):
        total = int(r.confusion[i].sum())
        cells = "".join(
            f'<td class="num"{" style=font-weight:bold" if i == j else ""}>'
            f"{int(r.confusion[i, j])}</td>" for j in range(len(labels)))
        rows.append(f"<tr><th>{esc(a)} ({total})</th>{cells}</tr>")
    return ("<p>Robot vs coding, ticks of each pair of focus labels over the compared ticks "
            "(rows: robot, after the filter; the diagonal agrees):</p>"
            f'<table class="confusion"><thead><tr>{head}</tr></thead><tbody>'
            + "".join(rows) + "</tbody></table>")


def _caption(r: SessionResult) -> str:
    window = f"{r.sliding_robot.window:g} s"
    rows = ("Top: the task phases. Then the focus of attention over time, one row per target "
            "(then Other and Unknown), shaded where the target is expected: ")
    if r.coding is None:
        return (rows + "the robot's estimate after the gaze-shift filter. Bottom: "
                f"with-me-ness from the robot over a sliding {window} window, plotted at the "
                "window centre.")
    return (rows + "robot estimate after the gaze-shift filter (blue, upper bar) and manual "
            "coding (orange, lower bar) (the paper's Fig. 7); the strip below shows per tick "
            "whether they agree (green), disagree (red) or are not compared (grey: either "
            f"unknown). Bottom: with-me-ness over a sliding {window} window, plotted at the "
            "window centre, from the coding (orange) and from the robot (blue) (Fig. 8). "
            "All panels share one time axis.")


def _provenance(inputs: Sequence[Path], config: StudyConfig | None) -> str:
    """Inputs with their sizes and SHA-256, and the configuration's settings."""
    import hashlib

    rows = []
    for path in inputs:
        data = path.read_bytes()
        digest = hashlib.sha256(data).hexdigest()
        rows.append(f"<tr><td><code>{esc(path)}</code></td><td class=\"num\">{len(data)}</td>"
                    f"<td><code>{digest}</code></td></tr>")
    parts = ["<details><summary>Provenance: withme "
             f"{esc(__version__)}, {len(inputs)} input file(s), the configuration</summary>"]
    if rows:
        parts.append('<table class="provenance"><thead><tr><th>input</th><th>bytes</th>'
                     "<th>SHA-256</th></tr></thead><tbody>" + "".join(rows)
                     + "</tbody></table>")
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
        parts.append('<table class="provenance"><tbody>' + "".join(
            f"<tr><th>{esc(k)}</th><td>{esc(v)}</td></tr>" for k, v in settings.items())
            + "</tbody></table>")
    parts.append("</details>")
    return "\n".join(parts)


def _inline_svg(svg: str, label: str) -> str:
    """An SVG document as an inline ``<svg>`` element labelled for screen readers."""
    return svg.replace("<svg ", f'<svg role="img" aria-label="{esc(label)}" ', 1)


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
    sections: list[str] = []
    toc: list[str] = []
    counts: dict[str, int] = {}
    for r in results:
        counts[r.name] = counts.get(r.name, 0) + 1
    for r in results:
        several = counts[r.name] > 1
        label = f"{r.name} — {r.person}" if several else r.name
        stem = figure_stem(f"{r.name}_{r.person}" if several else r.name, used)
        canvas, _files = write_session_figure(r, fig_dir / stem)
        figure = _inline_svg(canvas.svg(standalone=False), f"{label}: focus and with-me-ness")
        name = esc(label)
        numbers = _session_numbers(r)
        toc.append(f'<li><a href="#session-{esc(stem)}">{name}</a></li>')
        sections.append(
            f'<details class="session" id="session-{esc(stem)}">\n<summary>{name}</summary>\n'
            f"<p>{numbers}</p>\n{_phase_rows(r)}\n{_confusion_table(r)}\n"
            f"<figure>{figure}<figcaption>"
            f"{_caption(r)}"
            f" Files: <code>figures/{esc(stem)}.png</code>, <code>.svg</code>."
            "</figcaption></figure>\n</details>"
        )
        if progress is not None:
            progress(r)
    stamp = datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    meta = f"{len(results)} session(s)"
    if config_name:
        meta += f" · configuration {esc(config_name)}"
    meta += f" · generated {stamp} by withme {esc(__version__)}"
    coded = any(r.coding is not None for r in results)
    contents = [("summary", "Summary")] + ([("correlations", "Study correlations")]
                                           if coded else [])
    contents += [("shares", "Time share per target"), ("how", "How it is computed"),
                 ("sessions", "Sessions")]
    links = "".join(f'<li><a href="#{a}">{esc(t)}</a></li>' for a, t in contents)
    body = [
        f"<h1>{esc(title)}</h1>",
        f'<p class="meta">{meta}</p>',
        _provenance(inputs or [], config),
        f'<nav class="toc"><b>Contents</b><ul>{links}</ul>'
        f'<b>Sessions</b> (each folded: click to open)<ul>{"".join(toc)}</ul></nav>',
        '<h2 id="summary">Summary</h2>',
        _summary_table(results, summary),
        "<p>In brackets: 95 % circular block bootstrap intervals (see below).</p>",
    ]
    if coded:
        body += [
            '<h2 id="correlations">Study correlations</h2>',
            "<p>With-me-ness from the coding vs from the robot, across sessions (Pearson): "
            f"<b>{esc(format_correlation(summary.truth_vs_robot))}</b>.</p>",
            "<p>Per session: tracking rate and the Pearson r between the sliding with-me-ness "
            "series from the coding and from the robot.</p>",
        ]
    body += [
        _session_table(results),
        '<h2 id="shares">Time share per target</h2>',
        "<p>The share (%) of each session's time with each target in the robot's focus "
        "(after the gaze-shift filter), <i>other</i> (a face, no target) and <i>unknown</i> "
        "(no estimate); a tick with several targets in focus counts for each.</p>",
        _share_table(results),
        '<h2 id="how">How it is computed</h2>',
        _how_computed(results, config_name or (config.name if config else None), config),
        '<h2 id="sessions">Sessions</h2>',
        *sections,
    ]
    doc = (
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
        f"<title>{esc(title)}</title>\n<style>{_STYLE}</style>\n</head>\n<body>\n"
        + "\n".join(body)
        + "\n</body>\n</html>\n"
    )
    from withme.io.files import write_text_atomic

    return write_text_atomic(out / "report.html", doc, "report")
