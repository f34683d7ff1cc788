"""withme track: the pipeline on scripted head poses, the logs, the CLI, a SIGKILL mid-video.

The multi-person logs are checked against the core functions (FocusTimeline.from_samples,
trailing_withmeness) rather than through ``withme analyze``, whose multi-person reader is
built apart (see docs/formats.md)."""

from __future__ import annotations

import csv
import io
import json
import math
import os
import re
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from conftest import shared_path
from withme.cli import main
from withme.data.config import StudyConfig, load_preset
from withme.data.phases import PhaseFeed
from withme.data.timeline import FocusTimeline, PhaseTimeline
from withme.errors import WithmeError, WithmeWarning
from withme.geometry.transforms import R_CAMERA_FROM_FRONTAL_FACE
from withme.io.phases import read_phase_rows, read_phases_csv
from withme.io.phasestream import feed_from_stream, parse_phase_line
from withme.io.scenefile import scene_from_dict
from withme.pipeline.online import OnlineCore, default_config, target_map
from withme.pipeline.track import run_tracker
from withme.pose.types import HeadPose
from withme.withmeness.hard import trailing_withmeness

#: A at the camera, B 0.5 m to the camera's left (image left), C 0.5 m to its right.
SCENE = {
    "name": "abc",
    "camera": {"position": [0, 0, 0]},
    "targets": {
        "A": {"parent": "camera"},
        "B": {"parent": "camera", "position": [0, 0.5, 0], "label": "b"},
        "C": {"parent": "camera", "position": [0, -0.5, 0]},
    },
}
YAW_TO_C = math.degrees(math.atan2(0.5, 0.6))  # a face 0.6 m away turning to its left


def head(yaw_left: float, face_id: int = 0, depth: float = 0.6) -> HeadPose:
    """A face ``depth`` m in front of the camera, facing it, turned ``yaw_left`` degrees
    about its z axis (positive: towards the face's left = the image's right)."""
    r = R_CAMERA_FROM_FRONTAL_FACE @ Rotation.from_euler("z", yaw_left, degrees=True).as_matrix()
    return HeadPose(face_id, r, np.array([0.0, 0.0, depth]), (280.0, 200.0, 80.0, 80.0),
                    np.full((68, 2), 320.0), 1.0)


class Scripted:
    """A stand-in estimator: the poses of frame k are ``script[k]``."""

    def __init__(self, script: list[list[HeadPose]]) -> None:
        self.script = script

    def estimate(self, frame: np.ndarray, t: float | None = None) -> list[HeadPose]:
        return self.script[int(frame[0, 0, 0])]

    def reset(self) -> None:
        pass


def frames(n: int, fps: float = 10.0):
    for k in range(n):
        img = np.zeros((48, 64, 3), dtype=np.uint8)
        img[0, 0, 0] = k
        yield k, k / fps, img


def script(n: int) -> list[list[HeadPose]]:
    """A, then C, then no face, then B (labelled 'b'), then A and C at once (wide turn)."""
    out: list[list[HeadPose]] = []
    for k in range(n):
        block = k * 5 // n
        out.append(
            [[head(0.0)], [head(YAW_TO_C)], [], [head(-YAW_TO_C)], [head(YAW_TO_C / 2)]][block]
        )
    return out


@pytest.fixture
def scene():
    return scene_from_dict(SCENE, "test scene")


def read_rows(path: Path) -> list[dict[str, str]]:
    with path.open(encoding="utf-8") as f:
        return list(csv.DictReader(f))


def offline_w(focus_rows: list[dict[str, str]], config: StudyConfig, phases, person: str):
    """W per tick of one person, offline, from their focus.csv rows (core functions)."""
    rows = [r for r in focus_rows if r["person"] == person]
    times = np.array([float(r["t"]) for r in rows])
    codes = np.array([-1 if r["targets"] == "?" else
                      sum(1 << config.targets.index(n) for n in r["targets"].split("|")
                          if n in config.targets) for r in rows])
    n = round(times[-1] / 0.1) + 1
    focus = FocusTimeline.from_samples(times, codes, config.targets, n, 0.1)
    expected = PhaseTimeline.from_intervals(phases, n).expected(config.phases, config.targets)
    return trailing_withmeness(focus, expected, 300)


