"""Figures of a scene check, and the label layer of every scene figure (matplotlib).

Labels are placed by :func:`withme.report.labels.place_labels` in the figure's pixels (y down), at
the figure's own dpi: a PNG saved with :func:`save_png` has them exactly where they were
placed. Each drawn label is kept in a :class:`LabelLayer` (the panel's box and the
placements), so that a test can check that they stay inside the panel and apart.

:func:`angular_map`: one person's head (and gaze) directions as a density on pan and tilt
(degrees, the person frame of :mod:`withme.attention.eyehead`: 0 = horizontally toward the
camera, pan + toward the person's left, tilt + up), each target's direction (a cross) and
the edge of its tolerance (the model's tolerance plus its angular radius: the directions a
gaze may take to count as on it).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from withme.report.labels import Placement, place_labels

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from withme.fitting.check import PersonCheck, SceneCheck

FloatArray = NDArray[np.float64]
LABEL_FONT = 8.0
LABEL_PAD = 2.0  # pixels of background around a label's text


@dataclass
class LabelLayer:
    """The labels drawn on one panel: its box ``bounds`` (x0, y0, x1, y1; figure pixels,
    y down), the texts and their placements."""

    panel: str
    bounds: tuple[float, float, float, float]
    texts: list[str] = field(default_factory=list)
    placements: list[Placement] = field(default_factory=list)


def new_figure(width: float, height: float, dpi: int = 100) -> Figure:
    """A matplotlib figure of ``width`` x ``height`` pixels with an Agg canvas (no pyplot)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width / dpi, height / dpi), dpi=dpi)
    FigureCanvasAgg(fig)
    return fig


def save_png(fig: Figure, path: str | Path) -> Path:
    """The figure as a PNG at its own dpi (labels where they were placed)."""
    import matplotlib

    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    with matplotlib.rc_context({"text.hinting": "no_hinting"}):
        fig.savefig(p, format="png", dpi=fig.dpi, pil_kwargs={"compress_level": 1})
    return p


def panel_bounds(ax: Axes) -> tuple[float, float, float, float]:
    """The axes' box in figure pixels, y down (after its aspect is applied)."""
    ax.apply_aspect()
    fig = ax.figure
    h = fig.bbox.height
    b = ax.get_window_extent(fig.canvas.get_renderer())  # type: ignore[attr-defined]
    return float(b.x0), float(h - b.y1), float(b.x1), float(h - b.y0)


def to_pixels(ax: Axes, xy: FloatArray) -> FloatArray:
    """Data points (n, 2) of ``ax`` in figure pixels, y down."""
    ax.apply_aspect()
    p = ax.transData.transform(np.asarray(xy, dtype=np.float64).reshape(-1, 2))
    p[:, 1] = ax.figure.bbox.height - p[:, 1]
    return np.asarray(p, dtype=np.float64)


