"""The report's session figure (the paper's Fig. 7 and Fig. 8 on one time axis), drawn
directly from the arrays as SVG and as PNG, without matplotlib.

One layout (:func:`session_canvas`) in pixels of a 100 dpi figure, the shapes it holds
(rectangles, polylines, lines, text) written by two small writers: :meth:`Canvas.svg`
(text, one ``<path>`` per bar row) and :meth:`Canvas.png` (Pillow, drawn at twice the size
and reduced: anti-aliased). The panels, top to bottom, as :func:`withme.report.plots.plot_session`
draws them with matplotlib (which stays the way to draw a session into one's own Axes):
the phase strip with its legend; the focus rows (one per target, then Other and Unknown),
shaded where a target is expected, the robot's estimate after the gaze-shift filter (upper
bar) and the coding (lower bar); the agreement strip (agree, disagree, not compared); the
sliding W at the window centres, in percent. Time runs left to right, in seconds in the
data, labelled ``min:s``. Drawing a session takes milliseconds, matplotlib took about
0.2 s per session and 0.3 s to import.

What the figure shows, apart from how it is drawn, has its one home here, and
:mod:`withme.report.plots` draws from it too: the size and margins (:data:`MARGINS`), the
panels' ratios (:func:`panel_ratios`, :func:`figure_height`), the title
(:func:`session_title`), the phase bands (:func:`phase_bands`), the focus rows and the
expected targets (:func:`focus_masks`, :func:`expected_masks`, :func:`true_runs`), the
legends (:func:`focus_legend`, :data:`AGREEMENT_STATES`) and the sliding W curves
(:func:`w_curves`, :data:`W_LIMITS`, :data:`W_TICKS`).
"""

from __future__ import annotations

import html
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from withme.data.timeline import OTHER, UNKNOWN, FocusTimeline, runs
from withme.evaluation.agreement import AGREE, DISAGREE, NOT_COMPARED, tick_agreement
from withme.evaluation.study import SessionResult

#: The Okabe-Ito palette (Okabe & Ito, *Color Universal Design*, 2008): told apart by
#: readers with any common colour-vision deficiency. The figures, the report and the
#: annotated video (withme.pipeline.draw) take their colours from it.
OKABE_ITO = {"orange": "#e69f00", "sky blue": "#56b4e9", "bluish green": "#009e73",
             "yellow": "#f0e442", "blue": "#0072b2", "vermillion": "#d55e00",
             "reddish purple": "#cc79a7", "black": "#000000"}
ROBOT_COLOR = OKABE_ITO["blue"]
CODING_COLOR = OKABE_ITO["orange"]
AGREE_COLOR = OKABE_ITO["bluish green"]
DISAGREE_COLOR = OKABE_ITO["vermillion"]
NOT_COMPARED_COLOR = "#c7c7c7"
#: light tints (mixed with 50-55 % white) of the palette, for backgrounds
EXPECTED_COLOR = "#f8f2a0"  # yellow
#: (the phases' tints leave yellow out: it is the expected targets' band)
PHASE_COLORS = ("#f4d48c", "#b3ddf5", "#8cd3c0", "#8cc0dc", "#ecb78c", "#e8c3d7")
TEXT_COLOR = "#222222"
GREY_TEXT = "#666666"
FONT_FAMILY = "DejaVu Sans, Verdana, Arial, sans-serif"
#: The figure's resolution (dots per inch) and width (inches, then pixels), and its margins
#: (fractions of the figure): the same in :mod:`withme.report.plots`, whose GridSpec takes
#: them as :data:`MARGINS`, so that both drawings have one layout.
DPI = 100
WIDTH_IN = 12.0
WIDTH = round(WIDTH_IN * DPI)
LEFT, RIGHT, TOP, BOTTOM, HSPACE = 0.11, 0.83, 0.86, 0.11, 0.35
MARGINS = {"left": LEFT, "right": RIGHT, "top": TOP, "bottom": BOTTOM, "hspace": HSPACE}
PT = DPI / 72  # pixels per point


