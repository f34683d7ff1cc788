"""withme attend: the same focus and W as the online core, OpenFace input, bad pose tables."""

from __future__ import annotations

import csv
import math
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from conftest import shared_path
from withme.attention.models import AttentionSettings
from withme.cli import main
from withme.data.config import StudyConfig
from withme.data.poses import PoseTable
from withme.errors import WithmeError
from withme.geometry.transforms import R_CAMERA_FROM_FRONTAL_FACE
from withme.io.posetable import read_pose_table
from withme.io.scenefile import scene_from_dict
from withme.pipeline.attend import attend
from withme.pipeline.online import OnlineCore, TrackFrame
from withme.pose.types import HeadPose

#: Five targets: a sphere at the camera, two boxes (one turned), a point, a big sphere.
SCENE = {
    "name": "five",
    "camera": {"position": [0, 0, 0]},
    "targets": {
        "Robot": {"parent": "camera", "radius": 0.1},
        "Tablet": {"parent": "camera", "position": [0.3, 0.0, -0.4], "box": [0.2, 0.3, 0.02]},
        "Board": {"parent": "camera", "position": [0.2, 0.6, 0.1], "box": [0.05, 0.5, 0.4],
                  "rpy": [10, 20, 30]},
        "Door": {"parent": "camera", "position": [0.5, -0.7, 0.3]},
        "Window": {"parent": "camera", "position": [1.5, 0.0, 0.9], "radius": 0.4},
    },
}
CONFIG = StudyConfig(name="five", targets=("Robot", "Tablet", "Board", "Door", "Window"),
                     phases={"p": ("Robot",), "q": ("Tablet", "Board"), "r": ()},
                     window=2.0)
PHASES = [(0.0, 3.0, "p"), (3.0, 6.0, "q"), (6.5, 9.0, "r"), (9.0, 20.0, "p")]


def random_table(n_frames: int, seed: int = 1) -> PoseTable:
    """Up to four people, coming and going, heads turning anywhere around the camera."""
    rng = np.random.default_rng(seed)
    frame, t, person, rot, pos = [], [], [], [], []
    for k in range(n_frames):
        present = [p for p in range(4) if rng.random() < 0.8]
        for p in present:
            frame.append(k)
            t.append(k / 10)
            person.append(p)
            turn = Rotation.from_rotvec(rng.normal(0, 0.5, 3) * [0.5, 2.5, 0.5]).as_matrix()
            rot.append(turn @ R_CAMERA_FROM_FRONTAL_FACE)
            pos.append([-0.6 + 0.4 * p + rng.normal(0, 0.02), rng.normal(0, 0.05),
                        0.8 + rng.normal(0, 0.05)])
    m = len(t)
    return PoseTable(np.array(frame), np.array(t), np.array(person), np.array(rot),
                     np.array(pos), np.arange(2, m + 2), "<random>")


def _steps(core: OnlineCore, table: PoseTable) -> Iterator[TrackFrame]:
    """The online core stepped through a pose table, one frame of rows at a time (the
    table's person ids), as ``withme attend`` would."""
    i, n = 0, len(table)
    while i < n:
        j = i
        while j < n and table.frame[j] == table.frame[i]:
            j += 1
        poses = [HeadPose(int(table.person[k]), table.rotation[k], table.translation[k],
                          (0, 0, 1, 1), np.zeros((68, 2)), 1.0) for k in range(i, j)]
        yield core.step(poses, float(table.t[i]), int(table.frame[i]),
                        ids=[int(p) for p in table.person[i:j]])
        i = j


def core_rows(table: PoseTable, scene, config, phases, **options):
    """The online core on the same poses, frame by frame: ``(t, name) -> (targets, w)``."""
    from withme.data.phases import PhaseFeed

    core = OnlineCore(scene, config, phases=PhaseFeed.from_intervals(phases), **options)
    out = {}
    for frame in _steps(core, table):
        for p in frame.persons:
            out[(frame.t, p.name)] = (p.targets, p.update.w, p.update.phase)
    return out


@pytest.mark.parametrize("options", [{}, {"use_size": False}, {"occlusion": True},
                                     {"fov": 60.0}])
