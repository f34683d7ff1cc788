"""Nothing a researcher coded is dropped or left uncompared without a word.

Each case of the fuzz report, built on the generated HRI 2016-style session: BORIS
subjects matched by role, a second BORIS subject, two roles with a one-person log, a
duplicate tier hidden from a byte search, a duplicate annotation id, a BORIS STOP before
its START, a hole in a robot log, a phases.csv with a missing middle row, an empty coding
tier, a header-only BORIS export; warnings shown with --quiet and repeated in the report.
"""

from __future__ import annotations

import dataclasses
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from withme.data.config import StudyConfig, load_preset
from withme.errors import WithmeError, WithmeWarning
from withme.evaluation.study import analyze_session
from withme.io.boris import read_boris
from withme.io.elan import read_elan
from withme.io.phases import write_phases_csv
from withme.io.session import load_people, load_session
from withme.synthetic.session import KnownAnswer, make_session

FOCUS, PHASES = "Attention focus", "Robot state"


def _preset(**changes: object) -> StudyConfig:
    return dataclasses.replace(load_preset("hri2016"), **changes)  # type: ignore[arg-type]


def _boris_rows(annotations: list[tuple[float, float, str]], subject: str) -> list[str]:
    rows = []
    for start, end, label in annotations:
        rows.append(f"{start:.3f},{subject},{label},START")
        rows.append(f"{end:.3f},{subject},{label},STOP")
    return rows


def _to_boris(folder: Path, subjects: dict[str, list[tuple[float, float, str]]]) -> Path:
    """The ELAN coding of ``folder`` as a BORIS export (phases moved to phases.csv)."""
    eaf = next(folder.glob("*.eaf"))
    data = read_elan(eaf, [PHASES])
    write_phases_csv(folder / "phases.csv", data[PHASES])
    eaf.unlink()
    lines = ["Time,Subject,Behavior,Status"]
    for subject, coded in subjects.items():
        lines += _boris_rows(coded, subject)
    out = folder / "coding.boris.csv"
    out.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return out


def _agreement(folder: Path, config: StudyConfig) -> float:
    result = analyze_session(load_session(folder, config), config, resamples=0)
    return 100 * result.agreement


@pytest.fixture
def session(tmp_path: Path) -> Path:
    return make_session(tmp_path)[0]


def test_boris_subject_is_the_role(session: Path) -> None:
    coding = read_elan(next(session.glob("*.eaf")), [FOCUS])[FOCUS]
    config = _preset(coding_tiers={"Child": FOCUS})
    _to_boris(session, {"Child": coding})
    assert _agreement(session, config) == pytest.approx(KnownAnswer().agreement_pct, abs=0.2)


def test_a_second_boris_subject_is_an_error_or_a_warning(session: Path) -> None:
    coding = read_elan(next(session.glob("*.eaf")), [FOCUS])[FOCUS]
    _to_boris(session, {"Child": coding, "No focal subject": coding[:3]})
    with pytest.raises(WithmeError, match="'Child', 'No focal subject'"):
        load_session(session, load_preset("hri2016"))  # which one codes the child?
    config = _preset(coding_tiers={"Child": FOCUS})
    with pytest.warns(WithmeWarning, match="'No focal subject' is no person"):
        data = load_session(session, config)
    assert data.coding is not None and any("No focal subject" in n for n in data.notes)


def test_two_roles_for_a_one_person_log_warn(session: Path) -> None:
    config = _preset(coding_tiers={"Child": FOCUS, "Teacher": FOCUS})
    with pytest.warns(WithmeWarning, match="'Child', 'Teacher' of \\[tiers.roles\\] are not"):
        load_people(session, config)


@pytest.mark.parametrize("attribute", ["TIER_ID='Attention focus'",
                                       'TIER_ID = "Attention focus"',
                                       'TIER_ID="Attention&#32;focus"',
                                       "TIER_ID='Robot state'"])
def test_a_duplicate_tier_is_found_however_it_is_written(session: Path, attribute: str) -> None:
    eaf = next(session.glob("*.eaf"))
    text = eaf.read_text(encoding="utf-8")
    extra = (f'<TIER LINGUISTIC_TYPE_REF="default-lt" {attribute}><ANNOTATION>'
             '<ALIGNABLE_ANNOTATION ANNOTATION_ID="z1" TIME_SLOT_REF1="ts1" '
             'TIME_SLOT_REF2="ts2"><ANNOTATION_VALUE>other</ANNOTATION_VALUE>'
             '</ALIGNABLE_ANNOTATION></ANNOTATION></TIER>')
    eaf.write_text(text.replace("<LINGUISTIC_TYPE ", extra + "\n<LINGUISTIC_TYPE ", 1),
                   encoding="utf-8")
    name = "Robot state" if "Robot" in attribute else FOCUS
    with pytest.raises(WithmeError, match=f"2 tiers are named '{name}'"):
        load_session(session, load_preset("hri2016"))