@dataclass
class Canvas:
    """Shapes in pixels (origin top left), drawn in order.

    ``rects``: ``(color, x, y, w, h)`` arrays per group (one ``<path>`` each);
    ``lines``: ``(color, width, xs, ys)`` polylines; ``texts``: ``(x, y, text, size_px,
    anchor, color, rotate)`` with ``anchor`` two letters as Pillow's (``l``/``m``/``r``, then
    ``t``/``m``/``s``: top, middle, baseline); ``frames``: outlined rectangles.
    """

    width: int
    height: int
    items: list[tuple] = field(default_factory=list)

    def rects(self, color: str, x: np.ndarray, y: float | np.ndarray, w: np.ndarray,
              h: float | np.ndarray, label: str = "") -> None:
        """Rectangles ``[x, x + w) x [y, y + h)``, one group (``label`` names it, e.g.
        ``robot:A``; it is not drawn)."""
        x = np.asarray(x, dtype=float)
        if x.size:
            self.items.append(("rects", color, x, np.broadcast_to(y, x.shape).astype(float),
                               np.asarray(w, dtype=float),
                               np.broadcast_to(h, x.shape).astype(float), label))

    def group(self, label: str) -> list[tuple]:
        """The rectangle groups named ``label``."""
        return [i for i in self.items if i[0] == "rects" and i[-1] == label]

    def line(self, color: str, width: float, xs: np.ndarray, ys: np.ndarray) -> None:
        """A polyline; NaN in ``ys`` breaks it (as matplotlib does)."""
        xs, ys = np.asarray(xs, dtype=float), np.asarray(ys, dtype=float)
        ok = np.isfinite(ys)
        a, b, v = runs(ok)
        for s, e, good in zip(a, b, v, strict=True):
            if good and e - s >= 1:
                self.items.append(("line", color, width, xs[s:e], ys[s:e]))

    def text(self, x: float, y: float, text: str, size: float, anchor: str = "ls",
             color: str = TEXT_COLOR, rotate: bool = False) -> None:
        self.items.append(("text", x, y, text, size, anchor, color, rotate))

    def frame(self, x: float, y: float, w: float, h: float, color: str = "#000000") -> None:
        self.items.append(("frame", x, y, w, h, color))

    # -- writers ---------------------------------------------------------------------------
    def svg(self, standalone: bool = True) -> str:
        """The SVG document (``standalone``: with the XML declaration, for a file)."""
        out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{self.width}" '
               f'height="{self.height}" viewBox="0 0 {self.width} {self.height}" '
               f'font-family="{FONT_FAMILY}">',
               f'<rect width="{self.width}" height="{self.height}" fill="#ffffff"/>']
        if standalone:
            out.insert(0, '<?xml version="1.0" encoding="utf-8"?>')
        for item in self.items:
            kind = item[0]
            if kind == "rects":
                _, color, x, y, w, h, _label = item
                d = "".join(f"M{a:.2f} {b:.2f}h{c:.2f}v{e:.2f}h{-c:.2f}z" for a, b, c, e in
                            zip(x.tolist(), y.tolist(), w.tolist(), h.tolist(), strict=True))
                out.append(f'<path fill="{color}" d="{d}"/>')
            elif kind == "line":
                _, color, width, xs, ys = item
                pts = " ".join(f"{a:.2f},{b:.2f}" for a, b in zip(xs.tolist(), ys.tolist(),
                                                                  strict=True))
                out.append(f'<polyline fill="none" stroke="{color}" stroke-width="{width:.2f}" '
                           f'stroke-linejoin="round" stroke-linecap="round" points="{pts}"/>')
            elif kind == "frame":
                _, x0, y0, w0, h0, color = item
                out.append(f'<rect x="{x0:.2f}" y="{y0:.2f}" width="{w0:.2f}" '
                           f'height="{h0:.2f}" fill="none" stroke="{color}" '
                           'stroke-width="1"/>')
            else:
                _, x0, y0, text, size, anchor, color, rotate = item
                ha = {"l": "start", "m": "middle", "r": "end"}[anchor[0]]
                va = {"t": "hanging", "m": "central", "s": "alphabetic"}[anchor[1]]
                rot = f' transform="rotate(-90 {x0:.2f} {y0:.2f})"' if rotate else ""
                out.append(f'<text x="{x0:.2f}" y="{y0:.2f}" font-size="{size:.1f}" '
                           f'fill="{color}" text-anchor="{ha}" dominant-baseline="{va}"{rot}>'
                           f"{html.escape(text, quote=False)}</text>")
        out.append("</svg>")
        return "\n".join(out) + "\n"

    def png(self, path: str | Path, scale: int = 2) -> Path:
        """Write a PNG (drawn ``scale`` times larger, then reduced: anti-aliased edges)."""
        from PIL import Image, ImageDraw

        s = scale
        img = Image.new("RGB", (self.width * s, self.height * s), "#ffffff")
        draw = ImageDraw.Draw(img)
        for item in self.items:
            kind = item[0]
            if kind == "rects":
                _, color, x, y, w, h, _label = item
                x0, y0 = x * s, y * s
                x1, y1 = np.maximum(x0 + w * s - 1, x0), np.maximum(y0 + h * s - 1, y0)
                for box in np.stack([x0, y0, x1, y1], axis=1).tolist():
                    draw.rectangle(box, fill=color)
            elif kind == "line":
                _, color, width, xs, ys = item
                pts = np.stack([xs * s, ys * s], axis=1).ravel().tolist()
                if len(pts) >= 4:
                    draw.line(pts, fill=color, width=max(1, round(width * s)), joint="curve")
            elif kind == "frame":
                _, x0, y0, w0, h0, color = item
                draw.rectangle([x0 * s, y0 * s, (x0 + w0) * s, (y0 + h0) * s], outline=color,
                               width=s)
            else:
                _, x0, y0, text, size, anchor, color, rotate = item
                font = _font(size * s)
                if not rotate:
                    draw.text((x0 * s, y0 * s), text, fill=color, font=font, anchor=anchor)
                    continue
                box = [math.floor(v) for v in draw.textbbox((0, 0), text, font=font,
                                                             anchor=anchor)]
                w, h = box[2] - box[0], box[3] - box[1]
                tile = Image.new("L", (w + 2, h + 2), 0)
                ImageDraw.Draw(tile).text((1 - box[0], 1 - box[1]), text, fill=255,
                                          font=font, anchor=anchor)
                tile = tile.rotate(90, expand=True)
                # the anchor point of the unrotated text, after the rotation
                ax, ay = 1 - box[0], 1 - box[1]
                px, py = ay, tile.height - ax
                img.paste(Image.new("RGB", tile.size, color),
                          (round(x0 * s - px), round(y0 * s - py)), tile)
        img = img.reduce(s)
        from withme.io.files import atomic_path

        p = Path(path)
        with atomic_path(p, "figure") as tmp:
            img.save(tmp, format="PNG", compress_level=1)
        return p


