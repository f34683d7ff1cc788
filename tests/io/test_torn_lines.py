"""Logs written row by row, cut off by a kill: a half-written last line is left out with a
warning naming the file and the line, never read as data; ``session.json`` says the run did
not end from its start until its end (and ``killed`` once the next run finds it so)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

import hardening as h
from withme.data.config import StudyConfig
from withme.errors import WithmeWarning
from withme.io.lock import LOCK_NAME
from withme.io.tracklogs import drop_torn_line, run_ended

CONFIG = StudyConfig(name="t", targets=("Robot", "Tablet"),
                     aliases={"Robot": ("robot",), "Tablet": ("tablet",)})

FOCUS = "t,person,targets\n" + "".join(f"{i / 10:.4f},person_1,robot\n" for i in range(30))


def _record(folder: Path, **fields: object) -> None:
    (folder / "session.json").write_text(json.dumps({"withme": "x", **fields}),
                                         encoding="utf-8")


def test_a_short_last_line_without_its_line_end_is_dropped(tmp_path: Path) -> None:
    text = FOCUS + "3.0000,pers"
    with pytest.warns(WithmeWarning, match=r"focus.csv:32: the last line has no line end and "
                                           r"has 2 of the header's 3 cells"):
        assert drop_torn_line(text, tmp_path / "focus.csv") == FOCUS


def test_an_open_quote_is_a_torn_line(tmp_path: Path) -> None:
    with pytest.warns(WithmeWarning, match=r"f.csv:32: .*has 0 of the header's 3 cells"):
        assert drop_torn_line(FOCUS + '3.0000,person_1,"rob', tmp_path / "f.csv") == FOCUS


def test_a_header_that_is_no_csv_line_is_left_to_its_reader(tmp_path: Path) -> None:
    """A header with a cell over the csv module's field limit (a corrupt file, found by the
    fuzz suite, seed 228974317) and no final line end: the torn-line check leaves the text
    as it is (it raised UnboundLocalError), and the pose table's reader names the file."""
    from withme.errors import WithmeError
    from withme.io.posetable import read_pose_table

    text = "source,frame" + "x" * 200_000 + ",t\nv.mp4,0,0.0"
    assert drop_torn_line(text, tmp_path / "pose.csv") == text
    with pytest.raises(WithmeError, match=r"pose\.csv"):
        read_pose_table(h.write(tmp_path / "pose.csv", text))


def test_a_whole_last_line_without_line_end_is_kept(tmp_path: Path) -> None:
    """A hand-made file without a final line end: no record, or a record of a run that
    ended: the line is data."""
    text = FOCUS + "3.0000,person_1,tablet"
    assert drop_torn_line(text, tmp_path / "focus.csv") == text
    _record(tmp_path, ended="2026-01-01T00:00:00+00:00")
    assert drop_torn_line(text, tmp_path / "focus.csv") == text


def test_a_whole_looking_last_line_of_a_run_that_did_not_end_is_dropped(tmp_path: Path) -> None:
    """``3.0000,person_1,rob`` has all its cells, but the run was cut off while writing it
    (``robot`` cut to ``rob``): the record says the run did not end."""
    _record(tmp_path, ended=None, status="running", pid=1)
    assert run_ended(tmp_path) is False
    with pytest.warns(WithmeWarning, match=r"focus.csv:32: .*session.json says its run did "
                                           r"not end"):
        assert drop_torn_line(FOCUS + "3.0000,person_1,rob", tmp_path / "focus.csv") == FOCUS
    assert drop_torn_line(FOCUS, tmp_path / "focus.csv") == FOCUS  # whole: nothing dropped