def test_tracker_focus_and_logs(tmp_path: Path, scene, abc_config: StudyConfig) -> None:
    n = 100
    phases = [(0.0, 4.0, "p"), (4.0, 10.0, "q")]
    out = io.StringIO()
    summary = run_tracker(frames(n), scene, abc_config, tmp_path / "run", phases=phases,
                          estimator=Scripted(script(n)), json_lines=out, progress=False,
                          appearance=None, cuts=None, attention="paper")
    assert summary.frames == n and summary.with_face == 80
    focus = read_rows(tmp_path / "run" / "focus.csv")
    assert list(focus[0]) == ["t", "person", "role", "targets"] and len(focus) == n
    assert {r["person"] for r in focus} == {"person_1"}  # one face, one person throughout
    assert {r["role"] for r in focus} == {"-"}  # no seat, no role
    labels = [row["targets"] for row in focus]
    assert labels[:20] == ["A"] * 20
    assert labels[20:40] == ["C"] * 20
    assert labels[40:60] == ["?"] * 20  # the known person out of view
    assert labels[60:80] == ["B"] * 20  # scene target B reports the label 'b' = B
    assert all(set(lab.split("|")) == {"A", "C"} for lab in labels[80:])  # both, ranked
    assert read_phases_csv(tmp_path / "run" / "phases.csv") == phases
    # pose.csv: one row per face, with the person id
    poses = read_rows(tmp_path / "run" / "pose.csv")
    assert len(poses) == 80 and set(poses[0]) >= {"source", "frame", "t", "yaw", "person"}
    assert {r["person"] for r in poses} == {"person_1"}  # the key of focus.csv
    # JSON lines: one per frame
    records = [json.loads(line) for line in out.getvalue().splitlines()]
    assert len(records) == n
    p25 = records[25]["persons"][0]
    assert p25["focus"] == ["C"] and p25["in_cone"] == ["C"] and p25["person"] == 1
    assert p25["angles"][0] == pytest.approx(0.0, abs=1e-6)
    assert records[45]["persons"][0]["focus"] is None
    assert records[45]["persons"][0]["head"] is None
    assert records[5]["phase"] == "p" and records[5]["persons"][0]["w"] == 1.0
    # W online = W offline from the logs
    offline = offline_w(focus, abc_config, phases, "person_1")
    w_rows = read_rows(tmp_path / "run" / "withmeness.csv")
    assert list(w_rows[0]) == ["t", "person", "role", "phase", "w", "w_expected"]
    assert len(w_rows) == n
    for row in w_rows:
        tick = round(float(row["t"]) / 0.1)
        got = float(row["w"]) if row["w"] else math.nan
        assert (math.isnan(got) and math.isnan(offline[tick])) or got == pytest.approx(
            offline[tick], abs=1e-6
        )
    # p (A expected) 0-4 s: A for 2 s then C for 2 s; q (B|C): unknown 2 s, B 2 s, A|C 2 s
    assert float(w_rows[-1]["w"]) == pytest.approx((20 + 40) / 80)