_FONTS: dict[int, Any] = {}


def _font(size_px: float) -> Any:
    """DejaVu Sans (shipped with matplotlib, where installed) at ``size_px``; Pillow's own
    scalable default font when it is not found."""
    from PIL import ImageFont

    key = round(size_px)
    if key not in _FONTS:
        path = _dejavu()
        _FONTS[key] = (ImageFont.truetype(str(path), key) if path is not None
                       else ImageFont.load_default(key))
    return _FONTS[key]


def _dejavu() -> Path | None:
    import importlib.util

    spec = importlib.util.find_spec("matplotlib")
    for root in (spec.submodule_search_locations or []) if spec else []:
        path = Path(root) / "mpl-data" / "fonts" / "ttf" / "DejaVuSans.ttf"
        if path.is_file():
            return path
    return None


# -- what the session figure shows (both drawings: this one and withme.report.plots) -------
OTHER_ROW = "Other"
UNKNOWN_ROW = "Unknown"
#: The sliding W panel: its y range and ticks (percent), and the time axis's label.
W_LIMITS = (-3.0, 103.0)
W_TICKS = (0, 25, 50, 75, 100)
TIME_LABEL = "time (min:s); W at the window centre"
#: The agreement strip's states, per tick: state, colour, name (in the legend too).
AGREEMENT_STATES = ((AGREE, AGREE_COLOR, "agree"), (DISAGREE, DISAGREE_COLOR, "disagree"),
                    (NOT_COMPARED, NOT_COMPARED_COLOR, "not compared"))
#: Most columns of the phases' legend, and what the strip says when no phase occurs.
PHASE_LEGEND_COLUMNS = 4
NO_PHASE = "no phase"


def format_percent(value: float) -> str:
    """A fraction as a percentage with one decimal, e.g. ``37.5 %``; NaN as n/a."""
    return "n/a" if math.isnan(value) else f"{100 * value:.1f} %"


