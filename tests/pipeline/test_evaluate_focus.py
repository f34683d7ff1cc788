"""A focus table against a coding (``withme evaluate-focus``): known answers on generated
tables, and clear errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from withme.cli import main
from withme.evaluation.statistics import kappa_from_confusion
from withme.io.configfile import read_config
from withme.io.focustable import format_probabilities, parse_probabilities
from withme.pipeline.evaluate_focus import evaluate

CONFIG = """name = "two"
[labels]
other = ["unfocused"]
[targets]
Robot = ["robot"]
"Other person" = ["other person", "person_*"]
"""

# 10 frames of person 1 (focus names person_2 / Robot) and person 2 (person_1 / Robot)
EST = {"1": ["Robot"] * 4 + ["person_2"] * 4 + ["", ""],
       "2": ["person_1"] * 5 + ["Robot"] * 5}
CODE = {"1": ["robot"] * 3 + ["other person"] * 5 + ["unfocused", "robot"],
        "2": ["other person"] * 5 + ["robot"] * 5}


def times() -> list[float]:
    return [round(i / 22.0, 4) for i in range(10)]


def write_tables(tmp: Path, *, coding_t_shift: float = 0.0, bad_label: bool = False,
                 bad_name: bool = False) -> tuple[Path, Path, Path]:
    focus = tmp / "focus.csv"
    rows = ["t,person,targets,probabilities"]
    for person, names in EST.items():
        for i, (t, n) in enumerate(zip(times(), names, strict=True)):
            name = "Nobody" if bad_name and i == 2 else n
            rows.append(f"{t:.4f},person_{person},{name},")
    focus.write_text("\n".join(rows) + "\n", encoding="utf-8")
    coding = tmp / "coding.csv"
    rows = ["frame,t,person,vfoa"]
    for person, labels in CODE.items():
        for i, (t, label) in enumerate(zip(times(), labels, strict=True)):
            label = "tablet" if bad_label and i == 1 else label
            rows.append(f"{i},{t + (coding_t_shift if i == 7 else 0):.4f},{person},{label}")
    coding.write_text("\n".join(rows) + "\n", encoding="utf-8")
    config = tmp / "two.toml"
    config.write_text(CONFIG, encoding="utf-8")
    return focus, coding, config


def test_agreement_kappa_and_confusion_per_person(tmp_path: Path, capsys) -> None:
    focus, coding, config = write_tables(tmp_path)
    assert main(["evaluate-focus", str(focus), str(coding), "--config", str(config)]) == 0
    out = capsys.readouterr().out
    # person 1 (coding/estimate): 3 robot/Robot, 1 other person/Robot, 4 other person/
    # person_2, 1 unfocused/(none), 1 robot/(none): 8 of 10 agree
    assert "person person_1: 10 frames compared (0 not: unknown), agreement 0.800" in out
    assert "person person_2: 10 frames compared (0 not: unknown), agreement 1.000" in out
    m = np.array([[3, 0, 1], [1, 4, 0], [0, 0, 1]])  # rows Robot, Other person, other
    kappa = kappa_from_confusion(m)
    assert f"Cohen's kappa {kappa:.3f}" in out
    sklearn = pytest.importorskip("sklearn.metrics")
    ref = [0] * 3 + [1] * 5 + [2, 0]
    est = [0] * 4 + [1] * 4 + [2, 2]
    assert kappa == pytest.approx(sklearn.cohen_kappa_score(ref, est))
    lines = out.splitlines()
    assert lines[2].split() == ["Robot", "Other", "person", "other"]
    assert lines[3].split() == ["Robot", "3", "0", "1"]
    assert lines[4].split() == ["Other", "person", "1", "4", "0"]
    assert lines[5].split() == ["other", "0", "0", "1"]


def test_evaluate_returns_one_comparison_per_coded_person(tmp_path: Path) -> None:
    focus, coding, config_file = write_tables(tmp_path)
    config = read_config(config_file)
    one, two = evaluate(focus, coding, config, 0.001)
    assert (one.person, two.person) == ("person_1", "person_2")
    assert one.categories == ("Robot", "Other person", "other")
    np.testing.assert_array_equal(one.confusion, [[3, 0, 1], [1, 4, 0], [0, 0, 1]])
    assert one.agreement == pytest.approx(0.8) and two.agreement == 1.0
    assert one.kappa == kappa_from_confusion(one.confusion)


def test_probabilities_cell_round_trip() -> None:
    cell = format_probabilities({"Robot": 0.912, "person_2": 0.051, "none": 0.037})
    assert cell == "Robot=0.9120|person_2=0.0510|none=0.0370"
    assert parse_probabilities(cell) == {"Robot": 0.912, "person_2": 0.051, "none": 0.037}
    assert parse_probabilities("") is None


def test_elan_coding(tmp_path: Path, capsys) -> None:
    pytest.importorskip("pympi")
    from withme.io.elan import write_elan

    focus, _, config = write_tables(tmp_path)
    eaf = write_elan(tmp_path / "p1.eaf", {"Attention focus": [
        (0.0, 3 / 22, "robot"), (3 / 22, 8 / 22, "other person"), (8 / 22, 9 / 22, "unfocused")]})
    args = ["evaluate-focus", str(focus), str(eaf), "--config", str(config)]
    assert main(args) == 2
    assert "--person" in capsys.readouterr().err
    assert main([*args, "--person", "person_1"]) == 0
    out = capsys.readouterr().out
    # frame 9 (t = 0.409 s) is after the last annotation: not compared; ELAN keeps ms
    assert "person person_1: 9 frames compared (1 not: unknown), agreement 0.778" in out


def test_coding_frames_that_do_not_match_the_focus_times(tmp_path: Path, capsys) -> None:
    focus, coding, config = write_tables(tmp_path, coding_t_shift=0.01)
    assert main(["evaluate-focus", str(focus), str(coding), "--config", str(config)]) == 2
    err = capsys.readouterr().err
    assert "2 problems" in err
    assert f"{coding}:9: no row of person person_1 in focus.csv at t=0.3282 s" in err
    assert f"{coding}:19: no row of person person_2" in err
    assert "Traceback" not in err


def test_unknown_labels_on_either_side(tmp_path: Path, capsys) -> None:
    focus, coding, config = write_tables(tmp_path, bad_label=True)
    assert main(["evaluate-focus", str(focus), str(coding), "--config", str(config)]) == 2
    err = capsys.readouterr().err
    assert f"{coding}:3: unknown label 'tablet'" in err and f"{coding}:13:" in err
    focus, coding, config = write_tables(tmp_path, bad_name=True)
    assert main(["evaluate-focus", str(focus), str(coding), "--config", str(config)]) == 2
    err = capsys.readouterr().err
    assert f"{focus}:4: unknown target or label 'Nobody'" in err


def test_malformed_tables(tmp_path: Path, capsys) -> None:
    focus, coding, config = write_tables(tmp_path)
    bad = tmp_path / "bad.csv"
    bad.write_text("time,who\n1,2\n", encoding="utf-8")
    assert main(["evaluate-focus", str(bad), str(coding), "--config", str(config)]) == 2
    assert "bad.csv:1: expected the header 't,person,role,targets'" in capsys.readouterr().err
    assert main(["evaluate-focus", str(focus), str(bad), "--config", str(config)]) == 2
    assert "bad.csv:1: expected the header 'frame,t,person,vfoa'" in capsys.readouterr().err
    bad.write_text("t,person,targets,probabilities\nx,p,A,\n0.1,p,A,A=2\n", encoding="utf-8")
    assert main(["evaluate-focus", str(bad), str(coding), "--config", str(config)]) == 2
    err = capsys.readouterr().err
    assert "bad.csv:2: 't' is not a time" in err and "bad.csv:3: bad probability 'A=2'" in err
    missing = tmp_path / "none.csv"
    assert main(["evaluate-focus", str(missing), str(coding), "--config", str(config)]) == 2
    assert "Focus table not found" in capsys.readouterr().err


def _vfoa_focus_table(data: Path, model: str, out: Path) -> Path:
    """Person 1's focus over the vfoa_idiap poses (the robot a 0.12 m sphere at the camera,
    person 2's head a 0.10 m sphere at the sellion, as in the recording's README)."""
    import csv

    from withme.attention.models import AttentionSettings, PersonAttention
    from withme.geometry.scene import SceneView, Sphere
    from withme.geometry.transforms import Transform, rotation_from_aflw_angles
    from withme.io.focustable import format_probabilities

    frames: dict[int, tuple[float, dict[str, Transform]]] = {}
    with (data / "pose.csv").open(newline="", encoding="utf-8") as f:
        for r in csv.DictReader(f):
            pose = Transform(rotation_from_aflw_angles(float(r["yaw"]), float(r["pitch"]),
                                                       float(r["roll"])),
                             [float(r["x"]), float(r["y"]), float(r["z"])])
            frames.setdefault(int(r["frame"]), (float(r["t"]), {}))[1][r["face"]] = pose
    model_1 = PersonAttention(AttentionSettings(model))
    path = out / f"focus_{model}.csv"
    with path.open("w", encoding="utf-8") as f:
        f.write("t,person,targets,probabilities\n")
        for frame in sorted(frames):
            t, heads = frames[frame]
            view = SceneView(t, ("Robot", "person_2"), ("Robot", "person_2"),
                             np.array([np.zeros(3), heads["2"].translation]),
                             np.repeat(np.eye(3)[None], 2, 0), (Sphere(0.12), Sphere(0.10)))
            est = model_1.update(t, heads["1"], view)
            assert est.focus is not None
            f.write(f"{t:.4f},person_1,{'|'.join(est.focus.targets)},"
                    f"{format_probabilities(est.probabilities)}\n")
    return path


def test_vfoa_idiap_person_1_default_beats_the_paper_cone(tmp_path: Path, capsys) -> None:
    from conftest import shared_path

    data = shared_path("vfoa_idiap")
    config = Path(__file__).resolve().parents[2] / "examples" / "vfoa_idiap.toml"
    agreement = {}
    for model in ("paper", "probabilistic"):
        table = _vfoa_focus_table(data, model, tmp_path)
        args = ["evaluate-focus", str(table), str(data / "vfoa_person1.csv"),
                "--config", str(config)]
        assert main(args) == 0
        out = capsys.readouterr().out
        assert "person person_1: 1067 frames compared" in out
        agreement[model] = float(out.split("agreement ")[1].split(",")[0])
    assert agreement["paper"] == pytest.approx(0.856, abs=0.0005)  # docs/attention.md's figure
    assert agreement["probabilistic"] == pytest.approx(0.874, abs=0.0005)
