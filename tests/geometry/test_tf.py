"""The TF buffer of bags and the scene targets that follow TF frames (known answers)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from withme.errors import WithmeError, WithmeWarning
from withme.geometry.scene import Frame, Scene, Sphere
from withme.geometry.tf import TfTargets, TfTree
from withme.geometry.transforms import OPTICAL_FROM_BODY, Transform

S = 1_000_000_000


def test_chain_through_a_common_ancestor_and_interpolation() -> None:
    tree = TfTree(tolerance=0.5)
    yaw90 = Transform.from_rpy(0, 0, np.pi / 2, (1.0, 0.0, 0.0))
    tree.add("world", "base", 0, yaw90, static=True)
    tree.add("base", "cam", 0, Transform(np.eye(3), [0.0, 0.0, 1.0]), static=True)
    tree.add("/world", "toy", 10 * S, Transform(np.eye(3), [2.0, 0.0, 0.0]))
    tree.add("world", "toy", 12 * S, Transform(np.eye(3), [4.0, 2.0, 0.0]))
    assert tree.frames == {"world", "base", "cam", "toy"}
    # halfway between the samples: (3, 1, 0) in the world; the camera at (1, 0, 1), turned
    # 90 degrees left: world +x is the camera's -y, world +y its +x
    got = tree.lookup("cam", "toy", 11 * S)
    assert got is not None
    assert np.allclose(got.translation, [1.0, -2.0, -1.0])
    inverse = tree.lookup("toy", "cam", 11 * S)
    assert inverse is not None and np.allclose((inverse @ got).matrix, np.eye(4))
    assert tree.lookup("cam", "cam", 0) is not None
    # held for the tolerance beyond the samples, not further
    held = tree.lookup("world", "toy", 12 * S + S // 4)
    assert held is not None and np.allclose(held.translation, [4.0, 2.0, 0.0])
    assert tree.lookup("world", "toy", 13 * S) is None
    assert tree.lookup("world", "toy", 9 * S) is None
    assert tree.lookup("world", "elsewhere", 11 * S) is None
    with pytest.raises(WithmeError, match="invalid TF link"):
        tree.add("a", "a", 0, Transform())


def test_rotations_are_slerped() -> None:
    tree = TfTree()
    tree.add("w", "r", 0, Transform())
    tree.add("w", "r", 2 * S, Transform.from_rpy(0, 0, np.pi / 2))
    mid = tree.lookup("w", "r", S)
    assert mid is not None
    assert np.allclose(mid.rotation, Transform.from_rpy(0, 0, np.pi / 4).rotation)


def _scene() -> Scene:
    camera = Frame("camera", "world", Transform.from_rpy(0, 0, np.pi, (1.0, 0.0, 0.0)),
                   is_target=False)
    toy = Frame("toy", "table", Transform(np.eye(3), [9.0, 9.0, 9.0]), shape=Sphere(0.1))
    table = Frame("table", "world", Transform(np.eye(3), [0.5, 0.0, 0.0]), is_target=False)
    return Scene([camera, table, toy])


def test_tf_targets_place_the_target_seen_from_the_image_frame() -> None:
    scene = _scene()
    tree = TfTree()
    p_optical = np.array([0.1, -0.2, 0.8])  # right, up, ahead of the camera
    tree.add("cam_optical", "toy_frame", 5 * S, Transform(np.eye(3), p_optical))
    targets = TfTargets(scene, {"toy": "toy_frame"}, tree.lookup)
    assert targets.update("cam_optical", 5 * S, 0.0) == {"toy": True}
    view = scene.view(0.0)
    assert np.allclose(view.positions[view.names.index("toy")], p_optical)
    # in the scene's root: the camera at x = 1 looking back along -x
    body = OPTICAL_FROM_BODY.inverse().apply(p_optical)
    assert np.allclose(scene.transform("toy").translation, [1.0 - body[0], -body[1], body[2]])
    assert targets.never_seen == []


def test_tf_target_missing_warns_once_and_keeps_the_scene_pose() -> None:
    scene = _scene()
    targets = TfTargets(scene, {"toy": "robot_head"}, TfTree().lookup)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for k in range(5):
            assert targets.update("cam_optical", k * S, k) == {"toy": False}
    assert len([w for w in caught if issubclass(w.category, WithmeWarning)]) == 1
    assert "no TF from 'cam_optical' to 'robot_head'" in str(caught[0].message)
    assert np.allclose(scene.transform("toy").translation, [9.5, 9.0, 9.0])
    assert targets.never_seen == ["toy (robot_head)"]
    with pytest.raises(WithmeError, match=r"TF targets 'lamp' are not targets of the scene"):
        TfTargets(scene, {"lamp": "x"}, TfTree().lookup)


def test_scene_key_tf_frame() -> None:
    from withme.io.scenefile import scene_from_dict

    base = {"camera": {}, "targets": {"Robot": {"position": [1, 0, 0], "tf_frame": "/robot_head"}}}
    assert scene_from_dict(base).frames["Robot"].tf_frame == "robot_head"
    base["targets"]["Robot"]["tf_frame"] = 3
    with pytest.raises(WithmeError, match=r"targets.Robot.tf_frame: expected a TF frame name, "
                       r"but got 3"):
        scene_from_dict(base)
