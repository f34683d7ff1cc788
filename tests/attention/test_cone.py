"""The attention cone: known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from withme.attention.cone import (
    AttentionField,
    Focus,
    angles_to_axis,
    check_fov,
    cone_meets_box,
    cone_meets_sphere,
    focus_of,
)
from withme.errors import WithmeError
from withme.geometry.scene import Box, Frame, Scene, SceneView, Sphere
from withme.geometry.transforms import OPTICAL_FROM_BODY, Transform


def view_of(points_face: list[list[float]], shapes=None, names=None) -> SceneView:
    """Targets given in a face frame equal to the optical frame's body axes (head at 0)."""
    p = np.asarray(points_face, dtype=float)
    n = len(p)
    names = names or tuple(f"T{k}" for k in range(n))
    return SceneView(
        None,
        tuple(names),
        tuple(names),
        p,
        np.repeat(np.eye(3)[None], n, axis=0),
        tuple(shapes or [None] * n),
    )


#: A head at the origin whose face frame is the identity: face coordinates = "camera" ones.
HEAD = Transform()


def at_angle(deg: float, dist: float = 1.0, azimuth: float = 0.0) -> list[float]:
    a, b = math.radians(deg), math.radians(azimuth)
    return [dist * math.cos(a), dist * math.sin(a) * math.cos(b), dist * math.sin(a) * math.sin(b)]


def test_straight_ahead_in_focus() -> None:
    f = focus_of(HEAD, view_of([[2.0, 0, 0]]))
    assert f is not None and f.targets == ("T0",) and f.angles[0] == pytest.approx(0.0)


@pytest.mark.parametrize("azimuth", [0.0, 90.0, 137.0, 270.0])
def test_aperture_edge_40_degrees(azimuth: float) -> None:
    f = focus_of(HEAD, view_of([at_angle(19.9, 1.3, azimuth), at_angle(20.1, 1.3, azimuth)]))
    assert f is not None and f.targets == ("T0",)


def test_the_half_angle_and_its_tangent_bound_the_cone() -> None:
    field = AttentionField(40.0)
    assert field.half_angle == pytest.approx(math.radians(20.0))
    assert field.tan_half == pytest.approx(math.tan(math.radians(20.0)))
    # just inside and just outside the edge, by the documented test hypot(y, z) < tan_half x
    for deg, inside in ((19.9, True), (20.1, False)):
        x, y, z = at_angle(deg, 1.3, 45.0)
        assert (math.hypot(y, z) < field.tan_half * x) is inside
        got = field.focus(HEAD, view_of([[x, y, z]]))
        assert got is not None and (got.targets == ("T0",)) is inside


def test_other_fovs_reproduce_original_code() -> None:
    pts = [at_angle(9.9), at_angle(10.1), at_angle(14.9), at_angle(15.1)]
    f20 = focus_of(HEAD, view_of(pts), fov=20)
    f30 = focus_of(HEAD, view_of(pts), fov=30)
    assert f20 is not None and set(f20.targets) == {"T0"}
    assert f30 is not None and set(f30.targets) == {"T0", "T1", "T2"}


def test_behind_is_never_in_focus() -> None:
    f = focus_of(HEAD, view_of([[-1.0, 0, 0]]), fov=170)
    assert f == Focus()


def test_no_face_is_unknown_and_no_target_is_other() -> None:
    assert focus_of(None, view_of([[1.0, 0, 0]])) is None
    f = focus_of(HEAD, view_of([[0.0, 1.0, 0]]))
    assert f is not None and not f and f.first is None


def test_ranked_by_angle() -> None:
    f = focus_of(HEAD, view_of([at_angle(15), at_angle(2, 3.0), at_angle(8, 0.5)]))
    assert f is not None and f.targets == ("T1", "T2", "T0")
    assert f.first == "T1"
    assert list(f.angles) == pytest.approx([2, 8, 15])


