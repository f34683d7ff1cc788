"""The attention models in the online core and in ``withme attend``: online == offline."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from withme.cli import main
from withme.data.config import StudyConfig
from withme.data.poses import PoseTable
from withme.geometry.scene import Scene
from withme.geometry.transforms import Transform
from withme.pipeline.attend import attend
from withme.pipeline.online import OnlineCore

CONFIG = StudyConfig(name="two", targets=("Robot",), phases={"talk": ("Robot",)})


SCENE = ('[camera]\n[targets.Robot]\nparent = "camera"\n'
         'position = [0.2, -0.4, 0.0]\nradius = 0.12\n')  # optical (0.4, 0, 0.2)


def scene_file(folder: Path) -> Path:
    """A robot head (a 0.12 m sphere) 0.2 m in front of the camera, 0.4 m to its right."""
    path = folder / "s.toml"
    path.write_text(SCENE, encoding="utf-8")
    return path


def scene(folder: Path) -> Scene:
    from withme.io.scenefile import read_scene

    s = read_scene(scene_file(folder))
    np.testing.assert_allclose(s.view(None).positions[0], [0.4, 0.0, 0.2], atol=1e-12)
    return s


def looking(at: np.ndarray, towards: np.ndarray) -> Transform:
    x = (towards - at) / np.linalg.norm(towards - at)
    z = np.array([0.0, -1.0, 0.0]) - x[1] * x * -1.0
    z -= (z @ x) * x
    z /= np.linalg.norm(z)
    return Transform(np.column_stack([x, np.cross(z, x), z]), at)


def table(n: int = 120) -> PoseTable:
    """Two people 1.2 m away, 0.6 m apart, looking at the robot, each other, the camera."""
    rng = np.random.default_rng(1)
    a, b = np.array([-0.3, 0.0, 1.2]), np.array([0.3, 0.0, 1.2])
    robot = np.array([0.4, 0.0, 0.2])
    rows = []
    for i in range(n):
        goal_a = (robot, b, np.zeros(3))[(i // 20) % 3]
        goal_b = (a, robot)[(i // 30) % 2]
        for pid, at, goal in ((1, a, goal_a), (2, b, goal_b)):
            if pid == 2 and 50 <= i < 60:
                continue  # person 2 out of view for 10 frames
            pose = looking(at, goal + rng.normal(0, 0.03, 3))
            rows.append((i, i / 20.0, pid, pose.rotation, pose.translation))
    return PoseTable(np.array([r[0] for r in rows]), np.array([r[1] for r in rows]),
                     np.array([r[2] for r in rows]), np.array([r[3] for r in rows]),
                     np.array([r[4] for r in rows]), np.arange(len(rows)) + 2)


@pytest.mark.parametrize("model", ["eyehead", "probabilistic"])
def test_attend_equals_the_online_core_frame_by_frame(model: str, tmp_path: Path) -> None:
    t = table()
    offline = attend(t, scene(tmp_path), CONFIG, [(0.0, 6.0, "talk")], attention=model)
    core = OnlineCore(scene(tmp_path), CONFIG, appearance=None, attention=model)
    core.set_phase(0.0, "talk")
    rows = []
    for frame in np.unique(t.frame):
        k = np.flatnonzero(t.frame == frame)
        poses = [Transform(t.rotation[i], t.translation[i]) for i in k]
        f = core.step(poses, float(t.t[k[0]]), int(frame), ids=[int(t.person[i]) for i in k])
        if frame == 60:
            core.set_phase(6.0, None)
        rows.extend(f.persons)
    assert len(rows) == len(offline) == 240
    assert [p.targets for p in rows] == offline.targets
    assert offline.probabilities is not None
    assert [p.probabilities for p in rows] == offline.probabilities
    if model == "probabilistic":
        probs = [p for p in offline.probabilities if p is not None]
        assert len(probs) == 230  # 10 rows of person 2 out of view: unknown, no probabilities
        assert all(abs(sum(p.values()) - 1.0) < 1e-9 for p in probs)
        # each person's targets: the robot and the other person (never themselves)
        assert set(probs[0]) == {"Robot", "person_2", "none"}
        assert set(probs[1]) == {"Robot", "person_1", "none"}
    looked = {tg for tg in offline.targets if tg}
    assert {("Robot",), ("person_2",), ("person_1",)} <= looked


def test_the_paper_model_is_the_cone(tmp_path: Path) -> None:
    t = table()
    paper = attend(t, scene(tmp_path), CONFIG, attention="paper")
    assert paper.probabilities is None
    core = OnlineCore(scene(tmp_path), CONFIG, appearance=None, attention="paper")
    targets = []
    for frame in np.unique(t.frame):
        k = np.flatnonzero(t.frame == frame)
        poses = [Transform(t.rotation[i], t.translation[i]) for i in k]
        f = core.step(poses, float(t.t[k[0]]), int(frame), ids=[int(t.person[i]) for i in k])
        targets.extend(p.targets for p in f.persons)
        assert all(p.probabilities is None for p in f.persons)
    assert targets == paper.targets


def write_pose_csv(path: Path, t: PoseTable) -> None:
    from withme.geometry.transforms import aflw_angles_from_rotation

    with path.open("w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(("source", "frame", "t", "face", "yaw", "pitch", "roll", "x", "y", "z",
                    "quality", "person"))
        for i in range(len(t)):
            yaw, pitch, roll = aflw_angles_from_rotation(t.rotation[i])
            w.writerow(("gen", int(t.frame[i]), f"{t.t[i]:.4f}", int(t.person[i]),
                        f"{yaw:.4f}", f"{pitch:.4f}", f"{roll:.4f}",
                        *(f"{v:.5f}" for v in t.translation[i]), "1.000", int(t.person[i])))


def test_attend_cli_writes_probabilities_and_checks_the_tolerance(tmp_path: Path,
                                                                   capsys) -> None:
    poses = tmp_path / "pose.csv"
    write_pose_csv(poses, table())
    scene_path = scene_file(tmp_path)
    out = tmp_path / "out"
    assert main(["attend", str(poses), "--scene", str(scene_path), "--out", str(out)]) == 0
    with (out / "focus.csv").open(encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == ["t", "person", "role", "targets"]
    by_row: dict[tuple[str, str], dict[str, float]] = {}
    with (out / "probabilities.csv").open(encoding="utf-8") as f:
        for r in csv.DictReader(f):
            by_row.setdefault((r["t"], r["person"]), {})[r["target"]] = float(r["p"])
    probs = [by_row.get((r["t"], r["person"])) for r in rows]
    assert sum(p is None for p in probs) == 10  # the unknown rows
    for r, p in zip(rows, probs, strict=True):
        if p is not None:
            assert sum(p.values()) == pytest.approx(1.0, abs=3e-4)
            best = max(p, key=lambda k: p[k])
            assert r["targets"] == ("other" if best == "none" else best)
    for bad in ("0", "-3"):
        assert main(["attend", str(poses), "--scene", str(scene_path), "--out", str(out),
                     "--tolerance", bad]) == 2
        assert "'tolerance' above 0 and below 180 degrees" in capsys.readouterr().err
    assert main(["attend", str(poses), "--scene", str(scene_path), "--out", str(out),
                 "--dwell", "0"]) == 2
    assert "'dwell' to be a positive number" in capsys.readouterr().err


def test_vfoa_idiap_person_1_through_withme_attend(tmp_path: Path, capsys) -> None:
    """On person 1 in withme attend's geometry (a person's head a 0.10 m sphere centred
    0.10 m behind the sellion) the default model, chosen on generated people only, agrees
    with the coding on as many frames as ``probabilistic`` (936 of 1067), both well above
    the paper's cone."""
    from conftest import shared_path
    from withme.attention.models import AttentionSettings

    data = shared_path("vfoa_idiap")
    config = Path(__file__).resolve().parents[2] / "examples" / "vfoa_idiap.toml"
    agreement = {}
    for model in ("paper", "probabilistic", "adaptive"):
        out = tmp_path / model
        assert main(["attend", str(data / "pose.csv"), "--scene", str(data / "scene.toml"),
                     "--config", str(config), "--out", str(out), "--attention", model]) == 0
        capsys.readouterr()
        assert main(["evaluate-focus", str(out / "focus.csv"), str(data / "vfoa_person1.csv"),
                     "--config", str(config)]) == 0
        text = capsys.readouterr().out
        agreement[model] = float(text.split("agreement ")[1].split(",")[0])
    assert agreement == {"paper": pytest.approx(0.805, abs=5e-4),
                         "probabilistic": pytest.approx(0.877, abs=5e-4),
                         "adaptive": pytest.approx(0.877, abs=5e-4)}
    assert AttentionSettings().model == "adaptive"


