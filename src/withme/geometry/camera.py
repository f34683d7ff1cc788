"""Camera intrinsics: the pinhole model, from the image size or a focal length (the camera
files, an OpenCV calibration or a ROS camera_info, are read by :mod:`withme.io.camerafile`).

Pixels follow OpenCV: u to the right, v down, origin at the centre of the top-left pixel;
the camera's optical frame is z forward, x right, y down. Focal lengths and the principal
point are in pixels; ``dist`` holds OpenCV distortion coefficients (k1, k2, p1, p2[, k3...]).

A camera file's reader checks it against this model: focal lengths from :data:`MIN_FOCAL`
to :data:`MAX_FOCAL` pixels and a ``distortion_model`` that withme applies
(:data:`DISTORTION_MODELS`). A calibration of another size is scaled to the images only when
the aspect ratio is the same (with a warning), else refused (:meth:`CameraIntrinsics.scaled_to`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from withme.errors import ConfigurationError

FloatArray = NDArray[np.float64]

#: Horizontal field of view assumed for an uncalibrated camera, degrees (a typical webcam).
DEFAULT_HFOV_DEG = 60.0

#: Focal lengths (pixels) a camera file may give: a 1-pixel-wide field of view of 180
#: degrees up to a telescope; outside, a typo (1e-300) or another unit.
MIN_FOCAL, MAX_FOCAL = 1.0, 1e6

#: ROS ``distortion_model`` values withme applies (OpenCV's pinhole distortion).
DISTORTION_MODELS = ("plumb_bob", "rational_polynomial")

#: Relative difference of aspect ratios below which a calibration is scaled to the images.
ASPECT_TOLERANCE = 0.01


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics (pixels) and OpenCV distortion coefficients of one camera."""

    fx: float
    fy: float
    cx: float
    cy: float
    dist: FloatArray = field(default_factory=lambda: np.zeros(5))
    width: int = 0
    height: int = 0

    def __post_init__(self) -> None:
        for name in ("fx", "fy"):
            value = float(getattr(self, name))
            if not np.isfinite(value) or value <= 0:
                raise ConfigurationError(
                    f"Expected a positive focal length '{name}', but got {value}."
                )
        for name in ("cx", "cy"):
            if not np.isfinite(float(getattr(self, name))):
                raise ConfigurationError(f"Expected a finite principal point '{name}'.")
        d = np.asarray(self.dist, dtype=np.float64).reshape(-1)
        if d.size not in (0, 4, 5, 8, 12, 14) or not np.all(np.isfinite(d)):
            raise ConfigurationError(
                f"Expected 4, 5, 8, 12 or 14 finite distortion coefficients, but got {d.size}."
            )
        object.__setattr__(self, "dist", d)

    @classmethod
    def from_image_size(
        cls, width: int, height: int, hfov_deg: float = DEFAULT_HFOV_DEG
    ) -> CameraIntrinsics:
        """Default for an uncalibrated camera: principal point at the image centre, square
        pixels, focal length giving ``hfov_deg`` horizontally (60 degrees, a typical webcam;
        ``fx = width / 2 / tan(hfov / 2)``), no distortion."""
        if width <= 0 or height <= 0:
            raise ConfigurationError(f"Expected a positive image size, but got {width}x{height}.")
        if not 0.0 < hfov_deg < 180.0:
            raise ConfigurationError(
                f"Expected 'hfov_deg' between 0 and 180 degrees, but got {hfov_deg}."
            )
        f = width / 2.0 / float(np.tan(np.radians(hfov_deg) / 2.0))
        return cls(f, f, width / 2.0, height / 2.0, np.zeros(5), int(width), int(height))

    @classmethod
    def from_focal(cls, focal: float, width: int, height: int) -> CameraIntrinsics:
        """Square pixels of focal length ``focal`` (pixels), principal point at the centre."""
        return cls(focal, focal, width / 2.0, height / 2.0, np.zeros(5), int(width), int(height))

    @property
    def matrix(self) -> FloatArray:
        """The 3x3 camera matrix K."""
        return np.array(
            [[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]], dtype=np.float64
        )

    def scaled_to(self, width: int, height: int) -> CameraIntrinsics:
        """The same camera at another resolution (e.g. a calibration at 1280x720 used on a
        640x360 stream), with a warning. Returns ``self`` when the size is unknown or equal;
        a WithmeError when the aspect ratio differs (cropped or stretched images: scaling
        would bend every angle)."""
        if self.width <= 0 or self.height <= 0 or (width, height) == (self.width, self.height):
            return self
        sx, sy = width / self.width, height / self.height
        if abs(sx / sy - 1.0) > ASPECT_TOLERANCE:
            raise ConfigurationError(
                f"The camera calibration is for {self.width}x{self.height} images, but the "
                f"images are {width}x{height}, another aspect ratio: give the calibration of "
                "this image size (scaling it would stretch every angle)."
            )
        import warnings

        from withme.errors import WithmeWarning

        warnings.warn(f"the camera calibration for {self.width}x{self.height} is scaled to "
                      f"the {width}x{height} images (same aspect ratio)", WithmeWarning,
                      stacklevel=2)
        return CameraIntrinsics(
            self.fx * sx, self.fy * sy, self.cx * sx, self.cy * sy, self.dist, width, height
        )
