"""withme agree (two coders) and the BORIS reader: known answers and clear errors."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from withme.cli import main
from withme.data.config import StudyConfig
from withme.errors import WithmeError
from withme.io.boris import read_boris
from withme.io.elan import write_elan

TOML = """name = "two-coders"
[targets]
A = ["a"]
B = ["b"]
[phases]
p = ["A"]
q = ["B"]
"""


@pytest.fixture
def config_path(tmp_path: Path) -> Path:
    p = tmp_path / "study.toml"
    p.write_text(TOML, encoding="utf-8")
    return p


def rows_of(out: Path) -> dict[tuple[str, str], dict[str, str]]:
    with (out / "agreement.csv").open(encoding="utf-8") as f:
        return {(r["scope"], r["name"]): r for r in csv.DictReader(f)}


def run_agree(a: Path, b: Path, config: Path, out: Path, *extra: str) -> int:
    return main(["agree", str(a), str(b), "--config", str(config), "--out", str(out), "--quiet",
                 *extra])


def test_identical_codings_agree_perfectly(tmp_path: Path, config_path: Path) -> None:
    tiers = {"Attention focus": [(0.0, 4.0, "a"), (4.0, 10.0, "b")],
             "Robot state": [(0.0, 5.0, "p"), (5.0, 10.0, "q")]}
    a = write_elan(tmp_path / "a.eaf", tiers)
    b = write_elan(tmp_path / "b.eaf", tiers)
    assert run_agree(a, b, config_path, tmp_path / "out") == 0
    rows = rows_of(tmp_path / "out")
    assert rows[("all", "all")] == {"scope": "all", "name": "all", "ticks": "100",
                                    "agreement_pct": "100", "kappa": "1", "alpha": "1"}
    assert rows[("phase", "p")]["ticks"] == "50" and rows[("phase", "q")]["kappa"] == "1"
    assert (tmp_path / "out" / "agreement.png").stat().st_size > 1000
    assert (tmp_path / "out" / "agreement.svg").exists()


def test_agree_without_matplotlib_names_the_extra(
    tmp_path: Path, config_path: Path, capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """matplotlib (its figure) is in the `plots` extra: without it, one line naming the
    extra, exit status 2, and nothing written."""
    import importlib.util

    tiers = {"Attention focus": [(0.0, 4.0, "a"), (4.0, 10.0, "b")]}
    a = write_elan(tmp_path / "a.eaf", tiers)
    b = write_elan(tmp_path / "b.eaf", tiers)
    real = importlib.util.find_spec

    def find_spec(name: str, *args: object) -> object:
        return None if name == "matplotlib" else real(name, *args)  # type: ignore[arg-type]

    monkeypatch.setattr(importlib.util, "find_spec", find_spec)
    assert run_agree(a, b, config_path, tmp_path / "out") == 2
    err = capsys.readouterr().err
    assert "'matplotlib'" in err and "pip install 'withme[plots]'" in err
    assert not (tmp_path / "out").exists()


def test_two_tiers_of_one_file_by_hand(tmp_path: Path, config_path: Path) -> None:
    # 10 s = 100 ticks: A codes a 0-5, b 5-10; B codes a 0-4, b 4-9, other 9-10.
    f = write_elan(tmp_path / "s.eaf", {
        "coder 1": [(0.0, 5.0, "a"), (5.0, 10.0, "b")],
        "coder 2": [(0.0, 4.0, "a"), (4.0, 9.0, "b"), (9.0, 10.0, "other")],
    })
    assert run_agree(f, f, config_path, tmp_path / "out", "--tier-a", "coder 1",
                     "--tier-b", "coder 2") == 0
    row = rows_of(tmp_path / "out")[("all", "all")]
    # confusion (rows A: a, b; cols B: a, b, other) = [[40, 10, 0], [0, 40, 10]]
    # p_o = 0.8; p_e = (50*40 + 50*50 + 0*10) / 100^2 = 0.45; kappa = 0.35 / 0.55
    assert float(row["agreement_pct"]) == pytest.approx(80.0)
    assert float(row["kappa"]) == pytest.approx(0.35 / 0.55, abs=1e-5)
    # coincidences: a: 2*40 + 10 = 90, b: 10 + 2*40 + 10 = 100, other: 10; n = 200,
    # D_o = 40/200, D_e = (200^2 - (90^2 + 100^2 + 10^2)) / (200 * 199)
    d_e = (200**2 - (90**2 + 100**2 + 10**2)) / (200 * 199)
    assert float(row["alpha"]) == pytest.approx(1 - 0.2 / d_e, abs=1e-5)


def test_agree_errors(
    tmp_path: Path, config_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    a = write_elan(tmp_path / "a.eaf", {"Attention focus": [(0.0, 100.0, "a")]})
    short = write_elan(tmp_path / "b.eaf", {"Attention focus": [(0.0, 30.0, "a")]})
    assert run_agree(a, short, config_path, tmp_path / "out") == 2
    err = capsys.readouterr().err
    assert "do not cover the same time" in err and "covers 0.0-30.0 s (30.0 %" in err
    assert run_agree(a, a, config_path, tmp_path / "out", "--tier-b", "Gaze") == 2
    assert "no tier named 'Gaze'" in capsys.readouterr().err
    assert run_agree(a, a, config_path, tmp_path / "out") == 2
    assert "coder A and coder B are the same tier" in capsys.readouterr().err


BORIS = (
    "Observation id,Observation date,Description,Media file,Total length,FPS,Subject,"
    "Behavior,Behavioral category,Modifiers,Behavior type,Time,Comment\n"
    """obs1,2024-01-01,,v.mp4,10,25,Child,a,gaze,,START,0.0,