def test_two_people_look_at_each_other(scene, abc_config: StudyConfig) -> None:
    """Two faces side by side: each is a target of the other, never of themselves."""
    core = OnlineCore(scene, abc_config, appearance=None, attention="paper")
    left = np.array([-0.3, 0.0, 1.0])  # image left, 1 m away
    right = np.array([0.3, 0.0, 1.0])

    def facing(at: np.ndarray, towards: np.ndarray, face_id: int) -> HeadPose:
        from withme.geometry.scene import look_at_rotation
        from withme.geometry.transforms import OPTICAL_FROM_BODY

        # look_at_rotation works in a z-up frame: build it in the camera body frame
        body = OPTICAL_FROM_BODY.inverse()
        r = OPTICAL_FROM_BODY.rotation @ look_at_rotation(body.apply(at), body.apply(towards))
        box = (300.0 + 300 * at[0], 200.0, 60.0, 60.0)
        return HeadPose(face_id, r, at, box, np.zeros((68, 2)), 1.0)

    f = core.step([facing(left, right, 0), facing(right, left, 1)], 0.0)
    assert [p.person for p in f.persons] == [1, 2]
    assert f.person(1).targets == ("person_2",) and f.person(2).targets == ("person_1",)
    assert f.person(1).focus.targets == ("person_2",)
    # W counts a person the configuration does not know as other
    assert f.person(1).update.w != f.person(1).update.w  # no phase yet: undefined
    # both look at the camera (target A): A, and not themselves although their own head
    # is on the line of sight
    cam = np.zeros(3)
    f = core.step([facing(left, cam, 0), facing(right, cam, 1)], 0.1)
    assert f.person(1).targets == ("A",) and f.person(2).targets == ("A",)
    # one leaves: a '?' row for them, and they are no target any more
    f = core.step([facing(left, right, 0)], 0.2)
    assert f.person(1).targets == () and f.person(2).targets is None
    assert [p.in_view for p in f.persons] == [True, False]


def test_live_phases(scene, abc_config: StudyConfig, tmp_path: Path) -> None:
    assert parse_phase_line('{"t": 12.3, "phase": "Story telling"}') == (12.3, "Story telling")
    assert parse_phase_line("phase Waiting for feedback") == (None, "Waiting for feedback")
    assert parse_phase_line("phase") == (None, None)
    assert parse_phase_line('{"phase": null}') == (None, None)
    assert parse_phase_line("  ") is None
    feed = feed_from_stream(io.StringIO('phase p\n{"t": 3.0, "phase": "q"}\nnonsense\n'))
    feed.thread.join()
    tracker = OnlineCore(scene, abc_config, phases=feed)
    with pytest.warns(WithmeWarning, match="ignored phase change"):
        first = tracker.step([head(0.0)], 0.0)
    assert first.phase == "p" and first.persons[0].update.w == 1.0
    # the q change at 3.0 s came before the frame at 0.0 s was processed: it applies at 3.0
    assert tracker.step([head(0.0)], 2.9).persons[0].update.phase == "p"
    assert tracker.step([head(0.0)], 3.0).persons[0].update.phase == "q"
    tracker.set_phase(None, "idle")
    assert tracker.step([head(0.0)], 3.5).persons[0].update.phase == "idle"
    tracker.set_phase(None, "unheard of")
    with pytest.warns(WithmeWarning, match="'unheard of' is not in the configuration"):
        tracker.step([head(0.0)], 3.6)
    with pytest.raises(WithmeError, match="Frames must come in time order"):
        tracker.step([], 0.1)
    # live phases are written to phases.csv as they come
    feed = PhaseFeed()
    feed.push("p", 0.0)
    feed.push("q", 0.55)
    run_tracker(frames(10), scene, abc_config, tmp_path / "live", phases=feed,
                estimator=Scripted([[head(0.0)]] * 10), progress=False, appearance=None)
    assert read_phases_csv(tmp_path / "live" / "phases.csv") == [(0.0, 0.55, "p"),
                                                                  (0.55, 0.9, "q")]
    # a phase that comes late, and ends before the last frame: the time without a phase
    # is written as such (empty phase), from the first frame to the last
    feed = PhaseFeed()
    feed.push("p", 0.35)
    feed.push(None, 0.6)
    run_tracker(frames(10), scene, abc_config, tmp_path / "late", phases=feed,
                estimator=Scripted([[head(0.0)]] * 10), progress=False, appearance=None)
    assert read_phase_rows(tmp_path / "late" / "phases.csv") == [
        (0.0, 0.35, ""), (0.35, 0.6, "p"), (0.6, 0.9, "")]
    # no phase at all: no phases.csv (a folder without phases)
    run_tracker(frames(10), scene, abc_config, tmp_path / "none", phases=PhaseFeed(),
                estimator=Scripted([[head(0.0)]] * 10), progress=False, appearance=None)
    assert not (tmp_path / "none" / "phases.csv").exists()
    # phases given up front: their gaps within the run are written as time without a phase
    run_tracker(frames(10), scene, abc_config, tmp_path / "given",
                phases=[(0.2, 0.4, "p"), (0.5, 0.6, "q")],
                estimator=Scripted([[head(0.0)]] * 10), progress=False, appearance=None)
    assert read_phase_rows(tmp_path / "given" / "phases.csv") == [
        (0.0, 0.2, ""), (0.2, 0.4, "p"), (0.4, 0.5, ""), (0.5, 0.6, "q"), (0.6, 0.9, "")]


