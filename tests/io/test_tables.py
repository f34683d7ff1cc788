"""Tables that load cleanly: canonical focus cells, explicit other, DataFrames."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from sessions import make_result
from withme.data.timeline import OTHER, UNKNOWN, FocusTimeline
from withme.evaluation.study import MEASURE_COLUMNS, label_of, summarize
from withme.io.tables import write_confusion, write_phases_table, write_summary, write_ticks


def test_focus_cells_are_canonical_and_other_is_explicit() -> None:
    f = FocusTimeline(("A", "B", "C"), np.array([0b101, OTHER, UNKNOWN]))
    assert [label_of(f, int(c)) for c in f.codes] == ["A|C", "other", "?"]
    # a set is one cell whatever order it came in
    assert label_of(f, f.mask(["C", "A"])) == label_of(f, f.mask(["A", "C"])) == "A|C"


def test_tables_load_in_pandas_without_missing_focus(tmp_path: Path) -> None:
    pd = pytest.importorskip("pandas")
    result = make_result("s1")
    ticks = pd.read_csv(write_ticks(tmp_path / "t.csv", result))
    for col in ("robot_raw", "robot", "coding", "expected"):
        assert not ticks[col].isna().any(), col
    assert "other" in set(ticks["robot"])
    frame = result.to_dataframe()
    assert list(frame.columns) == list(ticks.columns)
    assert (frame["robot"] == ticks["robot"]).all()
    summary = summarize([result, make_result("s2")])
    df = summary.to_dataframe()
    assert list(df["session"]) == ["s1", "s2"] and list(df["person"]) == ["person", "person"]
    back = pd.read_csv(write_summary(tmp_path / "summary.csv", summary))
    assert set(MEASURE_COLUMNS) <= set(back.columns)
    assert back.loc[0, "agreement_pct"] == pytest.approx(df.loc[0, "agreement_pct"], rel=1e-5)
    assert back.loc[0, "agreement_pct_lo"] <= back.loc[0, "agreement_pct"]
    assert back.loc[0, "agreement_pct"] <= back.loc[0, "agreement_pct_hi"]


def test_phase_and_confusion_tables(tmp_path: Path) -> None:
    result = make_result("s1")
    with write_phases_table(tmp_path / "p.csv", [result]).open() as f:
        phases = list(csv.DictReader(f))
    assert {r["phase"] for r in phases} == {p.phase for p in result.per_phase}
    with write_confusion(tmp_path / "c.csv", [result]).open() as f:
        cells = list(csv.DictReader(f))
    assert result.coding is not None
    compared = int(np.count_nonzero(result.robot.known & result.coding.known))
    assert sum(int(c["ticks"]) for c in cells) == compared
    agree = sum(int(c["ticks"]) for c in cells if c["robot"] == c["coding"])
    assert agree / compared == pytest.approx(result.agreement)


def test_sliding_series_as_a_dataframe() -> None:
    pytest.importorskip("pandas")
    result = make_result("s1")
    df = result.sliding_robot.to_dataframe()
    assert list(df.columns) == ["t", "t_center", "w"]
    assert len(df) == len(result.sliding_robot)
    np.testing.assert_allclose(df["t_center"] - df["t"], result.sliding_robot.window / 2)
    np.testing.assert_array_equal(df["w"].to_numpy(), result.sliding_robot.w)
