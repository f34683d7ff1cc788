"""The face mesh's left-right vertex pairing, and the mirrored second look of the face-mesh
network: a mirrored crop gives the mirrored mesh (the pixel-centre convention), on a
photo and on a face rendered at a known pose."""

from __future__ import annotations

import numpy as np
import pytest

from withme.pose.meshmirror import MESH_MIDLINE, MIRROR_MAP, derive_mirror_map

cv2 = pytest.importorskip("cv2")

from withme.pose import unavailable_reason  # noqa: E402

needs_mesh = pytest.mark.skipif(
    unavailable_reason("mesh") is not None, reason=str(unavailable_reason("mesh"))
)


def test_mirror_map_pairs_the_known_vertices() -> None:
    assert np.array_equal(MIRROR_MAP[MIRROR_MAP], np.arange(468))  # an involution
    assert set(np.flatnonzero(MIRROR_MAP == np.arange(468))) == set(MESH_MIDLINE)
    for a, b in ((33, 263), (133, 362), (234, 454), (61, 291), (13, 13), (152, 152)):
        assert MIRROR_MAP[a] == b and MIRROR_MAP[b] == a


@pytest.fixture(scope="module")
def astronaut() -> np.ndarray:
    skimage_data = pytest.importorskip("skimage.data")
    return np.ascontiguousarray(cv2.cvtColor(skimage_data.astronaut(), cv2.COLOR_RGB2BGR))


def _mirrored(roi: object, width: int) -> object:
    """The crop of the mirrored image (x -> width - 1 - x, pixel centres) showing the
    mirror image of ``roi``'s crop."""
    from withme.pose.facemesh import Roi

    assert isinstance(roi, Roi)
    return Roi(width - 1 - roi.cx, roi.cy, roi.size, -roi.angle)


def _mirror_mesh(mesh: np.ndarray, width: int) -> np.ndarray:
    out = mesh[MIRROR_MAP].copy()
    out[:, 0] = width - 1 - out[:, 0]
    return out


@needs_mesh
def test_the_network_derives_the_same_pairing(astronaut: np.ndarray) -> None:
    """The mesh of a crop and of its mirror image (one run each, mirrored back) pair the
    vertices as :data:`MIRROR_MAP` does: derived again here on a face the table was not
    derived from."""
    from withme.pose import create_estimator
    from withme.pose.facemesh import FaceLandmarker, Roi

    est = create_estimator("mesh")
    landmarker = est.landmarker  # type: ignore[attr-defined]
    landmarker.mirror = False
    (pose,) = est.estimate(astronaut)
    roi = FaceLandmarker.roi(pose.mesh)
    w = astronaut.shape[1]
    mirrored = np.ascontiguousarray(astronaut[:, ::-1])
    pairs = []
    # five crops of the face: turned by -0.4 to 0.4 rad, 0.9 to 1.1 times the size
    for turn, scale in zip(np.linspace(-0.4, 0.4, 5), np.linspace(0.9, 1.1, 5), strict=True):
        crop = Roi(roi.cx, roi.cy, roi.size * scale, roi.angle + turn)
        a, _ = landmarker.mesh(astronaut, crop, bgr=True)
        b, _ = landmarker.mesh(mirrored, _mirrored(crop, w), bgr=True)
        b[:, 0] = w - 1 - b[:, 0]
        pairs.append((a, b))
    # one crop alone leaves a few close vertices ambiguous (4 of 468 here); five do not
    assert np.sum(derive_mirror_map(pairs[:1]) != MIRROR_MAP) <= 5
    assert np.array_equal(derive_mirror_map(pairs), MIRROR_MAP)
    # one network run alone is not symmetric: its mirrored mesh is off by a fraction of a
    # pixel on average, which the averaged run takes away (next test)
    a, b = pairs[2]
    assert np.abs(a - b[MIRROR_MAP])[:, :2].mean() > 0.05


def _rendered_face(yaw: float, pitch: float, roll: float) -> tuple[np.ndarray, object]:
    """A 640x480 frame of the astronaut's face on a head turned to (yaw, pitch, roll)
    degrees (AFLW convention), 0.7 m in front of a camera whose principal point is the
    image's centre in the pixel-centre convention ((w - 1) / 2)."""
    from withme.geometry.camera import CameraIntrinsics
    from withme.geometry.transforms import rotation_from_aflw_angles
    from withme.synthetic.session import TwoPersonVideo, _texture, render_frame

    w, h = 640, 480
    cam = CameraIntrinsics(600.0, 600.0, (w - 1) / 2, (h - 1) / 2, np.zeros(5), w, h)
    truth = [{"a": (rotation_from_aflw_angles(yaw, pitch, roll), np.array([0.0, 0.0, 0.7]))}]
    video = TwoPersonVideo(1, 10.0, (w, h), cam, truth, [{}], "", {"a": _texture("astronaut")})
    return render_frame(video, 0), cam


