"""``withme analyze``: its table on stdout, and exit code 2 with a message for a refusal."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from withme.cli import main
from withme.synthetic.session import make_session


def test_analyze_prints_the_table_and_what_it_wrote(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    folder, _ = make_session(tmp_path / "in")
    out = tmp_path / "out"
    assert main(["analyze", str(folder), "--preset", "hri2016", "--out", str(out),
                 "--no-report"]) == 0
    printed = capsys.readouterr().out
    assert printed.splitlines()[0].split()[:4] == ["session", "agree", "%", "kappa"]
    assert "with-me-ness, coding vs robot, across sessions:" in printed
    assert f"wrote {out / 'summary.csv'}, {out / 'study.csv'}" in printed


def test_duplicate_session_names_are_refused(tmp_path: Path) -> None:
    a, _ = make_session(tmp_path / "a", name="s")
    b, _ = make_session(tmp_path / "b", name="s")
    proc = subprocess.run(
        [sys.executable, "-m", "withme", "analyze", str(a), str(b), "--preset", "hri2016",
         "--out", str(tmp_path / "o")], capture_output=True, text=True, check=False)
    assert proc.returncode == 2 and "same name: s" in proc.stderr
