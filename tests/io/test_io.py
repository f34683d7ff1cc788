"""Readers and writers: a round trip for every format, and one test per error message."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from withme.data.config import StudyConfig
from withme.data.timeline import OTHER, UNKNOWN, FocusTimeline
from withme.errors import WithmeError, WithmeWarning
from withme.io.elan import read_elan, write_elan
from withme.io.focuslog import FocusLogWriter, read_focus_log, write_focus_log
from withme.io.phases import read_phase_rows, read_phases_csv, write_phases_csv
from withme.io.robotlog import read_robot_log, write_robot_log

A, B, C = 1, 2, 4


def put(tmp_path: Path, name: str, text: str) -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


# -- robot log -------------------------------------------------------------------------------
def test_robot_log_missing_ticks_are_other_and_lost_is_unknown(
    tmp_path: Path, abc_config: StudyConfig
) -> None:
    p = put(tmp_path, "log.csv", "0:a\n1:alpha\n3:B\n4:lost\n6:other\n6:other\n")
    focus = read_robot_log(p, abc_config)
    assert focus.codes.tolist() == [A, A, OTHER, B, UNKNOWN, OTHER, OTHER]
    assert focus.dt == 0.1 and focus.start == 0.0


def test_robot_log_stamped_at_tick_end_lands_one_tick_later(
    tmp_path: Path, abc_config: StudyConfig
) -> None:
    from dataclasses import replace

    cfg = replace(abc_config, robot_log_stamp="end", before_first_line="other")
    focus = read_robot_log(put(tmp_path, "log.csv", "0:a\n1:b\n"), cfg)
    assert focus.codes.tolist() == [OTHER, A, B]


@pytest.mark.parametrize(
    ("rule", "stamp", "expected"),
    [
        # the log starts at tick 3: ticks 0-2 (and 3 with the end stamp) precede its first line
        ("unknown", "start", [UNKNOWN, UNKNOWN, UNKNOWN, B, OTHER, A]),
        ("other", "start", [OTHER, OTHER, OTHER, B, OTHER, A]),
        ("first", "start", [B, B, B, B, OTHER, A]),
        ("unknown", "end", [UNKNOWN, UNKNOWN, UNKNOWN, UNKNOWN, B, OTHER, A]),
        ("other", "end", [OTHER, OTHER, OTHER, OTHER, B, OTHER, A]),
        ("first", "end", [B, B, B, B, B, OTHER, A]),
    ],
)
def test_the_time_before_the_first_line_follows_the_rule(
    tmp_path: Path, abc_config: StudyConfig, rule: str, stamp: str, expected: list[int]
) -> None:
    from dataclasses import replace

    cfg = replace(abc_config, robot_log_stamp=stamp, before_first_line=rule)
    focus = read_robot_log(put(tmp_path, "log.csv", "3:b\n5:a\n"), cfg)
    assert focus.codes.tolist() == expected


def test_an_unknown_before_first_line_rule_is_refused(tmp_path: Path) -> None:
    from withme.io.configfile import read_config

    p = put(tmp_path, "c.toml", '[targets]\nA = []\n[files]\nbefore_first_line = "zero"\n')
    with pytest.raises(WithmeError, match=r"'files\.before_first_line' must be one of"):
        read_config(p)


def test_robot_log_round_trip(tmp_path: Path, abc_config: StudyConfig) -> None:
    codes = np.array([A, A, OTHER, C, UNKNOWN, B, OTHER, OTHER, A])
    focus = FocusTimeline(abc_config.targets, codes, 0.1)
    back = read_robot_log(write_robot_log(tmp_path / "log.csv", focus, {UNKNOWN: "lost"}),
                          abc_config)
    np.testing.assert_array_equal(back.codes, codes)


def test_robot_log_errors(tmp_path: Path, abc_config: StudyConfig) -> None:
    with pytest.raises(WithmeError, match="Robot focus log not found"):
        read_robot_log(tmp_path / "nope.csv", abc_config)
    with pytest.raises(WithmeError, match="the robot focus log is empty"):
        read_robot_log(put(tmp_path, "e.csv", "\n\n"), abc_config)
    with pytest.raises(WithmeError, match=r"e.csv:2: expected 'TICK:LABEL'.*'x-y'"):
        read_robot_log(put(tmp_path, "e.csv", "0:a\nx-y\n"), abc_config)
    with pytest.raises(WithmeError, match=r"e.csv:3: tick 1 does not come after tick 5"):
        read_robot_log(put(tmp_path, "e.csv", "0:a\n5:a\n1:b\n"), abc_config)
    with pytest.raises(WithmeError, match=r"e.csv:2: tick 0 does not come after tick 0"):
        read_robot_log(put(tmp_path, "e.csv", "0:a\n0:b\n"), abc_config)
    with pytest.raises(WithmeError, match="tick 0 does not come after") as info:
        read_robot_log(put(tmp_path, "e.csv", "0:a\n0:b\n-3:c\n"), abc_config)
    assert "2 problems" in str(info.value)  # every problem of the file, at once


def test_robot_log_unknown_labels_warn_with_counts_or_fail_when_strict(
    tmp_path: Path, abc_config: StudyConfig
) -> None:
    p = put(tmp_path, "log.csv", "0:a\n1:sofa\n2:sofa\n3:cat\n")
    with pytest.warns(WithmeWarning, match=r"unknown labels.*'cat' x1, first at line 4.*'sofa' x2"):
        focus = read_robot_log(p, abc_config)
    assert focus.codes.tolist() == [A, UNKNOWN, UNKNOWN, UNKNOWN]
    with pytest.raises(WithmeError, match=r"log.csv: unknown labels: 'cat' x1"):
        read_robot_log(p, abc_config, strict=True)


# -- withme focus log ---------------------------------------------------------------------
def test_focus_log_round_trip(tmp_path: Path, abc_config: StudyConfig) -> None:
    codes = np.array([A, A, A | C, OTHER, OTHER, UNKNOWN, B, B, B, C])
    focus = FocusTimeline(abc_config.targets, codes, 0.1)
    back = read_focus_log(write_focus_log(tmp_path / "focus.csv", focus), abc_config)
    np.testing.assert_array_equal(back.codes, codes)


def test_focus_log_format_and_hold(tmp_path: Path, abc_config: StudyConfig) -> None:
    p = put(tmp_path, "f.csv", "t,targets\n0.0,A|b\n0.15,\n0.3,?\n0.4,c\n")
    focus = read_focus_log(p, abc_config)
    assert focus.codes.tolist() == [A | B, A | B, OTHER, UNKNOWN, C]


def test_focus_log_writer_flushes_every_row(tmp_path: Path) -> None:
    p = tmp_path / "focus.csv"
    writer = FocusLogWriter(p)
    writer.write(0.0, ["A", "B"])
    writer.write(0.04, [])
    writer.write(0.08, None)
    # not closed: what a killed process leaves behind must already be on disk
    assert p.read_text().splitlines() == ["t,targets", "0.0000,A|B", "0.0400,other", "0.0800,?"]
    writer.close()


def test_focus_log_errors(tmp_path: Path, abc_config: StudyConfig) -> None:
    with pytest.raises(WithmeError, match="Focus log not found"):
        read_focus_log(tmp_path / "no.csv", abc_config)
    with pytest.raises(WithmeError, match="the focus log is empty"):
        read_focus_log(put(tmp_path, "f.csv", ""), abc_config)
    with pytest.raises(WithmeError,
                       match=r"f.csv:1: expected the header 't,person,role,targets', "
                             r"'t,person,targets' or 't,targets'"):
        read_focus_log(put(tmp_path, "f.csv", "time,focus\n0,A\n"), abc_config)
    with pytest.raises(WithmeError, match=r"f.csv:3: expected 't,targets'"):
        read_focus_log(put(tmp_path, "f.csv", "t,targets\n0,A\nabc,A\n"), abc_config)
    with pytest.raises(WithmeError, match=r"f.csv:3: time 0.5 s comes after 1.0 s"):
        read_focus_log(put(tmp_path, "f.csv", "t,targets\n1.0,A\n0.5,A\n"), abc_config)
    with pytest.raises(WithmeError, match="has a header but no samples"):
        read_focus_log(put(tmp_path, "f.csv", "t,targets\n"), abc_config)
    p = put(tmp_path, "f.csv", "t,targets\n0,A|sofa\n")
    with pytest.warns(WithmeWarning, match=r"'sofa' x1, first at line 2"):
        assert read_focus_log(p, abc_config).codes.tolist() == [UNKNOWN]
    with pytest.raises(WithmeError, match="unknown labels: 'sofa'"):
        read_focus_log(p, abc_config, strict=True)


def test_person_focus_log_gives_one_timeline_per_person(
    tmp_path: Path, abc_config: StudyConfig
) -> None:
    from withme.io.focuslog import read_person_focus

    text = ("t,person,targets\n"
            "0.0,Child,A\n0.0,person_2,B|A\n"
            "0.1,Child,Facilitator\n0.1,person_2,?\n"   # looks at a person: other
            "0.2,Child,person_2\n0.2,person_2,C\n")
    with pytest.warns(WithmeWarning, match="'Facilitator' x1, first at line 4"):
        people = read_person_focus(put(tmp_path, "f.csv", text), abc_config)
    assert list(people) == ["Child", "person_2"]
    assert people["Child"].codes.tolist() == [A, UNKNOWN, OTHER]  # 'Facilitator': unknown name
    assert people["person_2"].codes.tolist() == [A | B, UNKNOWN, C]
    old = read_person_focus(put(tmp_path, "g.csv", "t,targets\n0,A\n0.1,\n"), abc_config)
    assert list(old) == ["person"] and old["person"].codes.tolist() == [A, OTHER]
    with pytest.warns(WithmeWarning), pytest.raises(WithmeError, match="holds 2 persons"):
        read_focus_log(tmp_path / "f.csv", abc_config)


def test_person_focus_log_errors(tmp_path: Path, abc_config: StudyConfig) -> None:
    from withme.io.focuslog import read_person_focus

    text = "t,person,targets\n0.5,Child,A\n0.2,Child,A\n0.1,Parent,A\n0.3,,A\nx,Child,A\n"
    with pytest.raises(WithmeError, match=r"(?s)3 problems.*f.csv:3: time 0.2 s comes after "
                       r"0.5 s for 'Child'.*f.csv:5: expected 't,person,targets'.*f.csv:6:"):
        read_person_focus(put(tmp_path, "f.csv", text), abc_config)


# -- ELAN ------------------------------------------------------------------------------------
def test_elan_round_trip(tmp_path: Path) -> None:
    tiers = {
        "Attention focus": [(0.0, 1.5, "robot"), (1.5, 2.25, "tablet"), (3.0, 4.0, "other")],
        "Robot state": [(0.0, 4.0, "Presentation")],
    }
    path = write_elan(tmp_path / "s.eaf", tiers)
    assert read_elan(path, ["Attention focus", "Robot state"]) == tiers


def test_elan_errors(tmp_path: Path) -> None:
    with pytest.raises(WithmeError, match="ELAN file not found"):
        read_elan(tmp_path / "none.eaf", ["x"])
    with pytest.raises(WithmeError, match="the ELAN file is empty"):
        read_elan(put(tmp_path, "e.eaf", ""), ["x"])
    with pytest.raises(WithmeError, match=r"e\.eaf: not a readable ELAN file"):
        read_elan(put(tmp_path, "e.eaf", "<ANNOTATION_DOCUMENT><oops"), ["x"])
    path = write_elan(tmp_path / "s.eaf", {"Gaze": [(0.0, 1.0, "a")]})
    with pytest.raises(WithmeError, match=r"s.eaf: no tier named 'Focus'; the file has: 'Gaze'"):
        read_elan(path, ["Focus"])
    path = write_elan(tmp_path / "o.eaf", {"Gaze": [(0.0, 2.0, "a"), (1.5, 3.0, "b")]})
    with pytest.raises(WithmeError, match=r"(?s)tier 'Gaze'.*'b' \[1.500, 3.000\) s overlaps 'a'"):
        read_elan(path, ["Gaze"])


def test_reads_a_large_real_elan_file() -> None:
    from conftest import shared_path

    path = shared_path("elan", "sample_3.0.eaf")
    from withme.io.elan import elan_tier_names

    names = elan_tier_names(path)
    assert len(names) == 6
    read: dict[str, int] = {}
    for tier in names:
        try:
            read[tier] = len(read_elan(path, [tier])[tier])
        except WithmeError as exc:  # subdivision tiers without times: said clearly
            assert "not aligned to a time" in str(exc) or "overlaps" in str(exc)
    assert read["text"] == 399 and read["gestures"] == 1197


# -- phases CSV ------------------------------------------------------------------------------
def test_phases_round_trip(tmp_path: Path) -> None:
    phases = [(0.0, 12.5, "Presentation"), (12.5, 30.0, "Writing word")]
    assert read_phases_csv(write_phases_csv(tmp_path / "p.csv", phases)) == phases


def test_rows_without_a_phase_are_known_time_without_a_phase(tmp_path: Path) -> None:
    rows = [(0.0, 12.5, ""), (12.5, 30.0, "Writing word"), (30.0, 31.0, "")]
    path = write_phases_csv(tmp_path / "p.csv", rows)
    assert path.read_text().splitlines()[1] == "0.0000,12.5000,-"
    assert read_phase_rows(path) == rows
    assert read_phases_csv(path) == [(12.5, 30.0, "Writing word")]  # the phases alone
    with pytest.raises(WithmeError, match=r"p.csv:3: phase 'B' starting at 5.0 s overlaps "
                       r"the time without a phase \(line 2, until 10.0 s\)"):
        read_phases_csv(put(tmp_path, "p.csv", "start,end,phase\n0,10,\n5,12,B\n"))
    with pytest.raises(WithmeError, match=r"p.csv:2: the time without a phase ends \(1.0 s\)"):
        read_phase_rows(put(tmp_path, "p.csv", "start,end,phase\n2,1,\n"))
    with pytest.raises(WithmeError, match=r"p.csv:2: expected 'start,end,phase'"):
        read_phase_rows(put(tmp_path, "p.csv", "start,end,phase\n0,1\n"))


def test_phases_errors(tmp_path: Path) -> None:
    with pytest.raises(WithmeError, match="Phase file not found"):
        read_phases_csv(tmp_path / "none.csv")
    with pytest.raises(WithmeError, match="the phase file is empty"):
        read_phases_csv(put(tmp_path, "p.csv", ""))
    with pytest.raises(WithmeError, match=r"p.csv:1: expected the header 'start,end,phase'"):
        read_phases_csv(put(tmp_path, "p.csv", "a,b\n"))
    with pytest.raises(WithmeError, match=r"p.csv:2: expected 'start,end,phase'"):
        read_phases_csv(put(tmp_path, "p.csv", "start,end,phase\n0,x,Talk\n"))
    with pytest.raises(WithmeError, match=r"p.csv:2: phase 'Talk' ends \(1.0 s\) before"):
        read_phases_csv(put(tmp_path, "p.csv", "start,end,phase\n2,1,Talk\n"))
    with pytest.raises(WithmeError, match=r"p.csv:3: phase 'B' starting at 5.0 s overlaps 'A'"):
        read_phases_csv(put(tmp_path, "p.csv", "start,end,phase\n0,10,A\n5,12,B\n"))


def test_no_warning_for_known_labels(tmp_path: Path, abc_config: StudyConfig) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        read_robot_log(put(tmp_path, "log.csv", "0:a\n1:b\n2:c\n"), abc_config)


def test_unknown_names_in_a_focus_log_make_the_sample_unknown(
    tmp_path: Path, abc_config: StudyConfig
) -> None:
    p = put(tmp_path, "f.csv", "t,targets\n0.0,sofa\n0.1,A|sofa\n0.2,A\n")
    with pytest.warns(WithmeWarning, match=r"counted as unknown focus.*'sofa' x2"):
        focus = read_focus_log(p, abc_config)
    assert focus.codes.tolist() == [UNKNOWN, UNKNOWN, A]


def test_times_in_the_wrong_unit_are_refused(tmp_path: Path, abc_config: StudyConfig) -> None:
    log = put(tmp_path, "log.csv", "0:a\n1457000000000:a\n")
    with pytest.raises(WithmeError, match=r"log.csv:2: tick 1457000000000 is .* beyond 604800 s"):
        read_robot_log(log, abc_config)
    focus = put(tmp_path, "f.csv", "t,targets\n0,A\n1e12,A\n")
    with pytest.raises(WithmeError, match=r"f.csv:3: time 1000000000000.0 s is beyond 604800 s"):
        read_focus_log(focus, abc_config)


def test_a_byte_order_mark_is_ignored(tmp_path: Path, abc_config: StudyConfig) -> None:
    from withme.io.session import read_robot_focus

    p = tmp_path / "focus.csv"
    p.write_bytes(b"\xef\xbb\xbft,targets\n0.0,A\n0.1,B\n")
    assert read_robot_focus(p, abc_config).codes.tolist() == [A, B]
    phases = tmp_path / "p.csv"
    phases.write_bytes(b"\xef\xbb\xbfstart,end,phase\n0,1,p\n")
    assert read_phases_csv(phases) == [(0.0, 1.0, "p")]


def test_output_folders_that_cannot_be_made(tmp_path: Path) -> None:
    from withme.io.files import make_folder

    afile = put(tmp_path, "afile", "x")
    with pytest.raises(WithmeError, match=r"afile: the output folder exists and is not a folder"):
        make_folder(afile)
    with pytest.raises(WithmeError, match=r"afile/sub: cannot create the output folder"):
        make_folder(afile / "sub")
    assert make_folder(tmp_path / "a" / "b").is_dir()


def test_a_focus_log_holds_each_sample_for_the_one_hold_time(
    tmp_path: Path, abc_config: StudyConfig
) -> None:
    """A at 0 s, B at 2 s: A holds for MAX_HOLD (0.5 s: ticks 0.0-0.5), then unknown until
    B; both readers' default is the one constant withme.data.timeline.MAX_HOLD."""
    import withme.data.timeline
    from withme.io import focuslog

    log = put(tmp_path, "f.csv", "t,targets\n0.0,A\n2.0,B\n")
    codes = read_focus_log(log, abc_config).codes.tolist()
    assert codes == [A] * 6 + [UNKNOWN] * 14 + [B]
    assert focuslog.read_focus_log.__defaults__ == (withme.data.timeline.MAX_HOLD, False)
    assert focuslog.read_person_focus.__defaults__[0] is withme.data.timeline.MAX_HOLD  # type: ignore[index]
    assert read_focus_log(log, abc_config, max_hold=1.0).codes.tolist() == [A] * 11 + [
        UNKNOWN] * 9 + [B]


