"""Every new error message of the analysis side: configuration keys, sessions, BORIS,
export-elan, agree and the ELAN writer."""

from __future__ import annotations

import warnings
from pathlib import Path

import pytest

from withme.cli import main
from withme.errors import WithmeError, WithmeWarning
from withme.io.boris import read_boris
from withme.io.configfile import read_config
from withme.io.elan import write_elan
from withme.io.session import load_people, load_session
from withme.synthetic.session import make_session

HEAD = ("Observation id,Subject,Behavior,Behavior type,Time\n")


def put(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[coverage]\ntolerance = -1\n", r"'coverage.tolerance' must be >= 0 seconds, got -1"),
        ("[coverage]\ntolerance = true\n", r"'coverage.tolerance' must be >= 0 seconds"),
        ("[coverage]\nallow_partial = 1\n", r"'coverage.allow_partial' must be true or false"),
        ("[tiers]\nroles = 3\n", r"\[tiers.roles\] must be a table of role = tier"),
        ('[tiers.roles]\nChild = ""\n', r"'tiers.roles.Child' must be a tier name"),
    ],
)
def test_new_configuration_keys_are_checked(tmp_path: Path, text: str, message: str) -> None:
    p = put(tmp_path / "c.toml", "[targets]\nA = []\n" + text)
    with pytest.raises(WithmeError, match=message):
        read_config(p)


def test_session_errors_of_the_person_axis(tmp_path: Path) -> None:
    from withme.data.config import load_preset

    cfg = load_preset("hri2016")
    folder, _ = make_session(tmp_path)
    put(folder / "x.boris.csv", HEAD + "o,Child,robot,START,0\no,Child,robot,STOP,1\n")
    with pytest.raises(WithmeError, match=r"both an ELAN coding .* and a BORIS export"):
        load_session(folder, cfg)
    two = tmp_path / "two"
    two.mkdir()
    put(two / "focus.csv", "t,person,targets\n0,a,Robot\n0,b,Tablet\n5,a,Robot\n5,b,Robot\n")
    put(two / "phases.csv", "start,end,phase\n0,5,Presentation\n")
    write_elan(two / "c.eaf", {"Attention focus": [(0.0, 5.0, "robot")]})
    with pytest.warns(WithmeWarning, match=r"holds 2 persons \(a, b\) and the configuration "
                                           r"maps no coding tier"):
        session = load_people(two, cfg)
    assert session.coding == {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(WithmeError, match=r"holds 2 persons .* read it with load_people"):
            load_session(two, cfg)


def test_boris_format_errors(tmp_path: Path) -> None:
    with pytest.raises(WithmeError, match=r"b.csv:1: no 'Status' \(or 'Behavior type'\)"):
        read_boris(put(tmp_path / "b.csv", "Time,Subject,Behavior\n1,x,y\n"))
    text = HEAD + ("o,C,a,START,x\n"           # 2: not a time
                   "o,C,a,START,1\n"           # 3
                   "o,C,a,START,2\n"           # 4: START again before the STOP
                   "o,C,a,STOP,3\n"            # 5
                   "o,C,b,START,2.5\n"         # 6: overlaps a [1, 3)
                   "o,C,b,STOP,4\n"            # 7
                   "o,C,a,MAYBE,5\n"           # 8
                   "o,C\n")                    # 9: short row
    with pytest.raises(WithmeError, match=r"(?s)5 problems.*b.csv:2: time 'x' is not a time.*"
                       r"b.csv:4: START of 'a' \(C\) at 2.0 s, but the START at line 3 has no "
                       r"STOP yet.*b.csv:6: 'b' \(C\) from 2.5 s overlaps 'a'.*b.csv:8: expected "
                       r"START, STOP or POINT in 'Behavior type', got 'MAYBE'.*b.csv:9: expected 5 "
                       r"fields, got 2"):
        read_boris(put(tmp_path / "b.csv", text))


def test_export_and_agree_path_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    folder, _ = make_session(tmp_path / "in")
    video = put(tmp_path / "v.mp4", "x")
    base = ["export-elan", str(folder), "--preset", "hri2016", "--video", str(video), "--out"]
    (tmp_path / "dir.eaf").mkdir()
    assert main([*base, str(tmp_path / "dir.eaf"), "--force"]) == 2
    assert "exists and is not a file" in capsys.readouterr().err
    assert main([*base, str(tmp_path / "no" / "s.eaf")]) == 0  # its folder is made
    assert (tmp_path / "no" / "s.eaf").read_text(encoding="utf-8").rstrip().endswith(
        "</ANNOTATION_DOCUMENT>")
    capsys.readouterr()
    boris = put(tmp_path / "c.boris.csv", HEAD + "o,A,robot,START,0\no,A,robot,STOP,600\n"
                "o,B,robot,START,0\no,B,robot,STOP,600\n")
    eaf = folder / "demo_session.eaf"
    assert main(["agree", str(eaf), str(boris), "--preset", "hri2016", "--tier-b", "Z",
                 "--out", str(tmp_path / "o")]) == 2
    assert "no subject 'Z'; the export has 'A', 'B'" in capsys.readouterr().err
    empty = write_elan(tmp_path / "e.eaf", {"Attention focus": []})
    assert main(["agree", str(eaf), str(empty), "--preset", "hri2016", "--out",
                 str(tmp_path / "o")]) == 2
    assert "no annotation to compare" in capsys.readouterr().err


def test_elan_writer_errors(tmp_path: Path) -> None:
    with pytest.raises(WithmeError, match=r"(?s)annotations must end after they start.*tier 'T': "
                                          r"annotation 'x' \[2.0, 1.0\) s"):
        write_elan(tmp_path / "a.eaf", {"T": [(2.0, 1.0, "x")]})
    (tmp_path / "d.eaf").mkdir()
    with pytest.raises(WithmeError, match=r"d.eaf: cannot write the ELAN file"):
        write_elan(tmp_path / "d.eaf", {"T": [(0.0, 1.0, "x")]})
