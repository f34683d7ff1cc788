"""Issue 11's malformed inputs, made from its descriptions: each ends in one clear error
(``WithmeError``; on the command line exit 2 and one ``error:`` line) or in a correct
result, never a traceback and never a plausible wrong number. The ones that need
``withme track`` are in ``outputs/test_session_folder.py``."""

from __future__ import annotations

import csv
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import hardening as h
from conftest import shared_path
from withme.cli import main
from withme.errors import WithmeError, WithmeWarning
from withme.io.camerafile import read_camera_info
from withme.io.configfile import read_config
from withme.io.elan import read_elan
from withme.io.focuslog import read_focus_log
from withme.io.phases import read_phases_csv
from withme.io.robotlog import read_robot_log
from withme.io.scenefile import read_scene
from withme.io.video import open_source, read_image

TIERS = ["Attention focus", "Robot state"]


@pytest.fixture
def study(tmp_path: Path) -> Path:
    return h.write(tmp_path / "study.toml", h.CONFIG)


def analyze(tmp_path: Path, capsys: pytest.CaptureFixture[str], folder: Path, config: Path,
            out: Path | None = None) -> tuple[int, str]:
    code = main(["analyze", str(folder), "--config", str(config), "--out",
                 str(out or tmp_path / "out"), "--quiet"])
    return code, capsys.readouterr().err


def config_with(tmp_path: Path, old: str, new: str) -> Path:
    assert old in h.CONFIG
    return h.write(tmp_path / "bad.toml", h.CONFIG.replace(old, new))


# == the 25 tracebacks (here and in test_session_folder.py) ===================================
def test_robot_log_tick_beyond_int64(tmp_path: Path, capsys, study: Path) -> None:
    """``100000000000000000000000000000:robot`` was an OverflowError in the fast parse."""
    folder = h.session(tmp_path / "s", log=h.ROBOT_LOG + "100000000000000000000000000000:robot\n")
    h.clean_error(*analyze(tmp_path, capsys, folder, study),
                  r"capturedFoA.csv:51: expected 'TICK:LABEL' with TICK a whole number")


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (('TIME_SLOT_REF2="ts2"', 'TIME_SLOT_REF2="ts9"'),
         r"annotation 'a1' refers to time slot 'ts9', which the file's TIME_ORDER does not have"),
        (('ANNOTATION_REF="a1"', 'ANNOTATION_REF="a9"'),
         r"reference annotation 'a2' leads to a missing annotation \('a9'\)"),
        (('<TIME_SLOT TIME_SLOT_ID="ts1" TIME_VALUE="0"/>\n'
          '<TIME_SLOT TIME_SLOT_ID="ts2" TIME_VALUE="5000"/>\n', ""),
         r"refers to time slot 'ts1', 'ts2', which the file's TIME_ORDER does not have"),
        # pympi's own getter loops forever on this one
        (('ANNOTATION_REF="a1"', 'ANNOTATION_REF="a2"'),
         r"reference annotation 'a2' leads to a cycle of references"),
    ],
    ids=["missing-time-slot", "missing-ref-annotation", "empty-time-order", "ref-cycle"],
)
def test_hand_edited_elan(tmp_path: Path, capsys, study: Path, edit: tuple[str, str],
                          match: str) -> None:
    assert edit[0] in h.EAF
    eaf = h.EAF.replace(*edit)
    path = h.write(tmp_path / "x.eaf", eaf)
    with pytest.raises(WithmeError, match=match):
        read_elan(path, TIERS)
    folder = h.session(tmp_path / "s", eaf=eaf)
    h.clean_error(*analyze(tmp_path, capsys, folder, study), match)


def test_reference_tier_takes_its_parents_times(tmp_path: Path) -> None:
    tiers = read_elan(h.write(tmp_path / "x.eaf", h.EAF), TIERS)
    assert tiers == {"Attention focus": [(0.0, 5.0, "robot")],
                     "Robot state": [(0.0, 5.0, "Presentation")]}


