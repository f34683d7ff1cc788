"""The field of attention: a cone along the face's x axis, and the focus it gives.

A head pose ``T_camera_face`` (face frame: origin at the sellion, x forward, y left, z up;
metres) and a :class:`~withme.scene.SceneView` (targets in the camera's optical frame) give
the targets in focus. A target at ``(X, Y, Z)`` in the face frame is in the field of
attention of aperture ``fov`` when ``sqrt(Y^2 + Z^2) < tan(fov / 2) * X`` (the paper's test,
with ``X > 0``); equivalently when its angle to the cone's axis is below ``fov / 2``.

Beyond the paper:

* a target with a size is in focus when the cone meets it: a :class:`~withme.scene.Sphere`
  when ``angle < fov/2 + asin(r / d)`` (or the sellion is inside it), a
  :class:`~withme.scene.Box` when the cone meets the box (exact test: a corner inside the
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

import numpy as np
from numpy.typing import ArrayLike, NDArray

from withme.errors import WithmeError
from withme.geometry import Transform
from withme.scene import Box, SceneView, Shape, Sphere

FloatArray = NDArray[np.float64]

#: Aperture of the field of attention used by default, degrees (the paper's value).
DEFAULT_FOV: float = 40.0


def check_fov(fov: float) -> float:
    """The aperture (full angle, degrees) if it lies in (0, 180)."""
    try:
        value = float(fov)
    except (TypeError, ValueError):
        raise WithmeError(f"Expected 'fov' between 0 and 180 degrees, but got {fov!r}.") from None
    if not (math.isfinite(value) and 0.0 < value < 180.0):
        raise WithmeError(f"Expected 'fov' between 0 and 180 degrees, but got {fov!r}.")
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


def _as_transform(head: object) -> Transform:
    if isinstance(head, Transform):
        return head
    t = getattr(head, "transform", None)
    if isinstance(t, Transform):
        return t
    raise WithmeError(f"Expected a head pose (HeadPose or Transform), but got {type(head)!r}.")


def angles_to_axis(points_face: ArrayLike) -> FloatArray:
    """Angle (degrees, 0-180) of points (n, 3) of the face frame to its x axis."""
    p = np.asarray(points_face, dtype=np.float64).reshape(-1, 3)
    return np.degrees(np.arctan2(np.hypot(p[:, 1], p[:, 2]), p[:, 0]))


def _in_cone(p: FloatArray, cos_half: float) -> NDArray[np.bool_]:
    """Points (n, 3) strictly inside the cone about +x of half-angle acos(cos_half)."""
    norm = np.linalg.norm(p, axis=-1)
    return np.asarray((p[..., 0] > cos_half * norm) & (norm > 0))


def cone_meets_sphere(centre: ArrayLike, radius: float, fov: float) -> bool:
    """Does the cone about +x (aperture ``fov`` degrees, apex at 0) meet the ball?"""
    c = np.asarray(centre, dtype=np.float64).reshape(3)
    d = float(np.linalg.norm(c))
    if d <= radius:
        return True
    theta = math.atan2(math.hypot(c[1], c[2]), c[0])
    return theta < math.radians(fov) / 2.0 + math.asin(radius / d)


_CORNERS = np.array(
    [[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=np.float64
)
_EDGES = np.array(
    [(i, j) for i in range(8) for j in range(i + 1, 8) if bin(i ^ j).count("1") == 1],
    dtype=np.int64,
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
    cos_half = math.cos(math.radians(fov) / 2.0)
    # apex (the origin) in the box frame
    apex = -(r.T @ c)
    if np.all(np.abs(apex) <= h):
        return True
    corners = c + (_CORNERS * h) @ r.T
    if _in_cone(corners, cos_half).any():
        return True
    # the axis ray (s >= 0) through the box: slab test in the box frame
    direction = r.T @ np.array([1.0, 0.0, 0.0])
    lo, hi = 0.0, math.inf
    for k in range(3):
        if abs(direction[k]) < 1e-12:
            if abs(apex[k]) > h[k]:
                lo, hi = 1.0, 0.0
                break
        else:
            s1 = (-h[k] - apex[k]) / direction[k]
            s2 = (h[k] - apex[k]) / direction[k]
            lo, hi = max(lo, min(s1, s2)), min(hi, max(s1, s2))
    if lo <= hi:
        return True
    # an edge crossing the cone: f(s) = (P.a)^2 - cos^2 |P|^2 > 0 with P.a > 0 inside (0, 1)
    a = corners[_EDGES[:, 0]]
    d = corners[_EDGES[:, 1]] - a
    c2 = cos_half * cos_half
    q2 = d[:, 0] ** 2 - c2 * np.einsum("ij,ij->i", d, d)
    q1 = 2.0 * (a[:, 0] * d[:, 0] - c2 * np.einsum("ij,ij->i", a, d))
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(q2 < 0, -q1 / (2.0 * q2), -1.0)
    ok = (s > 0) & (s < 1)
    if not ok.any():
        return False
    p = a[ok] + s[ok, None] * d[ok]
    return bool(_in_cone(p, cos_half).any())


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
        self._tan = math.tan(math.radians(self.fov) / 2.0)

    def focus(self, head: object | None, view: SceneView) -> Focus | None:
        """The focus of one head pose (``HeadPose`` or ``T_camera_face``) over a scene view.

        ``None`` without a head (unknown); an empty :class:`Focus` when no target is in the
        cone (other).
        """
        if head is None:
            return None
        t_cf = _as_transform(head)
        if len(view) == 0:
            return Focus()
        # targets in the face frame: p_face = R^T (p_cam - t)
        r_fc = t_cf.rotation.T
        pos = (view.positions - t_cf.translation) @ r_fc.T
        rot = r_fc @ view.rotations  # (n, 3, 3): target axes in the face frame
        # the paper's test on the origin
        radial = np.hypot(pos[:, 1], pos[:, 2])
        inside = radial < self._tan * pos[:, 0]
        if self.use_size:
            for k, shape in enumerate(view.shapes):
                if inside[k] or shape is None:
                    continue
                if isinstance(shape, Sphere):
                    inside[k] = cone_meets_sphere(pos[k], shape.radius, self.fov)
                elif isinstance(shape, Box):
                    inside[k] = cone_meets_box(rot[k], pos[k], shape.half, self.fov)
        if self.occlusion and inside.any():
            for i in np.flatnonzero(inside).tolist():
                for j, other in enumerate(view.shapes):
                    if j == i or other is None:
                        continue
                    if _ray_hits(other, rot[j], pos[j], pos[i]) < 1.0 - 1e-9:
                        if not _contains(other, rot[j], pos[j], pos[i]):
                            inside[i] = False
                            break
        idx = np.flatnonzero(inside)
        if idx.size == 0:
            return Focus()
        ang = np.degrees(np.arctan2(radial[idx], pos[idx, 0]))
        order = idx[np.argsort(ang, kind="stable")]
        ang = np.sort(ang, kind="stable")
        return Focus(
            tuple(view.names[k] for k in order),
            tuple(view.labels[k] for k in order),
            tuple(float(a) for a in ang),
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