def test_head_pose_is_applied() -> None:
    """A face in front of the camera looking back at it: the camera origin is straight ahead."""
    # face at 1 m along the optical axis, facing the camera: face x = optical -z
    r = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [-1.0, 0.0, 0.0]])
    head = Transform(r, [0.0, 0.0, 1.0])
    pts = np.array([[0.0, 0.0, 0.0], [0.5, 0.0, 1.0]])  # the camera; a point beside the face
    view = SceneView(None, ("cam", "side"), ("cam", "side"), pts,
                     np.repeat(np.eye(3)[None], 2, 0), (None, None))
    f = focus_of(head, view)
    assert f is not None and f.targets == ("cam",)
    # turn the head 30 degrees about its z axis (to its left): the camera leaves the cone
    turned = Transform(r @ Rotation.from_euler("z", 30, degrees=True).as_matrix(), [0, 0, 1.0])
    assert focus_of(turned, view) == Focus()


def test_sphere_cone_meets_surface() -> None:
    # centre 25 deg off-axis at 1 m: the 40-degree cone's edge is 5 deg away
    need = math.sin(math.radians(5))  # radius at which the sphere just touches the cone
    c = at_angle(25.0)
    assert not cone_meets_sphere(c, need * 0.99, 40)
    assert cone_meets_sphere(c, need * 1.01, 40)
    f = focus_of(HEAD, view_of([c, c], [Sphere(need * 1.01), Sphere(need * 0.99)]))
    assert f is not None and f.targets == ("T0",)
    # without sizes only origins count
    assert AttentionField(use_size=False).focus(HEAD, view_of([c], [Sphere(0.5)])) == Focus()
    # the head inside a sphere
    assert cone_meets_sphere([-0.1, 0, 0], 0.2, 40)


def test_box_cone_meets_faces_and_edges() -> None:
    eye = np.eye(3)
    # a wall 1 m ahead, 4 m wide: the axis goes through it (no corner in the cone)
    assert cone_meets_box(eye, [1.0, 0, 0], [0.01, 2.0, 2.0], 40)
    # a thin horizontal bar across the cone's lower half, corners far outside: an edge crosses
    z = -math.tan(math.radians(15))
    assert cone_meets_box(eye, [1.0, 0, z], [0.01, 3.0, 0.001], 40)
    z_out = -math.tan(math.radians(21)) - 0.002
    assert not cone_meets_box(eye, [1.0, 0, z_out], [0.01, 3.0, 0.001], 40)
    # a small box 25 deg off-axis: in only once big enough to reach the cone
    c = np.array(at_angle(25.0))
    assert not cone_meets_box(eye, c, [0.02, 0.02, 0.02], 40)
    assert cone_meets_box(eye, c, [0.1, 0.1, 0.1], 40)
    # apex inside the box
    assert cone_meets_box(eye, [0.0, 0, 0], [0.1, 0.1, 0.1], 40)
    # behind
    assert not cone_meets_box(eye, [-1.0, 0, 0], [0.3, 0.3, 0.3], 40)
    # rotated box: a long bar 45 deg about z whose tip pokes into the cone
    rot = Rotation.from_euler("z", 45, degrees=True).as_matrix()
    assert cone_meets_box(rot, [1.0, -0.6, 0.0], [0.5, 0.01, 0.01], 40)
    assert not cone_meets_box(rot, [1.0, -1.2, 0.0], [0.3, 0.01, 0.01], 40)


def test_box_target_in_view() -> None:
    f = focus_of(HEAD, view_of([at_angle(25.0)], [Box((0.2, 0.2, 0.2))]))
    assert f is not None and f.targets == ("T0",) and f.angles[0] == pytest.approx(25.0)


