"""The report's table of contents, its folded sessions and the time share per target."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from withme.cli import main
from withme.synthetic.session import make_session


def test_contents_link_to_every_section_and_sessions_are_folded(tmp_path: Path) -> None:
    for name in ("s1", "s2", "s3"):
        make_session(tmp_path / "in", name)
    out = tmp_path / "out"
    assert main(["analyze", *(str(tmp_path / "in" / n) for n in ("s1", "s2", "s3")),
                 "--preset", "hri2016", "--out", str(out), "--quiet"]) == 0
    html = (out / "report.html").read_text(encoding="utf-8")
    links = re.findall(r'<a href="#([^"]+)"', html)
    ids = set(re.findall(r' id="([^"]+)"', html))
    assert {"summary", "shares", "how", "sessions", "session-s1", "session-s3"} <= set(links)
    assert set(links) <= ids  # every link lands somewhere
    assert html.count('<details class="session"') == 3
    assert re.search(r'<details class="session" id="session-s2">\s*<summary>s2</summary>', html)
    # the time share per target: one row per session, the shares of the robot's focus
    from withme.data.config import load_preset
    from withme.evaluation.study import analyze_session
    from withme.io.session import load_session
    from withme.report.html import time_shares

    config = load_preset("hri2016")
    result = analyze_session(load_session(tmp_path / "in" / "s1", config), config)
    shares = time_shares(result)
    assert list(shares) == [*config.targets, "other", "unknown"]
    codes = result.robot.codes
    assert shares["Robot"] == pytest.approx(100 * ((codes >= 0) & (codes & 1 > 0)).mean())
    single = sum(shares.values())  # the generated session has one target at a time
    assert single == pytest.approx(100.0, abs=1e-6)
    row = re.search(r"<tr><td>s1</td><td>person</td>(.*?)</tr>", html)
    assert row and f"{shares['Tablet']:.1f}" in row.group(1)
    # the colour-blind-safe palette, in the figures too
    assert "#d62728" not in html and "#2ca02c" not in html
    assert "#009e73" in html and "#d55e00" in html
