"""The table convention (docs/formats-tables.md): every table every command writes reads
with pandas (and polars) with the dtypes it documents, no label as a missing value, rows in
time order; one person key ``person_<n>`` in every table, the role in its own column; and
session folders in withme 0.1's formats, and role sessions written before the role column,
analyse to the numbers they gave."""

from __future__ import annotations

import csv
import shutil
from pathlib import Path

import pandas as pd
import pytest

from conftest import TESTS, shared_path
from withme.cli import main

OLD = TESTS / "fixtures" / "session_0_1"
ROLES = TESTS / "fixtures" / "session_0_2_roles"

#: columns that hold labels: strings in every row, never a missing value
LABELS = {"person", "role", "targets", "target", "label", "phase", "expected", "robot_raw", "robot",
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


def _keyed(rows: list[list[str]], keys: dict[str, tuple[str, str]]) -> list[list[str]]:
    """An analysis table as written before the person key (``session,person,...``, a
    person named by their role) in the form written now: ``person`` the key and ``role``
    beside it, from ``keys`` (name -> key, role); every other cell as it was."""
    assert rows[0][:2] == ["session", "person"], rows[0]
    return [["session", "person", "role", *rows[0][2:]]] + [
        [r[0], *keys[r[1]], *r[2:]] for r in rows[1:]]


def _keys_of_record(folder: Path) -> dict[str, tuple[str, str]]:
    """Each person's name in ``folder/session.json`` -> their key and role there (the
    name, as the record of the form before the role column gives no role)."""
    import json

    persons = json.loads((folder / "session.json").read_text())["persons"]
    return {v["name"]: (k, v["name"]) for k, v in persons.items()}


#: The 0.1 fixture names its people by role and has no record: the name is the key too.
OLD_KEYS = {"Child": ("Child", "Child"), "Facilitator": ("Facilitator", "Facilitator")}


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
    assert _rows(out / "summary.csv") == _keyed(per_person, OLD_KEYS)
    study = _rows(out / "study.csv")
    assert study[0] == ["statistic", *expected[0][2:]]
    assert study[1:] == [[r[0], *r[2:]] for r in expected if r[0] in ("mean", "sd")]
    assert study[1][study[0].index("withmeness_robot_pct")] == "48.3701"
    for name in ("phases.csv", "confusion.csv"):
        assert _rows(out / name) == _keyed(_rows(OLD / "expected" / name), OLD_KEYS), name
    for name in ("track_Child_ticks.csv", "track_Facilitator_ticks.csv"):  # no key: the name
        assert _rows(out / "sessions" / name) == _rows(OLD / "expected" / name), name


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
        assert _rows(tmp_path / "an" / name) == _keyed(
            [r for r in _rows(OLD / "expected" / name) if r[0] not in ("mean", "sd")],
            OLD_KEYS), name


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
            assert list(df.columns) == ["t", "person", "role", "targets"]
        if path.name in ("pose.csv", "focus.csv", "withmeness.csv", "probabilities.csv"):
            assert df["person"].str.fullmatch(r"person_\d+").all(), path
    # the demo's tracked folder: two people seated as Child and Facilitator, by key and role
    demo = tmp_path / "demo" / "track"
    for name in ("pose.csv", "focus.csv", "withmeness.csv", "probabilities.csv"):
        df = pd.read_csv(demo / name)
        assert set(df["person"]) == {"person_1", "person_2"}, name
        if name != "pose.csv":
            assert dict(df[["person", "role"]].drop_duplicates().to_numpy().tolist()) == {
                "person_1": "Child", "person_2": "Facilitator"}, name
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


def _old_form(folder: Path, out: Path) -> None:
    """``folder``'s tables as written before the role column: a person with a role named by
    the role (where the row has one), no ``role`` column; the other files as they are."""
    out.mkdir()
    for path in folder.iterdir():
        if path.suffix != ".csv" or "role" not in _rows(path)[0]:
            shutil.copy(path, out / path.name)
            continue
        rows = _rows(path)
        i, r = rows[0].index("person"), rows[0].index("role")
        with (out / path.name).open("w", encoding="utf-8", newline="") as f:
            w = csv.writer(f, lineterminator="\n")
            w.writerow([c for k, c in enumerate(rows[0]) if k != r])
            for row in rows[1:]:
                named = row[r] if row[r] != "-" else row[i]
                w.writerow([named if k == i else c for k, c in enumerate(row) if k != r])


def _analysis(folder: Path, out: Path) -> dict[str, list[list[str]]]:
    """The tables ``withme analyze`` writes from ``folder`` with the role fixture's
    configuration (a coding tier per role)."""
    assert main(["analyze", str(folder), "--config", str(ROLES / "config.toml"), "--out",
                 str(out), "--quiet", "--no-report"]) == 0
    return {p.name: _rows(p) for p in sorted(out.rglob("*.csv"))}


def _tiers(path: Path) -> dict[str, list[tuple[float, float, str]]]:
    import xml.etree.ElementTree as ET

    from withme.io.elan import read_elan

    names = [t.get("TIER_ID") for t in ET.parse(path).getroot().iter("TIER")]
    return read_elan(path, [n for n in names if n])


def test_a_role_session_written_before_the_role_column_gives_the_numbers_it_gave(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The fixture (see its README) names the seated people by role in focus.csv,
    withmeness.csv and probabilities.csv; analyze, export-elan and evaluate-focus give what
    the code before the role column gave, and read_session gives the keys and roles."""
    from withme.io.sessiontables import read_session

    assert _rows(ROLES / "track" / "focus.csv")[:2] == [["t", "person", "targets"],
                                                         ["0.0000", "Child", "Robot"]]
    got = _analysis(ROLES / "track", tmp_path / "an")
    keys = _keys_of_record(ROLES / "track")
    assert keys == {"Child": ("person_1", "Child"), "Facilitator": ("person_2", "Facilitator")}
    # every cell as before, the person now the key with the role beside it
    for name in ("summary.csv", "confusion.csv", "phases.csv"):
        assert got[name] == _keyed(_rows(ROLES / "expected" / name), keys), name
    assert got["study.csv"] == _rows(ROLES / "expected" / "study.csv")
    for role, (key, _) in keys.items():  # the tick tables: named by key and role
        assert got[f"track_{key}_{role}_ticks.csv"] == _rows(
            ROLES / "expected" / f"track_{role}_ticks.csv"), role
    assert sorted(n for n in got if n.endswith("_ticks.csv")) == [
        "track_person_1_Child_ticks.csv", "track_person_2_Facilitator_ticks.csv"]
    summary = {r[1]: r for r in got["summary.csv"][1:]}
    assert summary["person_1"][2:5] == ["Child", "99.375", "98.125"]  # the role's tier
    (tmp_path / "demo.mp4").write_bytes(b"")  # the video the ELAN file links to
    assert main(["export-elan", str(ROLES / "track"), "--config", str(ROLES / "config.toml"),
                 "--video", str(tmp_path / "demo.mp4"), "--out", str(tmp_path / "x.eaf")]) == 0
    assert _tiers(tmp_path / "x.eaf") == _tiers(ROLES / "expected" / "export.eaf")
    capsys.readouterr()
    assert main(["evaluate-focus", str(ROLES / "track" / "focus.csv"),
                 str(ROLES / "track" / "coding.eaf"), "--config", str(ROLES / "config.toml"),
                 "--tier", "Gaze child", "--person", "Child"]) == 0
    assert capsys.readouterr().out == (ROLES / "expected" / "evaluate_focus_child.txt"
                                       ).read_text()
    tables = read_session(ROLES / "track")
    assert tables.roles == {"person_1": "Child", "person_2": "Facilitator"}
    for df in (tables.focus, tables.withmeness, tables.probabilities):
        assert set(df["person"]) == set(tables.poses["person"]) == {"person_1", "person_2"}
        assert list(df.columns[:3]) == ["t", "person", "role"]
    child = tables.person("Child")
    assert child.equals(tables.person("person_1")) and len(child) == 240
    assert set(child["role"]) == {"Child"}


def _seated_pose_table(path: Path) -> None:
    """The generated two-person video's true head poses as a pose table, 10 frames/s; the
    Facilitator (person 2) sits 0.5 m right of their seat until 2 s, then in it."""
    import numpy as np

    from withme.io.posecsv import PoseCsvWriter
    from withme.pose.types import HeadPose
    from withme.synthetic.session import two_person_video

    video = two_person_video(fps=10.0)
    ids = {"Child": 1, "Facilitator": 2}
    with PoseCsvWriter(path, persons=True) as out:
        for k in range(video.n):
            t = k / video.fps
            poses, persons = [], []
            for name, (r, sellion) in video.truth[k].items():
                where = np.asarray(sellion, dtype=float).copy()
                if name == "Facilitator" and t < 2.0:
                    where[1] -= 0.5
                poses.append(HeadPose(ids[name], r, where, (0.0, 0.0, 1.0, 1.0),
                                      np.zeros((68, 2)), 1.0))
                persons.append(ids[name])
            out.write("video", k, t, poses, persons)


def test_a_role_session_has_one_person_key_and_a_role_column(tmp_path: Path) -> None:
    """``withme attend`` with a seated scene: pose.csv, focus.csv, withmeness.csv and
    probabilities.csv name the people ``person_1``, ``person_2`` (pandas and polars); the
    ``role`` column says the role from the row where the head first sits in the seat
    (``-`` before); and analyze and export-elan give, from the folder, exactly what they give
    from the same tables in the form written before the role column."""
    from withme.io.sessiontables import read_session
    from withme.synthetic.session import TWO_PERSON_PHASES, TWO_PERSON_SCENE

    (tmp_path / "scene.toml").write_text(TWO_PERSON_SCENE)
    with (tmp_path / "phases.csv").open("w", encoding="utf-8") as f:
        f.write("start,end,phase\n" + "".join(f"{a},{b},{p}\n" for a, b, p in TWO_PERSON_PHASES))
    _seated_pose_table(tmp_path / "pose.csv")
    new = tmp_path / "new" / "session"  # (the analysis names a session by its folder)
    assert main(["attend", str(tmp_path / "pose.csv"), "--scene", str(tmp_path / "scene.toml"),
                 "--config", str(ROLES / "config.toml"), "--phases", str(tmp_path / "phases.csv"),
                 "--out", str(new), "--quiet"]) == 0
    shutil.copy(tmp_path / "pose.csv", new / "pose.csv")
    shutil.copy(ROLES / "track" / "coding.eaf", new / "coding.eaf")
    pl = pytest.importorskip("polars")
    for name in ("pose.csv", "focus.csv", "withmeness.csv", "probabilities.csv"):
        _check_table(new / name)
        _check_polars(new / name)
        assert set(pd.read_csv(new / name)["person"]) == {"person_1", "person_2"}, name
        assert set(pl.read_csv(new / name, infer_schema_length=None)["person"]) == {
            "person_1", "person_2"}, name
    focus = pd.read_csv(new / "focus.csv", keep_default_na=False)
    assert list(focus.columns) == ["t", "person", "role", "targets"]
    child, facilitator = (focus[focus["person"] == k] for k in ("person_1", "person_2"))
    assert set(child["role"]) == {"Child"}
    start = facilitator.loc[facilitator["role"] == "Facilitator", "t"].min()
    assert 2.0 <= start < 2.2  # the first frame with the head in the seat
    assert (facilitator.loc[facilitator["t"] < start, "role"] == "-").all()
    assert (facilitator.loc[facilitator["t"] >= start, "role"] == "Facilitator").all()
    assert focus["targets"].str.contains("Facilitator").any()  # a role as a target
    for name in ("withmeness.csv", "probabilities.csv"):
        other = pd.read_csv(new / name, keep_default_na=False)
        assert set(map(tuple, other[["t", "person", "role"]].to_numpy().tolist())) <= set(
            map(tuple, focus[["t", "person", "role"]].to_numpy().tolist())), name
    record = read_session(new).record["persons"]
    assert record["person_1"]["role"] == "Child" and record["person_1"]["role_from"] == 0.0
    assert record["person_2"]["role"] == "Facilitator"
    assert record["person_2"]["role_from"] == start
    # the analyses: the same from the new form as from the old one
    old = tmp_path / "old" / "session"
    old.parent.mkdir()
    _old_form(new, old)
    assert _rows(old / "focus.csv")[0] == ["t", "person", "targets"]
    got, before = _analysis(new, tmp_path / "an_new"), _analysis(old, tmp_path / "an_old")
    assert got == before
    persons = [tuple(r[1:3]) for r in got["summary.csv"][1:]]
    # the unit is (person, role): person_2 before the seat, then as the Facilitator
    assert sorted(persons) == [("person_1", "Child"), ("person_2", "-"),
                               ("person_2", "Facilitator")]
    for name in ("phases.csv", "confusion.csv"):
        assert {tuple(r[1:3]) for r in got[name][1:]} <= set(persons), name
    agreement = {tuple(r[1:3]): r[3] for r in got["summary.csv"][1:]}
    assert agreement["person_1", "Child"] and agreement["person_2", "Facilitator"]  # coded
    assert not agreement["person_2", "-"]  # no coding before the role starts
    assert sorted(n for n in got if n.endswith("_ticks.csv")) == [
        "session_person_1_Child_ticks.csv", "session_person_2_Facilitator_ticks.csv",
        "session_person_2_ticks.csv"]
    (tmp_path / "v.mp4").write_bytes(b"")  # the video the ELAN file links to
    for folder in (new, old):
        assert main(["export-elan", str(folder), "--config", str(ROLES / "config.toml"),
                     "--video", str(tmp_path / "v.mp4"),
                     "--out", str(tmp_path / f"{folder.parent.name}.eaf")]) == 0
    assert _tiers(tmp_path / "new.eaf") == _tiers(tmp_path / "old.eaf")
    tables, old_tables = read_session(new), read_session(old)
    assert tables.roles == {"person_1": "Child", "person_2": "Facilitator"}
    assert tables.person("person_2")["role"].tolist()[0] == "-"
    assert len(tables.person("Facilitator")) < len(tables.person("person_2"))
    # the old form read back: the keys from session.json, the roles in their column
    assert old_tables.focus.equals(tables.focus)


def test_the_session_writer_of_track_writes_the_key_and_the_role_as_attend(
        tmp_path: Path) -> None:
    """The online core (``withme track``'s) through the session writer, on the seated pose
    table: the same rows of focus.csv, withmeness.csv and probabilities.csv as ``withme
    attend`` writes (key, role from the row where it starts, targets, W), and the same
    persons in session.json."""
    import json

    from pipeline.test_attend import _steps
    from withme.data.phases import PhaseFeed
    from withme.io.posetable import read_pose_table
    from withme.io.scenefile import scene_from_toml
    from withme.pipeline.online import OnlineCore
    from withme.pipeline.outputs.session import SessionWriter
    from withme.synthetic.session import (
        TWO_PERSON_PHASES,
        TWO_PERSON_SCENE,
        two_person_config,
    )

    _seated_pose_table(tmp_path / "pose.csv")
    (tmp_path / "scene.toml").write_text(TWO_PERSON_SCENE)
    with (tmp_path / "phases.csv").open("w", encoding="utf-8") as f:
        f.write("start,end,phase\n" + "".join(f"{a},{b},{p}\n" for a, b, p in TWO_PERSON_PHASES))
    attend = tmp_path / "attend"
    config = tmp_path / "config.toml"
    shutil.copy(ROLES / "config.toml", config)
    assert main(["attend", str(tmp_path / "pose.csv"), "--scene", str(tmp_path / "scene.toml"),
                 "--config", str(config), "--phases", str(tmp_path / "phases.csv"),
                 "--out", str(attend), "--quiet"]) == 0
    table = read_pose_table(tmp_path / "pose.csv")
    core = OnlineCore(scene_from_toml(TWO_PERSON_SCENE, "two-person"), two_person_config(),
                      phases=PhaseFeed.from_intervals(list(TWO_PERSON_PHASES)))
    writer = SessionWriter(tmp_path / "track", "video", write_pose=False)
    for frame in _steps(core, table):  # frame by frame, the table's ids, as track's writer
        writer.write(frame)
    writer.close()
    for name in ("focus.csv", "withmeness.csv", "probabilities.csv"):
        got, want = _rows(tmp_path / "track" / name), _rows(attend / name)
        assert got[0] == want[0] and sorted(got[1:]) == sorted(want[1:]), name
    roles = {r[1]: r[2] for r in _rows(tmp_path / "track" / "focus.csv")[1:40]}
    assert roles == {"person_1": "Child", "person_2": "-"}  # not yet in the seat
    persons = json.loads((tmp_path / "track" / "session.json").read_text())["persons"]
    expected = json.loads((attend / "session.json").read_text())["persons"]
    assert {k: {x: v[x] for x in ("name", "role", "role_from")} for k, v in persons.items()} \
        == {k: {x: v[x] for x in ("name", "role", "role_from")} for k, v in expected.items()}
    assert persons["person_2"]["role"] == "Facilitator" and persons["person_2"]["role_from"] == 2