def test_the_phase_prior_tips_a_frame_toward_the_expected_target(tmp_path: Path) -> None:
    from scipy.spatial.transform import Rotation

    from withme.attention.models import AttentionSettings

    head = np.array([-0.3, 0.0, 1.2])
    to_robot = np.array([0.4, 0.0, 0.2]) - head
    size = np.degrees(np.arcsin(0.12 / np.linalg.norm(to_robot)))
    # the gaze misses the robot's sphere by 22 degrees: beyond the 20-degree tolerance
    turn = Rotation.from_rotvec(np.radians(22.0 + size) * np.array([0.0, -1.0, 0.0]))
    pose = looking(head, head + turn.apply(to_robot))
    got = {}
    for weight in (1.0, 3.0):
        core = OnlineCore(scene(tmp_path), CONFIG, appearance=None,
                          attention=AttentionSettings(prior_weight=weight))
        core.set_phase(0.0, "talk")  # expects the robot
        person = core.step([pose], 0.0, 0, ids=[1]).persons[0]
        assert person.probabilities is not None
        got[weight] = (person.targets, person.probabilities["Robot"])
    assert got[1.0][0] == () and got[3.0][0] == ("Robot",)
    # flat: exp(-(22/14.14)^2/2) = 0.298 against exp(-1) = 0.368 for no target
    assert got[1.0][1] == pytest.approx(0.298 / (0.298 + 0.368), abs=0.002)


