"""Where a person looks, from the head pose: an eye-head model with a moving reference.

People turn the head only part of the way toward what they look at; the eyes do the rest.
Freedman & Sparks (1997, J. Neurophysiol. 77:2328) measured the head's share of a gaze shift
growing with its amplitude; Stiefelhagen & Zhu (2002, CHI Extended Abstracts, "Head
orientation and gaze direction in meetings") found the head contributing 69 per cent of the
gaze direction on average in meetings. The dynamic head reference model of VFOA recognition
(Ba & Odobez 2009, IEEE TSMC-B 39(1); Sheikhi & Odobez 2015, Pattern Recognition Letters 66,
"Combining dynamic head pose-gaze mapping with the robot conversational state for attention
recognition in human-robot interactions") writes the head direction used to look at a
target as the reference direction moved a fraction ``share`` of the way toward the target::

    head = reference + share * (gaze - reference)          (pan and tilt apart)

where the reference is the person's resting head direction, estimated online as the mean
head direction over the last ``window`` seconds. Inverted, the gaze is the reference plus the
head's deviation from it divided by ``share``. The defaults (pan 0.6, tilt 0.4, 30 s) are those
of Idiap's implementation of that model (``idiap/vfoa``, ``vfoa/methods/HMM.py``:
``headgaze_ref_factor = [.4, .6]`` is the reference's weight, ``headpose_ref_duration = 30``).

Angles: pan and tilt in degrees in a frame of each person's own (REP-103 style): x is the
horizontal direction from the head toward the camera, z is up (the scene's up, given in the
camera's optical frame), y = z x x (to the person's left when facing the camera). Pan is
positive toward y (counter-clockwise seen from above), tilt positive up. With ``share = 1``
the gaze is the head's forward axis (the paper's cone). Only numpy: no file or image library.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from withme.errors import ConfigurationError

FloatArray = NDArray[np.float64]

#: Head's share of a gaze shift (pan, tilt), from Idiap's dynamic head reference model.
DEFAULT_HEAD_SHARE: tuple[float, float] = (0.6, 0.4)
#: Span of the reference (resting) head direction, seconds (Idiap's ``headpose_ref_duration``).
DEFAULT_REFERENCE_WINDOW: float = 30.0
#: The scene's up direction in a camera optical frame (x right, y down, z forward) when the
#: camera is upright.
OPTICAL_UP: tuple[float, float, float] = (0.0, -1.0, 0.0)
#: The gaze's tilt is kept within this many degrees of the horizon (the frame's poles).
MAX_TILT: float = 89.0


def check_share(share: float | ArrayLike, name: str = "head_share") -> tuple[float, float]:
    """``(pan, tilt)`` shares, each in (0, 1]; one number sets both."""
    values = np.broadcast_to(np.asarray(share, dtype=np.float64).reshape(-1), (2,))
    if not (np.all(np.isfinite(values)) and np.all(values > 0) and np.all(values <= 1)):
        raise ConfigurationError(
            f"Expected '{name}' between 0 (excluded) and 1, but got {share!r}."
        )
    return float(values[0]), float(values[1])


def check_window(window: float, name: str = "reference_window") -> float:
    """A span in seconds, positive and finite."""
    try:
        value = float(window)
    except (TypeError, ValueError):
        raise ConfigurationError(f"Expected '{name}' in seconds, but got {window!r}.") from None
    if not (math.isfinite(value) and value > 0):
        raise ConfigurationError(
            f"Expected '{name}' to be a positive number of seconds, but got {window!r}."
        )
    return value


def person_frame(position: ArrayLike, up: ArrayLike = OPTICAL_UP) -> FloatArray:
    """The rotation (3x3, columns x, y, z in the optical frame) of a person's pan/tilt frame.

    ``position``: the head in the camera's optical frame (m); x points horizontally from it
    toward the camera, z along ``up``. A head straight above or below the camera uses the
    optical axis' horizontal part instead.
    """
    p = np.asarray(position, dtype=np.float64).reshape(3)
    u = np.asarray(up, dtype=np.float64).reshape(3)
    u = u / np.linalg.norm(u)
    x = -p - float(-p @ u) * u
    n = float(np.linalg.norm(x))
    if n < 1e-9:
        x = np.array([0.0, 0.0, -1.0]) - float(-u[2]) * u
        n = float(np.linalg.norm(x))
        if n < 1e-9:
            x = np.array([1.0, 0.0, 0.0]) - float(u[0]) * u
            n = float(np.linalg.norm(x))
    x = x / n
    y = np.cross(u, x)
    return np.column_stack([x, y, u])


def pan_tilt(vectors: ArrayLike, frame: FloatArray) -> FloatArray:
    """Pan and tilt (degrees; shape (..., 2)) of optical-frame vectors in a person frame."""
    v = np.asarray(vectors, dtype=np.float64) @ frame  # components along x, y, z
    pan = np.degrees(np.arctan2(v[..., 1], v[..., 0]))
    tilt = np.degrees(np.arctan2(v[..., 2], np.hypot(v[..., 0], v[..., 1])))
    return np.stack([pan, tilt], axis=-1)


def direction(pan_tilt_deg: ArrayLike, frame: FloatArray) -> FloatArray:
    """Unit optical-frame vector of a pan and tilt (degrees) in a person frame."""
    a = np.radians(np.asarray(pan_tilt_deg, dtype=np.float64).reshape(2))
    c = math.cos(a[1])
    local = np.array([c * math.cos(a[0]), c * math.sin(a[0]), math.sin(a[1])])
    return np.asarray(frame @ local, dtype=np.float64)


def wrap(angle: float) -> float:
    """An angle in degrees wrapped into [-180, 180)."""
    return (angle + 180.0) % 360.0 - 180.0


class HeadReference:
    """The resting head direction: the mean pan and tilt of the last ``window`` seconds.

    Online and in constant time per sample (running sums over a queue). Pan is averaged as
    deviations from the first sample, so wrapping at 180 degrees does no harm.
    """

    def __init__(self, window: float = DEFAULT_REFERENCE_WINDOW) -> None:
        self.window = check_window(window)
        self._queue: deque[tuple[float, float, float]] = deque()
        self._sum_pan = 0.0
        self._sum_tilt = 0.0
        self._origin: float | None = None

    def update(self, t: float, pan: float, tilt: float) -> tuple[float, float]:
        """Add the head direction at time ``t`` (s); the reference (degrees) including it."""
        if self._origin is None:
            self._origin = pan
        d = wrap(pan - self._origin)
        self._queue.append((t, d, tilt))
        self._sum_pan += d
        self._sum_tilt += tilt
        while self._queue and t - self._queue[0][0] > self.window:
            _, old_p, old_t = self._queue.popleft()
            self._sum_pan -= old_p
            self._sum_tilt -= old_t
        n = len(self._queue)
        return wrap(self._origin + self._sum_pan / n), self._sum_tilt / n


class Gaze(NamedTuple):
    """One estimated gaze: origin (the sellion) and unit direction in the optical frame,
    with the head's and the reference's pan and tilt (degrees) in the person frame;
    ``eyes``: the iris-based eye estimate blended in (a
    :class:`withme.attention.eyes.EyeEstimate`), ``None`` when the eyes are not used; ``up``: the
    scene's up of the person frame, in the optical frame."""

    origin: FloatArray
    direction: FloatArray
    head: tuple[float, float]
    reference: tuple[float, float]
    eyes: Any = None
    up: tuple[float, float, float] = OPTICAL_UP

    @property
    def pan_tilt(self) -> tuple[float, float]:
        """The gaze direction's pan and tilt (degrees) in the person frame."""
        a = pan_tilt(self.direction, person_frame(self.origin, self.up))
        return float(a[0]), float(a[1])