@pytest.mark.parametrize("reader", ["manifest", "boris", "focus table", "coding"])
def test_a_row_the_csv_module_refuses_is_an_error_with_its_line(
    tmp_path: Path, reader: str
) -> None:
    """A field over the csv module's size limit (131072 characters), and on Python 3.10 a
    NUL character, made these readers raise csv.Error (a traceback); now file:line."""
    import sys

    from withme.io.boris import read_boris
    from withme.io.focustable import read_focus_table, read_frame_coding
    from withme.io.manifest import read_manifest

    header, read = {
        "manifest": ("session,robot_log", read_manifest),
        "boris": ("Time,Subject,Behavior,Status", read_boris),
        "focus table": ("t,targets", read_focus_table),
        "coding": ("frame,t,person,vfoa", read_frame_coding),
    }[reader]
    path = tmp_path / "table.csv"
    path.write_text(f"{header}\n1,a\n\"{'x' * 200_000}\",b\n", encoding="utf-8")
    with pytest.raises(WithmeError, match=r"table\.csv:3: not a readable CSV row \(field "
                       r"larger than field limit"):
        read(path)
    if sys.version_info < (3, 11):  # 3.11's csv module reads a NUL like any character
        path.write_text(f"{header}\n1,a\x00b\n", encoding="utf-8")
        with pytest.raises(WithmeError, match=r"table\.csv:2: not a readable CSV row \(line "
                           "contains NUL"):
            read(path)