@needs_mesh
@pytest.mark.parametrize("face", ["photo", "rendered"])
def test_mirrored_crop_gives_the_mirrored_mesh(astronaut: np.ndarray, face: str) -> None:
    """The mesh in the mirror image of a crop (the mirrored image, the mirrored crop about
    the same pixel-centre axis x = (w - 1) / 2) is the mirror image of the mesh, to
    rounding: the crop, its mirror and the landmarks read back all share one pixel
    convention."""
    from withme.pose import create_estimator
    from withme.pose.facemesh import FaceLandmarker

    img = astronaut if face == "photo" else _rendered_face(25.0, -5.0, 8.0)[0]
    est = create_estimator("mesh")
    (pose,) = est.estimate(img)
    roi = FaceLandmarker.roi(pose.mesh)
    w = img.shape[1]
    landmarker = est.landmarker  # type: ignore[attr-defined]
    mesh, presence = landmarker.mesh(img, roi, bgr=True)
    other, presence2 = landmarker.mesh(
        np.ascontiguousarray(img[:, ::-1]), _mirrored(roi, w), bgr=True
    )
    np.testing.assert_allclose(_mirror_mesh(other, w)[:, :2], mesh[:, :2], atol=1e-3)
    np.testing.assert_allclose(other[MIRROR_MAP, 2], mesh[:, 2], atol=1e-3)
    # the presence is each crop's own run's (MediaPipe's score): close, not equal
    assert presence > 0.9 and presence2 > 0.9


@needs_mesh
def test_rendered_face_mirrored_gives_mirrored_angles() -> None:
    """A face rendered at a known pose, and the mirrored frame (whose true pose is the
    mirrored one): yaw and roll change sign, pitch stays, within the 1 degree that the
    detector's own asymmetry leaves (its crop of the mirrored frame is not exactly the
    mirrored crop); the turn between two renders is the rendered one."""
    from withme.pose import create_estimator

    est = create_estimator("mesh")
    angles = {}
    for yaw in (0.0, 30.0):
        img, cam = _rendered_face(yaw, -10.0, 5.0)
        est.camera = cam  # type: ignore[assignment]
        (p,) = est.estimate(img)
        (q,) = est.estimate(np.ascontiguousarray(img[:, ::-1]))
        assert abs(p.yaw + q.yaw) < 1.0
        assert abs(p.roll + q.roll) < 1.0
        assert abs(p.pitch - q.pitch) < 1.0
        angles[yaw] = p.angles
    assert angles[30.0][0] - angles[0.0][0] == pytest.approx(30.0, abs=5.0)


@needs_mesh
def test_presence_is_the_crops_own_run(astronaut: np.ndarray) -> None:
    """The averaged mesh keeps the presence score of the crop's own run (MediaPipe's, for
    which its thresholds are made); below ``min_presence`` the mirror image is not run and
    the mesh is that run's alone."""
    from withme.pose import create_estimator
    from withme.pose.facemesh import FaceLandmarker

    est = create_estimator("mesh")
    (pose,) = est.estimate(astronaut)
    roi = FaceLandmarker.roi(pose.mesh)
    landmarker = est.landmarker  # type: ignore[attr-defined]
    averaged, presence = landmarker.mesh(astronaut, roi, bgr=True)
    skipped, same = landmarker.mesh(astronaut, roi, bgr=True, min_presence=1.01)
    landmarker.mirror = False
    single, alone = landmarker.mesh(astronaut, roi, bgr=True)
    assert presence == same == alone
    assert np.array_equal(skipped, single)
    assert not np.allclose(averaged, single, atol=0.05)


@needs_mesh
@pytest.mark.parametrize("bgr", [True, False])
def test_the_mirror_crop_is_the_warp_of_the_mirrored_map(astronaut: np.ndarray, bgr: bool) -> None:
    """The mirror image is read out of the crop's own warp made one pixel wider (no second
    warp): it must be, pixel for pixel, the warp with the mirrored map, for crops inside
    the image, across its edges, turned, and smaller or larger than the input."""
    from withme.pose import create_estimator
    from withme.pose.facemesh import LANDMARK_SIZE, Roi, _crop_rgb, mirrored_matrix

    landmarker = create_estimator("mesh").landmarker  # type: ignore[attr-defined]
    image = astronaut if bgr else np.ascontiguousarray(astronaut[..., ::-1])
    h, w = image.shape[:2]
    rng = np.random.default_rng(3)
    warp = {"flags": cv2.INTER_LINEAR, "borderMode": cv2.BORDER_REPLICATE}
    for _ in range(200):
        roi = Roi(rng.uniform(-0.2 * w, 1.2 * w), rng.uniform(-0.2 * h, 1.2 * h),
                  rng.uniform(20, 1.5 * max(w, h)), rng.uniform(-np.pi, np.pi))
        m = roi.corner_matrix(LANDMARK_SIZE)
        crop, flipped = landmarker._crop(image, m, bgr, True)
        assert np.array_equal(crop, _crop_rgb(image, m, LANDMARK_SIZE, bgr, **warp))
        mirrored = _crop_rgb(image, mirrored_matrix(m, LANDMARK_SIZE), LANDMARK_SIZE, bgr, **warp)
        assert np.array_equal(flipped, mirrored)
        assert crop.flags.c_contiguous and flipped.flags.c_contiguous
    crop_alone, none = landmarker._crop(image, m, bgr, False)
    assert none is None and np.array_equal(crop_alone, crop)