@pytest.mark.parametrize(
    ("line", "match"),
    [
        ("{oops", "Invalid JSON phase change"),
        ('{"t": 1}', "with a 'phase'"),
        ('{"phase": 3}', "'phase' to be a string or null"),
        ('{"phase": "p", "t": "soon"}', "'t' in seconds"),
        ("stage p", "Expected a phase change"),
    ],
)
def test_phase_line_errors(line: str, match: str) -> None:
    with pytest.raises(WithmeError, match=match):
        parse_phase_line(line)


def test_scene_must_fit_config(scene) -> None:
    config = StudyConfig(name="xy", targets=("A", "B"))
    with pytest.raises(WithmeError, match=r"scene target 'C': its name is not a target"):
        target_map(scene, config)
    hri = load_preset("hri2016")
    with pytest.raises(WithmeError, match=r"scene target 'B': label 'b' is not a target"):
        OnlineCore(scene, hri)
    # defaults: the preset named like the scene, else the scene's labels
    assert default_config(scene).targets == ("A", "b", "C")
    from withme.io.scenefile import load_scene

    assert default_config(load_scene("hri2016")).name == "hri2016"


def test_hri2016_scene_with_its_preset() -> None:
    """Built-in scene + preset: a child looking at the robot, then down at the tablet."""
    from withme.io.scenefile import load_scene

    scene = load_scene("hri2016")
    tracker = OnlineCore(scene, attention="paper")
    world_from_optical = scene.optical_from_root().inverse()
    sellion = np.array([-0.10, 0.0, 0.35])
    optical_from_world = scene.optical_from_root()

    def looking_at(point: list[float]) -> HeadPose:
        from withme.geometry.scene import look_at_rotation

        r_world = look_at_rotation(sellion, point)
        r = optical_from_world.rotation @ r_world
        return HeadPose(0, r, optical_from_world.apply(sellion), (0, 0, 1, 1),
                        np.zeros((68, 2)), 1.0)

    assert world_from_optical.apply(optical_from_world.apply(sellion)) == pytest.approx(sellion)
    robot = scene.transform("Robot").translation
    tablet = scene.transform("Tablet").translation
    facilitator = scene.transform("Facilitator").translation
    assert tracker.step([looking_at(list(robot))], 0.0).persons[0].targets == ("Robot",)
    assert tracker.step([looking_at(list(tablet))], 0.1).persons[0].targets[0] == "Tablet"
    got = tracker.step([looking_at(list(facilitator))], 0.2).persons[0].targets
    assert got == ("Facilitator",)


