"""Eye gaze on a real face (scikit-image's astronaut photograph, frontal, eyes 19 px wide)
through the mesh backend's iris network: moving the irises in the image turns the eyes,
mirroring the image flips that turn, a face too small turns the eyes off and leaves the
head's direction."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

cv2 = pytest.importorskip("cv2")

from withme.pose import unavailable_reason  # noqa: E402

if unavailable_reason("mesh"):
    pytest.skip(f"mesh: {unavailable_reason('mesh')}", allow_module_level=True)

from withme.attention.eyes import EyeEstimate, EyeGazeModel  # noqa: E402
from withme.attention.models import AttentionSettings, PersonAttention  # noqa: E402
from withme.geometry.scene import SceneView, Sphere  # noqa: E402
from withme.pose import create_estimator  # noqa: E402


@pytest.fixture(scope="module")
def astronaut() -> np.ndarray:
    skimage_data = pytest.importorskip("skimage.data")
    return np.ascontiguousarray(cv2.cvtColor(skimage_data.astronaut(), cv2.COLOR_RGB2BGR))


@pytest.fixture(scope="module")
def estimator() -> Any:
    return create_estimator("mesh", iris=True, max_faces=1)


def pose_of(estimator: Any, image: np.ndarray) -> Any:
    poses = estimator.estimate(image, None)
    assert len(poses) == 1 and poses[0].iris is not None and poses[0].eyelids is not None
    return poses[0]


def eyes_of(estimator: Any, image: np.ndarray) -> EyeEstimate:
    return EyeGazeModel().update(0.0, pose_of(estimator, image))


def shift_irises(image: np.ndarray, pose: Any, dx: int) -> np.ndarray:
    """The image with each iris disc (its network radius, +5 %) moved ``dx`` pixels along
    the image's x axis, the rest of the eye kept."""
    out = image.copy()
    for k in range(2):
        c = pose.iris[k, 0]
        r = float(np.linalg.norm(pose.iris[k, 1] - pose.iris[k, 3])) / 2
        half = int(r * 1.6)
        x0, y0 = round(float(c[0])), round(float(c[1]))
        patch = image[y0 - half:y0 + half + 1, x0 - half:x0 + half + 1].astype(np.float32)
        moved = cv2.warpAffine(patch, np.float32([[1, 0, dx], [0, 1, 0]]),
                               (2 * half + 1, 2 * half + 1), borderMode=cv2.BORDER_REFLECT)
        yy, xx = np.mgrid[-half:half + 1, -half:half + 1]
        mask = (np.hypot(xx - dx, yy) <= r * 1.05).astype(np.float32)[..., None]
        out[y0 - half:y0 + half + 1, x0 - half:x0 + half + 1] = (
            mask * moved + (1 - mask) * patch).astype(np.uint8)
    return out


def test_moved_irises_turn_the_eyes_and_the_mirror_turns_them_back(
    estimator: Any, astronaut: np.ndarray
) -> None:
    pose = pose_of(estimator, astronaut)
    width = float(np.linalg.norm(pose.mesh[133, :2] - pose.mesh[33, :2]))
    assert 15 < width < 25
    base = eyes_of(estimator, astronaut)
    assert 0 < base.weight < 1  # a 19 px eye: between the size ramp's 12 and 30 px
    assert abs(base.yaw) < 10  # she looks at the camera
    mirror = eyes_of(estimator, np.ascontiguousarray(astronaut[:, ::-1]))
    for dx in (3, -3):
        moved = shift_irises(astronaut, pose, dx)
        turned = eyes_of(estimator, moved)
        back = eyes_of(estimator, np.ascontiguousarray(moved[:, ::-1]))
        # image +x is the subject's left (+ yaw); the model predicts about 26 degrees for
        # 3 px on a 19 px eye, the network follows the disc part of the way
        assert 5 < np.sign(dx) * (turned.yaw - base.yaw) < 30
        assert 5 < -np.sign(dx) * (back.yaw - mirror.yaw) < 30


def test_a_small_face_has_its_eyes_off_and_the_head_direction(
    estimator: Any, astronaut: np.ndarray
) -> None:
    small = cv2.resize(astronaut, None, fx=0.4, fy=0.4, interpolation=cv2.INTER_AREA)
    pose = pose_of(estimator, small)
    assert float(np.linalg.norm(pose.mesh[133, :2] - pose.mesh[33, :2])) < 12
    view = SceneView(None, ("robot",), ("robot",), np.zeros((1, 3)), np.eye(3)[None],
                     (Sphere(0.1),))
    est = PersonAttention(AttentionSettings("eyehead", head_share=1.0, eyes=True)).update(
        0.0, pose, view)
    assert est.gaze is not None and est.gaze.eyes is not None
    assert est.gaze.eyes.weight == 0.0
    assert np.allclose(est.gaze.direction, pose.rotation[:, 0], atol=1e-12)


def test_track_eyes_writes_the_gaze_and_refuses_other_methods(
    astronaut: np.ndarray, tmp_path: Any, capsys: pytest.CaptureFixture[str]
) -> None:
    """``withme track --eyes`` on a short video of the photograph: every frame's JSON has
    the gaze with its eyes on (the iris on keyframes, held between them) at the weight of
    a 19 px eye; ``--method paper`` with ``--eyes`` is an error."""
    import json

    from withme.cli import main

    video = tmp_path / "astronaut.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 10.0, (512, 512))
    for _ in range(6):
        writer.write(astronaut)
    writer.release()
    out = str(tmp_path / "run")
    args = ["track", str(video), "--scene", "hri2016", "--out", out, "--no-progress",
            "--json-lines", "--eyes", "--attention", "eyehead"]
    assert main(args) == 0
    lines = [json.loads(x) for x in capsys.readouterr().out.splitlines() if x.strip()]
    gazes = [p["gaze"] for r in lines for p in r["persons"] if p["gaze"] is not None]
    assert len(lines) == 6 and len(gazes) == 6
    for g in gazes:
        assert g["eyes"] is not None and 0 < g["eyes"]["weight"] < 1
    assert main([*args[:6], "--eyes", "--method", "paper"]) == 2
    assert "need the iris points of the head-pose method 'mesh', not 'paper'" in (
        capsys.readouterr().err)