obs1,2024-01-01,,v.mp4,10,25,Child,a,gaze,,STOP,4.0,
obs1,2024-01-01,,v.mp4,10,25,Child,b,gaze,,START,4.0,
obs1,2024-01-01,,v.mp4,10,25,Child,smile,face,,POINT,5.0,
obs1,2024-01-01,,v.mp4,10,25,Child,b,gaze,,STOP,10.0,
"""
)


def test_boris_export_reads_as_a_coding(tmp_path: Path, config_path: Path) -> None:
    p = tmp_path / "s.boris.csv"
    p.write_text(BORIS, encoding="utf-8")
    assert read_boris(p) == {"Child": [(0.0, 4.0, "a"), (4.0, 10.0, "b")]}
    e = write_elan(tmp_path / "a.eaf", {"Attention focus": [(0.0, 4.0, "a"), (4.0, 10.0, "b")]})
    assert run_agree(e, p, config_path, tmp_path / "out") == 0
    assert rows_of(tmp_path / "out")[("all", "all")]["kappa"] == "1"


def test_boris_errors(tmp_path: Path, abc_config: StudyConfig) -> None:
    lines = BORIS.splitlines()
    p = tmp_path / "bad.boris.csv"
    # drop the first STOP: an unpaired START (and a START of 'a' never stopped)
    p.write_text("\n".join([lines[0], lines[1], lines[3], lines[5]]) + "\n", encoding="utf-8")
    with pytest.raises(WithmeError, match=r"bad.boris.csv:2: START of 'a' \(Child\) at 0.0 s "
                                          r"has no STOP"):
        read_boris(p)
    p.write_text("\n".join([lines[0], lines[2]]) + "\n", encoding="utf-8")
    with pytest.raises(WithmeError, match=r"bad.boris.csv:2: STOP of 'a' \(Child\) at 4.0 s "
                                          "without a START"):
        read_boris(p)
    p.write_text("Time,Subject\n1,x\n", encoding="utf-8")
    with pytest.raises(WithmeError, match="not a BORIS tabular event export"):
        read_boris(p)


@pytest.mark.parametrize("time", ["1e308", "1e7", "604800.5", "-1", "inf", "nan"])
def test_a_boris_time_beyond_a_session_is_refused_with_its_line(
    tmp_path: Path, config_path: Path, capsys: pytest.CaptureFixture[str], time: str
) -> None:
    """A STOP at 1e308 s (or anything beyond the 7 days every reader accepts) was read as a
    look lasting to the session's end; now the file and the line are named, exit 2."""
    p = tmp_path / "c.boris.csv"
    p.write_text(f"Time,Subject,Behavior,Status\n0,Child,a,START\n{time},Child,a,STOP\n",
                 encoding="utf-8")
    with pytest.raises(WithmeError, match=r"c\.boris\.csv:3: time .* (beyond 604800 s|is not a "
                                          r"time in seconds)"):
        read_boris(p)
    e = write_elan(tmp_path / "a.eaf", {"Attention focus": [(0.0, 4.0, "a")]})
    assert run_agree(e, p, config_path, tmp_path / "out") == 2
    err = capsys.readouterr().err
    assert "c.boris.csv:3: time" in err and "Traceback" not in err
    assert "has no STOP" not in err  # one problem: the bad time, not its START again
    # a bad START time: its STOP is not reported as a STOP without a START
    p.write_text(f"Time,Subject,Behavior,Status\n{time},Child,a,START\n4,Child,a,STOP\n",
                 encoding="utf-8")
    with pytest.raises(WithmeError) as caught:
        read_boris(p)
    assert "c.boris.csv:2: time" in str(caught.value)
    assert "without a START" not in str(caught.value)


def test_a_boris_time_of_exactly_seven_days_is_read(tmp_path: Path) -> None:
    p = tmp_path / "c.boris.csv"
    p.write_text("Time,Subject,Behavior,Status\n0,Child,a,START\n604800,Child,a,STOP\n",
                 encoding="utf-8")
    assert read_boris(p) == {"Child": [(0.0, 604800.0, "a")]}