def test_no_display_no_window(scene, abc_config: StudyConfig, tmp_path: Path,
                              monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.warns(WithmeWarning, match="no display"):
        summary = run_tracker(frames(5), scene, abc_config, tmp_path / "o", show=True,
                              estimator=Scripted([[head(0.0)]] * 5), progress=False,
                              annotate=tmp_path / "o" / "a.mp4", appearance=None)
    assert summary.frames == 5 and (tmp_path / "o" / "a.mp4").stat().st_size > 0


def test_moving_target(tmp_path: Path, abc_config: StudyConfig) -> None:
    """B slides from 0.5 m left of the camera to the camera over 2 s: it enters the cone."""
    (tmp_path / "b.csv").write_text("t,x,y,z\n0,0,0.5,0\n2,0,0,0\n", encoding="utf-8")
    (tmp_path / "s.toml").write_text(
        '[camera]\n[targets.A]\nparent = "camera"\nposition = [0, -0.5, 0]\n'
        '[targets.B]\nparent = "camera"\ntrajectory = "b.csv"\n', encoding="utf-8")
    from withme.io.scenefile import read_scene

    tracker = OnlineCore(read_scene(tmp_path / "s.toml"), abc_config, attention="paper")
    got = [tracker.step([head(0.0)], t).persons[0].targets
           for t in (0.0, 0.5, 1.0, 1.5, 2.0, 3.0)]
    # B at angle atan(y / 0.6) off the face's axis: in once y < 0.6 tan(20 deg) = 0.218 m
    assert got == [(), (), (), ("B",), ("B",), ("B",)]
    # a pose pushed at run time overrides the trajectory
    from withme.geometry.transforms import Transform

    tracker.scene.set_pose("B", Transform(translation=[0, 0.5, 0]))
    assert tracker.step([head(0.0)], 3.1).persons[0].targets == ()
    tracker.scene.set_pose("A", Transform())
    assert tracker.step([head(0.0)], 3.2).persons[0].targets == ("A",)


def test_output_and_phase_problems(tmp_path: Path, scene, abc_config: StudyConfig) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x", encoding="utf-8")
    with pytest.raises(WithmeError, match="cannot create the output folder"):
        run_tracker(frames(2), scene, abc_config, blocker / "out", estimator=Scripted([]),
                    progress=False)
    with (
        pytest.warns(WithmeWarning, match="none of the given phases is in the configuration"),
        pytest.warns(WithmeWarning, match="phase 'zz' is not in the configuration"),
    ):
        run_tracker(frames(2), scene, abc_config, tmp_path / "o", phases=[(0, 1, "zz")],
                    estimator=Scripted([[head(0.0)]] * 2), progress=False, appearance=None)


def test_no_frames_is_an_error(scene, abc_config: StudyConfig, tmp_path: Path) -> None:
    with pytest.raises(WithmeError, match="no frame could be read"):
        run_tracker(iter(()), scene, abc_config, tmp_path / "o", estimator=Scripted([]),
                    progress=False)


# -- the command line -------------------------------------------------------------------------
def test_cli_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = str(tmp_path / "o")
    assert main(["track", str(tmp_path / "none.mp4"), "--scene", "hri2016", "--out", out]) == 2
    assert "error:" in capsys.readouterr().err
    assert main(["track", "x.mp4", "--scene", "nope", "--out", out]) == 2
    assert "Scene file not found: nope" in capsys.readouterr().err
    assert main(["track", "x.mp4", "--scene", "hri2016", "--out", out, "--fov", "190"]) == 2
    assert "Expected 'fov' between 0 and 180 degrees" in capsys.readouterr().err
    assert main(["track", "x.mp4", "--scene", "hri2016", "--out", out, "--method", "x"]) == 2
    assert "Unknown head-pose method 'x'" in capsys.readouterr().err
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["track", str(empty), "--scene", "hri2016", "--out", out]) == 2
    assert "holds no images" in capsys.readouterr().err


