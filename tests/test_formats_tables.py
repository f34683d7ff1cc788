"""The table convention (docs/formats-tables.md): every table every command writes reads
with pandas (and polars) with the dtypes it documents, no label as a missing value, rows in
time order; and session folders in withme 0.1's formats analyse to the numbers 0.1 gave."""

from __future__ import annotations

import csv
import shutil
from pathlib import Path

import pandas as pd
import pytest

from conftest import TESTS, shared_path
from withme.cli import main

OLD = TESTS / "fixtures" / "session_0_1"

#: columns that hold labels: strings in every row, never a missing value
LABELS = {"person", "targets", "target", "label", "phase", "expected", "robot_raw", "robot",
          "coding", "session", "statistic", "source"}
#: columns that hold integers
INTEGERS = {"frame", "face", "ticks", "robot_counted", "robot_with_me", "coding_counted",
            "coding_with_me", "agree"}
#: the tables whose rows are in time order, and their time column
TIMED = {"pose.csv": "t", "focus.csv": "t", "withmeness.csv": "t", "probabilities.csv": "t",
         "phases.csv": "start"}


def _rows(path: Path) -> list[list[str]]:
    with path.open(encoding="utf-8", newline="") as f:
        return list(csv.reader(f))


def _analyze(folder: Path, out: Path) -> None:
    assert main(["analyze", str(folder), "--config", str(OLD / "config.toml"), "--out",
                 str(out), "--quiet", "--no-report"]) == 0


def test_a_0_1_session_folder_analyses_to_the_numbers_0_1_gave(tmp_path: Path) -> None:
    """The fixture was written and analysed by withme 0.1 (see its README): *other* as an
    empty cell, back-dated ``?`` rows, packed probabilities, ``mean``/``sd`` summary rows."""
    assert "probabilities" in _rows(OLD / "track" / "focus.csv")[0]  # really the old format
    out = tmp_path / "an"
    _analyze(OLD / "track", out)
    expected = _rows(OLD / "expected" / "summary.csv")
    per_person = [r for r in expected if r[0] not in ("mean", "sd")]
    assert _rows(out / "summary.csv") == per_person
    study = _rows(out / "study.csv")
    assert study[0] == ["statistic", *expected[0][2:]]
    assert study[1:] == [[r[0], *r[2:]] for r in expected if r[0] in ("mean", "sd")]
    assert study[1][study[0].index("withmeness_robot_pct")] == "48.3701"
    for name in ("phases.csv", "confusion.csv", "track_Child_ticks.csv",
                 "track_Facilitator_ticks.csv"):
        got = out / name if (out / name).exists() else out / "sessions" / name
        assert _rows(got) == _rows(OLD / "expected" / name), name


def test_a_session_folder_in_the_new_form_analyses_to_the_same_numbers(tmp_path: Path) -> None:
    """The same session rewritten in the new form (``other``, no back-dated rows, person
    keys, probabilities in their own table) gives the same tables."""
    from withme.io.sessiontables import read_session

    new = tmp_path / "track"
    new.mkdir()
    old = read_session(OLD / "track")
    shutil.copy(OLD / "track" / "phases.csv", new / "phases.csv")
    focus = old.focus  # the reader drops the back-dated rows and spells other out
    focus.to_csv(new / "focus.csv", index=False, float_format="%.4f")
    assert (focus["targets"] == "other").sum() == 73  # the 73 empty cells of 0.1
    _analyze(new, tmp_path / "an")
    for name in ("summary.csv", "phases.csv", "confusion.csv"):
        assert _rows(tmp_path / "an" / name)[1:] == [
            r for r in _rows(OLD / "expected" / name)[1:] if r[0] not in ("mean", "sd")]


def test_the_back_dated_rows_of_0_1_are_left_out_and_other_spelled_out(tmp_path: Path) -> None:
    """0.1 wrote a ``?`` row at t = 0 for each person first seen later, after rows of later
    times; the reader leaves them out (unknown before a person's first row says the same)."""
    from withme.io.sessiontables import read_session

    track = tmp_path / "old"
    track.mkdir()
    shutil.copy(OLD / "hamilton_focus.csv", track / "focus.csv")
    rows = _rows(track / "focus.csv")[1:]
    assert [k for k, r in enumerate(rows, start=2) if r[0] == "0.0000" and r[2] == "?"] == [56, 115]
    tables = read_session(track)
    assert len(tables.focus) == len(rows) - 2
    assert tables.focus["t"].is_monotonic_increasing
    assert (tables.focus["targets"] == "other").sum() == sum(r[2] == "" for r in rows)
    assert not tables.focus["targets"].isna().any()
    first = tables.focus.groupby("person")["t"].min()
    assert first["person_1"] == 0 and first["person_2"] > 0 and first["person_3"] > 0
    assert tables.probabilities.filter(like="p_").columns.tolist()[:2] == ["p_Robot", "p_Tablet"]


