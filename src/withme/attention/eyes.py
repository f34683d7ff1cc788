"""Eye gaze from the iris points: the eye-in-head direction, its reliability, and the fusion
with a head-based gaze.

The eyeball model (one eye, in the head frame: x forward, y to the face's left, z up):

* the eye rotates about a centre that lies on the line between its two corners, at their
  midpoint (a simplification: the canthi lie near the coronal plane through the centre of
  rotation; model-based gaze trackers anchor the eyeball centre to the corners in the same
  way, e.g. Ishikawa, Baker, Matthews & Kanade 2004, "Passive driver gaze tracking with
  active appearance models");
* the iris centre lies ``iris_radius`` = 10.5 mm in front of that centre: the centre of
  rotation is about 13.5 mm behind the corneal apex (Fry & Hill 1962, "The center of
  rotation of the eye", Am. J. Optom. 39:581) and the iris plane about 3 mm behind the apex
  (the anterior chamber depth of adults, about 3 mm);
* the eye is ``eye_width`` = 30 mm from corner to corner (the palpebral fissure length
  ex-en of adults, 30-31 mm in Farkas' anthropometry, 1994), which sets the scale: the
  offsets are measured in eye widths, so the face's distance and size drop out.

Seen under weak perspective by a camera toward which the head is turned by yaw ``psi``
(face to its left +) and pitch ``theta`` (up +), an eye turned by ``e`` in the head puts
its iris centre ``h`` eye widths from the corners' midpoint along the corners' line::

    h = iris_radius * sin(e + psi) / (eye_width * cos(psi))
    e = asin(h * eye_width * cos(psi) / iris_radius) - psi

with ``psi`` each eye's own view yaw: its line of sight passes ``half_ipd`` = 32 mm beside
the sellion's (half the adult interpupillary distance of about 63 mm, Dodgson 2004, "Variation
and extrema of human interpupillary distance"), 3 degrees apart at 0.6 m.

and the same across it, with ``theta`` and the offset ``v`` toward the top of the face, for
the eye's pitch. A head turned toward the camera's side thus moves the iris in the image
without any eye movement; the model takes that out. The eyes' pitch is measured but not
used by default (``use_pitch=False``): the iris' height between the lids depends on the
lids and on where the mesh puts the corners (on the Pexels clip it read 9 to 20 degrees
down on frames where the woman looks level, before the iris crop's pixel-convention fix,
which raised the clip's mean eye pitch from -4.5 to -1.6), so the gaze's tilt stays the
head's.

Reliability, per eye, a product of three ramps (0 below the first value, 1 above the
second, linear between):

* size: the eye's width in pixels, corrected for the yaw foreshortening, from
  ``min_eye_px`` 12 to ``full_eye_px`` 30: one pixel of iris offset is
  ``eye_width / iris_radius / width`` radians, 14 degrees at 12 px (no better than the
  head's own direction), 5.5 degrees at 30 px;
* openness: the eye aspect ratio of Soukupová & Čech (2016, "Real-time eye blink detection
  using facial landmarks", CVWW), from 0.15 to 0.25 about their blink threshold 0.2 (a
  closing eye hides the iris), on 6 points of the iris network's eyelid contour
  (:attr:`~withme.pose.types.HeadPose.eyelids`: corners 0 and 8, lids 3, 5 and 11, 13);
  without it, on the face mesh's 6 eye points, whose lids hardly close (on the Pexels clip
  their ratio stays 0.23-0.30 on shut eyes, the contour's falls to 0.12);
* visibility: the eye away from the camera is hidden by the nose bridge as the head turns:
  full up to ``far_yaw`` (20, 40) degrees of yaw from the line of sight, off beyond; the
  near eye up to (40, 60).

An eye whose model has no solution (``|sin| > 1``) or turns more than ``max_eye`` = 50
degrees (beyond the oculomotor range, about 45-55 degrees) is dropped. The eyes' angles are
averaged with their weights; the fused gaze is the normalised blend ``w * eye gaze + (1 - w)
* fallback`` with ``w`` the largest eye weight, so that with the eyes off (``w = 0``) it is
exactly the fallback (the head's axis, or the eye-head model's gaze). Iris points come only
on the face mesh's keyframes: the last eye-in-head angles are held for ``hold`` = 0.15 s
(the keyframe interval is at most 0.1 s).

Frames: image points in pixels; angles in degrees; the gaze a unit vector in the camera's
optical frame. Only numpy: no image library.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from withme.errors import ConfigurationError

FloatArray = NDArray[np.float64]

#: Distance of the iris centre from the eye's centre of rotation, mm (see the module).
IRIS_RADIUS_MM: float = 10.5
#: Corner-to-corner width of an adult eye, mm (Farkas 1994).
EYE_WIDTH_MM: float = 30.0
#: Half the interpupillary distance, mm (Dodgson 2004): each eye's centre beside the sellion.
HALF_IPD_MM: float = 32.0
#: Mesh vertices of each eye (the subject's right eye, then left): the corners along the
#: face's left (MediaPipe's 33, 133 and 362, 263) and the eye-aspect-ratio points
#: p1..p6 of Soukupová & Čech (corner, two upper, corner, two lower).
EYE_CORNERS: tuple[tuple[int, int], tuple[int, int]] = ((33, 133), (362, 263))
EAR_POINTS: tuple[tuple[int, ...], tuple[int, ...]] = (
    (33, 160, 158, 133, 153, 144), (362, 385, 387, 263, 373, 380))
#: The same 6 points in the iris network's eyelid contour (0 and 8 the corners, 1-7 the
#: lower lid and 9-15 the upper lid, each from corner 0 to corner 8).
LID_EAR_POINTS: tuple[int, ...] = (0, 11, 13, 8, 5, 3)
#: The mesh points read, per eye: the two corners, then the 6 eye-aspect-ratio points.
_MESH_POINTS = [i for k in range(2) for i in (*EYE_CORNERS[k], *EAR_POINTS[k])]


@dataclass(frozen=True)
class EyeSettings:
    """The eyeball model and the reliability ramps (mm, pixels, degrees, seconds)."""

    iris_radius: float = IRIS_RADIUS_MM
    eye_width: float = EYE_WIDTH_MM
    min_eye_px: float = 12.0
    full_eye_px: float = 30.0
    min_openness: float = 0.15
    full_openness: float = 0.25
    far_yaw: tuple[float, float] = (20.0, 40.0)
    near_yaw: tuple[float, float] = (40.0, 60.0)
    max_eye: float = 50.0
    hold: float = 0.15
    use_pitch: bool = False

    def __post_init__(self) -> None:
        problems = []
        for name in ("iris_radius", "eye_width", "max_eye"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                problems.append(f"'{name}' must be a positive number, not {v!r}")
        if not (isinstance(self.hold, (int, float)) and math.isfinite(self.hold)
                and self.hold >= 0):
            problems.append(f"'hold' must be >= 0 s, not {self.hold!r}")
        for name, lo, hi in (("eye_px", self.min_eye_px, self.full_eye_px),
                             ("openness", self.min_openness, self.full_openness),
                             ("far_yaw", *self.far_yaw), ("near_yaw", *self.near_yaw)):
            ok = all(isinstance(v, (int, float)) and math.isfinite(v) and v >= 0
                     for v in (lo, hi)) and lo < hi
            if not ok:
                problems.append(f"the '{name}' ramp must go from a number >= 0 to a larger "
                                f"one, not ({lo!r}, {hi!r})")
        if problems:
            raise ConfigurationError("Invalid eye settings: " + "; ".join(problems) + ".")


class EyeEstimate(NamedTuple):
    """The eyes of one face in one frame: eye-in-head ``yaw`` (to the face's left +) and
    ``pitch`` (up +), degrees, in the head frame; ``weight`` in [0, 1] (0 = eyes off);
    ``weights`` per eye (the subject's right, left); ``age`` seconds since the iris points
    they come from (0 = this frame)."""

    yaw: float
    pitch: float
    weight: float
    weights: tuple[float, float]
    age: float = 0.0


OFF = EyeEstimate(0.0, 0.0, 0.0, (0.0, 0.0))


def _ramp(x: float, lo: float, hi: float) -> float:
    return min(max((x - lo) / (hi - lo), 0.0), 1.0)


def openness(points: ArrayLike) -> float:
    """The eye aspect ratio of 6 points p1..p6 (pixels; corner, two upper-lid points,
    corner, two lower-lid points, Soukupová & Čech 2016):
    ``(|p2 - p6| + |p3 - p5|) / (2 |p1 - p4|)``; about 0.3 for an open eye, below 0.2 for a
    closing one."""
    return _openness(np.asarray(points, dtype=np.float64).reshape(6, 2).tolist())


def _openness(p: list[list[float]]) -> float:
    def dist(i: int, j: int) -> float:
        return math.hypot(p[i][0] - p[j][0], p[i][1] - p[j][1])

    return (dist(1, 5) + dist(2, 4)) / (2.0 * max(dist(0, 3), 1e-6))


def view_yaw_pitch(rotation: ArrayLike, position: ArrayLike) -> tuple[float, float]:
    """The head's yaw (face to its left +) and pitch (up +), degrees, relative to the line
    of sight from the camera to ``position`` (optical frame, m); ``rotation`` is
    ``T_camera_face``'s."""
    r = np.asarray(rotation, dtype=np.float64).reshape(3, 3)
    p = np.asarray(position, dtype=np.float64).reshape(3)
    n = float(np.linalg.norm(p))
    if not (math.isfinite(n) and n > 0):
        raise ConfigurationError(f"Expected a head position away from the camera, but got {p!r}.")
    d = -(r.T @ (p / n))  # toward the camera, in the face frame
    return (math.degrees(math.atan2(-d[1], d[0])),
            math.degrees(math.atan2(-d[2], math.hypot(d[0], d[1]))))


def eye_view_angles(rotation: ArrayLike, position: ArrayLike) -> FloatArray:
    """Each eye's view yaw and pitch ((2, 2) degrees: the subject's right eye, then left;
    :func:`view_yaw_pitch` of the eye's centre, ``HALF_IPD_MM`` to either side of the
    sellion ``position``, m)."""
    r = np.asarray(rotation, dtype=np.float64).reshape(3, 3)
    p = np.asarray(position, dtype=np.float64).reshape(3)
    side = r[:, 1] * (HALF_IPD_MM * 1e-3)  # toward the face's left
    return np.array([view_yaw_pitch(r, p - side), view_yaw_pitch(r, p + side)])


def eye_in_head(
    mesh: ArrayLike, iris: ArrayLike, yaw: float | ArrayLike, pitch: float | ArrayLike,
    settings: EyeSettings | None = None, eyelids: ArrayLike | None = None,
) -> EyeEstimate:
    """The eye-in-head direction of one face from its mesh ((468, 2 or 3), pixels), its
    iris points ((2, 5, 2), pixels, centre first), the view yaw and pitch (degrees, one for
    both eyes or one per eye: :func:`eye_view_angles`) and, for the openness, the eyelid
    contour ((2, 16, 2), pixels; ``None``: the mesh's eye points); see the module for the
    model and the weights. Non-finite points give eyes off."""
    s = settings or EyeSettings()
    m = np.asarray(mesh, dtype=np.float64)
    ir = np.asarray(iris, dtype=np.float64)
    lids = None if eyelids is None else np.asarray(eyelids, dtype=np.float64)
    if m.ndim != 2 or m.shape[0] != 468 or m.shape[1] < 2:
        raise ConfigurationError(f"Expected a face mesh of 468 points, but got shape {m.shape}.")
    if ir.shape != (2, 5, 2):
        raise ConfigurationError(f"Expected iris points of shape (2, 5, 2), but got {ir.shape}.")
    if lids is not None and lids.shape != (2, 16, 2):
        raise ConfigurationError(
            f"Expected eyelid points of shape (2, 16, 2), but got {lids.shape}."
        )
    # plain floats from here: this runs for every face of every keyframe
    pts = m[_MESH_POINTS, :2]
    lid = None if lids is None else lids[:, list(LID_EAR_POINTS)]
    if not (np.all(np.isfinite(pts)) and np.all(np.isfinite(ir))
            and (lid is None or np.all(np.isfinite(lid)))):
        return OFF
    mesh_xy = pts.tolist()
    iris_xy = ir[:, 0].tolist()
    lid_xy = None if lid is None else lid.tolist()
    yaws = np.broadcast_to(np.asarray(yaw, dtype=np.float64).reshape(-1), (2,)).tolist()
    pitches = np.broadcast_to(np.asarray(pitch, dtype=np.float64).reshape(-1), (2,)).tolist()
    angles: list[tuple[float, float]] = []
    weights: list[float] = []
    for k in range(2):
        yaw_k, pitch_k = float(yaws[k]), float(pitches[k])
        cy = math.cos(math.radians(yaw_k))
        (ax, ay), (bx, by) = mesh_xy[8 * k], mesh_xy[8 * k + 1]
        dx, dy = bx - ax, by - ay
        width = math.hypot(dx, dy)
        if width < 1e-6 or cy <= 0.05:
            angles.append((0.0, 0.0))
            weights.append(0.0)
            continue
        ux, uy = dx / width, dy / width  # toward the face's left; (uy, -ux) toward its top
        ox, oy = iris_xy[k][0] - 0.5 * (ax + bx), iris_xy[k][1] - 0.5 * (ay + by)
        h, v = (ox * ux + oy * uy) / width, (ox * uy - oy * ux) / width
        # eye widths to iris radii, corrected for the yaw foreshortening of the width
        k_mm = s.eye_width * cy / s.iris_radius
        sin_e, sin_p = h * k_mm, v * k_mm
        if abs(sin_e) > 1 or abs(sin_p) > 1:  # no eye turn puts the iris there
            angles.append((0.0, 0.0))
            weights.append(0.0)
            continue
        # the head's own turn moves the iris: sin(e + psi) with psi the view yaw
        e = math.degrees(math.asin(sin_e)) - yaw_k
        p = math.degrees(math.asin(sin_p)) - pitch_k if s.use_pitch else 0.0
        six = mesh_xy[8 * k + 2:8 * k + 8] if lid_xy is None else lid_xy[k]
        ear = _openness(six)
        far = (k == 0) == (yaw_k > 0)  # turning to its left takes the right eye away
        lo, hi = s.far_yaw if far else s.near_yaw
        w = (_ramp(width / cy, s.min_eye_px, s.full_eye_px)
             * _ramp(ear, s.min_openness, s.full_openness)
             * (1.0 - _ramp(abs(yaw_k), lo, hi)))
        if abs(e) > s.max_eye or abs(p) > s.max_eye:
            w = 0.0
        angles.append((e, p))
        weights.append(w)
    total = weights[0] + weights[1]
    if total <= 0:
        return EyeEstimate(0.0, 0.0, 0.0, (weights[0], weights[1]))
    yaw_e = (weights[0] * angles[0][0] + weights[1] * angles[1][0]) / total
    pitch_e = (weights[0] * angles[0][1] + weights[1] * angles[1][1]) / total
    return EyeEstimate(yaw_e, pitch_e, max(weights), (weights[0], weights[1]))


def eye_direction(rotation: ArrayLike, eyes: EyeEstimate) -> FloatArray:
    """The unit optical-frame direction of the eyes' gaze: the face's forward axis turned
    by the eye-in-head yaw and pitch (``rotation`` of ``T_camera_face``)."""
    r = np.asarray(rotation, dtype=np.float64).reshape(3, 3)
    a, b = math.radians(eyes.yaw), math.radians(eyes.pitch)
    local = np.array([math.cos(b) * math.cos(a), math.cos(b) * math.sin(a), math.sin(b)])
    return np.asarray(r @ local, dtype=np.float64)


def fuse(fallback: ArrayLike, eye_gaze: ArrayLike, weight: float) -> FloatArray:
    """``normalise(weight * eye_gaze + (1 - weight) * fallback)``; exactly ``fallback``
    (normalised) at ``weight = 0``."""
    f = np.asarray(fallback, dtype=np.float64).reshape(3)
    if weight <= 0:
        return np.asarray(f / np.linalg.norm(f), dtype=np.float64)
    g = weight * np.asarray(eye_gaze, dtype=np.float64).reshape(3) + (1.0 - weight) * f
    n = float(np.linalg.norm(g))
    if n < 1e-9:  # opposite directions, half and half: keep the fallback
        return np.asarray(f / np.linalg.norm(f), dtype=np.float64)
    return np.asarray(g / n, dtype=np.float64)


class EyeGazeModel:
    """The eyes of one person over time: :meth:`update` once per frame, in time order.

    Holds the last eye-in-head estimate for ``settings.hold`` seconds on frames without
    iris points (the face mesh's flow frames).
    """

    def __init__(self, settings: EyeSettings | None = None) -> None:
        self.settings = settings or EyeSettings()
        self._last: tuple[float, EyeEstimate] | None = None

    def update(self, t: float, head: object) -> EyeEstimate:
        """The eyes at time ``t`` (s) of a head pose (with ``rotation``, ``translation``
        and, for the eyes, ``mesh`` and ``iris``; anything else gives eyes off)."""
        mesh = getattr(head, "mesh", None)
        iris = getattr(head, "iris", None)
        if mesh is not None and iris is not None:
            view = eye_view_angles(getattr(head, "rotation"),  # noqa: B009
                                   getattr(head, "translation"))  # noqa: B009
            est = eye_in_head(mesh, iris, view[:, 0], view[:, 1], self.settings,
                              getattr(head, "eyelids", None))
            self._last = (float(t), est)
            return est
        if self._last is not None:
            age = float(t) - self._last[0]
            if 0 <= age <= self.settings.hold:
                return self._last[1]._replace(age=age)
        return OFF

    def reset(self) -> None:
        self._last = None