@pytest.mark.parametrize(
    ("old", "new", "match"),
    [
        ("tick = 0.1", "tick = 1e-9", r"'tick' must be a number of seconds from 0.001 to 60, "
                                       r"got 1e-09"),
        ("window = 2.0", "window = 1e308", r"'sliding.window' must be a number of seconds"),
        ("threshold = 0.5", "threshold = 1e308", r"'gaze_shift.threshold' must be a number of "
                                                 r"seconds from 0 to 60, got 1e\+308"),
        ('robot_log = "capturedFoA.csv"', 'robot_log = ""',
         r"'files.robot_log' must be a non-empty string, got ''"),
        ('robot_log = "capturedFoA.csv"', 'robot_log = "/etc/passwd"',
         r"'files.robot_log' = '/etc/passwd': must be a file name or glob inside the session"),
        ('elan = "*.eaf"', 'elan = "../*.eaf"', r"'files.elan' = '../\*.eaf': must stay inside"),
    ],
    ids=["tick-1e-9", "window-1e308", "threshold-1e308", "robot-log-empty", "robot-log-absolute",
         "elan-parent"],
)
def test_configuration_ranges_and_globs(tmp_path: Path, capsys, old: str, new: str,
                                        match: str) -> None:
    bad = config_with(tmp_path, old, new)
    with pytest.raises(WithmeError, match=match):
        read_config(bad)
    folder = h.session(tmp_path / "s")
    h.clean_error(*analyze(tmp_path, capsys, folder, bad), match)


def test_configuration_nested_deep(tmp_path: Path, capsys) -> None:
    """TOML nested tens of thousands deep was a RecursionError in the parser."""
    deep = h.write(tmp_path / "deep.toml", h.CONFIG + "x = " + "[" * 30000 + "]" * 30000 + "\n")
    with pytest.raises(WithmeError, match=r"deep.toml: arrays or inline tables nested 30000 "
                                          r"deep; at most 32"):
        read_config(deep)
    dotted = h.write(tmp_path / "dotted.toml", h.CONFIG + "[" + ".".join(["k"] * 40) + "]\n")
    with pytest.raises(WithmeError, match=r"dotted.toml: tables nested 3[0-9] deep"):
        read_config(dotted)
    folder = h.session(tmp_path / "s")
    h.clean_error(*analyze(tmp_path, capsys, folder, deep), "nested 30000 deep")


def test_scene_nested_deep(tmp_path: Path, capsys) -> None:
    scene = h.write(tmp_path / "deep.toml", h.SCENE + "x = " + "{a = " * 20000 + "1"
                    + "}" * 20000 + "\n")
    with pytest.raises(WithmeError, match=r"deep.toml: arrays or inline tables nested 20000"):
        read_scene(scene)
    code = main(["track", "0", "--scene", str(scene), "--out", str(tmp_path / "o")])
    h.clean_error(code, capsys.readouterr().err, "nested 20000 deep")


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (("cols: 3\n   dt: d\n   data: [ 554.3", "cols: 4\n   dt: d\n   data: [ 554.3"),
         r"cam.yml: 'camera_matrix' is 3x4 but its data holds 9 numbers"),
        (("rows: 3\n   cols: 3\n   dt: d", "rows: 3\n   cols: 3\n   dt: q"),
         r"cam.yml: 'camera_matrix': expected whole rows and cols from 1 to 64, a one-channel dt"),
        # OpenCV's own reader corrupted memory on this one (found by the fuzz suite)
        (("   cols: 3\n   dt: d\n   data: [ 554.3, 0., 320., 0., 554.3, 240., 0., 0., 1. ]",
          "   dt: d\n   dt: d"),
         r"'camera_matrix': an opencv-matrix holds rows, cols, dt and data, once each"),
        (("image_width: 640", "image_width: 1e30"),
         r"cam.yml: 'image_width' must be a whole number of pixels from 0 to 100000, got 1e\+30"),
        (("image_height: 480", "image_height: 480.5"),
         r"'image_height' must be a whole number of pixels"),
    ],
    ids=["rows-cols-vs-data", "dt-q", "heap-corruption", "width-1e30", "height-fractional"],
)
def test_opencv_calibration(tmp_path: Path, capsys, edit: tuple[str, str], match: str) -> None:
    assert edit[0] in h.OPENCV_CAMERA
    cam = h.write(tmp_path / "cam.yml", h.OPENCV_CAMERA.replace(*edit))
    with pytest.raises(WithmeError, match=match):
        read_camera_info(cam)
    img = h.write(tmp_path / "a.png", h.png_bytes())
    code = main(["pose", str(img), "--camera-info", str(cam), "--out", str(tmp_path / "p.csv")])
    h.clean_error(code, capsys.readouterr().err, match)