def test_attend_equals_the_online_core(options) -> None:
    options = {"attention": "paper", **options}  # the cone's vectorised path
    scene = scene_from_dict(SCENE, "five")
    table = random_table(120)
    result = attend(table, scene, CONFIG, PHASES, **options)
    expected = core_rows(table, scene, CONFIG, PHASES, **options)
    got = {(float(result.t[k]), result.names[k]): (result.targets[k], float(result.w[k]),
                                                   result.phases[k])
           for k in range(len(result))}
    assert set(got) == set(expected)
    hits = sum(bool(v[0]) for v in got.values())
    assert hits > 0.3 * len(got)  # the random heads do look at things
    people = sum(any(n.startswith("person_") for n in (v[0] or ())) for v in got.values())
    assert people > 20  # and at each other
    for key, (targets, w, phase) in expected.items():
        g_targets, g_w, g_phase = got[key]
        assert g_targets == targets, key
        assert g_phase == phase, key
        assert (math.isnan(w) and math.isnan(g_w)) or g_w == pytest.approx(w, abs=1e-9), key


OPENFACE_HEADER = ("frame, face_id, timestamp, confidence, success, gaze_0_x, gaze_0_y, "
                   "gaze_0_z, pose_Tx, pose_Ty, pose_Tz, pose_Rx, pose_Ry, pose_Rz, AU01_r")


def test_openface_csv_with_known_poses(tmp_path: Path) -> None:
    """Face 0 at 0.6 m looks into the camera (the robot), then turns 30 degrees (pose_Ry
    = +0.5236: the nose toward the image's left) to a target 0.35 m to the camera's left;
    face 3 at the side pitches down (+pose_Rx) at a tablet below the camera."""
    scene = tmp_path / "s.toml"
    scene.write_text('[camera]\n[targets.Robot]\nparent = "camera"\nradius = 0.05\n'
                     '[targets.Left]\nparent = "camera"\nposition = [0, 0.35, 0]\n'
                     '[targets.Low]\nparent = "camera"\nposition = [0.1, -0.3, -0.35]\n'
                     '[targets.Low2]\nparent = "camera"\nposition = [0.1, 0.2, 0.35]\n',
                     encoding="utf-8")
    ry = math.radians(30.0)
    # face 3 at (x=0.3, y=0, z=0.7 m optical) looking at Low: optical (0.3, 0.35, 0.1)
    d = np.array([0.3, 0.35, 0.1]) - np.array([0.3, 0.0, 0.7])
    rx = math.atan2(d[1], -d[2])  # +Rx turns the face's forward (-z) toward +y (down)
    lines = [OPENFACE_HEADER,
             "1, 0, 0.000, 0.98, 1, 0.1, 0.1, -0.9, 0.0, 0.0, 600.0, 0.0, 0.0, 0.0, 1.2",
             f"1, 3, 0.000, 0.97, 1, 0.1, 0.1, -0.9, 300.0, 0.0, 700.0, {rx:.6f}, 0.0, 0.0, 0",
             "2, 0, 0.033, 0.00, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0",  # not tracked: no pose
             f"3, 0, 0.067, 0.98, 1, 0.1, 0.1, -0.9, 0.0, 0.0, 600.0, 0.0, {ry:.6f}, 0.0, 0"]
    path = tmp_path / "openface.csv"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    table = read_pose_table(path)
    assert table.kind == "openface" and list(table.person) == [0, 3, 0]
    assert table.translation[1] == pytest.approx([0.3, 0.0, 0.7])
    out = tmp_path / "o"
    assert main(["attend", str(path), "--scene", str(scene), "--out", str(out),
                 "--attention", "paper"]) == 0
    rows = list(csv.DictReader((out / "focus.csv").open()))
    assert [(r["t"], r["person"], r["targets"]) for r in rows] == [
        ("0.0000", "person_0", "Robot"),
        ("0.0000", "person_3", "Low"),
        ("0.0670", "person_0", "Left"),
        ("0.0670", "person_3", "?"),  # face 3 is missing from frame 3: unknown
    ]


