"""Sessions whose files do not cover the same time; several persons; a second focus tier."""

from __future__ import annotations

import csv
import math
from dataclasses import replace
from pathlib import Path

import pytest

from withme.cli import main
from withme.data.config import load_preset
from withme.errors import WithmeError
from withme.evaluation.study import analyze_session
from withme.io.elan import write_elan
from withme.io.session import load_people, load_session
from withme.synthetic.session import make_session

CFG = load_preset("hri2016")


def test_a_log_cut_to_a_tenth_is_refused_with_what_covers_what(tmp_path: Path) -> None:
    folder, _ = make_session(tmp_path)
    log = folder / "capturedFoA.csv"
    lines = log.read_text().splitlines(keepends=True)
    log.write_text("".join(lines[: len(lines) // 10]))
    with pytest.raises(WithmeError, match=r"(?s)do not cover the same time \(tolerance 10 s.*"
                       r"capturedFoA.csv covers 0.1-59.0 s \(9.7 % of the session's "
                       r"0.1-610.0 s\); left out: 59.0-610.0 s"):
        load_session(folder, CFG)
    # allowed: analysed over the overlap, and the result (and report) says what was left out
    partial = replace(CFG, allow_partial=True)
    result = analyze_session(load_session(folder, partial), partial)
    assert result.notes and "left out" in result.notes[0]
    assert math.isfinite(result.withmeness_robot)


def test_a_short_phase_file_and_a_tiny_log_are_refused(tmp_path: Path) -> None:
    folder, _ = make_session(tmp_path)
    (folder / "phases.csv").write_text("start,end,phase\n10,43,Presentation\n")
    with pytest.raises(WithmeError, match=r"phases.csv covers 10.0-43.0 s \(5.3 % of the "
                       r"session's 0.1-620.0 s\); left out: 43.0-620.0 s"):
        load_session(folder, CFG)
    # time the file says has no phase counts as covered (what withme track writes)
    (folder / "phases.csv").write_text("start,end,phase\n0,10,\n10,43,Presentation\n"
                                       "43,620,\n")
    session = load_session(folder, CFG)
    assert not session.notes
    assert session.phases.phases[session.phases.codes[100]] == "Presentation"
    assert session.phases.codes[99] == session.phases.codes[430] == -1  # no phase
    (folder / "phases.csv").unlink()
    (folder / "capturedFoA.csv").write_text("".join(f"{k}:robot\n" for k in range(151)))
    with pytest.raises(WithmeError, match=r"capturedFoA.csv covers 0.1-15.2 s \(2.5 %"):
        load_session(folder, CFG)


def test_the_report_says_what_was_left_out(tmp_path: Path) -> None:
    folder, _ = make_session(tmp_path / "in")
    log = folder / "capturedFoA.csv"
    log.write_text("".join(log.read_text().splitlines(keepends=True)[:3000]))
    toml = (tmp_path / "partial.toml")
    toml.write_text(Path(__file__).parents[1].joinpath("src/withme/presets/hri2016.toml")
                    .read_text().replace("allow_partial = false", "allow_partial = true"))
    out = tmp_path / "out"
    assert main(["analyze", str(folder), "--config", str(toml), "--out", str(out),
                 "--quiet"]) == 0
    html = (out / "report.html").read_text(encoding="utf-8")
    assert "<b>Partial coverage:</b> capturedFoA.csv covers" in html


def test_two_tiers_named_as_the_focus_tier_are_an_error(tmp_path: Path) -> None:
    folder, _ = make_session(tmp_path)
    eaf = folder / "demo_session.eaf"
    text = eaf.read_text(encoding="utf-8")
    # a second, empty "Attention focus" tier (pympi would keep only one of the two)
    extra = '<TIER LINGUISTIC_TYPE_REF="default-lt" TIER_ID="Attention focus" />'
    eaf.write_text(text.replace("<LINGUISTIC_TYPE ", extra + "\n    <LINGUISTIC_TYPE ", 1),
                   encoding="utf-8")
    with pytest.raises(WithmeError, match="2 tiers are named 'Attention focus'"):
        load_session(folder, CFG)


def test_several_persons_give_one_row_and_one_section_each(tmp_path: Path) -> None:
    folder = tmp_path / "family"
    folder.mkdir()
    rows = ["t,person,targets"]
    for i in range(3000):  # 300 s, 0.1 s frames
        t = i / 10
        rows.append(f"{t:.1f},Child,{'Robot' if i % 100 < 80 else 'Facilitator'}")
        rows.append(f"{t:.1f},Facilitator,{'Facilitator' if i % 2 else 'Robot'}")
    (folder / "focus.csv").write_text("\n".join(rows) + "\n")
    write_elan(folder / "coding.eaf", {
        "Gaze child": [(0.0, 300.0, "robot")],
        "Gaze facilitator": [(0.0, 300.0, "tablet")],
        "Robot state": [(0.0, 300.0, "Presentation")],
    })
    toml = tmp_path / "family.toml"
    toml.write_text(Path(__file__).parents[1].joinpath("src/withme/presets/hri2016.toml")
                    .read_text().replace('phases = "Robot state"      # ELAN tier with the task '
                                         'phases', 'phases = "Robot state"\n\n[tiers.roles]\n'
                                         'Child = "Gaze child"\nFacilitator = "Gaze facilitator"')
                    .replace('Presentation = ["Robot"]', 'Presentation = ["Robot", "Facilitator"]'))
    session = load_people(folder, _config(toml))
    assert session.persons == ("Child", "Facilitator")
    out = tmp_path / "out"
    assert main(["analyze", str(folder), "--config", str(toml), "--out", str(out),
                 "--quiet"]) == 0
    with (out / "summary.csv").open() as f:
        summary = list(csv.DictReader(f))
    assert [(r["session"], r["person"]) for r in summary[:2]] == [("family", "Child"),
                                                                 ("family", "Facilitator")]
    child, facilitator = summary[0], summary[1]
    # the child looks at the robot or the facilitator, both expected
    assert float(child["withmeness_robot_pct"]) == pytest.approx(100.0)
    assert float(child["agreement_pct"]) == pytest.approx(80.0)
    # the facilitator is not her own target: only her glances at the robot count
    assert float(facilitator["withmeness_robot_pct"]) == pytest.approx(50.0, abs=0.1)
    html = (out / "report.html").read_text(encoding="utf-8")
    assert "<summary>family — Child</summary>" in html and (
        "<summary>family — Facilitator</summary>" in html)
    assert (out / "sessions" / "family_Child_ticks.csv").exists()


def _config(path: Path):  # type: ignore[no-untyped-def]
    from withme.io.configfile import read_config

    return read_config(path)