def test_image_header_claiming_100000_squared(tmp_path: Path, capsys) -> None:
    import struct
    import zlib

    def chunk(kind: bytes, data: bytes) -> bytes:
        crc = zlib.crc32(kind + data) & 0xFFFFFFFF
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", crc)

    header = struct.pack(">IIBBBBB", 100000, 100000, 8, 2, 0, 0, 0)
    png = (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(b"\0" * 64))
           + chunk(b"IEND", b""))
    path = h.write(tmp_path / "huge.png", png)
    with pytest.raises(WithmeError, match=r"huge.png: not a readable image \(its header claims "
                                          r"more pixels than can be decoded\)"):
        read_image(path)
    code = main(["pose", str(path), "--out", str(tmp_path / "p.csv"), "--no-progress"])
    h.clean_error(code, capsys.readouterr().err, "huge.png: not a readable image")


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda out: (out / "summary.csv").mkdir(parents=True),
         r"summary.csv: the summary table must be a file, but a folder of that name exists"),
        (lambda out: (out / "report.html").mkdir(parents=True),
         r"report.html: the report must be a file, but a folder"),
        (lambda out: h.write(out / "figures", "x"),
         r"figures: the figures folder exists and is not a folder"),
        (lambda out: (out / "figures" / "s.png").mkdir(parents=True),
         r"s.png: the figure must be a file"),
        (lambda out: h.write(out / "sessions", "x"),
         r"sessions: the folder of tick tables exists and is not a folder"),
        (lambda out: (out / "sessions" / "s_ticks.csv").mkdir(parents=True),
         r"s_ticks.csv: the tick table must be a file"),
        (lambda out: h.write(out, "x"), r"out: the output folder exists and is not a folder"),
        (lambda out: h.write(out.parent / "file", "x"),
         r"cannot create the output folder: .*file is a file, not a folder"),
    ],
    ids=["summary-dir", "report-dir", "figures-file", "figure-dir", "sessions-file",
         "ticks-dir", "out-file", "out-under-file"],
)
def test_analysis_outputs_that_collide(tmp_path: Path, capsys, study: Path, make,
                                       match: str) -> None:
    """Checked before any work: nothing is written when one output cannot be."""
    folder = h.session(tmp_path / "s")
    out = tmp_path / "out"
    make(out)
    target = tmp_path / "file" / "out" if "file is a file" in match else out
    h.clean_error(*analyze(tmp_path, capsys, folder, study, target), match)
    if out.is_dir():
        assert not (out / "summary.csv").is_file()


@pytest.mark.skipif(getattr(os, "geteuid", lambda: -1)() == 0,
                    reason="root writes into read-only folders")
def test_analysis_into_a_read_only_folder(tmp_path: Path, capsys, study: Path) -> None:
    folder = h.session(tmp_path / "s")
    out = tmp_path / "out"
    out.mkdir()
    out.chmod(0o500)
    try:
        h.clean_error(*analyze(tmp_path, capsys, folder, study, out), r"read-only")
    finally:
        out.chmod(0o700)


def test_pose_outputs_that_collide(tmp_path: Path, capsys) -> None:
    img = h.write(tmp_path / "a.png", h.png_bytes())
    (tmp_path / "p.csv").mkdir()
    code = main(["pose", str(img), "--out", str(tmp_path / "p.csv")])
    h.clean_error(code, capsys.readouterr().err, r"p.csv: the pose table must be a file")
    h.write(tmp_path / "ann", "x")
    code = main(["pose", str(img), "--out", str(tmp_path / "q.csv"), "--annotate",
                 str(tmp_path / "ann")])
    h.clean_error(code, capsys.readouterr().err, r"ann: the folder of annotated frames exists")