def test_bad_pose_tables(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    def run(text: str) -> str:
        path = tmp_path / "p.csv"
        path.write_text(text, encoding="utf-8")
        assert main(["attend", str(path), "--scene", "hri2016", "--out",
                     str(tmp_path / "o")]) == 2
        return capsys.readouterr().err

    head = "source,frame,t,face,yaw,pitch,roll,x,y,z,quality\n"
    ok = "v,{f},{t},{p},1.0,2.0,3.0,0.0,0.0,0.6,0.9\n"
    err = run(head.replace(",pitch", "") + "v,0,0.0,0,1,3,0,0,0.6,0.9\n")
    assert "p.csv:1: a pose table needs the columns" in err and "missing: pitch" in err
    text = (head + ok.format(f=0, t=0.0, p=0) + "v,1,0.1,0,abc,2.0,3.0,0,0,0.6,0.9\n"
            + ok.format(f=2, t=0.2, p=0) + ok.format(f=2, t=0.2, p=0)
            + ok.format(f=3, t=0.1, p=0))
    err = run(text)
    assert "error: Invalid pose table" in err and "3 problems" in err
    assert "p.csv:3: not a finite number in yaw: 'abc'" in err
    assert "p.csv:5: frame 2 has person 0 twice (also line 4)" in err
    assert "p.csv:6: time 0.1 s comes after 0.2 s (line 5)" in err
    err = run("frame, timestamp, confidence, success, pose_Tx, pose_Ty, pose_Tz, pose_Rx, "
              "pose_Ry, pose_Rz\n1, 0.0, 0.9, 1, 0, 0, 600, 0, 0, 0\n")
    assert "p.csv:1: unknown OpenFace version" in err
    err = run(OPENFACE_HEADER + "\n1, 0, 0.0, 0.9, 1, 0, 0, 0, 0, 0, 600, x, 0, 0, 0\n")
    assert "p.csv:2: not a number in pose_Rx" in err
    with pytest.raises(WithmeError, match="the pose table is empty"):
        (tmp_path / "e.csv").write_text("", encoding="utf-8")
        read_pose_table(tmp_path / "e.csv")
    # a finite but absurd position (fuzz suite, seed 15924884: its squares overflowed and
    # the row got a focus from NaN directions, exit 0); both the fast and the slow reader
    far = ok.format(f=1, t=0.1, p=0).replace("0.0,0.0,0.6", "-1e308,0.0,0.6")
    for text in (head + ok.format(f=0, t=0.0, p=0) + far,
                 head + far + "v,2,0.2,0,abc,2.0,3.0,0,0,0.6,0.9\n"):
        err = run(text)
        assert "head position (-1e+308, 0, 0.6) m is beyond 1000 m of the camera" in err, err


def test_attend_gives_the_focus_of_track(tmp_path: Path) -> None:
    """withme pose, then withme attend, frame for frame = withme track on the same video."""
    video = shared_path("videos", "pyfeat_single_face.mp4")
    scene = tmp_path / "s.toml"
    scene.write_text(
        '[camera]\n[targets.Robot]\nparent = "camera"\nradius = 0.05\n'
        '[targets.Tablet]\nparent = "camera"\nposition = [0, 0.3, 0]\n', encoding="utf-8"
    )
    assert main(["pose", str(video), "--out", str(tmp_path / "poses.csv")]) == 0
    phases = tmp_path / "phases.csv"
    phases.write_text("start,end,phase\n0,1.2,Presentation\n1.2,9,Writing word\n",
                      encoding="utf-8")
    common = ["--scene", str(scene), "--preset", "hri2016", "--phases", str(phases)]
    assert main(["attend", str(tmp_path / "poses.csv"), *common, "--out",
                 str(tmp_path / "a")]) == 0
    assert main(["track", str(video), *common, "--out", str(tmp_path / "t"),
                 "--no-progress"]) == 0

    def focus(folder: str) -> list[tuple[str, str]]:
        rows = csv.DictReader((tmp_path / folder / "focus.csv").open())
        return [(r["t"], r["targets"]) for r in rows if r["targets"] != "?"]

    tracked, attended = focus("t"), focus("a")
    assert len(tracked) >= 65 and tracked == attended
    assert {"Robot", "Tablet", ""} & {targets for _, targets in tracked}

    def w(folder: str) -> dict[str, tuple[str, str]]:
        rows = csv.DictReader((tmp_path / folder / "withmeness.csv").open())
        return {r["t"]: (r["phase"], r["w"]) for r in rows}

    # W too, on the frames of the pose table (every frame of this clip has a face)
    w_track, w_attend = w("t"), w("a")
    assert len(w_attend) == len(tracked) == len(w_track)
    assert w_attend == w_track and {p for p, _ in w_track.values()} == {"Presentation",
                                                                         "Writing word"}


def test_vectorised_pieces_equal_the_scalar_ones() -> None:
    """The numpy box test of attend = the online core's (the angle conversions: the tests
    of withme.geometry.transforms)."""
    from withme.attention.cone import AttentionField

    rng = np.random.default_rng(3)
    field = AttentionField(40.0)
    k = 4000
    centres = rng.normal(0, 0.5, (k, 3)) + np.array([0.6, 0.0, 0.0])
    r_cf = Rotation.random(k, random_state=4).as_matrix()
    boxes = Rotation.random(k, random_state=5).as_matrix()
    halves = rng.uniform(0.01, 0.3, (k, 3))
    got = field.meets_boxes(centres, r_cf, boxes, halves)
    want = [field.meets_box(tuple(centres[i]), r_cf[i], boxes[i], halves[i].tolist())
            for i in range(k)]
    assert got.tolist() == want and 0.1 < got.mean() < 0.9


def test_attend_with_a_late_phase_gives_a_folder_that_analyze_accepts(tmp_path: Path) -> None:
    """attend writes the time without a phase as explicit rows (as track does), so a phase
    given for 15-25 s of a 30 s table passes analyze's coverage check; W is known."""
    poses = tmp_path / "pose.csv"
    rows = ["source,frame,t,face,yaw,pitch,roll,x,y,z,quality"]
    for k in range(61):  # 30 s at 2 Hz, looking straight at the camera from 1 m
        rows.append(f"p.csv,{k},{k / 2:.1f},0,0,0,0,0,0,1.0,1")
    poses.write_text("\n".join(rows) + "\n", encoding="utf-8")
    scene = tmp_path / "s.toml"
    scene.write_text('[camera]\n[targets.Robot]\nparent = "camera"\nradius = 0.1\n',
                     encoding="utf-8")
    study = tmp_path / "study.toml"
    study.write_text('name = "late"\n[targets]\nRobot = ["robot"]\n'
                     '[phases]\nTalk = ["Robot"]\n', encoding="utf-8")
    phases = tmp_path / "phases.csv"
    phases.write_text("start,end,phase\n15,25,Talk\n", encoding="utf-8")
    out = tmp_path / "session"
    assert main(["attend", str(poses), "--scene", str(scene), "--config", str(study),
                 "--phases", str(phases), "--attention", "paper", "--out", str(out)]) == 0
    written = (out / "phases.csv").read_text(encoding="utf-8").splitlines()
    assert written[0] == "start,end,phase" and len(written) == 4
    assert written[2].endswith(",Talk") and written[1].endswith(",-") and written[3].endswith(",-")
    assert main(["analyze", str(out), "--config", str(study), "--out",
                 str(tmp_path / "report"), "--no-report", "--quiet"]) == 0
    summary = list(csv.DictReader((tmp_path / "report" / "summary.csv").open()))
    assert float(summary[0]["withmeness_robot_pct"]) == pytest.approx(100.0)

def core_table(table: PoseTable, scene, config, phases, attention) -> list[tuple]:
    """Every row of the online core on the same poses (frame by frame, the table's ids):
    ``(t, person, name, targets, phase, w, probabilities, expected w)``."""
    from withme.data.phases import PhaseFeed

    core = OnlineCore(scene, config, phases=PhaseFeed.from_intervals(phases),
                      attention=attention)
    out = []
    for frame in _steps(core, table):
        for p in frame.persons:
            out.append((frame.t, p.person, p.name, p.targets, p.update.phase, p.update.w,
                        p.probabilities, None if p.expected is None else p.expected.w))
    return out


def same_number(a: float, b: float) -> bool:
    """Equal to the last bit (NaN equals NaN)."""
    return (math.isnan(a) and math.isnan(b)) or a == b


#: The five targets and two seats: person 0 sits in the left one from the start (the
#: Child); person 3 wanders about the edge of the right one and becomes the Facilitator
#: when their head first enters it, later in the session (their name changes then).
SEATED = {**SCENE, "seats": {
    "left": {"parent": "camera", "position": [0.8, 0.6, 0.0], "radius": 0.2,
             "role": "Child"},
    "right": {"parent": "camera", "position": [0.8, -0.6, 0.0], "radius": 0.045,
              "role": "Facilitator"}}}
SEATED_CONFIG = StudyConfig(name="seated",
                            targets=("Robot", "Tablet", "Board", "Door", "Window", "Child",
                                     "Facilitator"),
                            phases={"p": ("Robot", "Child"), "q": ("Tablet", "Board"),
                                    "r": ()}, window=2.0)


@pytest.mark.parametrize("attention", [
    "probabilistic",
    "eyehead",
    AttentionSettings("probabilistic", use_size=False, fov=60.0, dwell=0.2),
    AttentionSettings("probabilistic", head_share=(1.0, 1.0), reference_window=1.0,
                      tolerances={"Robot": 5.0, "person_1": 20.0, "Child": 30.0}),
    AttentionSettings("eyehead", head_share=(0.5, 0.8), tolerance=15.0),
    AttentionSettings("probabilistic", prior_weight=3.0),  # frame by frame, the core's way
    AttentionSettings("eyehead", eyes=True),  # (poses without iris points: the head alone)
])
@pytest.mark.parametrize("seated", [False, True])
def test_attention_models_equal_the_online_core(attention, seated: bool) -> None:
    scene = scene_from_dict(SEATED if seated else SCENE, "five")
    config = SEATED_CONFIG if seated else CONFIG
    table = random_table(150, seed=3 if seated else 4)
    result = attend(table, scene, config, PHASES, attention=attention)
    expected = core_table(table, scene, config, PHASES, attention)
    assert len(result) == len(expected)
    model = attention if isinstance(attention, str) else attention.model
    assert (result.w_expected is None) == (model == "eyehead")
    for k, row in enumerate(expected):
        t, person, name, targets, phase, w, probs, w_expected = row
        assert float(result.t[k]) == t and int(result.person[k]) == person, k
        assert result.names[k] == name, k
        assert result.targets[k] == targets, k
        assert result.phases[k] == phase, k
        assert same_number(float(result.w[k]), w), k
        assert result.probabilities is not None
        assert result.probabilities[k] == probs, k  # the same floats, in the same order
        if probs is not None:
            assert list(result.probabilities[k]) == list(probs), k
        if result.w_expected is not None:
            assert same_number(float(result.w_expected[k]), w_expected), k
    # the tables exercise what they are meant to: absent people, people as targets, a role
    # taken mid-way, focus on most kinds of targets
    assert sum(r[3] is None for r in expected) > 20
    looked = {x for r in expected for x in (r[3] or ())}
    assert looked & {"Robot", "Tablet", "Board", "Door", "Window"}  # scene targets
    assert looked - {"Robot", "Tablet", "Board", "Door", "Window"}  # and people
    if seated:
        names3 = [r[2] for r in expected if r[1] == 3]
        assert names3[0] == "person_3" and names3[-1] == "Facilitator"
        # the tables' cells: the key always, the role from the row where it starts
        roles3 = [role for role, p in zip(result.roles, result.person.tolist(), strict=True)
                  if p == 3]
        assert roles3 == [None if n == "person_3" else n for n in names3]
        assert result.keys == [f"person_{r[1]}" for r in expected]
        assert looked & {"Child", "Facilitator"}  # people by their role
    if model == "probabilistic":
        top = [max(p.values()) for p in result.probabilities if p]
        assert min(top) < 0.9 and max(top) > 0.9  # doubtful rows and sure ones


def test_attend_models_empty_and_bad_tables() -> None:
    scene = scene_from_dict(SCENE, "five")
    table = random_table(6, seed=5)
    empty = PoseTable(table.frame[:0], table.t[:0], table.person[:0], table.rotation[:0],
                      table.translation[:0], table.lines[:0], "<empty>")
    for model in ("probabilistic", "eyehead"):
        assert len(attend(empty, scene, CONFIG, PHASES, attention=model)) == 0
    back = PoseTable(table.frame, table.t[::-1].copy(), table.person, table.rotation,
                     table.translation, table.lines, "<backwards>")
    with pytest.raises(WithmeError, match="Frames must come in time order"):
        attend(back, scene, CONFIG, PHASES)
