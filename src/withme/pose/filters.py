"""Temporal smoothing: the one-euro filter (Casiez, Roussel and Vogel, CHI 2012).

A first-order low-pass filter whose cutoff frequency rises with the speed of the signal:
``cutoff = min_cutoff + beta * |dx/dt|``. At rest it removes jitter strongly (cutoff
``min_cutoff`` Hz); during fast head turns it follows with little lag. The speed itself is
low-passed at ``d_cutoff`` Hz.

Defaults for head poses (tuned by eye on the shared face videos, 24-30 fps):

* rotation, filtered as a unit quaternion (x, y, z, w; sign kept continuous, renormalised):
  ``min_cutoff = 1.0`` Hz, ``beta = 1.5`` s (a head turning at 90 deg/s moves the quaternion by
  about 0.8 /s, which lifts the cutoff to about 2.2 Hz);
* translation in metres: ``min_cutoff = 1.0`` Hz, ``beta = 5.0`` s/m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def _alpha(cutoff: float, dt: float) -> float:
    tau = 1.0 / (2.0 * math.pi * cutoff)
    return 1.0 / (1.0 + tau / dt)


@dataclass
class OneEuroFilter:
    """One-euro filter of a vector signal sampled at irregular times (seconds)."""

    min_cutoff: float = 1.0
    beta: float = 0.0
    d_cutoff: float = 1.0
    _x: FloatArray | None = field(default=None, init=False, repr=False)
    _dx: FloatArray | None = field(default=None, init=False, repr=False)
    _t: float | None = field(default=None, init=False, repr=False)

    def reset(self) -> None:
        self._x = self._dx = None
        self._t = None

    def __call__(self, x: FloatArray, t: float) -> FloatArray:
        x = np.asarray(x, dtype=np.float64)
        if self._x is None or self._t is None or self._dx is None or t <= self._t:
            self._x, self._dx, self._t = x.copy(), np.zeros_like(x), t
            return x.copy()
        dt = t - self._t
        dx = (x - self._x) / dt
        a_d = _alpha(self.d_cutoff, dt)
        self._dx = a_d * dx + (1.0 - a_d) * self._dx
        cutoff = self.min_cutoff + self.beta * float(np.linalg.norm(self._dx))
        a = _alpha(cutoff, dt)
        self._x = a * x + (1.0 - a) * self._x
        self._t = t
        return self._x.copy()


@dataclass
class PoseFilter:
    """One-euro smoothing of a rigid pose: rotation as a quaternion, translation in metres."""

    rotation: OneEuroFilter = field(default_factory=lambda: OneEuroFilter(1.0, 1.5, 1.0))
    translation: OneEuroFilter = field(default_factory=lambda: OneEuroFilter(1.0, 5.0, 1.0))
    _last_q: FloatArray | None = field(default=None, init=False, repr=False)

    def reset(self) -> None:
        self.rotation.reset()
        self.translation.reset()
        self._last_q = None

    def __call__(
        self, rotation: FloatArray, translation: FloatArray, t: float
    ) -> tuple[FloatArray, FloatArray]:
        q = quaternion_from_matrix(rotation)
        if self._last_q is not None and float(q @ self._last_q) < 0:
            q = -q
        self._last_q = q
        qs = self.rotation(q, t)
        return matrix_from_quaternion(qs), self.translation(translation, t)


def quaternion_from_matrix(r: FloatArray) -> FloatArray:
    """Unit quaternion (x, y, z, w) of a rotation matrix (Shepperd's method)."""
    m = np.asarray(r, dtype=np.float64)
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, s / 4]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = [s / 4, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s]
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = [(m[0, 1] + m[1, 0]) / s, s / 4, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = [(m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, s / 4, (m[1, 0] - m[0, 1]) / s]
    v = np.array(q, dtype=np.float64)
    return v / np.linalg.norm(v)


def matrix_from_quaternion(q: FloatArray) -> FloatArray:
    """Rotation matrix of a quaternion (x, y, z, w), normalised first."""
    x, y, z, w = np.asarray(q, dtype=np.float64) / max(float(np.linalg.norm(q)), 1e-12)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ],
        dtype=np.float64,
    )
