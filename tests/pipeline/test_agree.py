"""Two codings compared from their files: the rows, the table and the figure written."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from withme.data.config import StudyConfig
from withme.errors import WithmeError
from withme.io.elan import write_elan
from withme.pipeline.agree import agree

CONFIG = StudyConfig(name="two-coders", targets=("A", "B"),
                     aliases={"A": ("a",), "B": ("b",)},
                     phases={"p": ("A",), "q": ("B",)})


def test_two_tiers_give_the_rows_the_table_and_the_figure(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    # 10 s = 100 ticks: coder 1 a 0-5, b 5-10; coder 2 a 0-4, b 4-9, other 9-10
    f = write_elan(tmp_path / "s.eaf", {
        "coder 1": [(0.0, 5.0, "a"), (5.0, 10.0, "b")],
        "coder 2": [(0.0, 4.0, "a"), (4.0, 9.0, "b"), (9.0, 10.0, "other")],
        "Robot state": [(0.0, 5.0, "p"), (5.0, 10.0, "q")],
    })
    out = tmp_path / "out"
    rows, written = agree(f, f, CONFIG, out, "coder 1", "coder 2")
    assert written == [out / "agreement.csv", out / "agreement.png", out / "agreement.svg"]
    assert all(p.stat().st_size > 0 for p in written)
    assert [(r.scope, r.name, r.ticks) for r in rows] == [
        ("all", "all", 100), ("target", "A", 100), ("target", "B", 100),
        ("phase", "p", 50), ("phase", "q", 50)]
    # confusion [[40, 10, 0], [0, 40, 10]]: p_o = 0.8, p_e = 0.45
    assert rows[0].agreement == pytest.approx(0.8)
    assert rows[0].kappa == pytest.approx(0.35 / 0.55)
    with (out / "agreement.csv").open(encoding="utf-8") as fh:
        table = list(csv.reader(fh))
    assert table[0] == ["scope", "name", "ticks", "agreement_pct", "kappa", "alpha"]
    assert table[1] == ["all", "all", "100", "80", f"{0.35 / 0.55:.6g}",
                        f"{rows[0].alpha:.6g}"]
    assert table[4][:4] == ["phase", "p", "50", "80"]  # coder 2 says a for 40 of p's 50


def test_one_tier_against_itself_is_refused_before_anything_is_written(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    f = write_elan(tmp_path / "s.eaf", {"Attention focus": [(0.0, 5.0, "a")]})
    with pytest.raises(WithmeError, match="coder A and coder B are the same tier"):
        agree(f, tmp_path / "." / "s.eaf", CONFIG, tmp_path / "out")
    assert not (tmp_path / "out").exists()