def draw_labels(
    ax: Axes,
    panel: str,
    anchors_px: Sequence[Sequence[float]],
    texts: Sequence[str],
    colours: Sequence[str],
    obstacles_px: Sequence[Sequence[float]] = (),
    priorities: Sequence[float] | None = None,
    fontsize: float = LABEL_FONT,
) -> LabelLayer:
    """Place and draw labels on ``ax`` (anchors in figure pixels, y down): each text on a
    light box, with a leader line when moved off its anchor. Returns the layer."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Rectangle
    from matplotlib.transforms import IdentityTransform

    fig = ax.figure
    bounds = panel_bounds(ax)
    layer = LabelLayer(panel, bounds, list(texts))
    if not texts:
        return layer
    renderer = fig.canvas.get_renderer()  # type: ignore[attr-defined]
    sizes = []
    for text in texts:
        probe = fig.text(0, 0, text, fontsize=fontsize)
        b = probe.get_window_extent(renderer)
        probe.remove()
        sizes.append((b.width + 2 * LABEL_PAD, b.height + 2 * LABEL_PAD))
    layer.placements = place_labels(anchors_px, sizes, bounds, obstacles_px,
                                    priorities=priorities)
    h = fig.bbox.height
    ident = IdentityTransform()
    for text, colour, pl in zip(texts, colours, layer.placements, strict=True):
        x0, y0, x1, y1 = pl.box
        if pl.leader is not None:
            fig.add_artist(Line2D([pl.anchor[0], pl.leader[0]], [h - pl.anchor[1],
                                  h - pl.leader[1]], transform=ident, color=colour, lw=0.7,
                                  alpha=0.8))
        fig.add_artist(Rectangle((x0, h - y1), x1 - x0, y1 - y0, transform=ident,
                                 facecolor="white", edgecolor=colour, lw=0.6, alpha=0.85))
        fig.text(x0 + LABEL_PAD, h - y1 + LABEL_PAD, text, fontsize=fontsize, color="black",
                 transform=ident, ha="left", va="bottom")
    return layer


def cone_edge(centre: FloatArray, radius_deg: float, frame: FloatArray,
              n: int = 90) -> FloatArray:
    """Pan and tilt (n, 2; degrees, pan unwrapped around the centre's) of the directions
    ``radius_deg`` away from the unit optical direction ``centre``, in person ``frame``."""
    from withme.attention.eyehead import pan_tilt

    c = np.asarray(centre, dtype=np.float64) / np.linalg.norm(centre)
    a = np.cross(c, [0.0, 0.0, 1.0] if abs(c[2]) < 0.9 else [1.0, 0.0, 0.0])
    a /= np.linalg.norm(a)
    b = np.cross(c, a)
    rho = math.radians(min(radius_deg, 179.0))
    phi = np.linspace(0, 2 * math.pi, n)
    dirs = math.cos(rho) * c + math.sin(rho) * (np.cos(phi)[:, None] * a
                                                 + np.sin(phi)[:, None] * b)
    pt = pan_tilt(dirs, frame)
    p0 = float(pan_tilt(c, frame)[0])
    pt[:, 0] = p0 + (pt[:, 0] - p0 + 180.0) % 360.0 - 180.0
    return np.asarray(pt, dtype=np.float64)


def angular_map(check: SceneCheck, person: PersonCheck,
                size: tuple[int, int] = (1000, 700)) -> tuple[Figure, list[LabelLayer]]:
    """One person's angular map (see the module docstring) and its label layer."""
    from withme.attention.eyehead import direction

    fig = new_figure(*size)
    ax = fig.add_axes((0.08, 0.1, 0.6, 0.78))
    cax = fig.add_axes((0.70, 0.1, 0.015, 0.78))
    head = person.head
    pans = [head[:, 0]]
    tilts = [head[:, 1]]
    for name, (p, t) in [*person.targets.items(), *person.people.items()]:
        r = person.tolerance.get(name, person.people_tolerance.get(name, 0.0))
        pans.append(np.array([p - r, p + r]))
        tilts.append(np.array([t - r, t + r]))
    lo_p = max(-180.0, float(np.nanmin(np.concatenate(pans))) - 5)
    hi_p = min(180.0, float(np.nanmax(np.concatenate(pans))) + 5)
    lo_t = max(-90.0, float(np.nanmin(np.concatenate(tilts))) - 5)
    hi_t = min(90.0, float(np.nanmax(np.concatenate(tilts))) + 5)
    bins = (np.arange(lo_p, hi_p + 2, 2.0), np.arange(lo_t, hi_t + 2, 2.0))
    hist, xe, ye = np.histogram2d(head[:, 0], head[:, 1], bins=bins)
    share = hist / max(1, len(head))
    masked = np.ma.masked_where(share <= 0, share)
    from matplotlib.colors import PowerNorm

    mesh = ax.pcolormesh(xe, ye, masked.T, cmap="Blues", shading="flat",
                         norm=PowerNorm(0.5, vmin=0.0, vmax=max(float(share.max()), 1e-9)))
    cb = fig.colorbar(mesh, cax=cax)
    cb.set_label("share of rows per 2-degree cell (head; square-root scale)", fontsize=8)
    cb.ax.tick_params(labelsize=7)
    if person.gaze is not None:
        g, _, _ = np.histogram2d(person.gaze[:, 0], person.gaze[:, 1], bins=bins)
        levels = np.unique(np.quantile(g[g > 0], [0.5, 0.9])) if g.max() > 0 else np.zeros(0)
        if len(levels) and min(g.shape) >= 2:
            ax.contour((xe[:-1] + xe[1:]) / 2, (ye[:-1] + ye[1:]) / 2, g.T,
                       levels=levels, colors="darkorange", linewidths=0.8)
    anchors, texts, colours = [], [], []
    for name, (p, t) in person.targets.items():
        edge = cone_edge(direction((p, t), person.frame), person.tolerance[name], person.frame)
        focus = next((tc.focus_by_person.get(person.name, math.nan) for tc in check.targets
                      if tc.name == name), math.nan)
        colour = "tab:green" if focus > 0.5 else "tab:red" if focus == 0 else "tab:olive"
        breaks = np.flatnonzero(np.abs(np.diff(edge[:, 0])) > 90) + 1  # across a pole
        for piece in np.split(edge, breaks):
            ax.plot(piece[:, 0], piece[:, 1], color=colour, lw=1.0)
        ax.plot([p], [t], marker="+", color=colour, ms=10, mew=1.5)
        anchors.append((p, t))
        texts.append(f"{name} ({100 * focus:.0f} % in focus)")
        colours.append(colour)
    for name, (p, t) in person.people.items():  # the other people: targets too
        centre = direction((p, t), person.frame)
        edge = cone_edge(centre, person.people_tolerance[name], person.frame)
        breaks = np.flatnonzero(np.abs(np.diff(edge[:, 0])) > 90) + 1
        for piece in np.split(edge, breaks):
            ax.plot(piece[:, 0], piece[:, 1], color="tab:purple", lw=1.0, ls="--")
        ax.plot([p], [t], marker="x", color="tab:purple", ms=8, mew=1.5)
        anchors.append((p, t))
        texts.append(f"{name} (a person)")
        colours.append("tab:purple")
    ax.set_xlim(lo_p, hi_p)
    ax.set_ylim(lo_t, hi_t)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("pan, degrees (0: toward the camera; +: the person's left)", fontsize=8)
    ax.set_ylabel("tilt, degrees (+: up)", fontsize=8)
    ax.tick_params(labelsize=7)
    ax.grid(True, color="#dddddd", lw=0.5)
    ax.set_title(f"{person.name}: where the head points ({person.rows} rows, model "
                 f"{check.model})\n{100 * person.outside:.0f} % of the {person.uses} "
                 "directions miss every target", fontsize=9)
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], color="tab:blue", lw=6, alpha=0.6, label="head directions"),
               Line2D([], [], color="tab:green", marker="+", lw=1,
                      label="target, its tolerance's edge\n(in focus > 50 %)"),
               Line2D([], [], color="tab:olive", marker="+", lw=1,
                      label="target in focus 0-50 %"),
               Line2D([], [], color="tab:red", marker="+", lw=1, label="target never in focus"),
               Line2D([], [], color="tab:purple", marker="x", lw=1, ls="--",
                      label="another person (median),\nthe default tolerance")]
    if person.gaze is not None:
        handles.insert(1, Line2D([], [], color="darkorange", lw=0.8,
                                 label="gaze directions\n(50 %, 90 % of peak)"))
    fig.legend(handles=handles, loc="upper left", bbox_to_anchor=(0.79, 0.88), fontsize=7,
               frameon=False)
    px = to_pixels(ax, np.array(anchors, dtype=np.float64).reshape(-1, 2))
    layer = draw_labels(ax, "angular map", px.tolist(), texts, colours)
    return fig, [layer]


def write_check_figures(
    check: SceneCheck, folder: str | Path
) -> list[tuple[Path, list[LabelLayer]]]:
    """``scene_check_<person>.png`` per person in ``folder``; the files and label layers."""
    out = []
    for person in check.persons:
        fig, layers = angular_map(check, person)
        safe = "".join(c if c.isalnum() or c in "-_" else "_" for c in person.name)
        out.append((save_png(fig, Path(folder) / f"scene_check_{safe}.png"), layers))
    return out
