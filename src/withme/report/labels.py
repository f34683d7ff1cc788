"""Placing text labels on a figure so that they stay inside it and do not overlap.

Coordinates are pixels of the image: x to the right, y down, the origin at the image's
top-left corner. A box is ``(x0, y0, x1, y1)`` with ``x0 <= x1`` and ``y0 <= y1``; two boxes
*intersect* when their interiors do (boxes that only touch along an edge do not).

:func:`place_labels` is greedy: labels are taken by priority (highest first, ties in the
given order) and each takes the first free position among candidates around its anchor:
the eight positions of cartographic practice (above-right, above-left, below-right,
below-left, right, left, above, below) at growing distances, then the free position nearest
to the anchor on a grid over the whole image (searched in windows growing around the
anchor). A label that ends up away from its anchor gets a leader line (from the anchor to
the nearest point of its box). When no free position exists, the label takes the in-bounds
position that overlaps least and is marked ``clear=False``. Pure NumPy: usable by OpenCV
and Matplotlib drawing alike.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from withme.errors import WithmeError

BoxTuple = tuple[float, float, float, float]

#: The candidate directions around an anchor, in order of preference (x right, y down).
DIRECTIONS: tuple[tuple[int, int], ...] = (
    (1, -1), (-1, -1), (1, 1), (-1, 1), (1, 0), (-1, 0), (0, -1), (0, 1),
)
#: Distances of the candidate rings, as multiples of ``gap``.
RINGS: tuple[float, ...] = (1.0, 2.0, 4.0, 8.0, 16.0)


@dataclass(frozen=True)
class Placement:
    """Where one label went.

    ``box``: its text box ``(x0, y0, x1, y1)`` in pixels; ``anchor``: the point it labels;
    ``leader``: the end of a leader line on the box's border (the line runs from ``anchor``
    to it) when the label was moved away from its anchor, else ``None``; ``clear``: the box
    lies inside the bounds and intersects no other label and no obstacle.
    """

    box: BoxTuple
    anchor: tuple[float, float]
    leader: tuple[float, float] | None
    clear: bool

    @property
    def origin(self) -> tuple[float, float]:
        """The box's top-left corner (x0, y0), pixels."""
        return self.box[0], self.box[1]


def image_bounds(width: float, height: float) -> BoxTuple:
    """The box of a ``width`` x ``height`` pixel image."""
    return 0.0, 0.0, float(width), float(height)


def boxes_intersect(a: Sequence[float], b: Sequence[float]) -> bool:
    """Whether the interiors of boxes ``a`` and ``b`` overlap."""
    return bool(a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3])


def box_inside(box: Sequence[float], bounds: Sequence[float]) -> bool:
    """Whether ``box`` lies within ``bounds`` (edges may touch)."""
    return bool(
        box[0] >= bounds[0] and box[1] >= bounds[1] and box[2] <= bounds[2]
        and box[3] <= bounds[3]
    )


def _as_boxes(boxes: Sequence[Sequence[float]], what: str) -> NDArray[np.float64]:
    arr = np.asarray(list(boxes), dtype=np.float64).reshape(-1, 4) if len(boxes) else np.zeros(
        (0, 4)
    )
    if not np.all(np.isfinite(arr)) or np.any(arr[:, 2] < arr[:, 0]) or np.any(
        arr[:, 3] < arr[:, 1]
    ):
        raise WithmeError(f"Expected {what} as finite (x0, y0, x1, y1) with x0<=x1, y0<=y1.")
    return arr


def _blocked(cands: NDArray[np.float64], taken: NDArray[np.float64]) -> NDArray[np.bool_]:
    """For candidate boxes (k, 4): whether each intersects any of ``taken`` (m, 4)."""
    if not len(taken):
        return np.zeros(len(cands), dtype=bool)
    c = cands[:, None, :]
    t = taken[None, :, :]
    hit = (c[..., 0] < t[..., 2]) & (t[..., 0] < c[..., 2]) & (c[..., 1] < t[..., 3]) & (
        t[..., 1] < c[..., 3]
    )
    return np.asarray(hit.any(axis=1))