def test_cli_camera_missing(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """No camera at index 99: a clear error and a non-zero exit."""
    code = main(["track", "99", "--scene", "hri2016", "--out", str(tmp_path / "o"), "--no-show"])
    assert code == 2
    assert "camera 99" in capsys.readouterr().err


def test_cli_on_a_short_video(tmp_path: Path) -> None:
    video = shared_path("videos", "pyfeat_single_face.mp4")
    scene = tmp_path / "s.toml"
    scene.write_text(
        '[camera]\n[targets.Robot]\nparent = "camera"\nradius = 0.05\n'
        '[targets.Tablet]\nparent = "camera"\nposition = [0, 0.3, 0]\n', encoding="utf-8"
    )
    phases = tmp_path / "phases.csv"
    phases.write_text("start,end,phase\n0,10,Presentation\n", encoding="utf-8")
    out = tmp_path / "out"
    code = main(["track", str(video), "--scene", str(scene), "--preset", "hri2016",
                 "--phases", str(phases), "--out", str(out), "--annotate",
                 str(out / "annotated.mp4"), "--no-progress"])
    assert code == 0
    focus = read_rows(out / "focus.csv")
    assert len(focus) == 72 and {r["person"] for r in focus} == {"person_1"}
    assert sum(r["targets"] != "?" for r in focus) > 0.9 * 72
    w = [float(r["w"]) for r in read_rows(out / "withmeness.csv") if r["w"]]
    assert len(w) > 60 and all(0.0 <= v <= 1.0 for v in w)
    import cv2

    cap = cv2.VideoCapture(str(out / "annotated.mp4"))
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == 72
    cap.release()


def test_a_late_live_phase_gives_a_folder_that_analyze_accepts(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """withme track on a real video (slowed to 2 fps: 36 s) with the only phase given on
    stdin for 15-25 s: phases.csv says 'no phase' for the rest, and withme analyze takes
    the folder (the phase covers less than the focus log by more than the 10 s tolerance);
    the same folder with a hand-written phases.csv of that phase alone is refused."""
    import cv2

    src = cv2.VideoCapture(str(shared_path("videos", "pyfeat_single_face.mp4")))
    video = tmp_path / "slow.mp4"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"mp4v"), 2.0, (320, 180))
    while True:
        ok, image = src.read()
        if not ok:
            break
        writer.write(cv2.resize(image, (320, 180)))
    writer.release()
    src.release()
    scene = tmp_path / "s.toml"
    scene.write_text('[camera]\n[targets.Robot]\nparent = "camera"\nradius = 0.05\n',
                     encoding="utf-8")
    out = tmp_path / "run"
    done = subprocess.run(
        [sys.executable, "-m", "withme", "track", str(video), "--scene", str(scene),
         "--preset", "hri2016", "--out", str(out), "--no-progress", "--phases", "-"],
        input='{"t": 15.0, "phase": "Presentation"}\n{"t": 25.0, "phase": null}\n',
        capture_output=True, text=True, env={**os.environ, "OMP_NUM_THREADS": "1"})
    assert done.returncode == 0, done.stderr
    assert read_phase_rows(out / "phases.csv") == [
        (0.0, 15.0, ""), (15.0, 25.0, "Presentation"), (25.0, 35.5, "")]
    assert main(["analyze", str(out), "--preset", "hri2016", "--out", str(tmp_path / "a"),
                 "--no-report", "--quiet"]) == 0
    summary = read_rows(tmp_path / "a" / "summary.csv")[0]
    # W over the Presentation phase alone (15-25 s, expects Robot), where focus.csv says
    # Robot (the camera) on every frame: 100 %
    focus = [r for r in read_rows(out / "focus.csv") if 15.0 <= float(r["t"]) < 25.0]
    assert len(focus) == 20 and {r["targets"] for r in focus} == {"Robot"}
    assert float(summary["withmeness_robot_pct"]) == 100.0
    (out / "phases.csv").write_text("start,end,phase\n15,25,Presentation\n", encoding="utf-8")
    capsys.readouterr()
    assert main(["analyze", str(out), "--preset", "hri2016", "--out", str(tmp_path / "b"),
                 "--no-report", "--quiet"]) == 2
    assert re.search(r"phases.csv covers 15.0-25.0 s \(28.1 % of the session's 0.0-35.6 s\); "
                     r"left out: 0.0-15.0 s and 25.0-35.6 s", capsys.readouterr().err)


