"""The field of attention: a cone along the face's x axis, and the focus it gives.

A head pose ``T_camera_face`` (face frame: origin at the sellion, x forward, y left, z up;
metres) and a :class:`~withme.geometry.scene.SceneView` (targets in the camera's optical frame) give
the targets in focus. A target at ``(X, Y, Z)`` in the face frame is in the field of
attention of aperture ``fov`` when ``sqrt(Y^2 + Z^2) < tan(fov / 2) * X`` (the paper's test,
with ``X > 0``); equivalently when its angle to the cone's axis is below ``fov / 2``.

Beyond the paper:

* a target with a size is in focus when the cone meets it: a :class:`~withme.geometry.scene.Sphere`
  when ``angle < fov/2 + asin(r / d)`` (or the sellion is inside it), a
  :class:`~withme.geometry.scene.Box` when the cone meets the box (exact test: a corner inside the
  cone, the cone's axis through the box, or an edge crossing the cone);
* ``occlusion=True``: a target whose origin is hidden, along the line of sight from the
  sellion, by another sized target that is nearer is not in focus;
* the targets in focus are ranked by the angle of their origin to the cone's axis.

No face gives ``None`` (unknown); a face and no target gives an empty :class:`Focus` (other).
Only numpy: no image or file libraries.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from withme.defaults import DEFAULT_FOV
from withme.errors import ConfigurationError
from withme.geometry.scene import Box, SceneView, Shape, Sphere

FloatArray = NDArray[np.float64]



def check_fov(fov: float) -> float:
    """The aperture (full angle, degrees) if it lies in (0, 180)."""
    try:
        value = float(fov)
    except (TypeError, ValueError):
        raise ConfigurationError(
            f"Expected 'fov' between 0 and 180 degrees, but got {fov!r}."
        ) from None
    if not (math.isfinite(value) and 0.0 < value < 180.0):
        raise ConfigurationError(f"Expected 'fov' between 0 and 180 degrees, but got {fov!r}.")
    return value


@dataclass(frozen=True)
class Focus:
    """Targets in focus, nearest to the cone's axis first.

    ``targets`` are scene target names, ``labels`` their study labels, ``angles`` the
    angle (degrees) of each target's origin to the cone's axis. Empty = *other*.
    """

    targets: tuple[str, ...] = ()
    labels: tuple[str, ...] = ()
    angles: tuple[float, ...] = ()

    def __bool__(self) -> bool:
        return bool(self.targets)

    @property
    def first(self) -> str | None:
        """The label of the target nearest the axis (``None`` = other)."""
        return self.labels[0] if self.labels else None


def _rotation_translation(head: object) -> tuple[FloatArray, FloatArray]:
    """``(R, t)`` of ``T_camera_face`` from a Transform or a HeadPose-like object."""
    r = getattr(head, "rotation", None)
    t = getattr(head, "translation", None)
    if isinstance(r, np.ndarray) and isinstance(t, np.ndarray) and r.shape == (3, 3):
        return r, t.reshape(3)
    raise ConfigurationError(
        f"Expected a head pose (HeadPose or Transform), but got {type(head)!r}."
    )


def angles_to_axis(points_face: ArrayLike) -> FloatArray:
    """Angle (degrees, 0-180) of points (n, 3) of the face frame to its x axis."""
    p = np.asarray(points_face, dtype=np.float64).reshape(-1, 3)
    return np.degrees(np.arctan2(np.hypot(p[:, 1], p[:, 2]), p[:, 0]))


def cone_meets_sphere(centre: ArrayLike, radius: float, fov: float) -> bool:
    """Does the cone about +x (aperture ``fov`` degrees, apex at 0) meet the ball?"""
    x, y, z = (float(v) for v in np.asarray(centre, dtype=np.float64).reshape(3))
    d = math.sqrt(x * x + y * y + z * z)
    if d <= radius:
        return True
    theta = math.atan2(math.hypot(y, z), x)
    return theta < math.radians(fov) / 2.0 + math.asin(radius / d)


#: The 12 edges of a box as pairs of corner indices (corner bits: x, y, z sign).
_EDGE_PAIRS: tuple[tuple[int, int], ...] = tuple(
    (i, j) for i in range(8) for j in range(i + 1, 8) if bin(i ^ j).count("1") == 1
)


def cone_meets_box(
    rotation: ArrayLike, centre: ArrayLike, half: ArrayLike, fov: float
) -> bool:
    """Does the cone about +x (apex at 0) meet the box ``centre + rotation @ [-h, h]``?

    ``rotation`` (3x3) and ``centre`` give the box frame in the cone's frame, ``half`` the
    half sizes (m). Exact: the apex is in the box, a corner is in the cone, the axis goes
    through the box, or an edge crosses the cone.
    """
    r = np.asarray(rotation, dtype=np.float64).reshape(3, 3)
    c = np.asarray(centre, dtype=np.float64).reshape(3)
    h = np.asarray(half, dtype=np.float64).reshape(3)
    if not cone_meets_sphere(c, math.sqrt(float(h @ h)), fov):
        return False  # not even the bounding sphere
    return _cone_meets_box(r, c, h, math.cos(math.radians(fov) / 2.0))


def _cone_meets_box(r: FloatArray, c: FloatArray, h: FloatArray, cos_half: float) -> bool:
    """The exact test of :func:`cone_meets_box`, in plain floats (a few dozen microseconds)."""
    rr, cc, hh = r.tolist(), c.tolist(), h.tolist()
    # the apex (the origin) in the box frame: -(R^T c)
    apex = [-(rr[0][k] * cc[0] + rr[1][k] * cc[1] + rr[2][k] * cc[2]) for k in range(3)]
    if abs(apex[0]) <= hh[0] and abs(apex[1]) <= hh[1] and abs(apex[2]) <= hh[2]:
        return True
    c2 = cos_half * cos_half
    ax = [[rr[i][k] * hh[k] for i in range(3)] for k in range(3)]  # half axes, cone frame
    corners = []
    for sx in (-1.0, 1.0):
        for sy in (-1.0, 1.0):
            for sz in (-1.0, 1.0):
                p = [cc[i] + sx * ax[0][i] + sy * ax[1][i] + sz * ax[2][i] for i in range(3)]
                if p[0] > 0 and p[0] * p[0] > c2 * (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]):
                    return True
                corners.append(p)
    # the axis ray (s >= 0) through the box: slab test in the box frame
    direction = rr[0]  # the cone's x axis in the box frame (row 0 of R = column 0 of R^T)
    lo, hi = 0.0, math.inf
    for k in range(3):
        if abs(direction[k]) < 1e-12:
            if abs(apex[k]) > hh[k]:
                lo, hi = 1.0, 0.0
                break
        else:
            s1 = (-hh[k] - apex[k]) / direction[k]
            s2 = (hh[k] - apex[k]) / direction[k]
            lo, hi = max(lo, min(s1, s2)), min(hi, max(s1, s2))
    if lo <= hi:
        return True
    # an edge crossing the cone: f(s) = (P.x)^2 - cos^2 |P|^2 > 0 with P.x > 0, s in (0, 1);
    # f is a parabola in s, concave (q2 < 0) when the edge can enter and leave the cone
    for i, j in _EDGE_PAIRS:
        a, b = corners[i], corners[j]
        d = [b[0] - a[0], b[1] - a[1], b[2] - a[2]]
        dd = d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
        q2 = d[0] * d[0] - c2 * dd
        if q2 >= 0:
            continue
        ad = a[0] * d[0] + a[1] * d[1] + a[2] * d[2]
        q1 = 2.0 * (a[0] * d[0] - c2 * ad)
        s = -q1 / (2.0 * q2)
        if 0 < s < 1:
            p = [a[0] + s * d[0], a[1] + s * d[1], a[2] + s * d[2]]
            if p[0] > 0 and p[0] * p[0] > c2 * (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]):
                return True
    return False


_CORNER_SIGNS = np.array([[sx, sy, sz] for sx in (-1.0, 1.0) for sy in (-1.0, 1.0)
                          for sz in (-1.0, 1.0)])


def _in_cone(p: FloatArray, c2: float) -> NDArray[np.bool_]:
    """Points (..., 3) strictly inside the cone about +x whose cos^2(half angle) is c2."""
    px = p[..., 0]
    return (px > 0) & (px * px > c2 * np.sum(p * p, axis=-1))


def _cones_meet_boxes(
    r: FloatArray, c: FloatArray, h: FloatArray, cos_half: float
) -> NDArray[np.bool_]:
    """:func:`_cone_meets_box` for many boxes at once (numpy): ``r`` (k, 3, 3) box -> cone
    rotations, ``c`` (k, 3) box centres in the cone frame, ``h`` (k, 3) half sizes."""
    k = c.shape[0]
    apex = -np.einsum("nik,ni->nk", r, c)  # the apex in the box frame
    hit = np.all(np.abs(apex) <= h, axis=1)
    c2 = cos_half * cos_half
    ax = r * h[:, None, :]  # column j: the box's half axis j in the cone frame
    corners = c[:, None, :] + np.einsum("sj,nij->nsi", _CORNER_SIGNS, ax)  # (k, 8, 3)
    hit |= np.any(_in_cone(corners, c2), axis=1)
    # the axis ray (s >= 0) through the box: slab test in the box frame
    direction = r[:, 0, :]
    lo = np.zeros(k)
    hi = np.full(k, np.inf)
    never = np.zeros(k, dtype=bool)
    with np.errstate(divide="ignore", invalid="ignore"):
        for j in range(3):
            dj, aj, hj = direction[:, j], apex[:, j], h[:, j]
            flat = np.abs(dj) < 1e-12
            never |= flat & (np.abs(aj) > hj)
            s1 = (-hj - aj) / dj
            s2 = (hj - aj) / dj
            lo = np.where(flat, lo, np.maximum(lo, np.minimum(s1, s2)))
            hi = np.where(flat, hi, np.minimum(hi, np.maximum(s1, s2)))
    hit |= ~never & (lo <= hi)
    # an edge crossing the cone (the parabola of the scalar test)
    for i, j in _EDGE_PAIRS:
        a = corners[:, i, :]
        d = corners[:, j, :] - a
        dd = np.sum(d * d, axis=1)
        q2 = d[:, 0] * d[:, 0] - c2 * dd
        ad = np.sum(a * d, axis=1)
        q1 = 2.0 * (a[:, 0] * d[:, 0] - c2 * ad)
        with np.errstate(divide="ignore", invalid="ignore"):
            s = -q1 / (2.0 * q2)
        ok = (q2 < 0) & (s > 0) & (s < 1)
        p = a + s[:, None] * d
        hit |= ok & _in_cone(p, c2)
    return hit


def _ray_hits(shape: Shape, rotation: FloatArray, centre: FloatArray, target: FloatArray) -> float:
    """Distance fraction (0-1) along the segment 0 -> target where it enters ``shape``
    (``inf`` if it does not). ``rotation``, ``centre``: the shape's frame."""
    if isinstance(shape, Sphere):
        # |s * target - centre|^2 = r^2
        a = float(target @ target)
        b = -2.0 * float(target @ centre)
        cc = float(centre @ centre) - shape.radius**2
        disc = b * b - 4 * a * cc
        if a == 0 or disc < 0 or cc <= 0:  # no hit, or the eye is inside the sphere
            return math.inf
        s = (-b - math.sqrt(disc)) / (2 * a)
        return s if 0 <= s <= 1 else math.inf
    h = shape.half
    origin = -(rotation.T @ centre)
    if np.all(np.abs(origin) <= h):  # the eye is inside the box
        return math.inf
    direction = rotation.T @ target
    lo, hi = 0.0, 1.0
    for k in range(3):
        if abs(direction[k]) < 1e-12:
            if abs(origin[k]) > h[k]:
                return math.inf
        else:
            s1 = (-h[k] - origin[k]) / direction[k]
            s2 = (h[k] - origin[k]) / direction[k]
            lo, hi = max(lo, min(s1, s2)), min(hi, max(s1, s2))
    return lo if lo <= hi else math.inf