class EyeHeadModel:
    """The gaze of one person from the head pose, one sample at a time (see the module).

    ``head_share``: the head's share of a gaze shift, pan and tilt (1 = the head's axis);
    ``reference_window``: seconds of head directions averaged into the reference;
    ``up``: the scene's up in the camera's optical frame.
    """

    def __init__(
        self,
        head_share: float | ArrayLike = DEFAULT_HEAD_SHARE,
        reference_window: float = DEFAULT_REFERENCE_WINDOW,
        up: ArrayLike = OPTICAL_UP,
    ) -> None:
        self.head_share = check_share(head_share)
        self.reference = HeadReference(reference_window)
        u = np.asarray(up, dtype=np.float64).reshape(-1)
        if u.shape != (3,) or not np.all(np.isfinite(u)) or float(np.linalg.norm(u)) < 1e-9:
            raise ConfigurationError(f"Expected 'up' to be a non-zero 3-vector, but got {up!r}.")
        self.up = u / np.linalg.norm(u)
        self._up = (float(self.up[0]), float(self.up[1]), float(self.up[2]))

    def update(self, t: float, rotation: ArrayLike, position: ArrayLike) -> Gaze:
        """The gaze at time ``t`` (s) of a head with ``T_camera_face`` = (rotation, position)."""
        # Plain floats: this runs for every person at every frame (see person_frame, pan_tilt
        # and direction for the same steps on arrays).
        r = np.asarray(rotation, dtype=np.float64).reshape(3, 3).tolist()
        p = np.asarray(position, dtype=np.float64).reshape(3)
        px, py, pz = p.tolist()
        ux, uy, uz = self._up
        dot = -(px * ux + py * uy + pz * uz)
        xx, xy, xz = -px - dot * ux, -py - dot * uy, -pz - dot * uz
        n = math.sqrt(xx * xx + xy * xy + xz * xz)
        if n < 1e-9:  # straight above or below the camera: the general helper
            (xx, yx, _), (xy, yy, _), (xz, yz, _) = person_frame(p, self.up).tolist()
        else:
            xx, xy, xz = xx / n, xy / n, xz / n
            yx, yy, yz = uy * xz - uz * xy, uz * xx - ux * xz, ux * xy - uy * xx
        hx, hy, hz = r[0][0], r[1][0], r[2][0]  # the face's forward axis
        a = hx * xx + hy * xy + hz * xz
        b = hx * yx + hy * yy + hz * yz
        c = hx * ux + hy * uy + hz * uz
        head_pan = math.degrees(math.atan2(b, a))
        head_tilt = math.degrees(math.atan2(c, math.hypot(a, b)))
        ref_pan, ref_tilt = self.reference.update(float(t), head_pan, head_tilt)
        s_pan, s_tilt = self.head_share
        if s_pan == 1.0 and s_tilt == 1.0:
            gaze = np.array((hx, hy, hz))  # exactly the head's axis
        else:
            pan = math.radians(ref_pan + wrap(head_pan - ref_pan) / s_pan)
            tilt = ref_tilt + (head_tilt - ref_tilt) / s_tilt
            tilt = math.radians(min(max(tilt, -MAX_TILT), MAX_TILT))
            cp, sp, ct, st = math.cos(pan), math.sin(pan), math.cos(tilt), math.sin(tilt)
            gaze = np.array((ct * (cp * xx + sp * yx) + st * ux,
                             ct * (cp * xy + sp * yy) + st * uy,
                             ct * (cp * xz + sp * yz) + st * uz))
        return Gaze(p, gaze, (head_pan, head_tilt), (ref_pan, ref_tilt), None, self._up)