def test_per_target_tolerance_from_the_command_line(tmp_path: Path, capsys) -> None:
    from scipy.spatial.transform import Rotation

    head = np.array([-0.3, 0.0, 1.2])
    to_robot = np.array([0.4, 0.0, 0.2]) - head
    turn = Rotation.from_rotvec(np.radians(10.0) * np.array([0.0, -1.0, 0.0]))
    pose = looking(head, head + turn.apply(to_robot))  # 10 degrees off the robot's centre
    one = PoseTable(np.array([0]), np.array([0.0]), np.array([1]), pose.rotation[None],
                    pose.translation[None], np.array([2]))
    poses = tmp_path / "pose.csv"
    write_pose_csv(poses, one)
    scene_path = scene_file(tmp_path)
    got = {}
    for tol in (["Robot=15"], ["Robot=5"], ["5", "Robot=15"], ["5"]):
        out = tmp_path / "_".join(tol).replace("=", "")
        assert main(["attend", str(poses), "--scene", str(scene_path), "--out", str(out),
                     "--attention", "eyehead", "--points",
                     *[x for t in tol for x in ("--tolerance", t)]]) == 0
        with (out / "focus.csv").open(encoding="utf-8") as f:
            got[" ".join(tol)] = next(csv.DictReader(f))["targets"]
    assert got == {"Robot=15": "Robot", "Robot=5": "other", "5 Robot=15": "Robot", "5": "other"}
    for bad, message in (("Robot=0", "tolerance of 'Robot'"),
                         ("wide", "Expected --tolerance DEG or NAME=DEG")):
        assert main(["attend", str(poses), "--scene", str(scene_path), "--out",
                     str(tmp_path / "x"), "--tolerance", bad]) == 2
        assert message in capsys.readouterr().err