def test_a_duplicate_annotation_id_is_an_error(session: Path) -> None:
    eaf = next(session.glob("*.eaf"))
    text = eaf.read_text(encoding="utf-8")
    ids = re.findall(r'ANNOTATION_ID="(a\d+)"', text)
    text = text.replace(f'ANNOTATION_ID="{ids[1]}"', f'ANNOTATION_ID="{ids[0]}"', 1)
    eaf.write_text(text, encoding="utf-8")
    with pytest.raises(WithmeError, match=f"annotation id '{ids[0]}' is used 2 times"):
        load_session(session, load_preset("hri2016"))


def test_boris_stop_before_start_names_both_lines(tmp_path: Path) -> None:
    p = tmp_path / "c.boris.csv"
    p.write_text("Time,Subject,Behavior,Status\n1.0,Child,robot,START\n5.0,Child,robot,STOP\n"
                 "88.90,Child,tablet,START\n8.890,Child,tablet,STOP\n", encoding="utf-8")
    with pytest.raises(WithmeError, match=r"c.boris.csv:5: STOP of 'tablet' \(Child\) at 8.89 "
                                          r"s comes before its START at 88.9 s \(line 4\)"):
        read_boris(p)


@pytest.mark.parametrize("time", ["1_0", "١٠", "nan", "1e400"])
def test_boris_times_are_ascii_decimals(tmp_path: Path, time: str) -> None:
    p = tmp_path / "c.boris.csv"
    p.write_text(f"Time,Subject,Behavior,Status\n{time},Child,robot,START\n"
                 "20,Child,robot,STOP\n", encoding="utf-8")
    with pytest.raises(WithmeError, match=r"c\.boris\.csv:2: time"):
        read_boris(p)


def test_header_only_boris_is_an_error(tmp_path: Path) -> None:
    p = tmp_path / "c.boris.csv"
    p.write_text("Time,Subject,Behavior,Status\n", encoding="utf-8")
    with pytest.raises(WithmeError, match="no START or STOP event"):
        read_boris(p)


def _cut_log(session: Path, start_s: float, end_s: float) -> None:
    log = session / "capturedFoA.csv"
    keep = [ln for ln in log.read_text(encoding="utf-8").splitlines(keepends=True)
            if not start_s <= int(ln.split(":")[0]) * 0.1 < end_s]
    log.write_text("".join(keep), encoding="utf-8")


def test_a_hole_in_the_robot_log_is_not_time_on_nothing(session: Path) -> None:
    config = load_preset("hri2016")
    before = _agreement(session, config)
    _cut_log(session, 200.0, 500.0)
    with pytest.raises(WithmeError, match=r"capturedFoA.csv:\d+-\d+: no line from tick 1999 "
                                          r"to tick 5000 \(300.0 s\)"):
        load_session(session, config)
    partial = dataclasses.replace(config, allow_partial=True)
    with pytest.warns(WithmeWarning, match="left out as unknown"):
        after = _agreement(session, partial)
    # left out, the hole does not drag the agreement down (counted as other it did)
    assert after >= before - 1.0
    bigger = dataclasses.replace(config, max_gap=400.0)
    assert _agreement(session, bigger) < before - 5.0  # as the user asked: other


def test_two_lines_far_apart_are_refused(tmp_path: Path) -> None:
    folder, _ = make_session(tmp_path)
    (folder / "capturedFoA.csv").write_text("0:robot\n10960:robot\n", encoding="utf-8")
    with pytest.raises(WithmeError, match=r"1095.9 s\)"):
        load_session(folder, load_preset("hri2016"))


def test_a_missing_row_of_phases_csv_is_a_coverage_hole(session: Path) -> None:
    eaf = next(session.glob("*.eaf"))
    phases = read_elan(eaf, [PHASES])[PHASES]
    write_phases_csv(session / "phases.csv", phases[:4] + phases[5:])
    with pytest.raises(WithmeError, match=r"phases\.csv has no row from"):
        load_session(session, load_preset("hri2016"))


def test_an_empty_coding_tier_warns_and_the_report_repeats_it(session: Path,
                                                              tmp_path: Path) -> None:
    eaf = next(session.glob("*.eaf"))
    text = eaf.read_text(encoding="utf-8")
    start = text.index(f'TIER_ID="{FOCUS}">')
    end = text.index("</TIER>", start)
    eaf.write_text(text[:start] + f'TIER_ID="{FOCUS}">' + text[end:], encoding="utf-8")
    out = tmp_path / "out"
    done = subprocess.run([sys.executable, "-m", "withme", "analyze", str(session), "--preset",
                           "hri2016", "--out", str(out), "--quiet"], capture_output=True,
                          text=True, env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)},
                          timeout=300)
    assert done.returncode == 0, done.stderr
    err = done.stderr  # --quiet: no table, but the warning all the same
    assert f"warning: {eaf}: the coding tier '{FOCUS}' has no annotation" in err
    html = (out / "report.html").read_text(encoding="utf-8")
    assert "<b>Warning:</b>" in html and "has no annotation" in html