def test_read_session_names_a_bad_file_and_line(tmp_path: Path) -> None:
    from withme.errors import WithmeError
    from withme.io.sessiontables import read_session

    with pytest.raises(WithmeError, match="not a session folder"):
        read_session(tmp_path)
    shutil.copytree(OLD / "track", tmp_path / "s")
    rows = (tmp_path / "s" / "pose.csv").read_text().splitlines()
    rows[3] = rows[3].rsplit(",", 1)[0] + ",somebody"
    (tmp_path / "s" / "pose.csv").write_text("\n".join(rows) + "\n")
    with pytest.raises(WithmeError, match=r"pose.csv:4: 'person' is not a person .*'somebody'"):
        read_session(tmp_path / "s")


def _check_table(path: Path) -> pd.DataFrame:
    df = pd.read_csv(path)
    assert len(df) > 0, path
    for col in df.columns:
        if col in LABELS:
            assert pd.api.types.is_string_dtype(df[col]), (path, col, df[col].dtype)
            assert not df[col].isna().any(), (path, col, "a label read as missing")
        elif col in INTEGERS:
            assert pd.api.types.is_integer_dtype(df[col]), (path, col, df[col].dtype)
        else:  # a measure: a number (written %.6g: an integral value reads as an integer)
            assert pd.api.types.is_numeric_dtype(df[col]), (path, col, df[col].dtype)
    time = TIMED.get(path.name, "t" if path.name.endswith("_ticks.csv") else None)
    if time in df.columns:  # (an analysis's phases.csv has no time column)
        assert df[time].is_monotonic_increasing, (path, "rows not in time order")
    return df


def _check_polars(path: Path) -> None:
    pl = pytest.importorskip("polars")
    df = pl.read_csv(path, infer_schema_length=None)
    for col in df.columns:
        if col in LABELS:
            assert df[col].dtype == pl.String, (path, col, df[col].dtype)
            assert df[col].null_count() == 0, (path, col)
        elif col in INTEGERS:
            assert df[col].dtype.is_integer(), (path, col, df[col].dtype)
        elif df[col].null_count() < len(df):  # (an all-empty column has no type in CSV)
            assert df[col].dtype in (pl.Float64, pl.Int64), (path, col, df[col].dtype)


def test_every_table_of_every_command_reads_with_pandas_and_polars(tmp_path: Path) -> None:
    """track (the Hamilton clip: six people, late arrivals, the probabilistic model), attend
    (its pose table), analyze (the demo's generated session and the tracked one), and the
    demo's own folders."""
    from withme.io.sessiontables import read_session

    clip = shared_path("videos", "face_recognition_short_hamilton_clip.mp4")
    track, attend = tmp_path / "track", tmp_path / "attend"
    assert main(["track", str(clip), "--scene", "hri2016", "--preset", "hri2016", "--out",
                 str(track), "--quiet"]) == 0
    assert main(["attend", str(track / "pose.csv"), "--scene", "hri2016", "--preset",
                 "hri2016", "--out", str(attend), "--quiet"]) == 0
    assert main(["demo", "--out", str(tmp_path / "demo"), "--quiet"]) == 0
    tables = sorted([*tmp_path.rglob("*.csv")])
    names = {p.name for p in tables}
    assert {"pose.csv", "focus.csv", "probabilities.csv", "withmeness.csv", "phases.csv",
            "summary.csv", "study.csv", "confusion.csv"} <= names
    for path in tables:
        if path.parent.name == "demo_session":
            continue  # the generated inputs (the robot's log in the paper's own format)
        df = _check_table(path)
        _check_polars(path)
        if path.name == "focus.csv":
            assert list(df.columns) == ["t", "person", "targets"]
        if path.name == "pose.csv":
            assert df["person"].str.fullmatch(r"person_\d+").all()
    focus = pd.read_csv(track / "focus.csv")
    assert (focus["targets"] == "other").sum() > 0  # the faces that look at no target
    persons = set(focus["person"])
    assert len(persons) == 6
    assert persons == set(pd.read_csv(track / "pose.csv")["person"])  # one key
    assert persons == set(pd.read_csv(track / "withmeness.csv")["person"])
    probs = pd.read_csv(track / "probabilities.csv")
    sums = probs.groupby(["t", "person"])["p"].sum()
    assert ((sums - 1).abs() < 2e-3).all()
    # the Python API gives the tables the folder holds: read_session, attend(...).tables()
    from withme.data.config import load_preset
    from withme.io.posetable import read_pose_table
    from withme.io.scenefile import builtin_scene
    from withme.pipeline.attend import attend as attend_poses

    folder = read_session(attend)
    memory = attend_poses(read_pose_table(track / "pose.csv"), builtin_scene("hri2016"),
                          load_preset("hri2016")).tables()
    assert memory.focus[["person", "targets"]].equals(folder.focus[["person", "targets"]])
    assert (memory.focus["t"] - folder.focus["t"]).abs().max() < 1e-4
    assert list(memory.probabilities.columns) == list(folder.probabilities.columns)
    assert (memory.probabilities.filter(like="p_") - folder.probabilities.filter(like="p_")
            ).abs().max().max() < 1e-4
    assert folder.record["frames"] == len(set(folder.focus["t"]))
    assert set(folder.record["persons"]) == persons
