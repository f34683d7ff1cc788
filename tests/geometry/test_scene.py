"""Scenes: the frame tree, moving targets, TOML files and their errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from withme.errors import WithmeError
from withme.geometry.scene import Box, Frame, Scene, Sphere, Trajectory, look_at_rotation
from withme.geometry.transforms import Transform
from withme.io.scenefile import BUILTIN_SCENES, check_scene, load_scene, read_scene, read_trajectory


def write(tmp_path: Path, text: str, name: str = "scene.toml") -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


MINIMAL = """
[camera]
position = [0, 0, 0]
[targets.A]
position = [1, 0, 0]
"""


def test_builtin_hri2016() -> None:
    assert "hri2016" in BUILTIN_SCENES
    s = load_scene("hri2016")
    assert set(s.labels) == {"Robot", "Tablet", "Secondary tablet", "Facilitator", "Observer"}
    world = {n: s.transform(n).translation for n in s.targets}
    # robot ~50 cm from the child's nominal sellion, secondary tablet 30 cm left of the tablet
    head = np.array([-0.10, 0.0, 0.35])
    assert np.linalg.norm(world["Robot"] - head) == pytest.approx(0.5, abs=0.03)
    assert world["Secondary tablet"] - world["Tablet"] == pytest.approx([0, 0.30, 0])
    assert np.linalg.norm(world["Facilitator"][:2] - head[:2]) == pytest.approx(0.6, abs=0.05)
    # the camera looks at the child: the nominal head is on the optical axis, in front
    p = s.optical_from_root().apply(head)
    assert p[2] > 0.3 and np.hypot(p[0], p[1]) < 1e-9
    assert check_scene("hri2016").name == "hri2016"


def test_frame_tree_composition(tmp_path: Path) -> None:
    p = write(tmp_path, """
name = "tree"
[camera]
position = [0, 0, 1]
rpy = [0, 0, 180]          # looks back along -x
[frames.table]
position = [1, 0, 0]
rpy = [0, 0, 90]           # table x = world y
[targets.cup]
parent = "table"
position = [0.5, 0, 0]
radius = 0.05
[targets.saucer]
parent = "cup"
position = [0, 0, -0.1]
box = [0.1, 0.1, 0.01]
label = "cup"
""")
    s = read_scene(p)
    assert s.name == "tree" and s.targets == ("cup", "saucer") and s.labels == ("cup", "cup")
    assert s.transform("cup").translation == pytest.approx([1.0, 0.5, 0.0])
    assert s.transform("saucer").translation == pytest.approx([1.0, 0.5, -0.1])
    assert s.transform_between("table", "saucer").translation == pytest.approx([0.5, 0, -0.1])
    # camera at (0,0,1) facing -x: the cup (1, 0.5, 0) is behind it (optical z < 0),
    # to the camera's right (world +y is the camera's right when it faces -x)
    v = s.view()
    assert v.positions[0] == pytest.approx([0.5, 1.0, -1.0])
    assert isinstance(v.shapes[0], Sphere) and isinstance(v.shapes[1], Box)
    assert v.shapes[1].size == (0.1, 0.1, 0.01)


def test_orientations(tmp_path: Path) -> None:
    r = look_at_rotation([0, 0, 0], [0, 1, 0])
    assert r[:, 0] == pytest.approx([0, 1, 0]) and r[:, 2] == pytest.approx([0, 0, 1])
    assert look_at_rotation([0, 0, 0], [0, 0, -2])[:, 0] == pytest.approx([0, 0, -1])
    p = write(tmp_path, """
[camera]
position = [0, 0, 0]
quaternion = [0, 0, 0.7071068, 0.7071068]
[targets.A]
position = [0, 1, 0]
""")
    s = read_scene(p)
    assert s.transform("camera").rotation @ [1, 0, 0] == pytest.approx([0, 1, 0], abs=1e-6)
    assert s.view().positions[0] == pytest.approx([0, 0, 1], abs=1e-6)  # straight ahead


def test_moving_target_from_file(tmp_path: Path) -> None:
    (tmp_path / "path.csv").write_text(
        "t,x,y,z,qx,qy,qz,qw\n0,0,0,0,0,0,0,1\n2,2,0,0,0,0,1,0\n", encoding="utf-8"
    )
    p = write(tmp_path, """
