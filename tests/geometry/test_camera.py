"""Camera intrinsics: defaults, checks, scaling to another image size (the camera files:
tests/io/test_camerafile.py)."""

from __future__ import annotations

import numpy as np
import pytest

from withme.errors import WithmeError, WithmeWarning
from withme.geometry.camera import CameraIntrinsics


def test_default_from_image_size() -> None:
    cam = CameraIntrinsics.from_image_size(640, 360)
    assert cam.fx == pytest.approx(320 / np.tan(np.radians(30)))
    assert (cam.cx, cam.cy, cam.width, cam.height) == (320, 180, 640, 360)
    assert not cam.dist.any()
    with pytest.raises(WithmeError, match="positive image size"):
        CameraIntrinsics.from_image_size(0, 10)
    with pytest.raises(WithmeError, match="'hfov_deg' between 0 and 180"):
        CameraIntrinsics.from_image_size(10, 10, hfov_deg=200)


def test_invalid_intrinsics() -> None:
    with pytest.raises(WithmeError, match="positive focal length 'fx'"):
        CameraIntrinsics(0, 1, 0, 0)
    with pytest.raises(WithmeError, match="finite principal point 'cy'"):
        CameraIntrinsics(1, 1, 0, float("nan"))
    with pytest.raises(WithmeError, match="distortion coefficients, but got 3"):
        CameraIntrinsics(1, 1, 0, 0, np.zeros(3))


def test_scaled_to() -> None:
    cam = CameraIntrinsics(600, 600, 320, 240, np.zeros(5), 640, 480)
    half = cam.scaled_to(320, 240)
    assert (half.fx, half.cx, half.cy) == (300, 160, 120)
    assert cam.scaled_to(640, 480) is cam


def test_another_size_scales_only_with_the_same_aspect_ratio() -> None:
    cam = CameraIntrinsics(900, 900, 640, 360, np.zeros(5), 1280, 720)
    with pytest.warns(WithmeWarning, match="1280x720 is scaled to the 640x360"):
        half = cam.scaled_to(640, 360)
    assert (half.fx, half.cx, half.cy) == (450, 320, 180)
    with pytest.raises(WithmeError, match="1280x720 images, but the images are 450x450"):
        cam.scaled_to(450, 450)
