"""The scene preview and the scene check on the shared Pexels clip, and bad input."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from conftest import shared_path
from withme.cli import main
from withme.fitting.preview import preview
from withme.io.posetable import read_pose_table
from withme.io.scenefile import load_scene
from withme.io.video import read_image
from withme.report.labels import box_inside, boxes_intersect


def _labels_inside_and_apart(layers):
    for layer in layers:
        assert layer.placements, layer.panel
        for i, a in enumerate(layer.placements):
            assert a.clear, (layer.panel, layer.texts[i])
            assert box_inside(a.box, layer.bounds), (layer.panel, layer.texts[i], a.box)
            for b in layer.placements[i + 1:]:
                assert not boxes_intersect(a.box, b.box), (layer.panel, a.box, b.box)


@pytest.fixture(scope="module")
def pexels_run(tmp_path_factory):
    """``withme track`` on the Pexels clip with the built-in hri2016 scene (once)."""
    video = shared_path("videos", "pyfeat_WolfgangLanger_Pexels.mp4")
    out = tmp_path_factory.mktemp("pexels") / "run"
    with pytest.warns(Warning) as record:
        assert main(["track", str(video), "--scene", "hri2016", "--out", str(out),
                     "--no-progress", "--quiet"]) == 0
    return video, out, [str(w.message) for w in record]


def test_track_warns_that_the_tablet_is_always_in_focus(pexels_run):
    _, out, messages = pexels_run
    assert any(re.search(r"target 'Tablet' is in focus on nearly every frame: 472 of 472", m)
               for m in messages), messages
    data = json.loads((out / "scene_check.json").read_text())
    tablet = next(t for t in data["targets"] if t["name"] == "Tablet")
    assert tablet["focus"] == 1.0
    assert tablet["in_view"] == 0.0  # below the image: the camera looks up at the face
    assert (out / "scene_check.csv").is_file()


def test_preview_shows_why(pexels_run, tmp_path):
    video, out, _ = pexels_run
    table = read_pose_table(out / "pose.csv")
    frames = preview(video, load_scene("hri2016"), tmp_path, table, count=3)
    assert [f.path.name for f in frames] == ["preview_1.png", "preview_2.png", "preview_3.png"]
    for f in frames:
        width, height = f.image_size
        assert (width, height) == (640, 360)
        tablet = f.targets["Tablet"]
        # the tablet lies off the image, below it: marked at the bottom border
        assert not tablet.in_image and tablet.border is not None
        assert tablet.border[1] > 0.9 * height
        # in both views the head's forward ray lies within the tablet's tolerance: wherever
        # she turns her head, the tablet holds it; the robot's does not hold it from the side
        assert f.accepted[("person_1", "Tablet", "top")]
        assert f.accepted[("person_1", "Tablet", "side")]
        assert not f.accepted[("person_1", "Robot", "side")]
        assert "person_1" in f.rays and len(f.rays["person_1"]) >= 2
        _labels_inside_and_apart(f.layers)
        assert {layer.panel for layer in f.layers} == {"camera", "top", "side"}


def test_preview_and_check_commands_on_the_session_folder(pexels_run, tmp_path, capsys):
    _, out, _ = pexels_run
    assert main(["scene", "preview", str(out), "--scene", "hri2016", "--frames", "1",
                 "--out", str(tmp_path / "p")]) == 0
    assert (tmp_path / "p" / "preview.png").stat().st_size > 50_000
    with pytest.warns(Warning, match="Tablet"):
        assert main(["scene", "check", str(out), "--scene", "hri2016",
                     "--out", str(tmp_path / "c")]) == 0
    err = capsys.readouterr().err
    assert "Tablet: 100.0 %, 0.0 %" in err  # in focus, in view (the video's size)
    assert (tmp_path / "c" / "scene_check_person_1.png").is_file()


def test_preview_of_an_image_without_poses(tmp_path):
    image = shared_path("faces")
    pics = sorted(p for p in image.rglob("*") if p.suffix.lower() in (".jpg", ".png"))
    if not pics:
        pytest.skip("no image in ../shared/data/faces")
    frames = preview(pics[0], load_scene("hri2016"), tmp_path)
    assert [f.path.name for f in frames] == ["preview.png"]
    assert frames[0].rays == {}
    _labels_inside_and_apart(frames[0].layers)
    # with the head-pose estimator: one forward ray per face it finds, each from the face
    from withme.pipeline.track import make_estimator

    estimator = make_estimator(None, None, 4)
    found = estimator.estimate(read_image(pics[0]), 0.0)
    (frame,) = preview(pics[0], load_scene("hri2016"), tmp_path / "faces", estimator=estimator)
    assert found and len(frame.rays) == len(found)
    for k, pose in enumerate(found):
        x, y, w, h = pose.box
        start = frame.rays[f"face {k + 1}"][0]
        assert x - w <= start[0] <= x + 2 * w and y - h <= start[1] <= y + 2 * h
    _labels_inside_and_apart(frame.layers)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["scene", "check", "{poses}", "--scene", "nowhere"], r"Scene file not found: nowhere"),
        (["scene", "check", "{empty}", "--scene", "hri2016"], r"empty.csv"),
        (["scene", "preview", "{bad}", "--scene", "hri2016", "--out", "{out}"], r"bad.mp4"),
        (["scene", "check", "{bad}", "--scene", "hri2016"], r"bad.mp4: scene check reads poses"),
        (["scene", "preview", "{missing}", "--scene", "hri2016", "--out", "{out}"],
         r"missing.png: not found"),
    ],
    ids=["unknown-scene", "no-rows", "unreadable-video", "video-for-check", "missing"],
)
def test_bad_input_is_a_clean_error(tmp_path, capsys, argv, message):
    empty = tmp_path / "empty.csv"
    empty.write_text("source,frame,t,face,yaw,pitch,roll,x,y,z,quality\n", encoding="utf-8")
    bad = tmp_path / "bad.mp4"
    bad.write_bytes(b"not a video at all" * 10)
    poses = tmp_path / "pose.csv"
    poses.write_text("source,frame,t,face,yaw,pitch,roll,x,y,z,quality\n"
                     "v,0,0.0,0,0,0,0,0,0,0.5,1\n", encoding="utf-8")
    names = {"empty": empty, "bad": bad, "poses": poses, "out": tmp_path / "o",
             "missing": tmp_path / "missing.png"}
    assert main([a.format(**names) for a in argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "Traceback" not in err
    assert re.search(message, err), err
    assert not (tmp_path / "o" / "preview.png").exists()


def test_the_scene_check_rows_of_attend(tmp_path, capsys):
    """withme attend checks the scene too, with the same numbers as withme scene check."""
    poses = tmp_path / "pose.csv"
    rows = ["source,frame,t,face,yaw,pitch,roll,x,y,z,quality"]
    rows += [f"v,{i},{i / 25:.4f},0,{20 * np.sin(i / 10):.3f},0,0,0.0,0.0,0.6,1"
             for i in range(50)]
    poses.write_text("\n".join(rows) + "\n", encoding="utf-8")
    assert main(["attend", str(poses), "--scene", "hri2016", "--out",
                 str(tmp_path / "a")]) == 0
    assert main(["scene", "check", str(poses), "--scene", "hri2016", "--out",
                 str(tmp_path / "c"), "--no-figures"]) == 0
    a = (tmp_path / "a" / "scene_check.csv").read_text()
    assert a == (tmp_path / "c" / "scene_check.csv").read_text()
    # the share in focus is that of attend's focus.csv
    focus = [r.split(",")[3] for r in
             (tmp_path / "a" / "focus.csv").read_text().splitlines()[1:]]
    share = f"{100 * sum('Tablet' in f.split('|') for f in focus) / len(focus):.1f}"
    tablet = [r for r in a.splitlines() if r.startswith("Tablet,Tablet,person_0")]
    assert tablet and tablet[0].split(",")[4] == share
    assert 0 < float(share) < 100
    assert f"Tablet: {share} %" in capsys.readouterr().err