[camera]
[frames.base]
position = [0, 1, 0]
[frames.cart]
parent = "base"
trajectory = "path.csv"
[targets.A]
parent = "cart"
position = [1, 0, 0]
""")
    s = read_scene(p)
    assert s.transform("A", 0.0).translation == pytest.approx([1, 1, 0])
    # at t = 1: cart at (1, 1, 0), rotated 90 deg about z: A = cart + (0, 1, 0)
    assert s.transform("A", 1.0).translation == pytest.approx([1, 2, 0], abs=1e-9)
    # at t = 2 and later: rotated 180 deg, held
    assert s.transform("A", 5.0).translation == pytest.approx([1, 1, 0], abs=1e-9)
    assert s.transform("A", -1.0).translation == pytest.approx([1, 1, 0])
    assert s.view(1.0).positions[0] == pytest.approx([-2, 0, 1], abs=1e-9)


def test_trajectory_positions_only() -> None:
    tr = Trajectory(np.array([0.0, 1.0]), np.array([[0, 0, 0], [1, 2, 3]]))
    assert tr.position(0.25) == pytest.approx([0.25, 0.5, 0.75])
    assert tr.rotation(0.5) is None
    frames = [Frame("camera", "world", is_target=False),
              Frame("A", "world", Transform.from_rpy(0, 0, 1.0), tr)]
    s = Scene(frames)
    assert s.transform("A", 0.5).rotation == pytest.approx(Transform.from_rpy(0, 0, 1.0).rotation)


def test_a_scene_says_whether_it_moves_by_trajectory_or_by_pushed_poses() -> None:
    tr = Trajectory(np.array([0.0, 1.0]), np.array([[0, 0, 0], [1, 2, 3]]))
    moving = Scene([Frame("camera", "world", is_target=False), Frame("B", "world", Transform(), tr),
                    Frame("A", "B", Transform(translation=[1, 0, 0]))])
    assert moving.has_trajectories and not moving.has_pushed_poses and not moving.is_static
    still = Scene([Frame("camera", "world", is_target=False),
                   Frame("A", "world", Transform(translation=[1, 0, 0]))])
    assert not still.has_trajectories and not still.has_pushed_poses and still.is_static
    still.set_pose("A", Transform(translation=[2, 0, 0]))
    assert still.has_pushed_poses and not still.has_trajectories and not still.is_static
    still.set_pose("A", None)
    assert not still.has_pushed_poses and still.is_static


def test_pushed_pose_overrides() -> None:
    s = Scene([Frame("camera", "world", is_target=False),
               Frame("B", "world", Transform(translation=[1, 0, 0])),
               Frame("A", "B", Transform(translation=[1, 0, 0]))])
    assert s.transform("A").translation == pytest.approx([2, 0, 0])
    s.set_pose("B", Transform(translation=[0, 3, 0]))
    assert s.transform("A").translation == pytest.approx([1, 3, 0])
    assert s.view().positions[1] == pytest.approx([-3, 0, 1])
    s.set_pose("B", None)
    assert s.transform("A").translation == pytest.approx([2, 0, 0])
    with pytest.raises(WithmeError, match="Unknown frame 'C'"):
        s.set_pose("C", Transform())
    with pytest.raises(WithmeError, match="Unknown target 'camera'"):
        s.target("camera")


def test_scene_tree_errors() -> None:
    cam = Frame("camera", "world", is_target=False)
    with pytest.raises(WithmeError, match="unknown parent 'nowhere'"):
        Scene([cam, Frame("A", "nowhere")])
    with pytest.raises(WithmeError, match=r"form a cycle"):
        Scene([cam, Frame("A", "B"), Frame("B", "A")])
    with pytest.raises(WithmeError, match="no 'camera' frame"):
        Scene([Frame("A", "world")])
    with pytest.raises(WithmeError, match="defined twice"):
        Scene([cam, Frame("A", "world"), Frame("A", "world")])
    with pytest.raises(WithmeError, match="no target"):
        Scene([cam])
    with pytest.raises(WithmeError, match="name of the root frame"):
        Scene([cam, Frame("world", "world")])


def test_file_errors_collected(tmp_path: Path) -> None:
    p = write(tmp_path, """