def test_expected_w_in_the_core_equals_the_offline_series(tmp_path: Path) -> None:
    from withme.withmeness.expected import hold_samples, soft_indicators

    t = table()
    result = attend(t, scene(tmp_path), CONFIG, [(0.0, 4.0, "talk")])  # the default model
    assert result.w_expected is not None and result.probabilities is not None
    rows = [k for k in range(len(result)) if result.names[k] == "person_2"]
    times = result.t[rows]
    # person 2's study targets: Robot; person_1 is not in the configuration: no target
    probs = np.array([[np.nan, np.nan] if result.probabilities[k] is None else
                      [result.probabilities[k]["Robot"],
                       result.probabilities[k]["person_1"] + result.probabilities[k]["none"]]
                      for k in rows])
    n_ticks = round(times[-1] / 0.1) + 1
    held = hold_samples(times, probs, n_ticks, 0.1, 0.0, 1.0)
    expected = (np.arange(n_ticks) * 0.1 < 4.0 - 1e-9).astype(float)[:, None]
    counted, with_me = soft_indicators(held, expected)
    c_e, c_w = np.cumsum(counted), np.cumsum(with_me)  # the window (30 s) holds it all
    tick = np.floor(times / 0.1 + 1e-6).astype(int)
    offline = np.where(c_e[tick] > 0, c_w[tick] / np.maximum(c_e[tick], 1e-300), np.nan)
    np.testing.assert_allclose(result.w_expected[rows], offline, atol=1e-9, equal_nan=True)
    assert np.isfinite(offline[:40]).all() and offline.max() <= 1.0


def test_withmeness_csv_carries_the_expected_w(tmp_path: Path) -> None:
    poses = tmp_path / "pose.csv"
    write_pose_csv(poses, table())
    config = tmp_path / "c.toml"
    config.write_text('name = "c"\n[targets]\nRobot = []\n[phases]\ntalk = ["Robot"]\n',
                      encoding="utf-8")
    phases = tmp_path / "phases.csv"
    phases.write_text("start,end,phase\n0,4,talk\n", encoding="utf-8")
    for model, filled in (("probabilistic", True), ("paper", False)):
        out = tmp_path / model
        assert main(["attend", str(poses), "--scene", str(scene_file(tmp_path)), "--config",
                     str(config), "--phases", str(phases), "--out", str(out),
                     "--attention", model]) == 0
        with (out / "withmeness.csv").open(encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
        assert list(rows[0]) == ["t", "person", "role", "phase", "w", "w_expected"]
        assert any(r["w_expected"] for r in rows) is filled


def test_analyze_reads_the_focus_log_with_probabilities(tmp_path: Path, capsys) -> None:
    from withme.io.focuslog import read_person_focus

    poses = tmp_path / "pose.csv"
    write_pose_csv(poses, table())
    config = tmp_path / "c.toml"
    config.write_text('name = "c"\n[targets]\nRobot = []\n[phases]\ntalk = ["Robot"]\n',
                      encoding="utf-8")
    phases = tmp_path / "phases.csv"  # attend copies it into the folder (never over itself)
    phases.write_text("start,end,phase\n0,6,talk\n", encoding="utf-8")
    out = tmp_path / "run"
    assert main(["attend", str(poses), "--scene", str(scene_file(tmp_path)), "--config",
                 str(config), "--phases", str(phases), "--out", str(out)]) == 0
    from withme.io.configfile import read_config

    people = read_person_focus(out / "focus.csv", read_config(config))
    assert set(people) == {"person_1", "person_2"}
    with (out / "focus.csv").open(encoding="utf-8") as f:
        rows = [r for r in csv.DictReader(f) if r["person"] == "person_1"]
    robot_rows = sum(r["targets"] == "Robot" for r in rows)
    assert robot_rows > 0
    assert main(["analyze", str(out), "--config", str(config), "--out", str(tmp_path / "a"),
                 "--quiet", "--no-report"]) == 0
    assert (tmp_path / "a" / "summary.csv").is_file()
    bad = tmp_path / "bad.csv"
    bad.write_text("t,person,targets,probs\n0,p,Robot,\n", encoding="utf-8")
    from withme.errors import WithmeError

    with pytest.raises(WithmeError, match="expected the header 't,person,role,targets'"):
        read_person_focus(bad, read_config(config))
