"""The crops of the face networks, in withme's pixel coordinates (OpenCV's: integers are
pixel centres). The iris crop follows MediaPipe's continuous coordinates (0 = the left/top
edge of the first pixel; ImageCroppingCalculator): a dot at a known sub-pixel position lands
where that convention puts it and maps back onto itself; the crop of a mirrored image with
the mirrored rectangle is the mirrored crop, and mirrored crop positions (``out - x``) map
back onto the mirrored image positions. The mesh crop and the detector input put the
rectangle's corners on the crop's pixel coordinates 0 and ``out`` (ImageToTensorCalculator
on the CPU). On a real face (scikit-image's astronaut), the iris centres of the mirrored
image are the mirror of the iris centres."""

from __future__ import annotations

import math

import numpy as np
import pytest

cv2 = pytest.importorskip("cv2")

from withme.pose.facemesh import IRIS_SIZE, Roi, square_matrix  # noqa: E402

W, H = 200, 160


def dot(x: float, y: float, sigma: float = 2.5) -> np.ndarray:
    """A bright Gaussian dot centred at pixel coordinates (x, y), float32 image."""
    yy, xx = np.mgrid[0:H, 0:W].astype(np.float64)
    return np.exp(-((xx - x) ** 2 + (yy - y) ** 2) / (2 * sigma**2)).astype(np.float32)


def centroid(img: np.ndarray) -> np.ndarray:
    """The intensity-weighted centre (pixel coordinates) of an image's bright part."""
    w = np.clip(img - 0.05 * img.max(), 0, None).astype(np.float64)
    yy, xx = np.mgrid[0 : img.shape[0], 0 : img.shape[1]]
    return np.array([(w * xx).sum() / w.sum(), (w * yy).sum() / w.sum()])


@pytest.mark.parametrize(
    "roi",
    [Roi(97.3, 81.6, 60.0, 0.0), Roi(101.2, 78.4, 44.5, 0.35), Roi(95.0, 85.0, 150.0, -0.6)],
)
def test_a_dot_lands_where_mediapipe_puts_it_and_maps_back(roi: Roi) -> None:
    x, y = 104.37, 75.81
    crop = cv2.warpAffine(dot(x, y), roi.matrix(IRIS_SIZE), (IRIS_SIZE, IRIS_SIZE),
                          flags=cv2.INTER_LINEAR)
    # MediaPipe: T = out / size * R (X - C) + out / 2 in continuous coordinates, X = x + 0.5,
    # C = centre + 0.5 (R turns by -angle); the crop's pixel coordinate is T - 0.5
    s = IRIS_SIZE / roi.size
    c, si = math.cos(roi.angle), math.sin(roi.angle)
    dx, dy = x - roi.cx, y - roi.cy
    expected = np.array([s * (c * dx + si * dy), s * (-si * dx + c * dy)]) + IRIS_SIZE / 2 - 0.5
    found = centroid(crop)
    assert np.allclose(found, expected, atol=0.03), (found, expected)
    # and back: the crop position in continuous coordinates (found + 0.5) is the dot
    back = roi.to_image((found + 0.5)[None], IRIS_SIZE)[0]
    assert np.allclose(back, (x, y), atol=0.03 / s + 1e-9), back


def test_the_roi_centre_is_the_crop_centre() -> None:
    # the crop centre (out - 1) / 2 in pixel coordinates is the ROI's centre, not out / 2
    roi = Roi(100.0, 80.0, 64.0, 0.0)  # one image pixel per crop pixel
    crop = cv2.warpAffine(dot(100.0, 80.0), roi.matrix(64), (64, 64), flags=cv2.INTER_LINEAR)
    assert np.allclose(centroid(crop), (31.5, 31.5), atol=0.01)