# == the 30 silent wrong results ============================================================
@pytest.mark.parametrize("fraction", [0.9, 0.99])
def test_truncated_video_is_an_error_saying_what_was_read(tmp_path: Path, fraction: float) -> None:
    full = h.write_video(tmp_path / "full.mp4", frames=100, faststart=True)
    assert sum(1 for _ in open_source(full)) == 100
    data = full.read_bytes()
    cut = h.write(tmp_path / "cut.mp4", data[: int(len(data) * fraction)])
    with pytest.raises(WithmeError, match=r"cut.mp4: the video ends after (\d+) of the 100 "
                                          r"frames its container announces .*truncated") as info:
        for _ in open_source(cut):
            pass
    read = int(str(info.value).split("after ")[1].split(" ")[0])
    assert read == h.count_frames(cut) < 100


@pytest.mark.parametrize("fraction", [0.9, 0.99])
def test_truncated_shared_video(tmp_path: Path, fraction: float) -> None:
    """The issue's case: the 472-frame video cut to 90 % or 99 % of its bytes."""
    video = shared_path("videos", "pyfeat_WolfgangLanger_Pexels.mp4")
    data = video.read_bytes()
    cut = h.write(tmp_path / "cut.mp4", data[: int(len(data) * fraction)])
    with pytest.raises(WithmeError, match=r"ends after \d+ of the 472 frames"):
        for _ in open_source(cut):
            pass


@pytest.mark.parametrize(
    ("old", "new", "match"),
    [
        ("tick = 0.1", "tick = true", r"'tick' must be a number of seconds .* got True"),
        ("window = 2.0", "window = true", r"'sliding.window' must be .* got True"),
        ("step = 1.0", "step = false", r"'sliding.step' must be .* got False"),
        ("threshold = 0.5", "threshold = true", r"'gaze_shift.threshold' must be .* got True"),
        ("window = 2.0", "windw = 2.0", r"\[sliding\] has unknown keys \['windw'\]"),
        ('focus = "Attention focus"', "focus = 3", r"'tiers.focus' must be a non-empty string"),
        ('name = "fuzz-study"', "name = 12", r"'name' must be a non-empty string, got 12"),
    ],
    ids=["tick-true", "window-true", "step-false", "threshold-true", "misspelt-key",
         "tier-number", "name-number"],
)
def test_configuration_types(tmp_path: Path, old: str, new: str, match: str) -> None:
    with pytest.raises(WithmeError, match=match):
        read_config(config_with(tmp_path, old, new))


@pytest.mark.parametrize(
    ("line", "shown"),
    [("1_000_000:robot", "1_000_000:robot"), ("١٢:robot", "١٢:robot"), ("+5:robot", "+5:robot"),
     ("-3:robot", "-3:robot"), ("0x10:robot", "0x10:robot")],
    ids=["underscores", "arabic-indic-digits", "plus", "negative", "hex"],
)
def test_robot_log_ticks_are_ascii_integers(tmp_path: Path, line: str, shown: str,
                                            abc_config) -> None:
    path = h.write(tmp_path / "log.csv", f"0:a\n{line}\n")
    with pytest.raises(WithmeError, match=rf"log.csv:2: expected 'TICK:LABEL' .* got "
                                          rf"'{re.escape(shown)}'"):
        read_robot_log(path, abc_config)


@pytest.mark.parametrize("text", ["1_0", "١", "nan", "inf", "0x1p3"])
def test_focus_and_phase_times_are_ascii_decimals(tmp_path: Path, text: str, abc_config) -> None:
    focus = h.write(tmp_path / "focus.csv", f"t,targets\n0,A\n{text},B\n")
    with pytest.raises(WithmeError, match=r"focus.csv:3: expected 't,targets' with t in seconds"):
        read_focus_log(focus, abc_config)
    phases = h.write(tmp_path / "phases.csv", f"start,end,phase\n0,{text},p\n")
    with pytest.raises(WithmeError, match=r"phases.csv:2: expected 'start,end,phase' in seconds"):
        read_phases_csv(phases)


