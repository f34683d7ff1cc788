"""Every reader on mutated copies of real inputs generated here (byte flips, truncations,
duplicated, deleted and swapped lines, huge numbers, deep nesting, odd bytes, swapped
words): each read ends in a result or a WithmeError within the time bound."""

from __future__ import annotations

from pathlib import Path

import pytest

import hardening as h
from conftest import SHARED_DATA
from fuzz.engine import assert_no_findings, count, fuzz_target
from withme.data.config import StudyConfig, load_preset

#: The package's own files (presets, scenes) serve as seeds too.
SRC = Path(__file__).resolve().parents[2] / "src" / "withme"

CONFIG = StudyConfig(name="fuzz", targets=("Robot", "Tablet"),
                     aliases={"Robot": ("robot",), "Tablet": ("tablet",)},
                     unknown_labels=("lost_track",), phases={"Presentation": ("Robot",)})

POSE_CSV = "source,frame,t,face,yaw,pitch,roll,x,y,z,quality,person\n" + "".join(
    f"v.mp4,{i},{i / 10:.4f},0,{10 + i},-5.0,2.0,0.01,0.02,0.6,0.9,0\n" for i in range(20)
)

OPENFACE_CSV = "frame, face_id, timestamp, confidence, success, pose_Tx, pose_Ty, pose_Tz, " \
    "pose_Rx, pose_Ry, pose_Rz\n" + "".join(
        f"{i + 1}, 0, {i / 10:.3f}, 0.98, 1, 10.0, 20.0, 600.0, 0.1, 0.2, 0.0\n"
        for i in range(20))


def _text(*texts: str) -> list[bytes]:
    return [t.encode("utf-8") for t in texts]


def _read_robot(path: Path) -> object:
    from withme.io.robotlog import read_robot_log

    return read_robot_log(path, CONFIG)


def _read_focus(path: Path) -> object:
    from withme.io.focuslog import read_focus_log

    return read_focus_log(path, CONFIG)


def _read_phases(path: Path) -> object:
    from withme.io.phases import read_phases_csv

    return read_phases_csv(path)


def _read_elan(path: Path) -> object:
    from withme.io.elan import elan_tier_names, read_elan

    elan_tier_names(path)
    return read_elan(path, ["Attention focus", "Robot state"])


def _read_config(path: Path) -> object:
    from withme.io.configfile import read_config

    return read_config(path)


def _read_scene(path: Path) -> object:
    from withme.io.scenefile import read_scene

    return read_scene(path)


def _read_trajectory(path: Path) -> object:
    from withme.io.scenefile import read_trajectory

    return read_trajectory(path)


def _read_camera(path: Path) -> object:
    from withme.io.camerafile import read_camera_info

    return read_camera_info(path)


def _read_image(path: Path) -> object:
    from withme.io.video import read_image

    return read_image(path)


def _read_video(path: Path) -> int:
    from withme.io.video import open_source

    return sum(1 for _ in open_source(path))


def _read_pose_table(path: Path) -> object:
    from withme.io.posetable import read_pose_table

    return read_pose_table(path)


def _elan_seeds() -> list[bytes]:
    """The hand-written document and one written by pympi (the demo's coding, 60 s)."""
    import tempfile

    from withme.io.elan import write_elan

    with tempfile.TemporaryDirectory() as tmp:
        p = write_elan(Path(tmp) / "c.eaf", {
            "Attention focus": [(0.0, 2.5, "robot"), (2.5, 4.0, "tablet"), (4.0, 6.0, "other")],
            "Robot state": [(0.0, 3.0, "Presentation"), (3.0, 6.0, "Break")],
        })
        written = p.read_bytes()
    return [h.EAF.encode(), written]