colour = "blue"
[camera]
position = [0, 0]
rpy = [0, 0, 0]
look_at = [1, 0, 0]
[targets.A]
parent = "nowhere"
radius = -1
[targets.B]
box = [1, 0, 1]
speed = 3
[targets.C]
radius = 0.1
box = [1, 1, 1]
label = ""
trajectory = "missing.csv"
[targets.D]
position = [1, 0, 0]
trajectory = "missing.csv"
""")
    with pytest.raises(WithmeError) as info:
        read_scene(p)
    msg = str(info.value)
    assert msg.startswith(f"Invalid scene {p}")
    for part in ("colour: unknown key", "camera.position: expected 3 numbers",
                 "camera: give at most one of look_at, rpy, quaternion",
                 "targets.A.radius: expected a positive number", "targets.B.box",
                 "targets.B.speed: unknown key", "targets.C: give either radius or box",
                 "targets.C.label", "targets.C.trajectory: Trajectory file not found",
                 "targets.D: give either position or trajectory"):
        assert part in msg, part
    with pytest.raises(WithmeError, match=r"targets\.A\.parent: unknown frame 'nowhere'"):
        read_scene(write(tmp_path, MINIMAL + 'parent = "nowhere"\n'))


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("[targets.A]\n", r"\[camera\]: missing"),
        ("[camera]\n", r"\[targets\]: expected at least one target"),
        ("[camera]\n[targets.camera]\n", "'camera' is the name of the camera frame"),
        ("[camera]\nlook_at = [0, 0, 0]\n[targets.A]\n", "look_at: the point is the frame"),
        ("[camera]\nquaternion = [0, 0, 0, 0]\n[targets.A]\n", "non-zero quaternion"),
        ("[camera]\n[targets]\nA = 3\n", r"\[targets\.A\]: expected a table"),
        ("camera = [\n", "Invalid TOML in scene file"),
    ],
)
def test_file_error_messages(tmp_path: Path, text: str, match: str) -> None:
    with pytest.raises(WithmeError, match=match):
        read_scene(write(tmp_path, text))


def test_missing_and_unknown_scene(tmp_path: Path) -> None:
    with pytest.raises(WithmeError, match=r"Scene file not found: .*built-in scenes: hri2016"):
        load_scene(str(tmp_path / "nope.toml"))
    with pytest.raises(WithmeError, match="Scene file not found"):
        check_scene("hri2017")


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("", "expected the header 't,x,y,z'"),
        ("t,x,y,z\n", "no samples"),
        ("t,x,y,z\n0,1,2\n", r":2: expected 4 finite numbers"),
        ("t,x,y,z\n1,0,0,0\n1,0,0,0\n", r":3: time 1.0 s does not come after 1.0 s"),
        ("t,x,y,z,qx,qy,qz,qw\n0,0,0,0,0,0,0,0\n", "the quaternion is zero"),
    ],
)
def test_trajectory_errors(tmp_path: Path, text: str, match: str) -> None:
    p = tmp_path / "tr.csv"
    p.write_text(text, encoding="utf-8")
    with pytest.raises(WithmeError, match=match):
        read_trajectory(p)
    with pytest.raises(WithmeError, match="Trajectory file not found"):
        read_trajectory(tmp_path / "none.csv")


def test_core_type_errors() -> None:
    with pytest.raises(WithmeError, match="positive sphere radius"):
        Sphere(0.0)
    with pytest.raises(WithmeError, match="three positive box sizes"):
        Box((1.0, -1.0, 1.0))
    with pytest.raises(WithmeError, match="strictly increasing times"):
        Trajectory(np.array([1.0, 0.0]), np.zeros((2, 3)))
    with pytest.raises(WithmeError, match="one position per time"):
        Trajectory(np.array([0.0, 1.0]), np.zeros((3, 3)))
    with pytest.raises(WithmeError, match="one non-zero quaternion per time"):
        Trajectory(np.array([0.0]), np.zeros((1, 3)), np.zeros((1, 4)))
    with pytest.raises(WithmeError, match="finite times and positions"):
        Trajectory(np.array([np.nan]), np.zeros((1, 3)))
    with pytest.raises(WithmeError, match="'look_at' to differ"):
        look_at_rotation([1, 1, 1], [1, 1, 1])


def test_more_scene_errors(tmp_path: Path) -> None:
    from withme.io.scenefile import builtin_scene

    with pytest.raises(WithmeError, match="Unknown scene 'x'; built-in scenes: hri2016"):
        builtin_scene("x")
    s = read_scene(write(tmp_path, MINIMAL))
    with pytest.raises(WithmeError, match="Unknown frame 'B'"):
        s.transform("B")
    for text, match in [
        ('root = 3\n' + MINIMAL, "root: expected a frame name"),
        ("frames = 3\n" + MINIMAL, r"\[frames\]: expected a table"),
        (MINIMAL + "parent = 7\n", r"targets\.A\.parent: expected a frame name"),
        (MINIMAL + "rpy = [0, 0]\n", r"targets\.A\.rpy: expected 3 numbers"),
        (MINIMAL + "radius = true\n", r"targets\.A\.radius: expected a positive number"),
        (MINIMAL + "trajectory = 5\n", r"targets\.A\.trajectory: expected a CSV file name"),
        ("[camera]\nradius = 1\n[targets.A]\n", r"camera\.radius: unknown key"),
    ]:
        with pytest.raises(WithmeError, match=match):
            read_scene(write(tmp_path, text))