def test_sigkill_mid_video_leaves_readable_logs(tmp_path: Path) -> None:
    """Kill withme track with SIGKILL mid-video: every frame it reported is in the logs,
    and the live phase still open at the kill covers them up to the last half second."""
    video = shared_path("videos", "pyfeat_WolfgangLanger_Pexels.mp4")
    scene = tmp_path / "s.toml"
    scene.write_text('[camera]\n[targets.Robot]\nparent = "camera"\nradius = 0.05\n',
                     encoding="utf-8")
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "withme", "track", str(video), "--scene", str(scene),
           "--preset", "hri2016", "--out", str(out), "--json-lines", "--no-progress",
           "--phases", "-"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                            stdin=subprocess.PIPE, text=True, env={**os.environ,
                            "OMP_NUM_THREADS": "1"})
    assert proc.stdout is not None and proc.stdin is not None
    proc.stdin.write("phase Presentation\n")
    proc.stdin.flush()
    reported = []
    for line in proc.stdout:
        reported.append(json.loads(line))
        if len(reported) == 20:
            proc.stdin.write("phase Story telling\n")
            proc.stdin.flush()
        if len(reported) >= 60:  # 2.5 s of video
            break
    proc.send_signal(signal.SIGKILL)
    rest = proc.stdout.read()
    proc.wait()
    assert proc.returncode == -signal.SIGKILL
    for line in rest.splitlines():
        if line.endswith("}"):
            reported.append(json.loads(line))
    last = reported[-1]
    assert last["frame"] < 471  # killed mid-video
    focus_rows = list(csv.reader((out / "focus.csv").open()))[1:]
    focus_rows = [r for r in focus_rows if len(r) == 4]
    expected_rows = [(rec["t"], p) for rec in reported for p in rec["persons"]]
    assert len(focus_rows) >= len(expected_rows)
    for (t, person), row in zip(expected_rows, focus_rows, strict=False):
        assert float(row[0]) == pytest.approx(t, abs=1e-4)
        assert row[1] == f"person_{person['person']}"  # the key, whatever the role
        assert row[2] == (person["role"] or "-")
        assert row[3] == ("?" if person["focus"] is None else "|".join(person["focus"]))
    w_rows = list(csv.DictReader((out / "withmeness.csv").open()))
    assert len(w_rows) >= len(expected_rows)
    pose_rows = list(csv.DictReader((out / "pose.csv").open()))
    frames_with_pose = {int(r["frame"]) for r in pose_rows if r.get("person")}
    assert {r["frame"] for r in reported for p in r["persons"] if p["head"] is not None} \
        <= frames_with_pose
    # the phases: the closed one as given, the open one up to the last half second at least
    from withme.io.phases import read_phases_csv

    phases = read_phases_csv(out / "phases.csv")
    assert [p for _, _, p in phases] == ["Presentation", "Story telling"]
    assert phases[-1][1] >= last["t"] - 0.5


def test_demo_frames_run_end_to_end(tmp_path: Path) -> None:
    """The built-in input of the demo: a real photo, moved; pose finds the face."""
    from withme.synthetic.session import demo_frames

    pytest.importorskip("skimage")
    phases = [(0.0, 1.0, "Presentation"), (1.0, 2.0, "Writing word")]
    out = tmp_path / "track"
    summary = run_tracker(demo_frames(20), "hri2016", "hri2016", out, phases=phases,
                          annotate=out / "annotated.mp4", progress=False)
    assert summary.frames == 20 and summary.with_face >= 18
    focus = read_rows(out / "focus.csv")
    assert {r["person"] for r in focus} == {"person_1"}  # one face, one person
    assert sum(r["targets"] != "?" for r in focus) >= 18


def test_realtime_plays_at_the_video_rate(scene, abc_config: StudyConfig, tmp_path: Path) -> None:
    """--realtime: frames are released at their own times (here 10 frames at 25 fps)."""
    import time

    from withme.pipeline.track import paced

    start = time.monotonic()
    released = []
    for _, t, _ in paced((k, k / 25, None) for k in range(10)):  # type: ignore[misc]
        released.append((t, time.monotonic() - start))
    assert all(wall >= t - 0.002 for t, wall in released)
    assert released[-1][1] >= 0.36
    summary = run_tracker(frames(5, fps=25.0), scene, abc_config, tmp_path / "rt",
                          estimator=Scripted([[head(0.0)]] * 5), progress=False,
                          appearance=None, realtime=True)
    assert summary.seconds >= 0.16 and summary.frames == 5