TEXT_TARGETS = {
    # name: (seeds, reader, suffix, runs)
    "robot log": (lambda: _text(h.ROBOT_LOG, "0:robot\n5:lost_track\n6:tablet\n6:tablet\n"),
                  _read_robot, ".csv", 350),
    "focus log": (lambda: _text(h.FOCUS_CSV), _read_focus, ".csv", 250),
    "phases csv": (lambda: _text(h.PHASES_CSV), _read_phases, ".csv", 250),
    "elan": (_elan_seeds, _read_elan, ".eaf", 250),
    "study config": (lambda: [h.CONFIG.encode(), (SRC / "presets" / "hri2016.toml").read_bytes()],
                     _read_config, ".toml", 300),
    "scene": (lambda: [h.SCENE.encode(), (SRC / "scenes" / "hri2016.toml").read_bytes()],
              _read_scene, ".toml", 250),
    "trajectory csv": (lambda: _text(h.TRAJECTORY, "t,x,y,z,qx,qy,qz,qw\n0,0,0,0,0,0,0,1\n"
                                                   "1,1,0,0,0,0,0.7071,0.7071\n"),
                       _read_trajectory, ".csv", 150),
    "camera (OpenCV YAML)": (lambda: _text(h.OPENCV_CAMERA), _read_camera, ".yml", 150),
    "camera (ROS YAML)": (lambda: _text(h.ROS_CAMERA), _read_camera, ".yaml", 150),
    "camera (OpenCV XML)": (lambda: _text(h.OPENCV_XML), _read_camera, ".xml", 100),
    "pose table": (lambda: _text(POSE_CSV, OPENFACE_CSV), _read_pose_table, ".csv", 150),
}


@pytest.mark.parametrize("name", list(TEXT_TARGETS))
def test_text_reader(name: str, tmp_path: Path) -> None:
    seeds, read, suffix, n = TEXT_TARGETS[name]
    setup = (lambda folder: h.write(folder / "tablet.csv", h.TRAJECTORY)) if name == "scene" \
        else None
    assert_no_findings(fuzz_target(name, seeds(), read, count(n), tmp_path, suffix,
                                   setup=setup))


def test_images(tmp_path: Path) -> None:
    import cv2

    png = h.png_bytes()
    ok, jpg = cv2.imencode(".jpg", h.image(96, 72, 3))
    assert ok
    for suffix, data in ((".png", png), (".jpg", jpg.tobytes())):
        tally = fuzz_target(f"image {suffix}", [data], _read_image, count(75),
                            tmp_path / suffix[1:], suffix, binary=True)
        assert_no_findings(tally)


@pytest.mark.parametrize("suffix", [".mp4", ".avi"])
def test_videos(tmp_path: Path, suffix: str) -> None:
    seeds = [h.write_video(tmp_path / f"seed{suffix}", frames=12, size=(48, 32)).read_bytes()]
    if suffix == ".mp4":
        seeds.append(h.write_video(tmp_path / "fast.mp4", frames=12, size=(48, 32),
                                   faststart=True).read_bytes())
    assert_no_findings(fuzz_target(f"video {suffix}", seeds, _read_video, count(40),
                                   tmp_path / "runs", suffix, binary=True))


def test_shared_files(tmp_path: Path) -> None:
    """Optionally, mutations of the recorded files of ../shared/data (skipped without it)."""
    session = SHARED_DATA / "hri2016" / "subject_1"
    if not session.is_dir():
        pytest.skip("../shared/data is only in the developers' workspace")
    config = load_preset("hri2016")
    from withme.io.robotlog import read_robot_log

    log = next(session.glob("*FoA*.csv"), None)
    eaf = next(session.glob("*.eaf"), None)
    if log is not None:
        lines = log.read_bytes().splitlines(keepends=True)[:400]
        assert_no_findings(fuzz_target("shared robot log", [b"".join(lines)],
                                       lambda p: read_robot_log(p, config), count(60),
                                       tmp_path / "log", ".csv"))
    if eaf is not None:
        assert_no_findings(fuzz_target("shared elan", [eaf.read_bytes()], _read_elan,
                                       count(30), tmp_path / "eaf", ".eaf"))