class AttentionField:
    """The cone of attention of aperture ``fov`` (degrees, full angle), with its options.

    ``use_size``: sized targets count when the cone meets them (else only their origins);
    ``occlusion``: a target hidden behind a nearer sized target is not in focus.
    """

    def __init__(self, fov: float = DEFAULT_FOV, use_size: bool = True, occlusion: bool = False):
        self.fov = check_fov(fov)
        self.use_size = bool(use_size)
        self.occlusion = bool(occlusion)
        self._half = math.radians(self.fov) / 2.0
        self._tan = math.tan(self._half)
        self._cos = math.cos(self._half)
        self._cache: tuple[SceneView, Any] | None = None
        self._shape_info: dict[int, tuple[Any, float, bool, list[float]]] = {}

    @property
    def half_angle(self) -> float:
        """Half the aperture, radians: a point is in the cone when its angle to the face's x
        axis is below it."""
        return self._half

    @property
    def tan_half(self) -> float:
        """``tan`` of :attr:`half_angle`: a point ``(x, y, z)`` of the face frame is in the
        cone when ``hypot(y, z) < tan_half * x``."""
        return self._tan

    def _box_outside(
        self,
        x: float,
        y: float,
        z: float,
        radial: float,
        r_cf: FloatArray,
        rot: list[list[float]],
        half: list[float],
    ) -> bool:
        """Is the box (centre ``x, y, z`` in the face frame, ``T_optical_box`` rotation
        ``rot``) beyond the plane through the apex that touches the cone on the side of the
        box's centre? (A sufficient test that the cone misses the box.)"""
        if radial <= 0:
            return False
        s, c = math.sin(self._half), self._cos
        # normal of that plane, face frame: -sin a * x_axis + cos a * (0, y, z) / radial
        m = (-s, c * y / radial, c * z / radial)
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = r_cf.tolist()
        mc = (r00 * m[0] + r01 * m[1] + r02 * m[2],  # the normal in the optical frame
              r10 * m[0] + r11 * m[1] + r12 * m[2],
              r20 * m[0] + r21 * m[1] + r22 * m[2])
        support = -s * x + c * radial  # m . centre
        for k in range(3):  # minus the box's half extent along m
            support -= half[k] * abs(rot[0][k] * mc[0] + rot[1][k] * mc[1] + rot[2][k] * mc[2])
        return support > 0

    def meets_box(
        self,
        centre_face: tuple[float, float, float],
        r_cf: FloatArray,
        box_rotation: FloatArray,
        half: list[float],
        box_rotation_list: list[list[float]] | None = None,
    ) -> bool:
        """Does the cone meet a box whose bounding sphere it meets? ``centre_face``: the box
        centre in the face frame (m); ``r_cf`` the head's rotation ``T_camera_face``;
        ``box_rotation`` the box's rotation in the optical frame; ``half`` its half sizes.
        Exact (a tangent-plane test first, then :func:`cone_meets_box`'s test)."""
        x, y, z = centre_face
        radial = math.sqrt(y * y + z * z)
        rot_list = box_rotation.tolist() if box_rotation_list is None else box_rotation_list
        if self._box_outside(x, y, z, radial, r_cf, rot_list, half):
            return False
        rot = r_cf.T @ box_rotation  # not separated by the plane tangent to the cone: exact
        return _cone_meets_box(rot, np.array((x, y, z)), np.asarray(half), self._cos)

    def meets_boxes(
        self,
        centres_face: FloatArray,
        r_cf: FloatArray,
        box_rotations: FloatArray,
        halves: FloatArray,
    ) -> NDArray[np.bool_]:
        """:meth:`meets_box` for many (head, box) pairs at once, with numpy: ``centres_face``
        (k, 3), ``r_cf`` (k, 3, 3), ``box_rotations`` (k, 3, 3) in the optical frame,
        ``halves`` (k, 3). The same tests in the same order (used by ``withme attend``)."""
        c = np.asarray(centres_face, dtype=np.float64).reshape(-1, 3)
        k = c.shape[0]
        out = np.zeros(k, dtype=bool)
        if k == 0:
            return out
        x, y, z = c[:, 0], c[:, 1], c[:, 2]
        radial = np.sqrt(y * y + z * z)
        s_, c_ = math.sin(self._half), self._cos
        with np.errstate(divide="ignore", invalid="ignore"):
            m = np.stack([np.full(k, -s_), c_ * y / radial, c_ * z / radial], axis=1)
        mc = np.einsum("nij,nj->ni", r_cf, m)  # the plane's normal, optical frame
        support = -s_ * x + c_ * radial
        support = support - np.sum(halves * np.abs(np.einsum("nik,ni->nk", box_rotations, mc)),
                                   axis=1)
        maybe = ~((radial > 0) & (support > 0))
        idx = np.flatnonzero(maybe)
        if idx.size:
            rot = np.einsum("nji,njk->nik", r_cf[idx], box_rotations[idx])  # r_cf^T @ box
            out[idx] = _cones_meet_boxes(rot, c[idx], halves[idx], self._cos)
        return out

    def _shapes(
        self, view: SceneView
    ) -> tuple[list[float], list[bool], list[list[float]], list[list[float]], list[Any]]:
        """Per target: radius (a box's bounding radius; 0 = a point), is a box, half sizes,
        and the origin in the optical frame; cached while the view is the same object (and
        per shape object, since a view with moving people is new at every frame)."""
        cached = self._cache
        if cached is not None and cached[0] is view:
            return cached[1]
        radius: list[float] = []
        is_box: list[bool] = []
        half: list[list[float]] = []
        for shape in view.shapes:
            info = self._shape_info.get(id(shape))
            if info is None or info[0] is not shape:
                h = shape.half if isinstance(shape, Box) else np.zeros(3)
                r = shape.radius if isinstance(shape, Sphere) else float(np.linalg.norm(h))
                info = (shape, float(r), isinstance(shape, Box), h.tolist())
                self._shape_info[id(shape)] = info
            radius.append(info[1])
            is_box.append(info[2])
            half.append(info[3])
        out = (radius, is_box, half, view.positions.tolist(), view.rotations.tolist())
        self._cache = (view, out)
        return out

    def focus(
        self, head: object | None, view: SceneView, skip: int | None = None
    ) -> Focus | None:
        """The focus of one head pose (``HeadPose`` or ``T_camera_face``) over a scene view.

        ``None`` without a head (unknown); an empty :class:`Focus` when no target is in the
        cone (other). ``skip``: the index of a target of the view to leave out (the person's
        own head: nobody is their own target).
        """
        if head is None:
            return None
        r_cf, t_cf = _rotation_translation(head)
        n = len(view)
        if n == 0:
            return Focus()
        # Plain floats: a scene has a handful of targets, and this runs at every frame.
        radius, is_box, half, points, rots = self._shapes(view)
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = r_cf.tolist()
        tx, ty, tz = t_cf.tolist()
        tan, half_angle = self._tan, self._half
        face = []  # targets in the face frame: p_face = R^T (p_cam - t)
        hits: list[tuple[float, int]] = []
        for k in range(n):
            if k == skip:
                face.append((math.nan, math.nan, math.nan))
                continue
            dx, dy, dz = points[k][0] - tx, points[k][1] - ty, points[k][2] - tz
            x = r00 * dx + r10 * dy + r20 * dz
            y = r01 * dx + r11 * dy + r21 * dz
            z = r02 * dx + r12 * dy + r22 * dz
            face.append((x, y, z))
            radial = math.sqrt(y * y + z * z)
            inside = radial < tan * x  # the paper's test, on the origin
            if not inside and self.use_size and radius[k] > 0:
                # a sphere (or a box's bounding sphere) meets the cone
                d = math.sqrt(x * x + radial * radial)
                r = radius[k]
                if d <= r or math.atan2(radial, x) < half_angle + math.asin(min(r / d, 1.0)):
                    if is_box[k]:
                        inside = self.meets_box((x, y, z), r_cf, view.rotations[k], half[k],
                                                rots[k])
                    else:
                        inside = True
            if inside:
                hits.append((math.degrees(math.atan2(radial, x)), k))
        if self.occlusion and hits:
            pos = np.array(face)
            blockers = [j for j in range(n) if radius[j] > 0 and j != skip]
            visible = []
            for angle, i in hits:
                hidden = False
                for j in blockers:
                    if j == i:
                        continue
                    shape = view.shapes[j]
                    assert shape is not None
                    rot = r_cf.T @ view.rotations[j]
                    if _ray_hits(shape, rot, pos[j], pos[i]) < 1.0 - 1e-9:
                        if not _contains(shape, rot, pos[j], pos[i]):
                            hidden = True
                            break
                if not hidden:
                    visible.append((angle, i))
            hits = visible
        if not hits:
            return Focus()
        hits.sort(key=lambda h: h[0])  # stable: ties keep the scene's order
        return Focus(
            tuple(view.names[k] for _, k in hits),
            tuple(view.labels[k] for _, k in hits),
            tuple(a for a, _ in hits),
        )


def _contains(shape: Shape, rotation: FloatArray, centre: FloatArray, point: FloatArray) -> bool:
    """Is ``point`` inside ``shape`` (then the shape does not hide it: e.g. nested targets)?"""
    if isinstance(shape, Sphere):
        return float(np.linalg.norm(point - centre)) <= shape.radius
    return bool(np.all(np.abs(rotation.T @ (point - centre)) <= shape.half))


def focus_of(
    head: object | None,
    view: SceneView,
    fov: float = DEFAULT_FOV,
    use_size: bool = True,
    occlusion: bool = False,
) -> Focus | None:
    """The focus of a head pose over a scene view (see :class:`AttentionField`)."""
    return AttentionField(fov, use_size, occlusion).focus(head, view)