def test_phase_times_beyond_a_session(tmp_path: Path) -> None:
    phases = h.write(tmp_path / "phases.csv", "start,end,phase\n0,1e12,p\n")
    with pytest.raises(WithmeError, match=r"phases.csv:2: phase 'p' at 0.0-1000000000000.0 s is "
                                          r"beyond 604800 s"):
        read_phases_csv(phases)


def test_string_in_ros_camera_matrix(tmp_path: Path) -> None:
    """A string in K was read as 0 (zero poses and no error)."""
    cam = h.write(tmp_path / "cam.yaml", h.ROS_CAMERA.replace("320.0, 0.0", "'320', 0.0"))
    with pytest.raises(WithmeError, match=r"cam.yaml: 'camera_matrix' holds values that are not "
                                          r"numbers"):
        read_camera_info(cam)
    cam = h.write(tmp_path / "d.yaml", h.ROS_CAMERA.replace("[0.1, -0.2", "[k1, -0.2"))
    with pytest.raises(WithmeError, match=r"'distortion_coefficients' holds values that are not"):
        read_camera_info(cam)


def test_string_in_opencv_sequence(tmp_path: Path) -> None:
    text = h.OPENCV_CAMERA.replace(
        "distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 5\n   dt: d\n"
        "   data: [ 0.1, -0.2, 0., 0., 0. ]", "distortion_coefficients: [ 0.1, k2, 0., 0. ]")
    cam = h.write(tmp_path / "cam.yml", text)
    with pytest.raises(WithmeError, match=r"cam.yml: 'distortion_coefficients' holds values"):
        read_camera_info(cam)


def test_ros_image_width_1e30(tmp_path: Path) -> None:
    cam = h.write(tmp_path / "cam.yaml", h.ROS_CAMERA.replace("image_width: 640",
                                                              "image_width: 1e30"))
    with pytest.raises(WithmeError, match=r"'image_width' must be a whole number of pixels"):
        read_camera_info(cam)


def test_fps_zero_is_refused(tmp_path: Path) -> None:
    """``--fps 0`` became 1 fps without a word."""
    folder = tmp_path / "imgs"
    h.write(folder / "a.png", h.png_bytes())
    for fps in (0, -5, math.nan, math.inf, 1e6):
        with pytest.raises(WithmeError, match=r"Expected a frame rate above 0 and at most 1000"):
            open_source(folder, fps=fps)
    assert open_source(folder, fps=12.5).fps == 12.5


@pytest.mark.parametrize("kind", ["config", "scene", "opencv-camera", "ros-camera", "robot-log"])
def test_byte_order_mark_is_accepted_everywhere(tmp_path: Path, kind: str, abc_config) -> None:
    """A BOM was accepted in CSV and ELAN but not in TOML or YAML: now in all of them,
    with the same result as without it."""
    text, read = {
        "config": (h.CONFIG, read_config),
        "scene": (h.SCENE, read_scene),
        "opencv-camera": (h.OPENCV_CAMERA, read_camera_info),
        "ros-camera": (h.ROS_CAMERA, read_camera_info),
        "robot-log": (h.ROBOT_LOG.replace("robot", "a").replace("tablet", "b"),
                      lambda p: read_robot_log(p, abc_config).codes.tolist()),
    }[kind]
    h.write(tmp_path / "tablet.csv", h.TRAJECTORY)
    plain = read(h.write(tmp_path / "plain.txt", text))
    bom = read(h.write(tmp_path / "bom.txt", "\ufeff".encode() + text.encode()))
    if kind == "config":
        assert (bom.targets, bom.phases, bom.tick) == (plain.targets, plain.phases, plain.tick)
    elif kind == "scene":
        assert bom.targets == plain.targets
    elif kind.endswith("camera"):
        assert (bom.fx, bom.cx, bom.width, list(bom.dist)) == (plain.fx, plain.cx, plain.width,
                                                               list(plain.dist))
    else:
        assert bom == plain


