"""Head pose on real faces: zero pose, mirror symmetry, model round trips, errors."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from conftest import shared_path as shared
from withme.errors import WithmeError
from withme.geometry.camera import CameraIntrinsics
from withme.geometry.transforms import (
    Transform,
    aflw_angles_from_rotation,
    rotation_from_aflw_angles,
)

cv2 = pytest.importorskip("cv2")
pytest.importorskip("dlib")

from withme.pose import unavailable_reason  # noqa: E402

for _method in ("mesh", "paper"):
    if unavailable_reason(_method):
        pytest.skip(f"{_method}: {unavailable_reason(_method)}", allow_module_level=True)

from withme.pose import METHODS, HeadPose, create_estimator  # noqa: E402
from withme.pose.filters import (  # noqa: E402
    OneEuroFilter,
    PoseFilter,
    matrix_from_quaternion,
    quaternion_from_matrix,
)
from withme.pose.headmodel import HEAD_MODEL_MM, MESH_TO_68, model_points_from_68  # noqa: E402
from withme.pose.mesh import fit_mesh  # noqa: E402
from withme.pose.models import load_shape_predictor, predictor_path  # noqa: E402
from withme.pose.solve import align_similarity, project, solve_pnp  # noqa: E402
from withme.pose.tracking import IdAssigner  # noqa: E402


@pytest.fixture(scope="module")
def astronaut() -> np.ndarray:
    skimage_data = pytest.importorskip("skimage.data")
    return np.ascontiguousarray(cv2.cvtColor(skimage_data.astronaut(), cv2.COLOR_RGB2BGR))


@pytest.fixture(scope="module")
def estimators() -> dict[str, Any]:
    return {m: create_estimator(m) for m in METHODS}


def test_methods() -> None:
    assert METHODS[0] == "mesh" and "paper" in METHODS


@pytest.mark.parametrize("method", ["mesh", "paper"])
def test_frontal_face_gives_near_zero_rotation(
    estimators: dict[str, Any], astronaut: np.ndarray, method: str
) -> None:
    poses = estimators[method].estimate(astronaut)
    assert len(poses) == 1
    pose = poses[0]
    assert isinstance(pose, HeadPose)
    # she looks into the camera: zero relative to the line of sight to her face
    assert np.abs(pose.view_angles).max() < 6.0
    assert pose.landmarks.shape == (68, 2)
    assert 0.0 < pose.quality <= 1.0
    assert 0.3 < pose.translation[2] < 1.5  # metres in front of the camera
    assert pose.translation[1] < 0  # the face is in the upper half of the image
    x, y, w, h = pose.box
    assert 150 < x + w / 2 < 300 and 50 < y + h / 2 < 200
    t = pose.transform
    assert isinstance(t, Transform)
    np.testing.assert_allclose(t.rotation, pose.rotation)


def test_frontal_aflw_image(estimators: dict[str, Any]) -> None:
    # labelled yaw -2.5, pitch -0.5, roll 3.3 degrees
    img = cv2.imread(str(shared("aflw2000", "images", "image00039.jpg")))
    for est in estimators.values():
        est.camera = CameraIntrinsics.from_focal(500, img.shape[1], img.shape[0])
        (pose,) = est.estimate(img)
        est.camera = None
        assert np.abs(pose.angles).max() < 5.0


def _centre(p: HeadPose) -> float:
    return p.box[0] + p.box[2] / 2


@pytest.mark.parametrize("method", ["mesh", "paper"])
def test_mirroring_flips_yaw_and_roll(
    estimators: dict[str, Any], astronaut: np.ndarray, method: str
) -> None:
    img = cv2.imread(str(shared("faces", "2009_004587.jpg")))
    for image in (astronaut, img):
        est = estimators[method]
        poses = sorted(est.estimate(image), key=_centre)
        mirrored = sorted(est.estimate(np.ascontiguousarray(image[:, ::-1])), key=_centre)[::-1]
        assert poses and len(poses) == len(mirrored)
        for p, q in zip(poses, mirrored, strict=True):
            assert abs(p.yaw + q.yaw) < 3.0 + 0.1 * abs(p.yaw)
            assert abs(p.roll + q.roll) < 3.0
            assert abs(p.pitch - q.pitch) < 3.0


def test_projected_model_recovers_pose() -> None:
    camera = CameraIntrinsics(800, 800, 320, 240, np.zeros(5), 640, 480)
    for yaw, pitch, roll, t in [
        (0, 0, 0, (0.0, 0.0, 0.8)),
        (30, -10, 5, (0.1, -0.05, 1.2)),
        (-50, 20, -15, (-0.2, 0.1, 2.0)),
    ]:
        truth = Transform(rotation_from_aflw_angles(yaw, pitch, roll), np.array(t))
        pts = project(HEAD_MODEL_MM, truth, camera)
        fit = solve_pnp(pts, camera)
        assert fit.plausible() and fit.residual < 1e-6
        assert aflw_angles_from_rotation(fit.transform.rotation) == pytest.approx(
            (yaw, pitch, roll), abs=1e-3
        )
        np.testing.assert_allclose(fit.transform.translation, t, atol=1e-5)


def test_mesh_fit_recovers_pose_of_a_weak_perspective_view() -> None:
    # a synthetic 68-point "mesh": the head model's points where the fit reads them, the
    # others spread on the model's bounding box; viewed far away (nearly orthographic)
    rng = np.random.default_rng(0)
    shape = rng.uniform(-60, 60, size=(68, 3)) + np.array([-40.0, 0.0, -60.0])
    for i, row in zip((27, 36, 45, 1, 15, 8, 30), HEAD_MODEL_MM[:7], strict=True):
        shape[i] = row
    shape[62] = shape[66] = HEAD_MODEL_MM[7]
    camera = CameraIntrinsics(5000, 5000, 320, 240, np.zeros(5), 640, 480)
    truth = Transform(rotation_from_aflw_angles(40, -15, 10), np.array([0.0, 0.0, 10.0]))
    p_cam = (shape / 1000.0) @ truth.rotation.T + truth.translation
    uv = p_cam[:, :2] / p_cam[:, 2:] * 5000 + [320, 240]
    mesh = np.column_stack([uv, (p_cam[:, 2] - 10.0) * 500.0])  # z in pixel scale
    cand = fit_mesh(mesh, camera)
    assert aflw_angles_from_rotation(cand.fit.transform.rotation) == pytest.approx(
        (40, -15, 10), abs=0.5
    )
    np.testing.assert_allclose(cand.fit.transform.translation, truth.translation, atol=0.01)
    assert len(MESH_TO_68) == 68


def test_align_similarity() -> None:
    rng = np.random.default_rng(1)
    a = rng.normal(size=(10, 3))
    r = rotation_from_aflw_angles(20, 30, -40)
    b = 2.5 * a @ r.T + [1, 2, 3]
    r2, s, t = align_similarity(a, b)
    np.testing.assert_allclose(r2, r, atol=1e-9)
    assert s == pytest.approx(2.5) and t == pytest.approx([1, 2, 3])


def test_model_points_from_68() -> None:
    lm = np.arange(136, dtype=float).reshape(68, 2)
    pts = model_points_from_68(lm)
    np.testing.assert_allclose(pts[0], lm[27])
    np.testing.assert_allclose(pts[7], (lm[62] + lm[66]) / 2)


def test_no_face(estimators: dict[str, Any]) -> None:
    dogs = cv2.imread(str(shared("faces", "dogs.jpg")))
    for est in estimators.values():
        assert est.estimate(dogs) == []
    blank = np.zeros((240, 320, 3), np.uint8)
    for est in estimators.values():
        assert est.estimate(blank) == []
        assert est.estimate(blank, 0.0) == []


def test_one_euro_filter() -> None:
    f = OneEuroFilter(min_cutoff=1.0, beta=0.0)
    assert f(np.array([0.0]), 0.0) == pytest.approx([0.0])
    out = [f(np.array([0.0 if i < 5 else 1.0]), i / 30)[0] for i in range(1, 60)]
    assert all(0 <= v <= 1 for v in out) and out[3] == 0.0
    assert 0.0 < out[10] < out[30] < 1.0  # a smooth approach to the step
    pf = PoseFilter()
    r0 = rotation_from_aflw_angles(0, 0, 0)
    for i in range(10):
        r, _ = pf(rotation_from_aflw_angles(i * 2.0, 0, 0), np.array([0, 0, 1.0]), i / 30)
        np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-9)
    assert 0 < aflw_angles_from_rotation(r)[0] < 18.0
    assert not np.allclose(r, r0)


def test_quaternion_conversions() -> None:
    from scipy.spatial.transform import Rotation

    rots = Rotation.random(50, random_state=3)
    for r in [*rots.as_matrix(), np.eye(3), np.diag([1.0, -1, -1]), np.diag([-1.0, 1, -1])]:
        q = quaternion_from_matrix(r)
        ref = Rotation.from_matrix(r).as_quat()
        assert abs(abs(float(q @ ref)) - 1) < 1e-9
        np.testing.assert_allclose(matrix_from_quaternion(q), r, atol=1e-9)


def test_ids_stay_stable() -> None:
    ids = IdAssigner()
    a, b = (0.0, 0.0, 10.0, 10.0), (50.0, 50.0, 10.0, 10.0)
    first = [t.face_id for t in ids.assign([a, b])]
    moved = [t.face_id for t in ids.assign([(51.0, 51.0, 10.0, 10.0), (1.0, 0.0, 10.0, 10.0)])]
    assert first == [0, 1] and moved == [1, 0]
    for _ in range(5):
        ids.assign([])
    assert [t.face_id for t in ids.assign([a])] == [2]  # forgotten; ids are never reused


def test_errors(estimators: dict[str, Any], tmp_path: Path) -> None:
    with pytest.raises(WithmeError, match="Unknown head-pose method 'x'; expected one of mesh"):
        create_estimator("x")
    with pytest.raises(WithmeError, match="Invalid option for method 'paper'"):
        create_estimator("paper", bogus=1)
    with pytest.raises(WithmeError, match="'max_faces' of at least 1"):
        create_estimator("paper", max_faces=0)
    with pytest.raises(WithmeError, match="'min_detection_confidence' between 0 and 1"):
        create_estimator("mesh", min_detection_confidence=2.0)
    with pytest.raises(WithmeError, match="'mesh_every' of at least 1"):
        create_estimator("mesh", mesh_every=0)
    est = estimators["paper"]
    with pytest.raises(WithmeError, match=r"uint8 array of shape \(h, w, 3\) in BGR order"):
        est.estimate(np.zeros((10, 10, 3), np.float32))
    with pytest.raises(WithmeError, match="at least 8x8 pixels"):
        est.estimate(np.zeros((4, 4, 3), np.uint8))
    with pytest.raises(WithmeError, match=r"nothere\.dat: model file not found"):
        load_shape_predictor(tmp_path / "nothere.dat")
    broken = tmp_path / "broken.dat"
    broken.write_bytes(b"not a model")
    with pytest.raises(WithmeError, match=r"broken\.dat: not a valid dlib shape predictor"):
        load_shape_predictor(broken)
    assert predictor_path().is_file()


def test_aflw_angles_of_headpose() -> None:
    r = rotation_from_aflw_angles(10, 20, 30)
    p = HeadPose(0, r, np.array([0, 0, 1.0]), (0, 0, 1, 1), np.zeros((68, 2)), 1.0)
    assert (p.yaw, p.pitch, p.roll) == pytest.approx((10, 20, 30))
    assert p.view_angles == pytest.approx((10, 20, 30))
    assert not math.isnan(p.quality)
