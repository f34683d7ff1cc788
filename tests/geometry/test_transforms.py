"""AFLW2000-3D angle convention and the helpers added to withme.geometry.transforms for head
pose."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from withme.errors import WithmeError
from withme.geometry.transforms import (
    R_CAMERA_FROM_FRONTAL_FACE,
    R_OPTICAL_FROM_BODY,
    aflw_angles,
    aflw_angles_from_rotation,
    euler_xyz,
    rotation_from_aflw_angles,
    rotation_to_direction,
    rotations_from_aflw_angles,
)


def test_frontal_face_is_zero_pose() -> None:
    assert aflw_angles_from_rotation(R_CAMERA_FROM_FRONTAL_FACE) == pytest.approx((0, 0, 0))
    # the frontal face is a body frame turned to face the camera (yaw 180 degrees)
    turned = R_OPTICAL_FROM_BODY @ np.diag([-1.0, -1.0, 1.0])
    np.testing.assert_allclose(turned, R_CAMERA_FROM_FRONTAL_FACE, atol=1e-12)


def test_signs_follow_the_shared_readme() -> None:
    nose_yaw = rotation_from_aflw_angles(30, 0, 0)[:, 0]  # face x axis in the optical frame
    assert nose_yaw[0] < 0  # +yaw: the nose turns toward the image's left (-x)
    nose_pitch = rotation_from_aflw_angles(0, 30, 0)[:, 0]
    assert nose_pitch[1] < 0  # +pitch: looking up (-y is up in the image)
    top_roll = rotation_from_aflw_angles(0, 0, 30)[:, 2]
    assert top_roll[0] > 0  # +roll: the top of the head tips toward the image's right


@settings(max_examples=60, deadline=None)
@given(
    st.floats(-85, 85),
    st.floats(-85, 85),
    st.floats(-85, 85),
)
def test_angles_round_trip(yaw: float, pitch: float, roll: float) -> None:
    r = rotation_from_aflw_angles(yaw, pitch, roll)
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-9)
    assert aflw_angles_from_rotation(r) == pytest.approx((yaw, pitch, roll), abs=1e-6)


def test_mirror_flips_yaw_and_roll() -> None:
    r = rotation_from_aflw_angles(25, -10, 15)
    mirror = np.diag([-1.0, 1.0, 1.0])  # image x -> -x; the face frame's y flips too
    mirrored = mirror @ r @ np.diag([1.0, -1.0, 1.0])
    yaw, pitch, roll = aflw_angles_from_rotation(mirrored)
    assert (yaw, pitch, roll) == pytest.approx((-25, -10, -15), abs=1e-9)


def test_vectorised_and_closed_forms_equal_the_scalar_ones() -> None:
    """euler_xyz = scipy's "XYZ"; aflw_angles (closed form) = aflw_angles_from_rotation, to
    the 3 decimals of a pose.csv too; rotations_from_aflw_angles = rotation_from_aflw_angles."""
    rng = np.random.default_rng(3)
    a, b, c = rng.uniform(-1.5, 1.5, (3, 50))
    ref = Rotation.from_euler("XYZ", np.column_stack([a, b, c])).as_matrix()
    np.testing.assert_allclose(euler_xyz(a, b, c), ref, atol=1e-12)
    for r in Rotation.random(2000, random_state=6).as_matrix():
        fast, checked = aflw_angles(r), aflw_angles_from_rotation(r)
        assert np.allclose(fast, checked, atol=1e-9)
        assert [f"{v:.3f}" for v in fast] == [f"{v:.3f}" for v in checked]
    yaw, pitch, roll = rng.uniform(-80, 80, (3, 50))
    many = rotations_from_aflw_angles(yaw, pitch, roll)
    assert many.shape == (50, 3, 3)
    for i in range(50):
        np.testing.assert_allclose(many[i], rotation_from_aflw_angles(yaw[i], pitch[i], roll[i]),
                                   atol=1e-12)
    assert aflw_angles(R_CAMERA_FROM_FRONTAL_FACE) == pytest.approx((0, 0, 0))
    assert aflw_angles(rotation_from_aflw_angles(30, 0, 0)) == pytest.approx((30, 0, 0))


def test_rotation_to_direction() -> None:
    np.testing.assert_allclose(rotation_to_direction([0, 0, 2]), np.eye(3), atol=1e-12)
    d = np.array([0.3, -0.2, 1.0])
    np.testing.assert_allclose(rotation_to_direction(d) @ [0, 0, 1], d / np.linalg.norm(d))
    with pytest.raises(WithmeError, match="Expected a non-zero direction"):
        rotation_to_direction([0, 0, 0])


def test_rotation_check_decides_as_allclose_and_det() -> None:
    """Transform's rotation check is written out for speed (it runs for every pose of every
    frame): it accepts exactly what ``np.allclose(r @ r.T, I, atol=1e-6)`` and a
    non-negative determinant accept, on rotations and on near-misses of every kind."""
    from scipy.spatial.transform import Rotation

    from withme.geometry.transforms import _as_rotation_matrix

    def reference(r: np.ndarray) -> bool:
        return bool(np.allclose(r @ r.T, np.eye(3), atol=1e-6)) and not np.linalg.det(r) < 0

    def accepted(r: np.ndarray) -> bool:
        try:
            _as_rotation_matrix(r)
        except WithmeError:
            return False
        return True

    rng = np.random.default_rng(7)
    kinds = {True: 0, False: 0}
    for k in range(6000):
        r = Rotation.random(random_state=k).as_matrix()
        kind = k % 6
        if kind == 1:  # noise around the tolerance
            r = r + rng.normal(0.0, 10 ** rng.uniform(-8, -4), (3, 3))
        elif kind == 2:  # a reflection
            r = -r
        elif kind == 3:
            r[rng.integers(3), rng.integers(3)] = rng.choice([np.nan, np.inf])
        elif kind == 4:  # scaled: the diagonal's tolerance
            r = r * (1 + 10 ** rng.uniform(-7, -4))
        elif kind == 5:  # one row off
            r[0] += 10 ** rng.uniform(-7, -4)
        expected = reference(r)
        assert accepted(r) == expected, (k, r)
        kinds[expected] += 1
    assert min(kinds.values()) > 1000  # both sides of the boundary were tried
