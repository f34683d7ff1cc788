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
        from scipy.spatial.transform import Rotation

        q = np.asarray(Rotation.from_matrix(rotation).as_quat(), dtype=np.float64)
        if self._last_q is not None and float(q @ self._last_q) < 0:
            q = -q
        self._last_q = q
        qs = self.rotation(q, t)
        qs /= max(float(np.linalg.norm(qs)), 1e-12)
        r = np.asarray(Rotation.from_quat(qs).as_matrix(), dtype=np.float64)
        return r, self.translation(translation, t)
