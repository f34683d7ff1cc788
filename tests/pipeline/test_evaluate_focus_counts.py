"""``evaluate-focus`` counts each coded frame once (cases of the fuzz report: a coding
with every frame twice "compared" 2,134 frames of a 1,067-frame clip; a header-only
coding printed nothing and exited 0)."""

from __future__ import annotations

from pathlib import Path

import pytest
from test_evaluate_focus import write_tables

from withme.cli import main


def test_a_frame_coded_twice_is_an_error_naming_both_lines(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    focus, coding, config = write_tables(tmp_path)
    lines = coding.read_text(encoding="utf-8").splitlines()
    coding.write_text("\n".join([*lines, lines[4]]) + "\n", encoding="utf-8")  # frame 3 again
    assert main(["evaluate-focus", str(focus), str(coding), "--config", str(config)]) == 2
    err = capsys.readouterr().err
    assert f"coding.csv:{len(lines) + 1}: frame 3 of person 1 is coded again (first at line 5)" \
        in err


def test_the_whole_coding_twice_is_not_twice_the_frames(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    focus, coding, config = write_tables(tmp_path)
    lines = coding.read_text(encoding="utf-8").splitlines()
    # the same frames under other frame numbers: they match the same rows of the table
    again = [f"{100 + k}," + line.split(",", 1)[1] for k, line in enumerate(lines[1:])]
    coding.write_text("\n".join([*lines, *again]) + "\n", encoding="utf-8")
    assert main(["evaluate-focus", str(focus), str(coding), "--config", str(config)]) == 2
    assert "matches the same row of focus.csv" in capsys.readouterr().err


def test_a_header_only_coding_is_an_error(tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    focus, coding, config = write_tables(tmp_path)
    coding.write_text("frame,t,person,vfoa\n", encoding="utf-8")
    assert main(["evaluate-focus", str(focus), str(coding), "--config", str(config)]) == 2
    assert "no coded frame" in capsys.readouterr().err
