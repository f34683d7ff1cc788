"""The study manifest of ``withme batch``: reading, and every problem reported at once."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from withme.cli import main
from withme.errors import WithmeError
from withme.io.manifest import read_manifest


@pytest.fixture
def files(tmp_path: Path) -> Path:
    (tmp_path / "clips").mkdir()
    (tmp_path / "clips" / "a.mp4").write_bytes(b"not read by the manifest")
    (tmp_path / "clips" / "b.mp4").write_bytes(b"x")
    (tmp_path / "scene.toml").write_text("[targets.Robot]\nposition = [1, 0, 0]\n")
    (tmp_path / "p.csv").write_text("start,end,phase\n0,1,Presentation\n")
    return tmp_path


def test_reads_rows_paths_and_free_columns(files: Path) -> None:
    m = files / "study.csv"
    m.write_text(
        "session,video,scene,preset,phases,participant,condition\n"
        "s1,clips/a.mp4,scene.toml,hri2016,p.csv,P01,robot\n"
        "s2,clips/b.mp4,hri2016,,,P02,tablet\n"
    )
    man = read_manifest(m)
    assert man.free_columns == ("participant", "condition")
    s1, s2 = man.sessions
    assert s1.video == files / "clips" / "a.mp4" and s1.scene == files / "scene.toml"
    assert s1.preset == "hri2016" and s1.phases == files / "p.csv"
    assert s2.scene == "hri2016" and s2.preset is None and s2.phases is None
    assert s2.extra == {"participant": "P02", "condition": "tablet"}
    assert s1.where.endswith("study.csv:2")


def test_toml_form(files: Path) -> None:
    m = files / "study.toml"
    m.write_text(
        '[[session]]\nsession = "s1"\nvideo = "clips/a.mp4"\nscene = "hri2016"\nage = 7\n'
        '[[session]]\nsession = "s2"\nvideo = "clips/b.mp4"\nscene = "scene.toml"\n'
    )
    man = read_manifest(m)
    assert [s.name for s in man.sessions] == ["s1", "s2"]
    assert man.free_columns == ("age",)
    assert man.sessions[0].extra == {"age": "7"} and man.sessions[1].extra == {"age": ""}


def test_missing_columns(files: Path) -> None:
    m = files / "study.csv"
    m.write_text("name,video\ns1,clips/a.mp4\n")
    with pytest.raises(WithmeError, match=r"study.csv:1: 3 problems:\n  missing column 'session'"
                       r"\n  missing column 'scene'\n  the columns are: name, video"):
        read_manifest(m)


def test_every_problem_at_once(files: Path) -> None:
    m = files / "study.csv"
    m.write_text(
        "session,video,scene,preset,config,coding,fps\n"
        "s1,clips/a.mp4,hri2016,,,,\n"
        "S1,clips/b.mp4,hri2016,,,,\n"          # duplicate, ignoring case
        "s3,clips/missing.mp4,hri2016,,,,\n"    # no such video
        "s4,clips/a.mp4,nowhere.toml,,,,\n"     # neither a file nor a built-in scene
        "s5,clips/a.mp4,hri2016,hri2017,,,\n"   # unknown preset
        "s6,clips/a.mp4,hri2016,hri2016,p.csv,,\n"  # preset and config
        "s7,clips/a.mp4,hri2016,,,c.eaf,\n"     # no such coding
        "a/b,clips/a.mp4,hri2016,,,,0\n"        # bad name, bad fps
        "s9,clips/a.mp4\n"                      # short row
    )
    with pytest.raises(WithmeError) as info:
        read_manifest(m)
    text = str(info.value)
    assert "9 problems" in text
    for expected in (
        "study.csv:3: duplicate session name 'S1' (first at",
        "study.csv:4: video 'clips/missing.mp4'",
        "study.csv:5: scene 'nowhere.toml'",
        "study.csv:6: unknown preset 'hri2017'",
        "study.csv:7: give 'preset' or 'config', not both",
        "study.csv:8: coding 'c.eaf'",
        "study.csv:9: session name 'a/b' cannot be a folder name",
        "study.csv:9: 'fps' must be a number above 0",
        "study.csv:10: expected 7 fields, got 2",
    ):
        assert expected in text


def test_cli_reports_manifest_problems_before_work(files: Path, capsys: pytest.CaptureFixture[str]
                                                   ) -> None:
    m = files / "study.csv"
    m.write_text("session,video,scene\ns1,clips/none.mp4,hri2016\n")
    out = files / "out"
    assert main(["batch", str(m), "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "error: Manifest" in err and "clips/none.mp4" in err and "does not exist" in err
    assert not out.exists()  # no work started


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs named pipes")
def test_a_pipe_as_video_is_refused_before_work(files: Path) -> None:
    """A named pipe that nobody writes, given as a session's video: the batch hashed its
    inputs whole before any work, and hung there for ever; now the manifest check names it
    (a real ``withme batch`` process, bounded by a timeout)."""
    os.mkfifo(files / "clips" / "pipe.mp4")
    m = files / "study.csv"
    m.write_text("session,video,scene\ns1,clips/pipe.mp4,hri2016\ns2,clips/a.mp4,hri2016\n")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    done = subprocess.run([sys.executable, "-m", "withme", "batch", str(m), "--out",
                           str(files / "out"), "--quiet"], capture_output=True, text=True,
                          timeout=120, env=env)
    assert done.returncode == 2, done.stderr
    assert "clips/pipe.mp4" in done.stderr and "neither a file nor a folder" in done.stderr
    assert "Traceback" not in done.stderr and not (files / "out").exists()


def test_a_home_of_a_user_that_does_not_exist_is_a_problem_named(files: Path) -> None:
    """``~nobody-here/v.mp4`` (a fuzz finding, seed 484586332: pathlib raised RuntimeError
    "Could not determine home directory") is one of the manifest's problems, as a video and
    as a scene."""
    m = files / "study.csv"
    m.write_text("session,video,scene\ns1,~no-such-user-x/v.mp4,hri2016\n"
                 "s2,clips/a.mp4,~no-such-user-x/scene.toml\n")
    with pytest.raises(WithmeError) as err:
        read_manifest(m)
    text = str(err.value)
    assert "study.csv:2: video '~no-such-user-x/v.mp4': no such user for '~'" in text
    assert "study.csv:3: scene '~no-such-user-x/scene.toml': no such user for '~'" in text


def test_empty_manifest(files: Path) -> None:
    (files / "e.csv").write_text("")
    with pytest.raises(WithmeError, match="the manifest is empty"):
        read_manifest(files / "e.csv")
    (files / "h.csv").write_text("session,video,scene\n")
    with pytest.raises(WithmeError, match="has a header but no session"):
        read_manifest(files / "h.csv")


@pytest.mark.parametrize("column", ["role", "person", "kappa", "sliding_r", "status"])
def test_a_free_column_named_like_a_column_of_the_tables_is_refused(
    files: Path, capsys: pytest.CaptureFixture[str], column: str
) -> None:
    """summary.csv has session, person, role and the measures, the report's Batch table a
    status: a free column of one of those names was copied in as a second column of that
    name (two 'role' columns: which one is the analysis's?)."""
    m = files / "study.csv"
    m.write_text(f"session,video,scene,{column},condition\ns1,clips/a.mp4,hri2016,x,robot\n")
    with pytest.raises(WithmeError, match=rf"study.csv:1: the free column '{column}' would "
                                          r"duplicate a column of the batch's tables \(summary"
                                          rf".*rename it \(e.g. 'participant_{column}'\)"):
        read_manifest(m)
    out = files / "out"
    assert main(["batch", str(m), "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert f"error: {m}:1: the free column '{column}'" in err and "Traceback" not in err
    assert not out.exists()  # refused before any work


def test_free_columns_that_collide_are_named_together_in_toml_too(files: Path) -> None:
    m = files / "study.toml"
    m.write_text('[[session]]\nsession = "s1"\nvideo = "clips/a.mp4"\nscene = "hri2016"\n'
                 'person = "P01"\nage = 7\nrole = "child"\n')
    with pytest.raises(WithmeError, match=r"study.toml: the free columns 'person', 'role' would "
                                          r"duplicate .*rename them"):
        read_manifest(m)
    # a name that only looks alike is a column of its own
    m.write_text('[[session]]\nsession = "s1"\nvideo = "clips/a.mp4"\nscene = "hri2016"\n'
                 'participant_role = "child"\nRole = "x"\n')
    assert read_manifest(m).free_columns == ("participant_role", "Role")
