"""Eye gaze from iris points on generated faces: the eyeball model projected by a pinhole
camera with a known head turn and a known eye turn, the reliability weights, the fusion,
the attention models with --eyes, and bad input."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import pytest

from withme.attention.eyes import (
    EAR_POINTS,
    EYE_CORNERS,
    EYE_WIDTH_MM,
    IRIS_RADIUS_MM,
    LID_EAR_POINTS,
    EyeGazeModel,
    EyeSettings,
    eye_direction,
    eye_in_head,
    eye_view_angles,
    fuse,
    view_yaw_pitch,
)
from withme.attention.models import AttentionSettings, PersonAttention, gaze_json
from withme.errors import WithmeError
from withme.geometry.scene import SceneView, Sphere

FOCAL = 800.0  # pixels
CENTRE = np.array([320.0, 240.0])
#: facing the camera: forward -z, the face's left +x (the image's right), up -y
FACING = np.column_stack([[0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


def rot_z(deg: float) -> np.ndarray:
    a = math.radians(deg)
    return np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])


def rot_y(deg: float) -> np.ndarray:  # about the face's left axis: + = the face looks down
    a = math.radians(deg)
    return np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]])


class Face(NamedTuple):
    rotation: np.ndarray
    translation: np.ndarray
    mesh: np.ndarray
    iris: np.ndarray | None
    eyelids: np.ndarray | None


def face(head_yaw: float, eye_yaw: float, distance: float = 0.6, scale: float = 1.0,
         openness: float = 0.3, head_pitch: float = 0.0) -> Face:
    """A face whose eyes follow the module's eyeball model (mm, head frame), seen by a
    pinhole camera: the head turned by ``head_yaw`` to its left and ``head_pitch`` up,
    both eyes by ``eye_yaw`` to the left; ``scale`` sizes the face."""
    r = FACING @ rot_z(head_yaw) @ rot_y(-head_pitch)
    t = np.array([0.0, 0.0, distance])
    mm = 1e-3 * scale
    w, rad = EYE_WIDTH_MM, IRIS_RADIUS_MM
    mesh = np.zeros((468, 2))
    iris = np.zeros((2, 5, 2))
    lids = np.zeros((2, 16, 2))

    def project(p_face_mm: np.ndarray) -> np.ndarray:
        p = t + r @ (np.asarray(p_face_mm) * mm)
        return CENTRE + FOCAL * p[:2] / p[2]

    e = math.radians(eye_yaw)
    for k, side in enumerate((-1.0, 1.0)):  # the subject's right eye, then left
        c = np.array([0.0, side * 32.0, 0.0])  # eye centres 64 mm apart
        a, b = c + np.array([0, -w / 2, 0]), c + np.array([0, w / 2, 0])
        i0, i1 = EYE_CORNERS[k]
        mesh[i0], mesh[i1] = project(a), project(b)
        iris[k, 0] = project(c + rad * np.array([math.cos(e), math.sin(e), 0.0]))
        for j in range(1, 5):
            iris[k, j] = iris[k, 0] + (j - 2.5)  # the rim is not used
        # the lids: 16 contour points from corner a (0) to corner b (8)
        for j in range(9):
            f = j / 8
            y = -w / 2 + f * w
            lift = openness * w * math.sin(math.pi * f) * 0.75
            lids[k, j] = project(c + np.array([0, y, -lift]))  # lower lid (0..8)
            if 1 <= j <= 7:
                lids[k, 8 + j] = project(c + np.array([0, y, lift]))  # upper lid (9..15)
        for n, idx in enumerate(EAR_POINTS[k]):
            mesh[idx] = lids[k, LID_EAR_POINTS[n]]
    return Face(r, t, mesh, iris, lids)


@pytest.mark.parametrize("head_yaw", [-30.0, 0.0, 20.0])
@pytest.mark.parametrize("eye_yaw", [-20.0, 0.0, 15.0])
def test_the_eye_turn_is_recovered_whatever_the_head_turn(head_yaw: float,
                                                         eye_yaw: float) -> None:
    f = face(head_yaw, eye_yaw)
    yaw, pitch = view_yaw_pitch(f.rotation, f.translation)
    assert yaw == pytest.approx(head_yaw, abs=1e-9) and pitch == pytest.approx(0, abs=1e-9)
    view = eye_view_angles(f.rotation, f.translation)
    est = eye_in_head(f.mesh, f.iris, view[:, 0], view[:, 1], eyelids=f.eyelids)
    # the model is weak perspective; a turned eye's corners differ in depth by up to
    # 15 mm at 0.6 m, which shifts their projected midpoint: within 2.5 degrees
    assert est.yaw == pytest.approx(eye_yaw, abs=2.5)
    assert est.weight > 0.5
    # the eye-in-head direction turns the head's axis by the eye's yaw
    g = eye_direction(f.rotation, est)
    cos = float(g @ f.rotation[:, 0])
    assert math.degrees(math.acos(min(cos, 1.0))) == pytest.approx(abs(est.yaw), abs=1e-6)


def test_view_pitch_sign() -> None:
    f = face(0.0, 0.0, head_pitch=15.0)
    assert view_yaw_pitch(f.rotation, f.translation)[1] == pytest.approx(15.0, abs=1e-9)


def test_a_small_face_turns_the_eyes_off() -> None:
    big = eye_in_head(*face(0.0, 10.0)[2:4], 0.0, 0.0, eyelids=face(0.0, 10.0).eyelids)
    f = face(0.0, 10.0, distance=4.0)  # eye about 6 px wide
    width = float(np.linalg.norm(f.mesh[133] - f.mesh[33]))
    assert width < EyeSettings().min_eye_px
    small = eye_in_head(f.mesh, f.iris, 0.0, 0.0, eyelids=f.eyelids)
    assert big.weight == 1.0 and small.weight == 0.0


def test_closed_eyes_and_the_far_eye_turn_off() -> None:
    shut = face(0.0, 10.0, openness=0.1)
    assert eye_in_head(shut.mesh, shut.iris, 0.0, 0.0, eyelids=shut.eyelids).weight == 0.0
    f = face(35.0, 0.0)  # the face turned to its left: its right eye (0) goes away
    est = eye_in_head(f.mesh, f.iris, 35.0, 0.0, eyelids=f.eyelids)
    assert est.weights[0] == pytest.approx(0.25, abs=0.05)  # (40 - 35) / (40 - 20)
    assert est.weights[1] == 1.0
    f = face(65.0, 0.0)
    assert eye_in_head(f.mesh, f.iris, 65.0, 0.0, eyelids=f.eyelids).weight == 0.0


def test_mirrored_face_flips_the_eye_yaw() -> None:
    f = face(10.0, 12.0)
    m = f.mesh.copy()
    m[:, 0] = 640.0 - m[:, 0]
    iris = f.iris.copy()[::-1]  # the subject's right eye becomes the left
    iris[..., 0] = 640.0 - iris[..., 0]
    lids = f.eyelids.copy()[::-1][:, [8, 7, 6, 5, 4, 3, 2, 1, 0, 15, 14, 13, 12, 11, 10, 9]]
    lids[..., 0] = 640.0 - lids[..., 0]
    mesh = m.copy()
    for (a, b), (c, d) in zip(EYE_CORNERS, EYE_CORNERS[::-1], strict=True):
        mesh[[a, b]] = m[[d, c]]
    est = eye_in_head(mesh, iris, -10.0, 0.0, eyelids=lids)
    assert est.yaw == pytest.approx(-eye_in_head(f.mesh, f.iris, 10.0, 0.0,
                                                 eyelids=f.eyelids).yaw, abs=1e-9)


def test_fuse_is_the_fallback_with_the_eyes_off() -> None:
    head = np.array([0.0, 0.0, -2.0])
    eyes = np.array([1.0, 0.0, 0.0])
    assert np.array_equal(fuse(head, eyes, 0.0), [0.0, 0.0, -1.0])
    assert np.allclose(fuse(head, eyes, 1.0), eyes)
    half = fuse([0.0, 0.0, -1.0], eyes, 0.5)
    assert np.allclose(half, [math.sqrt(0.5), 0.0, -math.sqrt(0.5)])


def test_the_eyes_are_held_between_keyframes() -> None:
    model = EyeGazeModel()
    f = face(0.0, 15.0)
    first = model.update(0.0, f)
    no_iris = f._replace(iris=None)
    assert model.update(0.1, no_iris) == first._replace(age=pytest.approx(0.1))
    assert model.update(0.2, no_iris).weight == 0.0  # beyond hold (0.15 s)


def target_view() -> SceneView:
    # the camera 0.6 m in front of the face; a target 45 degrees to its left
    return SceneView(None, ("cam", "left"), ("cam", "left"),
                     np.array([[0.0, 0.0, 0.0], [0.6, 0.0, 0.0]]),
                     np.repeat(np.eye(3)[None], 2, axis=0), (Sphere(0.05), Sphere(0.05)))


def test_eyes_turn_the_focus_and_the_json() -> None:
    """Head straight at the camera, eyes 40 degrees to the face's left, toward the target
    45 degrees to its left: with the eyes the focus is the target, without the camera."""
    f = face(0.0, 40.0)
    view = target_view()
    for model in ("eyehead", "probabilistic"):
        plain = PersonAttention(AttentionSettings(model, fov=30.0))
        eyes = PersonAttention(AttentionSettings(model, fov=30.0, eyes=True))
        a = plain.update(0.0, f, view)
        b = eyes.update(0.0, f, view)
        assert a.focus is not None and b.focus is not None
        assert a.focus.targets[:1] == ("cam",) and b.focus.targets[:1] == ("left",)
        assert b.gaze is not None and b.gaze.eyes is not None
        js = gaze_json(b.gaze)
        assert js is not None and js["eyes"] is not None
        assert js["eyes"]["weight"] == 1.0  # type: ignore[index]
        assert js["eyes"]["yaw"] == pytest.approx(40.0, abs=1.5)  # type: ignore[index]
        assert float(js["pan"]) == pytest.approx(40.0, abs=1.5)  # type: ignore[arg-type]
        assert gaze_json(a.gaze)["eyes"] is None  # type: ignore[index]


def test_with_the_eyes_off_the_gaze_is_the_models() -> None:
    """A face too small for its eyes: the gaze with --eyes is exactly the head's axis
    (head share 1) or the eye-head model's gaze."""
    f = face(10.0, 30.0, distance=4.0)
    view = target_view()
    for share in (1.0, (0.69, 1.0)):
        plain = PersonAttention(AttentionSettings("eyehead", head_share=share))  # type: ignore[arg-type]
        eyes = PersonAttention(AttentionSettings("eyehead", head_share=share, eyes=True))  # type: ignore[arg-type]
        a, b = plain.update(0.0, f, view), eyes.update(0.0, f, view)
        assert a.gaze is not None and b.gaze is not None and b.gaze.eyes is not None
        assert b.gaze.eyes.weight == 0.0
        assert np.allclose(b.gaze.direction, a.gaze.direction, atol=1e-12)
        if share == 1.0:
            assert np.allclose(b.gaze.direction, f.rotation[:, 0], atol=1e-12)
    # a pose without mesh or iris (another backend): eyes off, the same gaze
    bare = f._replace(mesh=None, iris=None)
    b = PersonAttention(AttentionSettings("eyehead", head_share=1.0, eyes=True)).update(
        0.0, bare, view)
    assert b.gaze is not None and np.allclose(b.gaze.direction, f.rotation[:, 0])