@pytest.mark.parametrize(
    ("name", "read"),
    [("log.csv", "robot"), ("focus.csv", "focus"), ("phases.csv", "phases"),
     ("study.toml", "config"), ("scene.toml", "scene")],
)
def test_decode_errors_carry_the_line(tmp_path: Path, name: str, read: str, abc_config) -> None:
    good = {"robot": "0:a\n1:b\n", "focus": "t,targets\n0,A\n",
            "phases": "start,end,phase\n0,1,p\n", "config": h.CONFIG, "scene": h.SCENE}[read]
    path = h.write(tmp_path / name, good.encode() + b"\n\n# caf\xe9 \xff\n")
    line = good.count("\n") + 3
    readers = {
        "robot": lambda p: read_robot_log(p, abc_config),
        "focus": lambda p: read_focus_log(p, abc_config),
        "phases": read_phases_csv,
        "config": read_config,
        "scene": read_scene,
    }
    with pytest.raises(WithmeError, match=rf"{name}:{line}: not UTF-8 text \(byte 0xe9 at "
                                          r"column 6\)"):
        readers[read](path)


def test_unknown_label_warning_is_bounded(tmp_path: Path, abc_config) -> None:
    """A 2 MB label made a 2 MB warning line; 500 labels made a line of all 500."""
    huge = "x" * 2_000_000
    lines = ["0:a", f"1:{huge}", f"2:{huge}"] + [f"{i}:label{i}" for i in range(3, 503)]
    path = h.write(tmp_path / "log.csv", "\n".join(lines) + "\n")
    with pytest.warns(WithmeWarning, match=r"unknown labels") as record:
        focus = read_robot_log(path, abc_config)
    message = str(record[0].message)
    assert len(message) < 2000
    assert "(2,000,000 characters) x2, first at line 2" in message
    assert "and 491 more labels (x491)" in message
    assert focus.codes[1] == focus.codes[2] == -1 and len(focus) == 503  # unknown, as it says


