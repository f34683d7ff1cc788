"""The annotated frame's layout: with many people and targets in view, every label inside
the image, none over another, a face, the panel or the map; one label per person."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from withme.data.config import StudyConfig
from withme.geometry.transforms import R_CAMERA_FROM_FRONTAL_FACE
from withme.io.scenefile import read_scene
from withme.pipeline.draw import annotate_frame
from withme.pipeline.online import OnlineCore
from withme.pose.types import HeadPose
from withme.report.labels import box_inside, boxes_intersect

pytest.importorskip("cv2")

W, H = 640, 360
FX = W / 2 / np.tan(np.radians(30))  # the default 60-degree horizontal field of view


def crowded_scene(folder: Path, n_targets: int) -> Path:
    """``n_targets`` spheres with long names on a grid in front of the camera."""
    text = "[camera]\n"
    for k in range(n_targets):
        x = 1.5 + 0.3 * (k % 3)  # ahead (the camera frame: x forward, y left, z up)
        y = 0.6 - 1.2 * (k % 5) / 4
        z = 0.25 - 0.5 * (k // 5) / max(1, (n_targets - 1) // 5)
        text += (f'[targets."Secondary tablet {k}"]\nparent = "camera"\n'
                 f"position = [{x:.3f}, {y:.3f}, {z:.3f}]\nradius = 0.05\n")
    path = folder / "crowd.toml"
    path.write_text(text, encoding="utf-8")
    return path


def face(k: int, n: int, depth: float = 1.0) -> HeadPose:
    """Person ``k`` of ``n`` in a row across the image, facing the camera."""
    x = -0.5 + 1.0 * k / max(1, n - 1)
    y = -0.15 + 0.3 * (k % 2)
    side = 0.18 * FX / depth
    u, v = W / 2 + FX * x / depth, H / 2 + FX * y / depth
    return HeadPose(k, R_CAMERA_FROM_FRONTAL_FACE, np.array([x, y, depth]),
                    (u - side / 2, v - side / 2, side, side), np.full((68, 2), u), 1.0)


@pytest.mark.parametrize(("people", "targets"), [(6, 10), (8, 15), (3, 4)])
@pytest.mark.parametrize("overlay", ["minimal", "full"])
def test_labels_inside_and_apart(tmp_path: Path, people: int, targets: int,
                                 overlay: str) -> None:
    scene = read_scene(crowded_scene(tmp_path, targets))
    names = tuple(f"Secondary tablet {k}" for k in range(targets))
    core = OnlineCore(scene, StudyConfig(name="crowd", targets=names), max_people=people)
    poses = [face(k, people) for k in range(people)]
    frame = core.step(poses, 0.0, 0, ids=list(range(1, people + 1)))
    image = np.full((H, W, 3), 90, dtype=np.uint8)
    drawn, layout = annotate_frame(image, frame, scene, overlay=overlay)
    assert drawn.shape == image.shape and not np.array_equal(drawn, image)
    import cv2

    cv2.imwrite(str(tmp_path / "frame.png"), drawn)  # (to look at: pytest --basetemp)
    person_labels = [t for t, _, _ in layout.labels if t.startswith("person_")]
    assert len(person_labels) == people  # one label per person, no second name label
    assert len({t.split(":")[0] for t in person_labels}) == people
    target_labels = [t for t, _, _ in layout.labels if t.startswith("Secondary")]
    assert len(target_labels) >= targets // 2  # the targets in the image have their names
    boxes = [b for _, b, _ in layout.labels]
    for i, a in enumerate(boxes):
        assert box_inside(a, (0, 0, W, H)), (layout.labels[i], "outside the image")
        for j in range(i + 1, len(boxes)):
            assert not boxes_intersect(a, boxes[j]), (layout.labels[i], layout.labels[j])
        for obstacle in [*layout.faces, layout.panel, *([layout.map] if layout.map else [])]:
            assert not boxes_intersect(a, obstacle), (layout.labels[i], obstacle)
    if layout.map is not None:
        assert not boxes_intersect(layout.panel, layout.map)


def test_the_panel_takes_a_corner_without_faces() -> None:
    """Faces in the top-left corner: the panel goes to another corner."""
    from withme.io.scenefile import builtin_scene

    scene = builtin_scene("hri2016")
    core = OnlineCore(scene, max_people=2)
    poses = [HeadPose(k, R_CAMERA_FROM_FRONTAL_FACE, np.array([-0.4 + 0.1 * k, -0.2, 1.0]),
                      (20.0 + 70 * k, 10.0, 60.0, 60.0), np.full((68, 2), 40.0), 1.0)
             for k in range(2)]
    frame = core.step(poses, 0.0, 0, ids=[1, 2])
    _, layout = annotate_frame(np.zeros((H, W, 3), np.uint8), frame, scene)
    assert all(not boxes_intersect(layout.panel, f) for f in layout.faces)
    assert layout.panel[0] > W / 2  # moved right
