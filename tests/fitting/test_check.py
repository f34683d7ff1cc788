"""The scene check on generated poses: shares, sizes, occlusion and the warnings."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from withme.attention.models import AttentionSettings
from withme.data.poses import PoseTable
from withme.errors import WithmeError, WithmeWarning
from withme.fitting.check import MIN_ROWS_TO_WARN, check_pose_table
from withme.fitting.figures import write_check_figures
from withme.geometry.camera import CameraIntrinsics
from withme.io.scenefile import scene_from_toml
from withme.report.labels import box_inside, boxes_intersect

# the camera at the root's origin looking along +x; a person 1 m in front of it, facing it
SCENE = """
name = "bench"
[camera]
[targets.A]
position = [0.5, 0.2, 0.0]
radius = 0.1
[targets.B]
position = [0.5, -0.2, 0.0]
radius = 0.1
[targets.C]
position = [2.0, 0.0, 0.0]
radius = 0.05
[targets.D]
position = [-1.0, 0.0, 0.0]
"""
HEAD_ROOT = np.array([1.0, 0.0, 0.0])


def _optical(v):
    """Root vector (x forward, y left, z up) of the camera at the origin -> optical frame."""
    v = np.asarray(v, dtype=float)
    return np.array([-v[1], -v[2], v[0]])


def _face(forward_root, up_root=(0.0, 0.0, 1.0)):
    """T_camera_face rotation of a head whose x axis points along ``forward_root``."""
    x = _optical(forward_root)
    x /= np.linalg.norm(x)
    z = _optical(up_root)
    z = z - (z @ x) * x
    if np.linalg.norm(z) < 1e-9:  # looking straight up: the head's top toward the camera
        z = _optical((-1.0, 0.0, 0.0))
    z /= np.linalg.norm(z)
    return np.column_stack([x, np.cross(z, x), z])


def _table(directions, head=HEAD_ROOT, fps=25.0):
    n = len(directions)
    return PoseTable(
        frame=np.arange(n, dtype=np.int64), t=np.arange(n) / fps,
        person=np.ones(n, dtype=np.int64),
        rotation=np.array([_face(d) for d in directions]),
        translation=np.tile(_optical(head), (n, 1)),
        lines=np.arange(2, n + 2, dtype=np.int64), source="generated.csv")


def _towards(point, head=HEAD_ROOT):
    return np.asarray(point, dtype=float) - head


PAPER = AttentionSettings("paper", fov=30.0)
CAMERA = CameraIntrinsics.from_image_size(640, 480)


def _check(directions, scene=SCENE, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", WithmeWarning)
        return check_pose_table(_table(directions), scene_from_toml(scene), None,
                                kw.pop("settings", PAPER), kw.pop("camera", CAMERA), **kw)


def test_shares_sizes_and_occlusion_of_a_generated_session():
    rows = [_towards((0.5, 0.2, 0.0))] * 60 + [_towards((0.5, -0.2, 0.0))] * 40
    check = _check(rows)
    t = {x.name: x for x in check.targets}
    assert check.rows == 100 and check.frames == 100
    assert t["A"].focus == pytest.approx(0.6) and t["B"].focus == pytest.approx(0.4)
    assert t["C"].focus == 0 and t["D"].focus == 0
    # A and B in the image (u = 320 -/+ 554 * 0.4); C straight ahead but behind the head;
    # D behind the camera
    assert t["A"].in_view == 1 and t["B"].in_view == 1 and t["C"].in_view == 1
    assert t["D"].in_view == 0 and t["D"].behind_camera == 1
    assert t["A"].occluded == 0 and t["C"].occluded == 1
    assert math.isnan(t["D"].occluded)
    d = math.hypot(0.5, 0.2)
    assert t["A"].distance["person_1"] == pytest.approx(d)
    assert t["A"].angular_radius["person_1"] == pytest.approx(math.degrees(math.asin(0.1 / d)))
    assert t["A"].tolerance["person_1"] == pytest.approx(15 + math.degrees(math.asin(0.1 / d)))
    # the person's head directions: on A's and B's directions in the person frame
    (p,) = check.persons
    assert p.outside == 0 and p.uses == "head"
    pan_a, tilt_a = p.targets["A"]
    assert tilt_a == pytest.approx(0, abs=1e-9)
    assert abs(pan_a) == pytest.approx(math.degrees(math.atan2(0.2, 0.5)))
    assert np.allclose(np.sort(np.unique(np.round(p.head[:, 0], 6))),
                       np.sort([p.targets["A"][0], p.targets["B"][0]]))
    # no warning but the one about the targets never looked at
    assert len(check.warnings) == 1 and "never in focus in 100 rows" in check.warnings[0]
    assert "C, D" in check.warnings[0]
    table = check.table()
    row = next(r for r in table if r["target"] == "A" and r["person"] == "person_1")
    assert row["focus_pct"] == "60.0" and row["in_view_pct"] == "100.0"


def test_without_an_image_size_in_view_is_unknown_not_zero():
    check = _check([_towards((0.5, 0.2, 0.0))] * 5, camera=None)
    assert all(math.isnan(t.in_view) and math.isnan(t.occluded) for t in check.targets)
    assert "?" in check.summary()


def test_a_target_around_the_head_is_reported_twice():
    scene = SCENE + '[targets.Room]\nposition = [0.7, 0.0, 0.0]\nradius = 0.8\n'
    rows = [_towards((0.5, 0.2, 0.0))] * MIN_ROWS_TO_WARN
    check = _check(rows, scene)
    text = "\n".join(check.warnings)
    assert "target 'Room' is in focus on nearly every frame: 100 of 100 rows" in text
    assert "target 'Room' holds person_1's head on 100 %" in text
    few = "\n".join(_check(rows[: MIN_ROWS_TO_WARN - 1], scene).warnings)
    assert "nearly every frame" not in few  # too short a run to say
    assert "target 'Room' holds person_1's head" in few  # but a head inside a target is wrong


def test_a_person_looking_where_no_target_is():
    rows = [np.array([0.0, 0.0, 1.0])] * MIN_ROWS_TO_WARN  # straight up
    check = _check(rows)
    assert check.persons[0].outside == 1
    assert any("person_1's head direction misses every target on 100 %" in w
               for w in check.warnings)
    few = _check(rows[: MIN_ROWS_TO_WARN - 1])  # too few rows to say
    assert not any("misses every target" in w for w in few.warnings)


def test_a_target_behind_the_camera_and_the_person():
    # the person faces the root's +y (sideways); E is behind the camera and behind them
    scene = SCENE + '[targets.E]\nposition = [-1.0, -1.0, 0.0]\nradius = 0.1\n'
    sideways = [np.array([0.0, 1.0, 0.0])] * 10
    check = _check(sideways, scene)
    text = "\n".join(check.warnings)
    assert "target 'E' is behind the camera and behind every person" in text
    assert "target 'D'" not in text  # D is behind the camera but beside the person


def test_the_gaze_model_moves_the_directions():
    rows = [_towards((0.5, 0.2, 0.0))] * 30 + [_towards((0.5, -0.2, 0.0))] * 30
    check = _check(rows, settings=AttentionSettings("eyehead", fov=30.0))
    p = check.persons[0]
    assert p.uses == "gaze" and p.gaze is not None
    # the eye-head model puts the gaze beyond the head's turn (share 0.6 of the pan)
    assert np.abs(p.gaze[-1, 0]) > np.abs(p.head[-1, 0]) + 1


def test_empty_table_is_an_error_naming_it():
    table = _table([])
    with pytest.raises(WithmeError, match=r"generated\.csv: the pose table has no rows"):
        check_pose_table(table, scene_from_toml(SCENE))


def test_angular_maps_are_drawn_with_labels_inside_and_apart(tmp_path):
    rows = [_towards((0.5, 0.2, 0.0))] * 60 + [_towards((0.5, -0.2, 0.0))] * 40
    check = _check(rows)
    check.write(tmp_path)
    (path, layers), = write_check_figures(check, tmp_path)
    assert path.stat().st_size > 10_000
    from PIL import Image

    assert Image.open(path).size == (1000, 700)
    for layer in layers:
        assert len(layer.placements) == 4
        for i, a in enumerate(layer.placements):
            assert a.clear and box_inside(a.box, layer.bounds)
            for b in layer.placements[i + 1:]:
                assert not boxes_intersect(a.box, b.box)
    assert (tmp_path / "scene_check.csv").read_text().startswith("target,label,person,rows")


def test_people_looking_at_each_other_are_not_outside_every_target():
    n = MIN_ROWS_TO_WARN
    left, right = np.array([1.0, 0.3, 0.0]), np.array([1.0, -0.3, 0.0])
    table = PoseTable(
        frame=np.repeat(np.arange(n, dtype=np.int64), 2), t=np.repeat(np.arange(n) / 25, 2),
        person=np.tile(np.array([1, 2], dtype=np.int64), n),
        rotation=np.array([_face(right - left), _face(left - right)] * n),
        translation=np.array([_optical(left), _optical(right)] * n),
        lines=np.arange(2, 2 * n + 2, dtype=np.int64), source="two.csv")
    check = check_pose_table(table, scene_from_toml(SCENE), None, PAPER, CAMERA)
    assert [p.outside for p in check.persons] == [0.0, 0.0]
    assert not any("misses every target" in w for w in check.warnings)
    # on each one's angular map, the other sits where the head points (the head centre is
    # 10 cm behind the sellion, on the line they look along)
    one, two = check.persons
    assert np.allclose(one.people["person_2"], one.head[0], atol=1e-6)
    assert np.allclose(two.people["person_1"], two.head[0], atol=1e-6)
    size = math.degrees(math.asin(0.1 / 0.7))  # 0.6 m apart, plus the 0.1 m behind
    assert one.people_tolerance["person_2"] == pytest.approx(15 + size)
    # the same two looking away from each other (straight up) miss everything
    up = np.array([_face(np.array([0.0, 0.0, 1.0]), (-1.0, 0.0, 0.0))] * (2 * n))
    away = PoseTable(table.frame, table.t, table.person, up, table.translation, table.lines,
                     "two.csv")
    check = check_pose_table(away, scene_from_toml(SCENE), None, PAPER, CAMERA)
    assert [p.outside for p in check.persons] == [1.0, 1.0]


def test_preview_of_the_generated_scene(tmp_path):
    """Projected centres, a target hidden behind the head drawn dashed, one behind the
    camera marked at the border; the labels inside their panels and apart."""
    from withme.fitting.preview import preview

    table = _table([_towards((0.5, 0.2, 0.0))] * 3)
    (frame,) = preview(None, scene_from_toml(SCENE), tmp_path, table, CAMERA, PAPER, count=1,
                       image_size=(640, 480))
    assert frame.path is not None and frame.path.name == "preview.png"
    f = CAMERA.fx
    a = frame.targets["A"]
    assert a.in_image and np.allclose(a.centre, [320 - f * 0.2 / 0.5, 240], atol=1e-6)
    c = frame.targets["C"]  # straight ahead, 2 m away, behind the head at 1 m
    assert c.in_image and np.allclose(c.centre, [320, 240], atol=1e-6)
    assert c.outline and all(hidden for _, hidden in c.outline)
    assert a.outline and not any(hidden for _, hidden in a.outline)
    d = frame.targets["D"]  # behind the camera
    assert d.centre is None and not d.in_image and d.border is not None
    assert d.off_axis == pytest.approx(180.0)
    camera_layer = next(layer for layer in frame.layers if layer.panel == "camera")
    assert any(t.startswith("D: behind the camera") for t in camera_layer.texts)
    # the head looks at A: A's tolerance holds the ray from above, not B's
    assert frame.accepted[("person_1", "A", "top")]
    assert not frame.accepted[("person_1", "B", "top")]
    for layer in frame.layers:
        for i, p in enumerate(layer.placements):
            assert p.clear and box_inside(p.box, layer.bounds), (layer.panel, layer.texts[i])
            for q in layer.placements[i + 1:]:
                assert not boxes_intersect(p.box, q.box)


def test_angular_map_of_a_head_that_never_moves(tmp_path):
    """Every gaze in one cell (the contour levels coincide): drawn without the contours."""
    check = _check([_towards((0.5, 0.2, 0.0))] * 20,
                   settings=AttentionSettings("eyehead", fov=30.0))
    assert check.persons[0].gaze is not None
    assert np.ptp(check.persons[0].gaze, axis=0).max() < 1e-9
    ((path, layers),) = write_check_figures(check, tmp_path)
    assert path.is_file() and all(p.clear for p in layers[0].placements)


def test_the_sink_checks_the_frames_of_a_run(tmp_path):
    """What track and ros do: the online core's frames into SceneCheckSink, then the files."""
    from withme.fitting.check import CHECK_CSV, CHECK_JSON, SceneCheckSink
    from withme.pipeline.online import OnlineCore
    from withme.pose.types import HeadPose

    scene = scene_from_toml(SCENE)
    core = OnlineCore(scene, None, appearance=None, attention=PAPER)
    sink = SceneCheckSink(scene, PAPER, CAMERA, tmp_path)
    table = _table([_towards((0.5, 0.2, 0.0))] * 30 + [_towards((0.5, -0.2, 0.0))] * 20)
    for i in range(len(table)):
        pose = HeadPose(0, table.rotation[i], table.translation[i], (300, 220, 40, 40),
                        np.zeros((68, 2)), 1.0)
        sink.write(core.step([pose], float(table.t[i]), i, ids=[1]))
    sink.close()
    assert sink.check is not None and sink.files == [tmp_path / CHECK_CSV, tmp_path / CHECK_JSON]
    t = {x.name: x for x in sink.check.targets}
    assert t["A"].focus == pytest.approx(0.6) and t["B"].focus == pytest.approx(0.4)
    assert t["C"].occluded == 1 and t["A"].in_view == 1
    # the same numbers as the check of the pose table itself
    again = check_pose_table(table, scene, None, PAPER, CAMERA)
    assert sink.check.table() == again.table()
