"""Readers that leave rows out say how many they kept and left out, and why, in one
warning (``RowsLeftOut``), and ``session.json`` of ``attend`` and ``analyze`` records the
counts: OpenFace rows without a tracked face, BORIS POINT events, ``?`` rows of a focus
table read as a coding."""

from __future__ import annotations

import dataclasses
import json
import warnings
from pathlib import Path

import pytest

import hardening as h
from withme.data.config import load_preset
from withme.io.files import RowsLeftOut, RowTally, left_out_counts

OPENFACE = "frame, face_id, timestamp, confidence, success, pose_Tx, pose_Ty, pose_Tz, " \
    "pose_Rx, pose_Ry, pose_Rz\n" + "".join(
        f"{i + 1}, 0, {i / 10:.3f}, 0.98, {0 if i in (3, 4, 9) else 1}, 10.0, 20.0, 600.0, "
        "0.1, 0.2, 0.0\n" for i in range(20))


def _left_out(call) -> tuple[object, list[RowsLeftOut]]:  # type: ignore[no-untyped-def]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = call()
    return result, [w.message for w in caught if isinstance(w.message, RowsLeftOut)]


def test_the_tally_says_kept_left_out_and_why(tmp_path: Path) -> None:
    tally = RowTally(tmp_path / "x.csv", "pose table")
    tally.keep(10)
    for line in range(2, 9):
        tally.drop("blurry", line)
    tally.drop("late", 20)
    with pytest.warns(RowsLeftOut, match=r"pose table .*x.csv: 10 rows kept, 8 left out: 7 "
                                         r"blurry \(lines 2, 3, 4, 5, 6, \.\.\.\); 1 late "
                                         r"\(line 20\)\.") as caught:
        tally.report()
    assert caught[0].message.counts == {"file": str(tmp_path / "x.csv"), "what": "pose table",
                                        "kept": 10, "left_out": {"blurry": 7, "late": 1}}
    quiet = RowTally(tmp_path / "y.csv", "pose table")
    quiet.keep(3)
    _, said = _left_out(quiet.report)
    assert said == []  # nothing left out: nothing said


@pytest.mark.parametrize("blank", [False, True], ids=["fast reader", "row reader"])
def test_openface_rows_without_a_face(tmp_path: Path, blank: bool) -> None:
    """Both the pandas path and the row-by-row one (a blank line) count the same rows."""
    from withme.io.posetable import read_pose_table

    text = OPENFACE.replace("\n6, ", "\n\n6, ") if blank else OPENFACE
    path = h.write(tmp_path / "of.csv", text)
    table, said = _left_out(lambda: read_pose_table(path))
    assert len(table) == 17  # type: ignore[arg-type]
    assert len(said) == 1 and said[0].counts["kept"] == 17
    reason, = said[0].counts["left_out"]
    assert said[0].counts["left_out"][reason] == 3 and "success = 0" in reason
    lines = "5, 6, 11" if not blank else "5, 6, 12"
    assert f"(lines {lines})" in str(said[0])


def test_boris_point_events(tmp_path: Path) -> None:
    from withme.io.boris import read_boris

    path = h.write(tmp_path / "c.boris.csv", "Time,Subject,Behavior,Status\n"
                   "0.0,Child,robot,START\n1.5,Child,robot,POINT\n2.0,Child,robot,STOP\n"
                   "3.0,Child,tablet,POINT\n")
    coded, said = _left_out(lambda: read_boris(path))
    assert coded == {"Child": [(0.0, 2.0, "robot")]}
    assert len(said) == 1 and said[0].counts["kept"] == 2
    assert "2 POINT events (no duration: the state coding has none) (lines 3, 5)" in str(said[0])


def test_unknown_rows_of_a_focus_table_coding(tmp_path: Path) -> None:
    from withme.io.coding import read_coding

    path = h.write(tmp_path / "f.csv", "t,person,targets\n0.0,p1,robot\n0.1,p1,?\n0.2,p1,other\n")
    coding, said = _left_out(lambda: read_coding(path, ["p1"]))
    assert [label for _, label, _ in coding.frames["p1"]] == ["robot", ""]  # type: ignore[attr-defined]
    assert len(said) == 1 and said[0].counts["left_out"] == {"with targets '?' (not coded)": 1}


def test_left_out_counts_collect_and_still_warn(tmp_path: Path) -> None:
    tally = RowTally(tmp_path / "z.csv", "table")
    tally.drop("odd", 2)
    with pytest.warns(RowsLeftOut), left_out_counts() as counts:
        tally.report()
    assert counts == [tally.counts()]


def test_attend_records_what_was_left_out(tmp_path: Path) -> None:
    from withme.cli import main

    h.write(tmp_path / "scene.toml", h.SCENE)
    h.write(tmp_path / "tablet.csv", h.TRAJECTORY)
    h.write(tmp_path / "study.toml", h.CONFIG)
    h.write(tmp_path / "of.csv", OPENFACE)
    with pytest.warns(RowsLeftOut, match="success = 0"):
        assert main(["attend", str(tmp_path / "of.csv"), "--scene", str(tmp_path / "scene.toml"),
                     "--config", str(tmp_path / "study.toml"), "--out", str(tmp_path / "out"),
                     "--quiet"]) == 0
    record = json.loads((tmp_path / "out" / "session.json").read_text(encoding="utf-8"))
    assert record["ended"] is not None and "status" not in record
    assert [c["kept"] for c in record["left_out"]] == [17]
    assert list(record["left_out"][0]["left_out"].values()) == [3]


def test_analyze_records_what_was_left_out(tmp_path: Path) -> None:
    from withme.io.elan import read_elan
    from withme.io.phases import write_phases_csv
    from withme.pipeline.analyze import analyze_folders
    from withme.synthetic.session import make_session

    session = make_session(tmp_path / "in")[0]
    eaf = next(session.glob("*.eaf"))
    data = read_elan(eaf, ["Attention focus", "Robot state"])
    write_phases_csv(session / "phases.csv", data["Robot state"])
    eaf.unlink()
    rows = ["Time,Subject,Behavior,Status", "0.500,Child,robot,POINT"]
    for a, b, label in data["Attention focus"]:
        rows += [f"{a:.3f},Child,{label},START", f"{b:.3f},Child,{label},STOP"]
    (session / "coding.boris.csv").write_text("\n".join(rows) + "\n", encoding="utf-8")
    config = dataclasses.replace(load_preset("hri2016"), coding_tiers={"Child": "Attention focus"})
    with pytest.warns(RowsLeftOut, match="1 POINT events"):
        analyze_folders([session], config, tmp_path / "out", report=False)
    record = json.loads((tmp_path / "out" / "session.json").read_text(encoding="utf-8"))
    counts, = record["left_out"]
    assert counts["what"] == "BORIS export" and counts["kept"] == 2 * len(data["Attention focus"])
    assert counts["left_out"] == {"POINT events (no duration: the state coding has none)": 1}
