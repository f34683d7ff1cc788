"""The study analysis stage: session folders -> summary, study, tick tables, record, report."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from withme.data.config import load_preset
from withme.errors import WithmeError
from withme.evaluation.study import SUMMARY_COLUMNS
from withme.pipeline.analyze import analyze_folders
from withme.synthetic.session import make_session


def test_analysis_writes_summary_ticks_and_report(tmp_path: Path) -> None:
    folder, known = make_session(tmp_path / "in")
    out = tmp_path / "out"
    results: list[object] = []
    summary, written = analyze_folders([folder], load_preset("hri2016"), out, progress=False,
                                       results_out=results)
    assert written == [out / "summary.csv", out / "study.csv", out / "report.html",
                       out / "session.json"]
    assert [r.name for r in results] == ["demo_session"]  # type: ignore[attr-defined]
    assert summary.rows["demo_session"]["withmeness_truth_pct"] == pytest.approx(
        known.withmeness_truth_pct)
    with (out / "summary.csv").open() as f:
        rows = list(csv.reader(f))
    assert tuple(rows[0]) == SUMMARY_COLUMNS
    assert [r[0] for r in rows[1:]] == ["demo_session"]
    col = SUMMARY_COLUMNS.index("withmeness_truth_pct")
    assert float(rows[1][col]) == pytest.approx(known.withmeness_truth_pct, abs=1e-4)
    assert rows[1][1:3] == ["person", "-"]  # a robot log: no key, the analysis' name, no role
    with (out / "study.csv").open() as f:
        study = list(csv.reader(f))  # the study's mean and SD: their own table
    assert [r[0] for r in study] == ["statistic", "mean", "sd"]
    assert study[0] == ["statistic", *SUMMARY_COLUMNS[3:]]
    col = study[0].index("withmeness_truth_pct")
    assert float(study[1][col]) == pytest.approx(known.withmeness_truth_pct, abs=1e-4)
    with (out / "sessions" / "demo_session_ticks.csv").open() as f:
        ticks = list(csv.DictReader(f))
    assert len(ticks) == 6200
    assert ticks[150]["phase"] == "Presentation" and ticks[150]["coding"] == "Robot"
    assert (out / "report.html").stat().st_size > 10_000
    assert (out / "phases.csv").is_file() and (out / "confusion.csv").is_file()


def test_without_report_only_the_tables(tmp_path: Path) -> None:
    folder, _ = make_session(tmp_path / "in")
    out = tmp_path / "out"
    _, written = analyze_folders([folder], load_preset("hri2016"), out, report=False,
                                 progress=False)
    assert written == [out / "summary.csv", out / "study.csv", out / "session.json"]
    assert not (out / "report.html").exists() and not (out / "figures").exists()


def test_refusals_come_before_any_work(tmp_path: Path) -> None:
    cfg = load_preset("hri2016")
    a, _ = make_session(tmp_path / "a", name="s")
    b, _ = make_session(tmp_path / "b", name="s")
    with pytest.raises(WithmeError, match="same name: s"):
        analyze_folders([a, b], cfg, tmp_path / "o1", progress=False)
    mean, _ = make_session(tmp_path / "c", name="Mean")
    with pytest.raises(WithmeError, match=r"aggregate row of summary\.csv"):
        analyze_folders([mean], cfg, tmp_path / "o2", progress=False)
    blocked = tmp_path / "o3"
    (blocked / "summary.csv").mkdir(parents=True)  # a folder where the summary goes
    with pytest.raises(WithmeError, match="summary"):
        analyze_folders([a], cfg, blocked, progress=False)
    assert not (tmp_path / "o1").exists() and not (tmp_path / "o2").exists()
    assert sorted(p.name for p in blocked.iterdir()) == ["summary.csv"]
