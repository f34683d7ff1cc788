"""The ``withme pose`` command."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from conftest import shared_path as shared
from withme.cli import main
from withme.errors import WithmeError

cv2 = pytest.importorskip("cv2")
pytest.importorskip("dlib")

from withme.pose import unavailable_reason  # noqa: E402

for _method in ("mesh", "paper"):
    if unavailable_reason(_method):
        pytest.skip(f"{_method}: {unavailable_reason(_method)}", allow_module_level=True)

from withme.io.posecsv import POSE_COLUMNS, PoseCsvWriter  # noqa: E402

HEADER = "source,frame,t,face,yaw,pitch,roll,x,y,z,quality"




@pytest.fixture(scope="module")
def astronaut_png(tmp_path_factory: pytest.TempPathFactory) -> Path:
    skimage_data = pytest.importorskip("skimage.data")
    path = tmp_path_factory.mktemp("img") / "astronaut.png"
    cv2.imwrite(str(path), cv2.cvtColor(skimage_data.astronaut(), cv2.COLOR_RGB2BGR))
    return path


def test_image_to_csv_with_annotation(astronaut_png: Path, tmp_path: Path) -> None:
    out = tmp_path / "poses.csv"
    ann = tmp_path / "ann"
    for method in ("mesh", "paper"):
        assert (
            main(
                [
                    "pose",
                    str(astronaut_png),
                    "--method",
                    method,
                    "--out",
                    str(out),
                    "--annotate",
                    str(ann),
                ]
            )
            == 0
        )
        lines = out.read_text().splitlines()
        assert lines[0] == HEADER
        rows = list(csv.DictReader(lines))
        assert len(rows) == 1 and rows[0]["frame"] == "0" and rows[0]["face"] == "0"
        assert 0.3 < float(rows[0]["z"]) < 1.5
    assert (ann / "astronaut.jpg").is_file()


def test_video_with_camera_info_and_annotated_video(tmp_path: Path) -> None:
    cam = tmp_path / "cam.yaml"
    cam.write_text(
        "image_width: 640\nimage_height: 360\ncamera_matrix:\n  rows: 3\n  cols: 3\n"
        "  data: [550, 0, 320, 0, 550, 180, 0, 0, 1]\n"
    )
    out = tmp_path / "v.csv"
    video = tmp_path / "ann.avi"
    code = main(
        [
            "pose",
            str(shared("videos", "pyfeat_single_face.mp4")),
            "--out",
            str(out),
            "--camera-info",
            str(cam),
            "--annotate",
            str(video),
            "--no-progress",
        ]
    )
    assert code == 0
    rows = list(csv.DictReader(out.read_text().splitlines()))
    assert len(rows) == 72
    assert float(rows[1]["t"]) == pytest.approx(1 / 30, abs=1e-3)
    cap = cv2.VideoCapture(str(video))
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == 72
    cap.release()


def test_bad_inputs_exit_with_a_message(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "o.csv"
    assert main(["pose", str(tmp_path / "none.jpg"), "--out", str(out)]) == 2
    assert "error: " in capsys.readouterr().err
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"garbage")
    assert main(["pose", str(bad), "--out", str(out)]) == 2
    assert "bad.png: not a readable image" in capsys.readouterr().err
    badcam = tmp_path / "cam.yaml"
    badcam.write_text("fps: 3\n")
    assert main(["pose", str(bad), "--out", str(out), "--camera-info", str(badcam)]) == 2
    assert "cam.yaml: expected an OpenCV calibration" in capsys.readouterr().err
    truncated = tmp_path / "cut.mp4"
    data = shared("videos", "pyfeat_single_face.mp4").read_bytes()
    truncated.write_bytes(data[: len(data) // 3])
    assert main(["pose", str(truncated), "--out", str(out), "--no-progress"]) == 2
    assert "cut.mp4" in capsys.readouterr().err


def test_csv_writer(tmp_path: Path) -> None:
    from withme.pose import HeadPose

    path = tmp_path / "w.csv"
    pose = HeadPose(
        3, np.eye(3)[[2, 0, 1]].T, np.array([0.1, 0.2, 1.0]), (0, 0, 1, 1), np.zeros((68, 2)), 0.5
    )
    with PoseCsvWriter(path) as w:
        w.write("cam", 7, 0.25, [pose])
        w.write("cam", 8, 0.3, [])
        assert path.read_text().count("\n") == 2  # flushed as it goes
    rows = list(csv.reader(path.read_text().splitlines()))
    assert tuple(rows[0]) == POSE_COLUMNS
    assert rows[1][:4] == ["cam", "7", "0.2500", "3"] and rows[1][7:] == [
        "0.1000",
        "0.2000",
        "1.0000",
        "0.500",
    ]
    with PoseCsvWriter(tmp_path / "no" / "dir" / "x.csv"):  # the folder is made
        pass
    assert (tmp_path / "no" / "dir" / "x.csv").read_text(encoding="utf-8").startswith("source,")
    (tmp_path / "file").write_text("", encoding="utf-8")
    with pytest.raises(WithmeError, match=r"file: the folder of the pose table exists and is "
                                          r"not a folder"):
        PoseCsvWriter(tmp_path / "file" / "x.csv")


def test_folder_rows_name_each_image(tmp_path: Path, astronaut_png: Path) -> None:
    folder = tmp_path / "imgs"
    folder.mkdir()
    img = cv2.imread(str(astronaut_png))
    cv2.imwrite(str(folder / "b.png"), img)
    cv2.imwrite(str(folder / "a.jpg"), img[:, ::-1])
    out = tmp_path / "f.csv"
    assert main(["pose", str(folder), "--out", str(out), "--quiet"]) == 0
    raw = out.read_bytes()
    assert b"\r" not in raw and raw.endswith(b"\n")  # LF line endings
    rows = list(csv.DictReader(raw.decode().splitlines()))
    assert [r["source"] for r in rows] == [str(folder / "a.jpg"), str(folder / "b.png")]
    assert all(r["frame"] == "0" and float(r["t"]) == 0.0 for r in rows)
    # the same rows as naming the images one by one
    one = tmp_path / "one.csv"
    assert main(["pose", str(folder / "a.jpg"), str(folder / "b.png"), "--out", str(one),
                 "--quiet"]) == 0
    assert one.read_bytes() == raw


def test_crowd_beyond_max_faces_warns(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "c.csv"
    crowd = shared("faces", "bald_guys.jpg")
    from withme.errors import WithmeWarning

    with pytest.warns(WithmeWarning, match=r"more faces than --max-faces 3 in .*bald_guys\.jpg: "
                      r"only the 3 best-fitting were kept \(raise --max-faces to keep more\)"):
        assert main(["pose", str(crowd), "--out", str(out), "--max-faces", "3"]) == 0
    assert capsys.readouterr().err.strip() == f"1 frame, 3 head poses -> {out}"
    assert len(out.read_text().splitlines()) == 4
    assert main(["pose", str(crowd), "--out", str(out), "--max-faces", "0"]) == 2
    assert "error: --max-faces: expected at least 1, but got 0" in capsys.readouterr().err
    assert main(["pose", str(crowd), "--out", str(out), "--quiet", "--max-faces", "30"]) == 0
    assert capsys.readouterr().err == ""


def test_no_mesh_mirror_runs_the_mesh_once(astronaut_png: Path, tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    """``--no-mesh-mirror``: the face mesh without its mirror image, the same face with a
    pose a little different (the average of two runs against one run); the option
    belongs to ``mesh`` alone."""
    from withme.pipeline.track import make_estimator

    rows = {}
    for flag in ("--mesh-mirror", "--no-mesh-mirror"):
        out = tmp_path / f"{flag}.csv"
        assert main(["pose", str(astronaut_png), flag, "--out", str(out), "--quiet"]) == 0
        (rows[flag],) = csv.DictReader(out.read_text().splitlines())
    both, once = rows["--mesh-mirror"], rows["--no-mesh-mirror"]
    angles = [(float(both[k]), float(once[k])) for k in ("yaw", "pitch", "roll")]
    assert all(abs(a - b) < 5.0 for a, b in angles)  # the same face
    assert any(abs(a - b) > 0.01 for a, b in angles)  # not the same run
    img = cv2.imread(str(astronaut_png))
    est = make_estimator(None, None, 4, mesh_mirror=False)
    assert est.landmarker.mirror is False
    (pose,) = est.estimate(img)
    assert np.allclose(pose.angles, [float(once[k]) for k in ("yaw", "pitch", "roll")],
                       atol=1e-3)
    assert make_estimator(None, None, 4).landmarker.mirror is True  # nothing shared
    assert main(["pose", str(astronaut_png), "--method", "paper", "--no-mesh-mirror",
                 "--out", str(tmp_path / "p.csv")]) == 2
    err = capsys.readouterr().err
    assert "--no-mesh-mirror is an option of the head-pose method 'mesh', not 'paper'" in err
    assert "Traceback" not in err
