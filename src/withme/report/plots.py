"""The paper's session figures (HRI 2016, Fig. 7 and Fig. 8), drawn with matplotlib.

For one's own layouts and notebooks (``axes=``); the report draws the same session figure
without matplotlib (:mod:`withme.report.sessionfigure`, milliseconds per figure).

Figures are built on :class:`matplotlib.figure.Figure` directly, so no pyplot state and no
display are needed. Every function returns ``(fig, axes)`` (a list of Axes) and accepts
``axes=`` to draw into existing Axes instead. Time is in seconds in the data (the x values
of every artist); the tick labels show ``min:s``.

Bars are drawn from run-length encodings (:func:`withme.data.timeline.runs`) with
``broken_barh``: one collection per row, not one patch per tick.

Rows of the focus panel, top to bottom: one per target, then *Other* (an estimate with no
target) and *Unknown* (no estimate: lost track, or not coded). In each row the upper thin
bar is the robot's estimate (after the gaze-shift filter), the lower one the manual coding.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import PathCollection
from matplotlib.figure import Figure
from matplotlib.patches import Patch
from matplotlib.path import Path as MplPath
from matplotlib.ticker import FuncFormatter, MultipleLocator
from numpy.typing import ArrayLike

from withme.data.timeline import FocusTimeline, runs
from withme.evaluation.agreement import tick_agreement
from withme.evaluation.study import SessionResult
from withme.report.sessionfigure import (
    AGREE_COLOR,
    AGREEMENT_STATES,
    CODING_COLOR,
    DISAGREE_COLOR,
    DPI,
    EXPECTED_COLOR,
    MARGINS,
    NO_PHASE,
    NOT_COMPARED_COLOR,
    OTHER_ROW,
    PHASE_LEGEND_COLUMNS,
    ROBOT_COLOR,
    TIME_LABEL,
    UNKNOWN_ROW,
    W_LIMITS,
    W_TICKS,
    WIDTH_IN,
    expected_masks,
    figure_height,
    focus_legend,
    focus_masks,
    format_percent,
    panel_ratios,
    phase_bands,
    session_title,
    time_step,
    too_short_text,
    true_runs,
    w_curves,
    w_label,
)
from withme.report.sessionfigure import format_time as _format_time

__all__ = [
    "AGREE_COLOR", "CODING_COLOR", "DISAGREE_COLOR", "DPI", "EXPECTED_COLOR", "FIGSIZE",
    "MARGINS", "NOT_COMPARED_COLOR", "OTHER_ROW", "ROBOT_COLOR", "UNKNOWN_ROW",
    "draw_agreement_strip", "draw_focus_rows", "draw_phase_strip", "focus_rows",
    "plot_focus_comparison", "plot_session", "plot_withmeness_timeline", "save_figure",
    "span_arrays", "spans", "time_step",
]

#: The default size (inches) of Fig. 7 and Fig. 8 drawn apart; :func:`plot_session` is as
#: high as the report's figure (:func:`~withme.report.sessionfigure.figure_height`). The
#: margins (:data:`~withme.report.sessionfigure.MARGINS`, figure fractions) are fixed and
#: the same for every session figure, so that Fig. 7 and Fig. 8 of a session have plot areas
#: of one width on one time axis (and no layout engine runs at save time: constrained layout
#: cost most of the report's time).
FIGSIZE = (WIDTH_IN, 5.0)
#: Row name and per-tick mask of the focus panel (one home:
#: :func:`withme.report.sessionfigure.focus_masks`).
focus_rows = focus_masks


# -- helpers ------------------------------------------------------------------------------
def spans(mask: ArrayLike, start: float, dt: float) -> list[tuple[float, float]]:
    """``(x, width)`` in seconds of the runs of True in a per-tick boolean mask."""
    x, w = span_arrays(mask, start, dt)
    return list(zip(x.tolist(), w.tolist(), strict=True))


def span_arrays(mask: ArrayLike, start: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """:func:`spans` as two arrays: left edges and widths, seconds."""
    a, b = true_runs(mask)
    return start + a * dt, (b - a) * dt


def _bars(ax: Axes, x: np.ndarray, width: np.ndarray, y: float, height: float, color: str,
          label: str, zorder: float = 2) -> PathCollection:
    """Rectangles ``[x, x + width) x [y, y + height)`` as one collection holding one compound
    path (what ``broken_barh`` draws, built from arrays in one go: the SVG file gets one
    ``<path>`` per row instead of one per rectangle, which was most of its writing time)."""
    n = x.size
    verts = np.empty((n, 5, 2))
    verts[:, 0, 0] = verts[:, 1, 0] = verts[:, 4, 0] = x
    verts[:, 2, 0] = verts[:, 3, 0] = x + width
    verts[:, 0, 1] = verts[:, 3, 1] = verts[:, 4, 1] = y
    verts[:, 1, 1] = verts[:, 2, 1] = y + height
    codes = np.tile(np.array([MplPath.MOVETO, MplPath.LINETO, MplPath.LINETO, MplPath.LINETO,
                              MplPath.CLOSEPOLY], dtype=MplPath.code_type), n)
    paths = [MplPath(verts.reshape(-1, 2), codes)] if n else []
    coll = PathCollection(paths, facecolors=color, edgecolors="none", zorder=zorder,
                          label=label)
    ax.add_collection(coll, autolim=False)
    return coll


def _time_axis(ax: Axes, t0: float, t1: float, label: str = "time (min:s)") -> None:
    ax.set_xlim(t0, t1)
    ax.xaxis.set_major_locator(MultipleLocator(time_step(t1 - t0)))
    ax.xaxis.set_major_formatter(FuncFormatter(_format_time))
    ax.set_xlabel(label)


def _new_axes(n: int, ratios: Sequence[float], figsize: tuple[float, float]) -> list[Axes]:
    fig = Figure(figsize=figsize, dpi=DPI)
    grid = fig.add_gridspec(n, 1, height_ratios=list(ratios), **MARGINS)
    first = fig.add_subplot(grid[0])
    axes = [first] + [fig.add_subplot(grid[k], sharex=first) for k in range(1, n)]
    return axes


def _figure_of(axes: Sequence[Axes]) -> Figure:
    fig = axes[0].get_figure()
    assert isinstance(fig, Figure)
    return fig


def _check_axes(axes: Sequence[Axes] | None, n: int, ratios: Sequence[float],
                figsize: tuple[float, float]) -> list[Axes]:
    if axes is None:
        return _new_axes(n, ratios, figsize)
    axes = list(axes)
    if len(axes) != n:
        raise ValueError(f"Expected {n} Axes for this figure, but got {len(axes)}.")
    return axes


def draw_focus_rows(
    ax: Axes,
    robot: FocusTimeline,
    coding: FocusTimeline | None = None,
    expected: ArrayLike | None = None,
) -> list[str]:
    """Draw the focus rows into ``ax`` (first row on top); returns the row names.

    With ``coding`` each row holds two thin bars (robot above, coding below); without, one
    robot bar. With ``expected`` (bitmask per tick), a target's row is shaded while the
    target is expected.
    """
    rows = focus_rows(robot)
    coded = focus_rows(coding) if coding is not None else None
    start, dt = robot.start, robot.dt
    if expected is not None:
        for k, mask in enumerate(expected_masks(expected, robot.targets)):
            x, w = span_arrays(mask, start, dt)
            if x.size:
                _bars(ax, x, w, k - 0.48, 0.96, EXPECTED_COLOR, "_expected", zorder=0)
    for k, (_name, mask) in enumerate(rows):
        if coded is None:
            _bars(ax, *span_arrays(mask, start, dt), k - 0.3, 0.6, ROBOT_COLOR, "_robot")
        else:
            _bars(ax, *span_arrays(mask, start, dt), k - 0.38, 0.34, ROBOT_COLOR, "_robot")
            _bars(ax, *span_arrays(coded[k][1], start, dt), k + 0.04, 0.34, CODING_COLOR,
                  "_coding")
    names = [name for name, _ in rows]
    ax.set_yticks(range(len(names)), names)
    ax.set_ylim(len(names) - 0.5, -0.5)  # first row on top
    for k in range(len(names) - 1):
        ax.axhline(k + 0.5, color="#e0e0e0", linewidth=0.6, zorder=1)
    ax.tick_params(axis="y", length=0)
    handles = [Patch(color=color, label=label) for color, label in
               focus_legend(coded is not None, expected is not None)]
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=9,
              frameon=False)
    return names


def draw_agreement_strip(ax: Axes, robot: FocusTimeline, coding: FocusTimeline) -> np.ndarray:
    """Per-tick agreement strip (green agree, red disagree, grey not compared)."""
    states = tick_agreement(robot, coding)
    a, b, v = runs(states)
    for state, color, _name in AGREEMENT_STATES:
        keep = v == state
        _bars(ax, robot.start + a[keep] * robot.dt, (b[keep] - a[keep]) * robot.dt, 0.0, 1.0,
              color, f"_state{state}")
    ax.set_ylim(0, 1)
    ax.set_yticks([0.5], ["agreement"])
    ax.tick_params(axis="y", length=0)
    handles = [Patch(color=color, label=name) for _state, color, name in AGREEMENT_STATES]
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.0, 1.3), fontsize=8,
              frameon=False)
    return states


def draw_phase_strip(ax: Axes, result: SessionResult) -> list[str]:
    """The task phases as a coloured strip (no phase left blank); returns phase names shown."""
    phases = result.phases
    shown: list[str] = []
    handles = []
    for band in phase_bands(result):
        _bars(ax, phases.start + band.first * phases.dt, (band.end - band.first) * phases.dt,
              0.0, 1.0, band.color, f"_phase{band.index}")
        shown.append(band.name)
        handles.append(Patch(color=band.color, label=band.label))
    if not shown:
        ax.text(0.5, 0.5, NO_PHASE, transform=ax.transAxes, ha="center", va="center",
                fontsize=8, color="#666666")
    ax.set_ylim(0, 1)
    ax.set_yticks([0.5], ["phase"])
    ax.tick_params(axis="y", length=0)
    ax.legend(handles=handles, loc="lower left", bbox_to_anchor=(0.0, 1.0), fontsize=8,
              ncol=min(len(handles), PHASE_LEGEND_COLUMNS) or 1, frameon=False, borderaxespad=0.2)
    return shown


def _hide_x(ax: Axes) -> None:
    """No x axis on a panel above another that has it (shared x): not drawn at all, which
    also skips laying out its ticks at save time."""
    ax.xaxis.set_visible(False)


# -- figures ------------------------------------------------------------------------------
def plot_focus_comparison(
    result: SessionResult,
    axes: Sequence[Axes] | None = None,
    figsize: tuple[float, float] = FIGSIZE,
) -> tuple[Figure, list[Axes]]:
    """The paper's Fig. 7: robot-estimated vs coded focus over time, and their agreement.

    ``axes`` (returned and accepted): ``[focus rows, agreement strip]``; without a coding,
    only ``[focus rows]`` with the robot's bars.
    """
    robot, coding = result.robot, result.coding
    n = 1 if coding is None else 2
    axes = _check_axes(axes, n, [len(robot.targets) + 2, 0.7][:n], figsize)
    fig = _figure_of(axes)
    draw_focus_rows(axes[0], robot, coding)
    t0, t1 = robot.start, robot.end
    if coding is None:
        _time_axis(axes[0], t0, t1)
        title = f"{result.name}: focus of attention estimated by the robot (no coding)"
    else:
        draw_agreement_strip(axes[1], robot, coding)
        _hide_x(axes[0])
        _time_axis(axes[1], t0, t1)
        title = (f"{result.name}: robot-estimated vs coded focus of attention "
                 f"(agreement {format_percent(result.agreement)}, κ = {result.kappa:.2f})")
    fig.suptitle(title, fontsize=11)
    return fig, axes


def plot_withmeness_timeline(
    result: SessionResult,
    axes: Sequence[Axes] | None = None,
    figsize: tuple[float, float] = FIGSIZE,
) -> tuple[Figure, list[Axes]]:
    """The paper's Fig. 8: focus rows with the expected targets shaded, and sliding W.

    ``axes``: ``[phase strip, focus rows, sliding with-me-ness]``. The sliding series are
    plotted at the centre of each window, in percent; the legend holds the session's
    overall W, the title the Pearson r between the two series. Without a coding, only the
    robot's bars and the robot's W.
    """
    robot, coding = result.robot, result.coding
    axes = _check_axes(axes, 3, [0.45, len(robot.targets) + 2, 3.2], figsize)
    fig = _figure_of(axes)
    ax_phase, ax_focus, ax_w = axes
    draw_phase_strip(ax_phase, result)
    draw_focus_rows(ax_focus, robot, coding, expected=result.expected)
    _draw_sliding(ax_w, result)
    _hide_x(ax_phase)
    _hide_x(ax_focus)
    _time_axis(ax_w, robot.start, robot.end, label=TIME_LABEL)
    if coding is None:
        title = f"{result.name}: with-me-ness from the robot (no coding)"
    else:
        title = f"{result.name}: with-me-ness, coding vs robot; sliding {result.sliding_r}"
    fig.suptitle(title, fontsize=11)
    return fig, axes


def plot_session(
    result: SessionResult,
    axes: Sequence[Axes] | None = None,
    figsize: tuple[float, float] | None = None,
) -> tuple[Figure, list[Axes]]:
    """The paper's Fig. 7 and Fig. 8 of one session as one figure on one time axis.

    ``axes``: ``[phase strip, focus rows, agreement strip, sliding with-me-ness]`` (without
    a coding, no agreement strip). The focus rows hold the robot's estimate after the
    gaze-shift filter (upper bar) and the coding (lower bar), shaded where a target is
    expected (Fig. 8); the strip below says per tick whether they agree (Fig. 7); the
    bottom panel is the sliding W at the window centres, in percent. Drawing the focus rows
    once for both figures is also what makes the report cheap to draw.
    """
    robot, coding = result.robot, result.coding
    ratios = panel_ratios(result)
    size = figsize or (FIGSIZE[0], figure_height(result))
    axes = _check_axes(axes, len(ratios), ratios, size)
    fig = _figure_of(axes)
    ax_phase, ax_focus, ax_w = axes[0], axes[1], axes[-1]
    draw_phase_strip(ax_phase, result)
    draw_focus_rows(ax_focus, robot, coding, expected=result.expected)
    if coding is not None:
        draw_agreement_strip(axes[2], robot, coding)
        # one legend for the focus rows and the strip (the strip is too low for its own)
        strip_legend = axes[2].get_legend()
        if strip_legend is not None:
            strip_legend.remove()
        handles = [Patch(color=color, label=label) for color, label in
                   focus_legend(True, expected=True, agreement=True)]
        ax_focus.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.0, 1.0),
                        fontsize=9, frameon=False)
    _draw_sliding(ax_w, result)
    for ax in axes[:-1]:
        _hide_x(ax)
    _time_axis(ax_w, robot.start, robot.end, label=TIME_LABEL)
    fig.suptitle(session_title(result), fontsize=11)
    return fig, axes


def _draw_sliding(ax_w: Axes, result: SessionResult) -> None:
    for color, label, t, w in w_curves(result):
        ax_w.plot(t, w, color=color, linewidth=1.3, label=label)
    s = result.sliding_robot
    if len(s) == 0:
        ax_w.text(0.5, 0.5, too_short_text(s.window), transform=ax_w.transAxes, ha="center",
                  va="center", color="#666666")
    ax_w.set_ylim(*W_LIMITS)
    ax_w.set_yticks(list(W_TICKS))
    ax_w.set_ylabel(w_label(s.window), fontsize=9)
    ax_w.grid(True, axis="y", color="#e8e8e8", linewidth=0.6)
    ax_w.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=9, frameon=False)


def save_figure(fig: Figure, path: str | Path, dpi: int = DPI) -> tuple[Path, Path]:
    """Write ``path.png`` and ``path.svg`` (``path`` without suffix); returns both paths."""
    base = Path(path)
    base.parent.mkdir(parents=True, exist_ok=True)
    png = base.with_name(base.name + ".png")
    svg = base.with_name(base.name + ".svg")
    import matplotlib

    # no font hinting (FreeType's auto-hinter was a sixth of the PNG's drawing time)
    from withme.io.files import atomic_path

    with matplotlib.rc_context({"text.hinting": "no_hinting"}), atomic_path(png, "figure") as tmp:
        fig.savefig(tmp, format="png", dpi=dpi, pil_kwargs={"compress_level": 1})
    # text as SVG text, not glyph paths: a tenth of the file and of the time
    with matplotlib.rc_context({"svg.fonttype": "none", "path.simplify": True}), \
            atomic_path(svg, "figure") as tmp:
        fig.savefig(tmp, format="svg")
    return png, svg