def test_readers_of_the_track_logs_leave_the_torn_line_out(tmp_path: Path) -> None:
    from withme.io.focuslog import read_person_focus
    from withme.io.focustable import read_focus_table
    from withme.io.posetable import read_pose_table
    from withme.io.sessiontables import read_session
    from withme.web.review import _read_w

    h.write(tmp_path / "focus.csv", FOCUS + "3.0")
    h.write(tmp_path / "withmeness.csv", "t,person,phase,w,w_expected\n0.0000,person_1,-,,\n"
            "0.1000,person_1,-,0.5")
    pose = ("source,frame,t,face,yaw,pitch,roll,x,y,z,quality,person\n"
            "v,0,0.0000,0,1.0,2.0,3.0,0.1,0.2,0.6,0.9,person_1\nv,1,0.1000,0,1.0,2.")
    h.write(tmp_path / "pose.csv", pose)
    with pytest.warns(WithmeWarning, match=r"focus.csv:32: the last line"):
        people = read_person_focus(tmp_path / "focus.csv", CONFIG)
    assert people["person_1"].end == pytest.approx(3.0)  # last whole row at 2.9 s, + a tick
    with pytest.warns(WithmeWarning, match=r"focus.csv:32: the last line"):
        assert len(read_focus_table(tmp_path / "focus.csv")) == 30
    with pytest.warns(WithmeWarning, match=r"pose.csv:3: the last line"):
        assert len(read_pose_table(tmp_path / "pose.csv")) == 1
    with pytest.warns(WithmeWarning, match=r"withmeness.csv:3: the last line"):
        assert _read_w(tmp_path / "withmeness.csv") == {"person_1": [(0.0, None)]}
    with pytest.warns(WithmeWarning, match=r"the last line has no line end"):
        tables = read_session(tmp_path)
    assert len(tables.focus) == 30 and len(tables.withmeness) == 1 and len(tables.poses) == 1


def test_session_json_says_the_run_has_not_ended_until_it_ends(tmp_path: Path) -> None:
    from withme.pipeline.outputs.session import SessionWriter

    out = tmp_path / "out"
    writer = SessionWriter(out, "v.mp4", record={"command": ["withme", "track"]})
    running = json.loads((out / "session.json").read_text(encoding="utf-8"))
    assert running["ended"] is None and running["status"] == "running"
    assert running["pid"] == os.getpid() and running["command"] == ["withme", "track"]
    assert run_ended(out) is False
    writer.close()
    done = json.loads((out / "session.json").read_text(encoding="utf-8"))
    assert done["ended"] and "status" not in done and "pid" not in done
    assert run_ended(out) is True
    assert list(done)[:3] == ["withme", "command", "started"]


def test_the_next_run_marks_the_killed_run_and_analyze_warns(tmp_path: Path) -> None:
    """A folder left by a run that was killed (its lock stale, its record running): the
    next track moves it aside and its record then says ``killed``; analysing the moved
    folder warns that its logs stop where the run was cut off."""
    from withme.io.session import load_people
    from withme.pipeline.outputs.session import lock_session_folder

    out = tmp_path / "s"
    out.mkdir()
    h.write(out / "focus.csv", FOCUS + "3.0000,person_1,rob")
    _record(out, ended=None, status="running", pid=999999999, started="then")
    (out / LOCK_NAME).write_text("999999999\nwithme track dead\n")
    with pytest.warns(WithmeWarning, match="ended without closing this folder"):
        lock = lock_session_folder(out)
    lock.release()
    kept = tmp_path / "s.killed-999999999"
    record = json.loads((kept / "session.json").read_text(encoding="utf-8"))
    assert record["status"] == "killed" and record["ended"] is None
    assert record["started"] == "then" and record["killed_found"]
    with pytest.warns(WithmeWarning) as caught:
        session = load_people(kept, CONFIG)
    said = " ".join(str(w.message) for w in caught)
    assert "focus.csv:32: the last line has no line end" in said
    assert "the run that wrote this folder (pid 999999999) was killed" in said
    assert any("was killed" in note for note in session.notes)
    assert session.robot["person_1"].end == pytest.approx(3.0)