def test_warnings_do_not_glue_onto_the_progress_bar(tmp_path: Path, study: Path) -> None:
    """Warnings printed while a progress bar is drawn start on a line of their own."""
    sessions = [h.session(tmp_path / f"s{k}", log=h.ROBOT_LOG.replace("\n3:robot", "\n3:sofa"))
                for k in range(3)]
    proc = subprocess.run(
        [sys.executable, "-m", "withme", "analyze", *map(str, sessions), "--config", str(study),
         "--out", str(tmp_path / "out"), "--no-report", "--progress"],  # a bar off a terminal
        capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    assert "sessions:" in proc.stderr
    assert proc.stderr.count("warning:") == 3
    for piece in proc.stderr.replace("\r", "\n").split("\n"):
        if "warning:" in piece:
            assert piece.lstrip(" ").startswith("warning:"), repr(piece)


def test_numpy_warnings_do_not_leak(tmp_path: Path, study: Path) -> None:
    """Degenerate sessions (everything unknown, one session, constant series) give empty
    cells, not RuntimeWarnings on the terminal."""
    lost = h.session(tmp_path / "lost", log="".join(f"{i}:lost_track\n" for i in range(50)))
    const = h.session(tmp_path / "const", log="".join(f"{i}:robot\n" for i in range(50)))
    proc = subprocess.run(
        [sys.executable, "-W", "error::RuntimeWarning", "-m", "withme", "analyze", str(lost),
         str(const), "--config", str(study), "--out", str(tmp_path / "out"), "--quiet"],
        capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    assert "RuntimeWarning" not in proc.stderr and "Traceback" not in proc.stderr
    with (tmp_path / "out" / "summary.csv").open(encoding="utf-8") as f:
        rows = {r["session"]: r for r in csv.DictReader(f)}
    assert rows["lost"]["withmeness_robot_pct"] == ""  # undefined: every robot tick unknown
    assert float(rows["const"]["withmeness_robot_pct"]) == pytest.approx(100.0)


def test_grid_memory_is_bounded_before_allocation(tmp_path: Path) -> None:
    from withme.data.config import StudyConfig

    fine = StudyConfig(name="fine", targets=("A",), tick=0.001)
    path = h.write(tmp_path / "log.csv", "0:A\n600000000:A\n")  # 6.9 days of 1 ms ticks
    with pytest.raises(WithmeError, match=r"log.csv: the session would need 600,000,001 ticks "
                                          r"of 0.001 s .* more than the 20,000,000"):
        read_robot_log(path, fine)
    focus = h.write(tmp_path / "focus.csv", "t,targets\n0,A\n500000,A\n")
    with pytest.raises(WithmeError, match=r"focus.csv: the session would need"):
        read_focus_log(focus, fine)


def test_a_correct_session_still_gives_its_known_answer(tmp_path: Path, capsys,
                                                        study: Path) -> None:
    """The checks refuse nothing that is right: the generated session, analysed."""
    folder = h.session(tmp_path / "s")
    code, err = analyze(tmp_path, capsys, folder, study)
    assert code == 0, err
    with (tmp_path / "out" / "summary.csv").open(encoding="utf-8") as f:
        row = next(csv.DictReader(f))
    # robot: 7 of 10 ticks robot, 3 tablet; coding: robot for all 5 s; Presentation expects
    # Robot over the whole session -> agreement 70 %, W coding 100 %, W robot 70 %
    assert row["session"] == "s"
    got = [float(row[k]) for k in ("agreement_pct", "withmeness_truth_pct",
                                   "withmeness_robot_pct")]
    assert got == pytest.approx([70.0, 100.0, 70.0])
    assert np.isfinite(float(row["kappa"]))


# == found by the fuzz suite (tests/fuzz) ===================================================
@pytest.mark.parametrize("reader", ["focus", "phases", "trajectory", "pose table"])
def test_csv_field_over_the_csv_modules_limit(tmp_path: Path, reader: str, abc_config) -> None:
    """An unclosed quote swallowing 200 kB made csv.Error (field larger than field limit)."""
    from withme.io.posetable import read_pose_table
    from withme.io.scenefile import read_trajectory

    head = {"focus": "t,targets\n0,A\n", "phases": "start,end,phase\n0,1,p\n",
            "trajectory": "t,x,y,z\n0,0,0,0\n", "pose table": "frame,t,face,yaw,pitch,roll,x,y,z\n"}
    path = h.write(tmp_path / "x.csv", head[reader] + '1,"' + "x" * 200_000 + "\n")
    read = {"focus": lambda p: read_focus_log(p, abc_config), "phases": read_phases_csv,
            "trajectory": read_trajectory, "pose table": read_pose_table}[reader]
    with pytest.raises(WithmeError, match=r"x.csv:\d+: not a readable CSV row \(field larger"):
        read(path)


def test_elan_time_beyond_a_session(tmp_path: Path) -> None:
    """A TIME_VALUE of 400 digits was an OverflowError when printed in seconds."""
    path = h.write(tmp_path / "x.eaf", h.EAF.replace('TIME_VALUE="5000"',
                                                     'TIME_VALUE="' + "9" * 400 + '"'))
    with pytest.raises(WithmeError, match=r"annotation 'a1' has the time 9+ ms, outside 0 to "
                                          r"604800000 ms"):
        read_elan(path, TIERS)


def test_scene_trajectory_name_too_long(tmp_path: Path) -> None:
    """A 3000-character trajectory name was an OSError (File name too long)."""
    scene = h.write(tmp_path / "s.toml", h.SCENE.replace('"tablet.csv"', '"' + "t" * 3000 + '"'))
    with pytest.raises(WithmeError, match=r"Cannot read trajectory file .*: File name too long"):
        read_scene(scene)


@pytest.mark.parametrize("kind", ["withme", "openface"])
def test_pose_table_frame_beyond_int64(tmp_path: Path, kind: str) -> None:
    """frame = 1e308 was a numpy RuntimeWarning (invalid value in cast) and a wrong frame."""
    from withme.io.posetable import read_pose_table

    text = ("frame,t,face,yaw,pitch,roll,x,y,z\n1e308,0,0,0,0,0,0,0,0.6\n" if kind == "withme"
            else "frame, face_id, timestamp, confidence, success, pose_Tx, pose_Ty, pose_Tz, "
                 "pose_Rx, pose_Ry, pose_Rz\n1e308, 0, 0, 0.9, 1, 0, 0, 600, 0, 0, 0\n")
    path = h.write(tmp_path / "p.csv", text)
    with pytest.raises(WithmeError, match=r"p.csv:2: frame and (face|face_id) must be integers"):
        read_pose_table(path)


def test_configuration_integer_too_large_for_a_float(tmp_path: Path) -> None:
    """tick = 10**30 (a TOML integer) was an OverflowError in math.isfinite."""
    with pytest.raises(WithmeError, match=r"'tick' must be a number of seconds .* got 1000000000"):
        read_config(config_with(tmp_path, "tick = 0.1", "tick = " + "1" + "0" * 30))


@pytest.mark.parametrize(
    ("old", "new"),
    [("position = [0.4, 0.0, 0.4]", "position = [0.4, 0.0, " + "9" * 400 + "]"),
     ("position = [0.4, 0.0, 0.4]", "position = [0.4, 1e300, 0.4]"),
     ("radius = 0.12", "radius = " + "9" * 400),
     ("look_at = [-0.1, 0.0, 0.35]", "look_at = [-0.1, 0.0, 1e308]")],
    ids=["int-beyond-float", "1e300-position", "huge-radius", "1e308-look-at"],
)
def test_scene_numbers_beyond_any_room(tmp_path: Path, old: str, new: str) -> None:
    """Found by `make fuzz`: a 400-digit integer was an OverflowError, 1e300 a numpy
    overflow warning in the transforms."""
    h.write(tmp_path / "tablet.csv", h.TRAJECTORY)
    assert old in h.SCENE
    scene = h.write(tmp_path / "s.toml", h.SCENE.replace(old, new))
    with pytest.raises(WithmeError, match=r"expected (3 numbers \(each within \+-1e\+06\)|a "
                                          r"positive number of metres)"):
        read_scene(scene)
    traj = h.write(tmp_path / "t.csv", "t,x,y,z\n0,0,0,1e300\n")
    from withme.io.scenefile import read_trajectory

    with pytest.raises(WithmeError, match=r"t.csv:2: expected 4 finite numbers"):
        read_trajectory(traj)


def test_camera_file_of_hundreds_of_megabytes(tmp_path: Path) -> None:
    """Found by `make fuzz` (seed 466927014): a 350 MB mutated camera file took 20 s."""
    big = h.write(tmp_path / "cam.yaml", h.ROS_CAMERA + "# " + "x" * (2 << 20) + "\n")
    with pytest.raises(WithmeError, match=r"cam.yaml: 2,097,[0-9]{3} bytes is not a camera file"):
        read_camera_info(big)


def test_a_person_id_beyond_a_float_is_no_person(tmp_path: Path) -> None:
    """Found by the fuzz suite (seed 352910992): ``person_`` and 400 digits was an
    OverflowError (int too large to convert to float) in the pose table's person column."""
    from fuzz.test_readers import POSE_CSV
    from withme.errors import WithmeError
    from withme.io.posetable import read_pose_table

    lines = POSE_CSV.splitlines()
    cells = lines[1].split(",")
    cells[-1] = "person_" + "9" * 400
    path = tmp_path / "pose.csv"
    path.write_text("\n".join([lines[0], ",".join(cells), *lines[2:]]) + "\n")
    try:
        table = read_pose_table(path)
    except WithmeError as exc:  # a clear refusal naming the file is as good as a table
        assert "pose.csv" in str(exc)
    else:
        assert len(table.t) == len(lines) - 1