def _overlap_area(cands: NDArray[np.float64], taken: NDArray[np.float64]) -> NDArray[np.float64]:
    if not len(taken):
        return np.zeros(len(cands))
    c = cands[:, None, :]
    t = taken[None, :, :]
    dx = np.clip(np.minimum(c[..., 2], t[..., 2]) - np.maximum(c[..., 0], t[..., 0]), 0, None)
    dy = np.clip(np.minimum(c[..., 3], t[..., 3]) - np.maximum(c[..., 1], t[..., 1]), 0, None)
    return np.asarray((dx * dy).sum(axis=1))


def _ring_candidates(
    ax: float, ay: float, w: float, h: float, gap: float
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Boxes (k, 4) around the anchor (the eight directions, ring by ring), and whether
    each is away from the anchor (beyond the first ring: it needs a leader line)."""
    boxes, away = [], []
    for ring, mult in enumerate(RINGS):
        d = gap * mult
        for dx, dy in DIRECTIONS:
            x0 = ax + d if dx > 0 else (ax - d - w if dx < 0 else ax - w / 2)
            y0 = ay + d if dy > 0 else (ay - d - h if dy < 0 else ay - h / 2)
            boxes.append((x0, y0, x0 + w, y0 + h))
            away.append(ring > 0)
    return np.asarray(boxes, dtype=np.float64), np.asarray(away, dtype=bool)


def _grid_candidates(
    ax: float, ay: float, w: float, h: float, bounds: NDArray[np.float64], step: float,
    reach: float = math.inf,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The in-bounds boxes on a grid of ``step`` pixels from the bounds' corner (plus the far
    edges) near enough to have their nearest point within ``reach`` of the anchor (all:
    ``inf``), with those distances (in grid order)."""
    x_hi, y_hi = bounds[2] - w, bounds[3] - h
    if x_hi < bounds[0] or y_hi < bounds[1]:
        return np.zeros((0, 4)), np.zeros(0)

    def axis(lo: float, hi: float, a: float, size: float) -> NDArray[np.float64]:
        first, last = lo, hi
        if math.isfinite(reach):  # the grid's own points between a - reach - size, a + reach
            first = max(lo, lo + math.floor((a - reach - size - lo) / step) * step)
            last = min(hi, a + reach)
        pts = np.arange(first, last + 1e-9, step) if last >= first else np.zeros(0)
        if hi <= last + 1e-9 and (not len(pts) or pts[-1] < hi - 1e-9):
            pts = np.append(pts, hi)
        return pts

    xs = axis(bounds[0], x_hi, ax, w)
    ys = axis(bounds[1], y_hi, ay, h)
    if not len(xs) or not len(ys):
        return np.zeros((0, 4)), np.zeros(0)
    gx, gy = np.meshgrid(xs, ys)
    x0, y0 = gx.ravel(), gy.ravel()
    cx = np.clip(ax, x0, x0 + w)  # nearest point of each box to the anchor
    cy = np.clip(ay, y0, y0 + h)
    return np.column_stack([x0, y0, x0 + w, y0 + h]), np.hypot(cx - ax, cy - ay)


def _nearest_free(
    ax: float, ay: float, w: float, h: float, bounds: NDArray[np.float64], step: float,
    taken: NDArray[np.float64],
) -> NDArray[np.float64] | None:
    """The free grid box nearest to the anchor: searched in windows growing fourfold (a
    free box within a window's reach is the nearest of the whole grid), then everywhere."""
    outside = math.hypot(max(bounds[0] - ax, 0.0, ax - bounds[2]),
                         max(bounds[1] - ay, 0.0, ay - bounds[3]))
    reach = outside + 4.0 * (w + h + step)
    span = float(np.hypot(bounds[2] - bounds[0], bounds[3] - bounds[1]))
    far = float(np.hypot(max(abs(ax - bounds[0]), abs(ax - bounds[2])),
                         max(abs(ay - bounds[1]), abs(ay - bounds[3]))))
    while True:
        whole = reach >= far + span
        cands, dist = _grid_candidates(ax, ay, w, h, bounds, step,
                                       math.inf if whole else reach)
        if len(cands):
            ok = ~_blocked(cands, taken) & (dist <= reach)
            if ok.any():  # the nearest free box (the first of equals in grid order)
                return cands[int(np.argmin(np.where(ok, dist, np.inf)))]
        if whole:
            return None
        reach *= 4.0


def _leader(box: NDArray[np.float64], ax: float, ay: float) -> tuple[float, float]:
    return float(np.clip(ax, box[0], box[2])), float(np.clip(ay, box[1], box[3]))


def place_labels(
    anchors: Sequence[Sequence[float]],
    sizes: Sequence[Sequence[float]],
    bounds: Sequence[float],
    obstacles: Sequence[Sequence[float]] = (),
    *,
    priorities: Sequence[float] | None = None,
    gap: float = 4.0,
    grid: float | None = None,
) -> list[Placement]:
    """Place one text box per anchor; returns the placements in the order of ``anchors``.

    ``anchors``: (x, y) pixels of what each label names (may lie outside ``bounds``);
    ``sizes``: (w, h) pixels of each label's text box; ``bounds``: the image's box
    ``(x0, y0, x1, y1)`` (see :func:`image_bounds`); ``obstacles``: boxes no label may cover
    (faces, a legend, a panel); ``priorities``: higher is placed first (default: the given
    order); ``gap``: pixels between an anchor and its label's nearest corner on the first
    ring (later rings at 2, 4, 8, 16 times it); ``grid``: the step of the whole-image
    search, pixels (default: half the smallest label side, at least 2).

    Every label lies inside ``bounds`` and intersects no other label and no obstacle,
    whenever a free position exists on the candidates; otherwise ``clear`` is ``False``.
    """
    pts = np.asarray(list(anchors), dtype=np.float64).reshape(-1, 2)
    dims = np.asarray(list(sizes), dtype=np.float64).reshape(-1, 2)
    if len(pts) != len(dims):
        raise WithmeError(f"Expected one size per label anchor, but got {len(dims)} sizes "
                          f"for {len(pts)} anchors.")
    if not np.all(np.isfinite(pts)) or not np.all(np.isfinite(dims)) or np.any(dims < 0):
        raise WithmeError("Expected finite label anchors and non-negative finite sizes.")
    area = _as_boxes([bounds], "the bounds")[0]
    obst = _as_boxes(obstacles, "obstacle boxes")
    if priorities is not None and len(priorities) != len(pts):
        raise WithmeError(f"Expected one priority per label, but got {len(priorities)} "
                          f"for {len(pts)} labels.")
    prio = np.zeros(len(pts)) if priorities is None else -np.asarray(priorities, dtype=float)
    order = np.argsort(prio, kind="stable")
    step = grid if grid is not None else max(2.0, float(dims.min(initial=4.0)) / 2.0)
    if not (math.isfinite(step) and step > 0):
        raise WithmeError(f"Expected a positive label grid step, but got {grid}.")
    placed: list[NDArray[np.float64]] = []
    result: dict[int, Placement] = {}
    for i in order:
        ax, ay = float(pts[i, 0]), float(pts[i, 1])
        w, h = float(dims[i, 0]), float(dims[i, 1])
        taken = np.vstack([obst, *placed]) if placed else obst
        ring, away = _ring_candidates(ax, ay, w, h, gap)
        ok = ~_blocked(ring, taken) & (ring[:, 0] >= area[0]) & (ring[:, 1] >= area[1]) & (
            ring[:, 2] <= area[2]) & (ring[:, 3] <= area[3])
        box: NDArray[np.float64] | None = None
        moved = False
        if ok.any():
            k = int(np.argmax(ok))
            box, moved = ring[k], bool(away[k])
        else:
            box = _nearest_free(ax, ay, w, h, area, step, taken)
            moved = box is not None
        clear = box is not None
        if box is None:  # no free place: the least overlapping in-bounds one
            cands, dist = _grid_candidates(ax, ay, w, h, area, step)
            if len(cands):  # the least overlap, the nearest of equals
                box = cands[int(np.lexsort((dist, _overlap_area(cands, taken)))[0])]
            else:  # the label is larger than the image: top-left, clipped by the drawer
                box = np.array([area[0], area[1], area[0] + w, area[1] + h])
            moved = True
        inside = bool(box[0] <= ax <= box[2] and box[1] <= ay <= box[3])
        nearest = _leader(box, ax, ay)
        far = math.hypot(nearest[0] - ax, nearest[1] - ay) > gap * 1.5 * math.sqrt(2)
        leader = nearest if (moved and far and not inside) else None
        placed.append(box[None, :])
        result[int(i)] = Placement(
            box=(float(box[0]), float(box[1]), float(box[2]), float(box[3])),
            anchor=(ax, ay), leader=leader, clear=clear,
        )
    return [result[i] for i in range(len(pts))]