def test_nobody_in_view_at_first_is_covered_unknown(tmp_path: Path, scene,
                                                     abc_config: StudyConfig) -> None:
    """A session whose person sits down 15 s after the recording starts, with phases given
    from 0: focus.csv covers the run from its first frame (session.json's t_first; 0.1
    back-dated a '?' row), so that withme
    analyze takes the folder (it was a coverage error: focus.csv covered 15-20 s of the
    session's 0-20 s), and the time before them counts as unknown, not as any focus."""
    from withme.evaluation.study import analyze_session
    from withme.io.session import load_people

    n = 200  # 20 s at 10 fps; a face from 15 s on
    poses = [[] if k < 150 else [head(0.0)] for k in range(n)]
    run_tracker(frames(n), scene, abc_config, tmp_path / "late", phases=[(0.0, 20.0, "p")],
                estimator=Scripted(poses), progress=False, appearance=None)
    rows = (tmp_path / "late" / "focus.csv").read_text().splitlines()
    # no back-dated row: the record gives the run's first frame, from which the log covers
    assert rows[1].startswith("15.0000,person_1,")
    record = json.loads((tmp_path / "late" / "session.json").read_text())
    assert record["t_first"] == 0.0 and record["frames"] == n
    assert record["persons"]["person_1"]["seconds_in_view"] == pytest.approx(5.0)
    session = load_people(tmp_path / "late", abc_config)
    assert session.persons == ("person_1",) and session.notes == ()
    data = session.person("person_1")
    focus = data.robot
    assert not focus.known[: int(14.9 / abc_config.tick)].any()
    assert focus.known[int(15.05 / abc_config.tick):].all()
    summary = analyze_session(data, abc_config)
    # W over the time the focus is known: head(0.0) looks at A, which phase p expects
    assert summary.withmeness_robot == pytest.approx(1.0)


class _FrontalFace:
    """An estimator (the core's ``estimate(frame, t)``): one frontal face 1 m ahead."""

    def estimate(self, frame: np.ndarray, t: float | None = None) -> list[HeadPose]:
        return [HeadPose(0, R_CAMERA_FROM_FRONTAL_FACE, np.array([0.0, 0.0, 1.0]),
                         (20.0, 10.0, 24.0, 24.0), np.zeros((68, 2)), 1.0)]


class _Sink:
    """A sink that keeps the frame numbers it is given; the one with ``signal_at`` sends
    that signal to this process while it writes its ``signal_at``-th frame."""

    def __init__(self, signal_at: int | None = None, signum: int = signal.SIGINT) -> None:
        self.frames: list[int] = []
        self.closed = False
        self.signal_at, self.signum = signal_at, signum

    def write(self, frame: object) -> None:
        self.frames.append(frame.index)  # type: ignore[attr-defined]
        if len(self.frames) == self.signal_at:
            os.kill(os.getpid(), self.signum)
            for _ in range(1000):  # the handler runs between these bytecodes
                pass

    def close(self) -> None:
        self.closed = True


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_during_a_frame_stops_once_every_sink_has_it(signum: int) -> None:
    """Ctrl-C (or SIGTERM, as the command line turns it into an interrupt) that comes while
    the first sink writes frame 3 stops the run after the second sink has frame 3 too:
    the outputs of an interrupted run end on the same frame. The handlers are put back."""
    from withme.cli.console import Terminated, terminate_as_interrupt
    from withme.io.scenefile import load_scene
    from withme.pipeline.track import run_frames

    core = OnlineCore(load_scene("hri2016"), estimator=_FrontalFace())
    first, second = _Sink(signal_at=3, signum=signum), _Sink()
    frames = ((k, k / 10, np.zeros((48, 64, 3), np.uint8)) for k in range(10))
    before = signal.getsignal(signal.SIGINT)
    expected = KeyboardInterrupt if signum == signal.SIGINT else Terminated
    with terminate_as_interrupt(), pytest.raises(expected):
        run_frames(frames, core, [first, second])
    assert first.frames == second.frames == [0, 1, 2]
    assert first.closed and second.closed
    assert signal.getsignal(signal.SIGINT) is before