def format_time(x: float, _pos: object = None) -> str:
    """Seconds as ``min:s`` (rounded to the second)."""
    sign = "-" if x < 0 else ""
    total = round(abs(float(x)))
    return f"{sign}{total // 60}:{total % 60:02d}"


def time_step(duration: float, max_ticks: int = 12) -> float:
    """A round tick spacing (s): the smallest of 1 s ... 1 h giving at most ``max_ticks``."""
    for step in (1, 2, 5, 10, 15, 30, 60, 120, 300, 600, 900, 1200, 1800, 3600):
        if duration / step <= max_ticks:
            return float(step)
    return float(3600 * math.ceil(duration / 3600 / max_ticks))


def true_runs(mask: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """First and end (exclusive) tick of each run of True in a per-tick boolean mask."""
    a, b, v = runs(np.asarray(mask, dtype=bool))
    keep = v.astype(bool)
    return a[keep], b[keep]


def focus_masks(focus: FocusTimeline) -> list[tuple[str, np.ndarray]]:
    """Row name and per-tick mask: each target, then Other and Unknown."""
    rows = [(t, focus.in_focus(t)) for t in focus.targets]
    rows.append((OTHER_ROW, np.asarray(focus.codes == OTHER)))
    rows.append((UNKNOWN_ROW, np.asarray(focus.codes == UNKNOWN)))
    return rows


def expected_masks(expected: ArrayLike, targets: Sequence[str]) -> list[np.ndarray]:
    """Per target (in order), the per-tick mask of its being expected (``expected``: the
    bitmask of expected targets per tick)."""
    e = np.asarray(expected, dtype=np.int64)
    return [(e & (1 << k)) != 0 for k in range(len(targets))]


def panel_ratios(result: SessionResult) -> list[float]:
    """Height ratios of the panels: phase strip, focus rows (one per target, then Other and
    Unknown), the agreement strip (only with a coding), sliding W."""
    rows = len(result.robot.targets) + 2
    return [0.45, rows, 0.6, 3.0] if result.coding is not None else [0.45, rows, 3.0]


def figure_height(result: SessionResult) -> float:
    """The figure's height (inches): 0.3 per focus row, 0.4 for the agreement strip."""
    rows = len(result.robot.targets) + 2
    return 3.4 + 0.3 * rows + (0.4 if result.coding is not None else 0)


def session_title(result: SessionResult) -> str:
    """The figure's title: the session's name, agreement, kappa and sliding-W correlation."""
    if result.coding is None:
        return f"{result.name}: focus and with-me-ness estimated by the robot (no coding)"
    return (f"{result.name}: robot vs coding, agreement {format_percent(result.agreement)}, "
            f"κ = {result.kappa:.2f}; sliding W {result.sliding_r}")


@dataclass(frozen=True)
class PhaseBand:
    """One phase's runs in the phase strip: ticks ``[first, end)``, colour, legend label."""

    index: int
    name: str
    color: str
    label: str
    first: np.ndarray
    end: np.ndarray


def phase_bands(result: SessionResult) -> list[PhaseBand]:
    """The phases that occur, in the phase table's order, each with its colour (the phases'
    tints) and its legend label (``(nothing expected)`` for a phase that expects nothing)."""
    phases = result.phases
    a, b, v = runs(phases.codes)
    bands = []
    for k, name in enumerate(phases.phases):
        keep = v == k
        if not keep.any():
            continue
        nothing = not np.any(result.expected[phases.codes == k])
        bands.append(PhaseBand(k, name, PHASE_COLORS[k % len(PHASE_COLORS)],
                               f"{name} (nothing expected)" if nothing else name,
                               a[keep], b[keep]))
    return bands


def focus_legend(coded: bool, expected: bool = True,
                 agreement: bool = False) -> list[tuple[str, str]]:
    """``(colour, label)`` of the focus panel's legend: robot, coding (``coded``), expected
    (``expected``), then the agreement strip's states (``agreement``)."""
    entries = [(ROBOT_COLOR, "robot (filtered)")]
    if coded:
        entries.append((CODING_COLOR, "coding"))
    if expected:
        entries.append((EXPECTED_COLOR, "expected"))
    if agreement:
        entries += [(color, name) for _state, color, name in AGREEMENT_STATES]
    return entries


def w_curves(result: SessionResult) -> list[tuple[str, str, np.ndarray, np.ndarray]]:
    """The sliding W curves, the coding's (if any) then the robot's: ``(colour, label, t,
    w)`` with ``t`` the window centres (s) and ``w`` in percent; the label holds the
    session's overall W."""
    half = result.sliding_robot.window / 2
    curves = []
    if result.sliding_truth is not None:
        s = result.sliding_truth
        curves.append((CODING_COLOR, f"coding (W = {format_percent(result.withmeness_truth)})",
                       s.t + half, 100 * s.w))
    s = result.sliding_robot
    curves.append((ROBOT_COLOR, f"robot (W = {format_percent(result.withmeness_robot)})",
                   s.t + half, 100 * s.w))
    return curves


def w_label(window: float) -> str:
    """The sliding W panel's y label (``window`` in seconds)."""
    return f"W, {window:g} s window (%)"


def too_short_text(window: float) -> str:
    """What the sliding W panel says for a session shorter than one window (s)."""
    return f"session shorter than one {window:g} s window"


# -- the session figure, drawn ----------------------------------------------------------
def _panels(height: float, ratios: list[float]) -> list[tuple[float, float]]:
    """``(top, height)`` in pixels of each panel, as a matplotlib GridSpec lays them out."""
    n = len(ratios)
    avail = (TOP - BOTTOM) * height
    cell = avail / (n + HSPACE * (n - 1))
    total = sum(ratios)
    out, y = [], (1 - TOP) * height
    for r in ratios:
        h = cell * n * r / total
        out.append((y, h))
        y += h + HSPACE * cell
    return out


def session_canvas(result: SessionResult) -> Canvas:
    """The figure of one session (see the module docstring), in pixels."""
    robot, coding = result.robot, result.coding
    nrows = len(robot.targets) + 2
    coded = coding is not None
    height = round(DPI * figure_height(result))
    c = Canvas(WIDTH, height)
    x0, x1 = LEFT * WIDTH, RIGHT * WIDTH
    t0, t1 = robot.start, robot.end
    span = (t1 - t0) or 1.0
    scale = (x1 - x0) / span

    def px(t: np.ndarray | float) -> np.ndarray:
        return x0 + (np.asarray(t, dtype=float) - t0) * scale

    def bars(tick_runs: tuple[np.ndarray, np.ndarray], y: float, h: float, color: str,
             label: str) -> None:
        a, b = tick_runs
        c.rects(color, px(t0 + a * robot.dt), y, (b - a) * robot.dt * scale, h, label)

    panels = _panels(height, panel_ratios(result))
    small, tick, legend = 8 * PT, 10 * PT, 9 * PT
    legend_x = x1 + 0.01 * WIDTH

    def legend_rows(entries: list[tuple[str, str, str]], top: float, size: float) -> None:
        """Entries ``(kind, color, label)`` (kind ``patch`` or ``line``), one per row."""
        step = size * 1.5
        for k, (kind, color, label) in enumerate(entries):
            yc = top + step * (k + 0.5)
            if kind == "patch":
                c.rects(color, np.array([legend_x]), yc - size * 0.35, np.array([2 * size]),
                        size * 0.7, "legend")
            else:
                c.line(color, 1.3 * PT, np.array([legend_x, legend_x + 2 * size]),
                       np.array([yc, yc]))
            c.text(legend_x + 2.6 * size, yc, label, size, "lm")

    c.text(WIDTH / 2, 0.02 * height, session_title(result), 11 * PT, "mt")

    # phase strip, its legend above it
    top, h = panels[0]
    entries = []
    for band in phase_bands(result):
        bars((band.first, band.end), top, h, band.color, f"phase:{band.name}")
        entries.append((band.color, band.label))
    if not entries:
        c.text((x0 + x1) / 2, top + h / 2, NO_PHASE, small, "mm", GREY_TEXT)
    ncol = min(len(entries), PHASE_LEGEND_COLUMNS) or 1
    col_w = (x1 - x0) / ncol
    lines = math.ceil(len(entries) / ncol)
    for k, (color, label) in enumerate(entries):
        row, col = divmod(k, ncol)
        yc = top - 4 - small * 1.45 * (lines - row - 0.5)
        xl = x0 + col * col_w
        c.rects(color, np.array([xl]), yc - small * 0.35, np.array([2 * small]), small * 0.7,
                "legend")
        c.text(xl + 2.6 * small, yc, label, small, "lm")
    c.frame(x0, top, x1 - x0, h)
    c.text(x0 - 5, top + h / 2, "phase", tick, "rm")

    # focus rows
    top, h = panels[1]
    row_h = h / nrows
    for k, mask in enumerate(expected_masks(result.expected, robot.targets)):
        bars(true_runs(mask), top + row_h * (k + 0.02), row_h * 0.96, EXPECTED_COLOR,
             f"expected:{robot.targets[k]}")
    for k in range(nrows - 1):
        yk = top + row_h * (k + 1)
        c.line("#e0e0e0", 0.6 * PT, np.array([x0, x1]), np.array([yk, yk]))
    robot_rows = focus_masks(robot)
    coding_rows = focus_masks(coding) if coding is not None else None
    for k, (name, mask) in enumerate(robot_rows):
        yk = top + row_h * k
        if coding_rows is None:
            bars(true_runs(mask), yk + row_h * 0.2, row_h * 0.6, ROBOT_COLOR, f"robot:{name}")
        else:
            bars(true_runs(mask), yk + row_h * 0.12, row_h * 0.34, ROBOT_COLOR, f"robot:{name}")
            bars(true_runs(coding_rows[k][1]), yk + row_h * 0.54, row_h * 0.34, CODING_COLOR,
                 f"coding:{name}")
        c.text(x0 - 5, yk + row_h / 2, name, tick, "rm")
    c.frame(x0, top, x1 - x0, h)
    legend_rows([("patch", color, label) for color, label in
                 focus_legend(coded, expected=True, agreement=coded)], top, legend)

    # agreement strip
    if coding is not None:
        top, h = panels[2]
        states = tick_agreement(robot, coding)
        a, b, v = runs(states)
        for state, color, name in AGREEMENT_STATES:
            keep = v == state
            bars((a[keep], b[keep]), top, h, color, f"strip:{name}")
        c.frame(x0, top, x1 - x0, h)
        c.text(x0 - 5, top + h / 2, "agreement", tick, "rm")

    # sliding W
    top, h = panels[-1]
    lo, hi = W_LIMITS

    def py(w: np.ndarray | float) -> np.ndarray:
        return top + (hi - np.asarray(w, dtype=float)) / (hi - lo) * h

    for w in W_TICKS:
        yw = float(py(w))
        c.line("#e8e8e8", 0.6 * PT, np.array([x0, x1]), np.array([yw, yw]))
        c.line("#000000", 0.8 * PT, np.array([x0 - 3.5 * PT, x0]), np.array([yw, yw]))
        c.text(x0 - 5 * PT, yw, str(w), tick, "rm")
    s = result.sliding_robot
    w_legend = []
    for color, label, t, wc in w_curves(result):
        c.line(color, 1.3 * PT, px(t), py(wc))
        w_legend.append(("line", color, label))
    if len(s) == 0:
        c.text((x0 + x1) / 2, top + h / 2, too_short_text(s.window), tick, "mm", GREY_TEXT)
    c.frame(x0, top, x1 - x0, h)
    legend_rows(w_legend, top, legend)
    c.text(x0 - 0.06 * WIDTH, top + h / 2, w_label(s.window), legend, "mm", rotate=True)
    # the time axis
    step = time_step(span)
    first = math.ceil(t0 / step - 1e-9) * step
    for t in np.arange(first, t1 + 1e-9, step):
        xt = float(px(t))
        c.line("#000000", 0.8 * PT, np.array([xt, xt]), np.array([top + h, top + h + 3.5 * PT]))
        c.text(xt, top + h + 5 * PT, format_time(t), tick, "mt")
    c.text((x0 + x1) / 2, top + h + 5 * PT + tick * 1.5, TIME_LABEL, tick, "mt")
    return c


def write_session_figure(result: SessionResult, base: str | Path,
                         png: bool = True) -> tuple[Canvas, list[Path]]:
    """Write ``base.svg`` (and ``base.png``); the canvas (for inline SVG) and the files."""
    b = Path(base)
    b.parent.mkdir(parents=True, exist_ok=True)
    canvas = session_canvas(result)
    svg = b.with_name(b.name + ".svg")
    from withme.io.files import write_text_atomic

    write_text_atomic(svg, canvas.svg(), "figure")
    files = [svg]
    if png:
        files.insert(0, canvas.png(b.with_name(b.name + ".png")))
    return canvas, files