def target_angles(
    gaze: Gaze, positions: ArrayLike, radii: ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """Per target: the angle (degrees) of its centre to the gaze, and the angle by which the
    gaze misses its sphere (``centre angle - asin(r / d)``, 0 when inside or hitting it).

    ``positions`` (n, 3) in the optical frame (m), ``radii`` (n,) in m (0 = a point).
    """
    centre, miss = angles_rad(gaze, np.asarray(positions, dtype=np.float64).reshape(-1, 3),
                              np.asarray(radii, dtype=np.float64).reshape(-1))
    return np.degrees(centre), np.degrees(miss)


def angles_rad(gaze: Gaze, positions: FloatArray, radii: FloatArray) -> tuple[FloatArray,
                                                                             FloatArray]:
    """:func:`target_angles` in radians, for float64 arrays of shapes (n, 3) and (n,)."""
    p = positions - gaze.origin
    d = np.sqrt(np.einsum("ij,ij->i", p, p))
    inv = 1.0 / np.maximum(d, 1e-12)
    centre = np.arccos(np.minimum(np.maximum((p @ gaze.direction) * inv, -1.0), 1.0))
    ratio = radii * inv
    # inside the sphere (ratio >= 1) the gaze cannot miss it
    miss = np.maximum(centre - np.arcsin(np.minimum(ratio, 1.0)), 0.0) * (ratio < 1.0)
    return centre, miss


def check_tolerance(tolerance: float | ArrayLike, n: int, name: str = "tolerance") -> FloatArray:
    """Per-target angular tolerances (degrees, each > 0 and < 180), broadcast to ``n``."""
    try:
        values = np.broadcast_to(np.asarray(tolerance, dtype=np.float64).reshape(-1), (n,))
    except ValueError:
        raise ConfigurationError(
            f"Expected '{name}': one value or one per target ({n}), but got {tolerance!r}."
        ) from None
    bad = ~(np.isfinite(values) & (values > 0) & (values < 180))
    if bad.any():
        raise ConfigurationError(
            f"Expected '{name}' above 0 and below 180 degrees, but got {tolerance!r}."
        )
    return np.array(values, dtype=np.float64)


def cone_focus(miss: ArrayLike, centre: ArrayLike, tolerance: FloatArray) -> list[int]:
    """Targets (indices) whose sphere the gaze misses by less than their tolerance (degrees:
    the cone's half-angle, per target), nearest centre first. With one tolerance of
    ``fov / 2`` and the head's axis as gaze this is the paper's cone on spheres."""
    m = np.asarray(miss, dtype=np.float64)
    c = np.asarray(centre, dtype=np.float64)
    hits = np.flatnonzero(m < tolerance)
    return [int(k) for k in hits[np.argsort(c[hits], kind="stable")]]


def reference_rows(
    t: ArrayLike, pan: ArrayLike, tilt: ArrayLike, window: float = DEFAULT_REFERENCE_WINDOW
) -> tuple[list[float], list[float]]:
    """:class:`HeadReference` over a whole series of one person (times in s, increasing;
    pan and tilt in degrees): the reference (pan, tilt) of every sample, the same numbers
    as feeding the samples one by one (the same running sums, in plain floats)."""
    win = check_window(window)
    ts = np.asarray(t, dtype=np.float64).reshape(-1).tolist()
    pans = np.asarray(pan, dtype=np.float64).reshape(-1).tolist()
    tilts = np.asarray(tilt, dtype=np.float64).reshape(-1).tolist()
    out_pan: list[float] = []
    out_tilt: list[float] = []
    if not ts:
        return out_pan, out_tilt
    origin = pans[0]
    devs = [(p - origin + 180.0) % 360.0 - 180.0 for p in pans]  # wrap(pan - origin)
    sum_pan = sum_tilt = 0.0
    first = 0
    for i, ti in enumerate(ts):
        sum_pan += devs[i]
        sum_tilt += tilts[i]
        while first <= i and ti - ts[first] > win:
            sum_pan -= devs[first]
            sum_tilt -= tilts[first]
            first += 1
        k = i + 1 - first
        out_pan.append((origin + sum_pan / k + 180.0) % 360.0 - 180.0)
        out_tilt.append(sum_tilt / k)
    return out_pan, out_tilt


def gaze_rows(
    model: EyeHeadModel, t: ArrayLike, rotation: ArrayLike, position: ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """:meth:`EyeHeadModel.update` over a whole series of one person, from a fresh model
    with the settings of ``model`` (which is not changed): origins and unit gaze directions
    (n, 3; optical frame), the same numbers as feeding the samples one by one.

    ``t`` (n,) seconds, increasing; ``rotation`` (n, 3, 3) and ``position`` (n, 3) the
    ``T_camera_face`` of each sample. The transcendental functions are those of
    :mod:`math` (numpy's vectorised ones may differ in the last bit)."""
    r = np.asarray(rotation, dtype=np.float64).reshape(-1, 3, 3)
    p = np.array(position, dtype=np.float64).reshape(-1, 3)
    ux, uy, uz = model._up
    px, py, pz = p[:, 0], p[:, 1], p[:, 2]
    dot = -(px * ux + py * uy + pz * uz)
    xx, xy, xz = -px - dot * ux, -py - dot * uy, -pz - dot * uz
    n = np.sqrt(xx * xx + xy * xy + xz * xz)
    low = n < 1e-9
    with np.errstate(divide="ignore", invalid="ignore"):
        xx, xy, xz = xx / n, xy / n, xz / n
    yx, yy, yz = uy * xz - uz * xy, uz * xx - ux * xz, ux * xy - uy * xx
    if low.any():  # straight above or below the camera: the general helper
        for i in np.flatnonzero(low).tolist():
            (xx[i], yx[i], _), (xy[i], yy[i], _), (xz[i], yz[i], _) = \
                person_frame(p[i], model.up).tolist()
    hx, hy, hz = r[:, 0, 0], r[:, 1, 0], r[:, 2, 0]
    a = hx * xx + hy * xy + hz * xz
    b = hx * yx + hy * yy + hz * yz
    c = hx * ux + hy * uy + hz * uz
    al, bl = a.tolist(), b.tolist()
    head_pan = np.degrees(list(map(math.atan2, bl, al)))
    head_tilt = np.degrees(list(map(math.atan2, c.tolist(), map(math.hypot, al, bl))))
    ref_pan, ref_tilt = reference_rows(t, head_pan, head_tilt, model.reference.window)
    s_pan, s_tilt = model.head_share
    if s_pan == 1.0 and s_tilt == 1.0:
        return p, np.column_stack([hx, hy, hz])  # exactly the head's axis
    rp = np.array(ref_pan)
    rt = np.array(ref_tilt)
    pan = np.radians(rp + ((head_pan - rp + 180.0) % 360.0 - 180.0) / s_pan).tolist()
    tilt = rt + (head_tilt - rt) / s_tilt
    tilt = np.radians(np.minimum(np.maximum(tilt, -MAX_TILT), MAX_TILT)).tolist()
    cp = np.array(list(map(math.cos, pan)))
    sp = np.array(list(map(math.sin, pan)))
    ct = np.array(list(map(math.cos, tilt)))
    st = np.array(list(map(math.sin, tilt)))
    gaze = np.column_stack([ct * (cp * xx + sp * yx) + st * ux,
                            ct * (cp * xy + sp * yy) + st * uy,
                            ct * (cp * xz + sp * yz) + st * uz])
    return p, gaze