@pytest.mark.parametrize("angle", [0.0, 0.3, -0.45])
def test_the_crop_of_the_mirror_is_the_mirrored_crop(angle: float) -> None:
    rng = np.random.default_rng(3)
    img = cv2.GaussianBlur(rng.uniform(0, 255, (H, W, 3)).astype(np.float32), (0, 0), 1.5)
    roi = Roi(91.7, 77.2, 71.3, angle)
    mirrored = Roi(W - 1 - roi.cx, roi.cy, roi.size, -angle)
    a = cv2.warpAffine(img, roi.matrix(IRIS_SIZE), (IRIS_SIZE, IRIS_SIZE),
                       flags=cv2.INTER_LINEAR)
    b = cv2.warpAffine(np.ascontiguousarray(img[:, ::-1]), mirrored.matrix(IRIS_SIZE),
                       (IRIS_SIZE, IRIS_SIZE), flags=cv2.INTER_LINEAR)
    # OpenCV's bilinear weights are quantised to 1/32 of a pixel: a few intensity levels
    assert np.abs(b[:, ::-1] - a).max() < 1.0
    # a crop position T and its mirror out - T (MediaPipe's flip) map to mirrored pixels
    t = np.array([[10.25, 40.5], [31.0, 2.75], [63.5, 63.5]])
    p = roi.to_image(t, IRIS_SIZE)
    q = mirrored.to_image(np.column_stack([IRIS_SIZE - t[:, 0], t[:, 1]]), IRIS_SIZE)
    assert np.allclose(q[:, 0], W - 1 - p[:, 0], atol=1e-9)
    assert np.allclose(q[:, 1], p[:, 1], atol=1e-9)


def test_the_mesh_crop_puts_the_roi_corners_on_pixel_coordinates_0_and_out() -> None:
    # MediaPipe's ImageToTensorCalculator on the CPU, and the face-mesh network's landmarks
    # read as pixel coordinates of its input: half a crop pixel right of the continuous map
    roi = Roi(101.2, 78.4, 44.5, 0.35)
    out = 192
    m = roi.corner_matrix(out)
    assert np.allclose(m[:, 2] - roi.matrix(out)[:, 2], 0.5)
    c, si = math.cos(roi.angle), math.sin(roi.angle)
    half = roi.size / 2
    corners = np.array([[roi.cx + c * u - si * v, roi.cy + si * u + c * v]
                        for u, v in ((-half, -half), (half, -half), (half, half))])
    assert np.allclose(corners @ m[:, :2].T + m[:, 2], [[0, 0], [out, 0], [out, out]])
    x, y = 104.37, 75.81
    crop = cv2.warpAffine(dot(x, y), m, (out, out), flags=cv2.INTER_LINEAR)
    found = centroid(crop)
    assert np.allclose(roi.to_image(found[None], out)[0], (x, y), atol=0.01)


def test_the_detector_square_puts_its_corners_on_pixel_coordinates_0_and_out() -> None:
    x0, y0, side, out = -20, 0, 240, 192  # a letterbox wider than the image
    m = square_matrix(x0, y0, side, out)
    corners = np.array([[x0, y0], [x0 + side, y0 + side]], dtype=np.float64)
    assert np.allclose(corners @ m[:, :2].T + m[:, 2], [[0, 0], [out, out]])


def test_the_irises_of_a_mirrored_face_are_the_mirrored_irises() -> None:
    from withme.pose import create_estimator, unavailable_reason

    if unavailable_reason("mesh"):
        pytest.skip(f"mesh: {unavailable_reason('mesh')}")
    skimage_data = pytest.importorskip("skimage.data")
    from withme.geometry.camera import CameraIntrinsics

    img = np.ascontiguousarray(cv2.cvtColor(skimage_data.astronaut(), cv2.COLOR_RGB2BGR))
    h, w = img.shape[:2]
    est = create_estimator("mesh", iris=True, max_faces=1)
    est.camera = CameraIntrinsics(500.0, 500.0, (w - 1) / 2, (h - 1) / 2, np.zeros(5), w, h)
    (p,), (q,) = est.estimate(img), est.estimate(np.ascontiguousarray(img[:, ::-1]))
    assert p.iris is not None and q.iris is not None
    # each eye's iris centre in the mirror is the mirror of the other eye's: per eye, the
    # sums of x are w - 1 to well under half a crop pixel (0.7 image pixels here; the flip
    # read as pixel coordinates put them 1 crop pixel off: +0.63 px per eye)
    bias = (p.iris[:, 0, 0].sum() + q.iris[:, 0, 0].sum()) / 2 - (w - 1)
    assert abs(bias) < 0.2, bias
    assert np.allclose(p.iris[::-1, 0, 1], q.iris[:, 0, 1], atol=0.5)