def test_bad_input_is_a_clear_error() -> None:
    f = face(0.0, 0.0)
    with pytest.raises(WithmeError, match="face mesh of 468 points"):
        eye_in_head(f.mesh[:68], f.iris, 0.0, 0.0)
    with pytest.raises(WithmeError, match=r"iris points of shape \(2, 5, 2\)"):
        eye_in_head(f.mesh, np.zeros((2, 4, 2)), 0.0, 0.0)
    with pytest.raises(WithmeError, match=r"eyelid points of shape \(2, 16, 2\)"):
        eye_in_head(f.mesh, f.iris, 0.0, 0.0, eyelids=np.zeros((2, 71, 2)))
    bad = f.iris.copy()
    bad[0, 0, 0] = np.nan
    assert eye_in_head(f.mesh, bad, 0.0, 0.0).weight == 0.0  # a lost point: eyes off
    with pytest.raises(WithmeError, match="head position away from the camera"):
        view_yaw_pitch(f.rotation, [0.0, 0.0, 0.0])
    with pytest.raises(WithmeError, match=r"'iris_radius' must be a positive.*'hold' must be"):
        EyeSettings(iris_radius=0.0, hold=-1.0)
    with pytest.raises(WithmeError, match="'eye_px' ramp must go from"):
        EyeSettings(min_eye_px=30.0, full_eye_px=12.0)
    with pytest.raises(WithmeError, match="eyes are not used by the 'paper'"):
        AttentionSettings("paper", eyes=True)
    with pytest.raises(WithmeError, match="'eye_settings' must be EyeSettings, not dict"):
        AttentionSettings("eyehead", eyes=True, eye_settings={})  # type: ignore[arg-type]
    from withme.pipeline.track import make_estimator

    with pytest.raises(WithmeError, match="need the iris points of the head-pose method "
                                          "'mesh', not 'paper'"):
        make_estimator("paper", None, 1, iris=True)