def test_occlusion() -> None:
    pts = [[2.0, 0, 0], [1.0, 0, 0], [3.0, 0.6, 0.0]]
    shapes = [None, Sphere(0.1), Box((0.1, 0.1, 0.1))]
    plain = focus_of(HEAD, view_of(pts, shapes))
    assert plain is not None and set(plain.targets) == {"T0", "T1", "T2"}
    hidden = focus_of(HEAD, view_of(pts, shapes), occlusion=True)
    assert hidden is not None and set(hidden.targets) == {"T1", "T2"}
    # a box hides too; a target inside a sized target is not hidden by it
    boxed = view_of([[2.0, 0, 0], [1.0, 0, 0]], [None, Box((0.2, 0.5, 0.5))])
    got = focus_of(HEAD, boxed, occlusion=True)
    assert got is not None and got.targets == ("T1",)
    nested = view_of([[1.0, 0, 0], [1.0, 0, 0]], [Sphere(0.05), Sphere(0.3)])
    got = focus_of(HEAD, nested, occlusion=True)
    assert got is not None and set(got.targets) == {"T0", "T1"}


def test_focus_over_scene_view() -> None:
    """A camera looking at a face that looks back: the target at the camera is in focus."""
    frames = [
        Frame("camera", "world", Transform(), is_target=False),
        Frame("cam_target", "camera", Transform()),
        Frame("left", "camera", Transform(translation=[0, 0.6, 0])),
    ]
    view = Scene(frames).view()
    r = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [-1.0, 0.0, 0.0]])
    f = focus_of(Transform(r, [0.0, 0.0, 0.8]), view)
    assert f is not None and f.targets == ("cam_target",)
    # the "left" target is 0.6 m to the camera's left = the image's left = optical -x
    assert view.positions[1] == pytest.approx([-0.6, 0, 0])
    assert OPTICAL_FROM_BODY.apply([0, 0.6, 0]) == pytest.approx([-0.6, 0, 0])


def test_angles_to_axis() -> None:
    assert angles_to_axis([[1, 0, 0], [0, 1, 0], [-1, 0, 0]]) == pytest.approx([0, 90, 180])


@pytest.mark.parametrize("bad", [0, 180, -5, 400, float("nan"), "wide"])
def test_fov_errors(bad: object) -> None:
    with pytest.raises(WithmeError, match="Expected 'fov' between 0 and 180 degrees"):
        check_fov(bad)  # type: ignore[arg-type]
    with pytest.raises(WithmeError, match="'fov'"):
        AttentionField(bad)  # type: ignore[arg-type]


def test_bad_head() -> None:
    with pytest.raises(WithmeError, match="Expected a head pose"):
        focus_of("face", view_of([[1, 0, 0]]))


def _box_points(rot: np.ndarray, centre: np.ndarray, half: np.ndarray, n: int = 9) -> np.ndarray:
    """A grid of points on and in the box (cone frame), for a brute-force check."""
    g = np.linspace(-1.0, 1.0, n)
    local = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3) * half
    return centre + local @ rot.T


def test_box_test_against_brute_force() -> None:
    """Random boxes near the cone's edge: the exact test, the focus (with its shortcut) and
    a dense sampling of the box agree (sampling can only miss a grazing contact)."""
    rng = np.random.default_rng(3)
    field = AttentionField(40.0)
    half_angle = math.radians(20.0)
    disagreements = 0
    for _ in range(300):
        rot = Rotation.random(random_state=rng).as_matrix()
        half = rng.uniform(0.01, 0.3, 3)
        centre = np.array(at_angle(rng.uniform(0, 60), rng.uniform(0.3, 2.0), rng.uniform(0, 360)))
        exact = cone_meets_box(rot, centre, half, 40.0)
        pts = _box_points(rot, centre, half)
        sampled = bool(np.any(np.arctan2(np.hypot(pts[:, 1], pts[:, 2]), pts[:, 0]) < half_angle))
        if sampled:
            assert exact
        disagreements += exact != sampled
        # the same box seen by a head somewhere in the camera's frame
        head = Transform(Rotation.random(random_state=rng).as_matrix(), rng.normal(0, 1, 3))
        view = SceneView(None, ("b",), ("b",), head.apply(centre)[None],
                         (head.rotation @ rot)[None], (Box(tuple(2 * half)),))
        got = field.focus(head, view)
        assert got is not None and bool(got) == exact
    assert disagreements < 15  # grazing contacts between grid points
