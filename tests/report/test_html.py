"""The HTML report: content, formatting, escaping, embedded figures, files written."""

from __future__ import annotations

import dataclasses
import math
import re
import warnings
from pathlib import Path
from xml.etree import ElementTree

import pytest

from conftest import shared_path
from sessions import CONFIG, make_result
from withme.evaluation.study import SessionResult, summarize
from withme.report.html import figure_stem, format_value, write_report

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def external_references(html: str) -> list[str]:
    """src/href values that are not inline data, and any script or stylesheet link."""
    refs = [v for v in re.findall(r'(?:src|href)\s*=\s*"([^"]*)"', html)
            if not v.startswith("data:") and not v.startswith("#")]
    refs += re.findall(r"<script|<link|@import|url\(", html)
    return refs


@pytest.fixture(scope="module")
def report(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[SessionResult]]:
    results = [make_result("s1"), make_result("<b>&"), make_result("uncoded", coded=False)]
    out = tmp_path_factory.mktemp("report")
    seen: list[str] = []
    path = write_report(results, summarize(results), out, title="Study <i>", config_name="t",
                        progress=lambda r: seen.append(r.name), config=CONFIG)
    assert seen == ["s1", "<b>&", "uncoded"]
    return path, results


def test_report_is_one_html_file_in_out_dir(report: tuple[Path, list[SessionResult]]) -> None:
    path, _ = report
    assert path.name == "report.html"
    html = path.read_text(encoding="utf-8")
    assert html.startswith("<!DOCTYPE html>")
    assert "<title>Study &lt;i&gt;</title>" in html
    assert external_references(html) == []


def test_report_has_every_session_and_formatted_numbers(
    report: tuple[Path, list[SessionResult]],
) -> None:
    path, _ = report
    html = path.read_text(encoding="utf-8")
    start = html.index('<table class="summary">')
    table = html[start : html.index("</table>", start)]
    rows = re.findall(r"<tr[^>]*>(.*?)</tr>", table)
    cells = [[re.sub(r"\s*<span class=\"ci\">.*?</span>", "", c)
              for c in re.findall(r"<t[dh][^>]*>(.*?)</t[dh]>", row)] for row in rows]
    assert cells[0][0] == "session" and len(cells[0]) == 7
    # s1 (hand-computed in test_plots): agreement 75 %, W coding 40 %, W robot 37.5 %,
    # ignoring Other 30 / 70 ticks
    assert cells[1][:5] == ["s1", "75.0", cells[1][2], "40.0", "37.5"]
    assert cells[1][5] == "42.9"
    assert re.fullmatch(r"-?\d\.\d\d", cells[1][2])  # kappa with two decimals
    assert cells[2][0] == "&lt;b&gt;&amp;"
    assert cells[3][:2] == ["uncoded", "n/a"]  # no coding: no agreement
    assert cells[3][4] == "37.5"
    assert [c[0] for c in cells[4:]] == ["mean", "SD"]
    assert cells[4][1] == "75.0" and cells[5][1] == "0.0"  # two equal coded sessions
    assert cells[4][4] == "37.5"
    # every defined measure of a session has its bootstrap interval
    assert re.search(r'75.0 <span class="ci">\[\d+\.\d, \d+\.\d\]</span>', table)


def test_report_has_correlations_tracking_and_conventions(
    report: tuple[Path, list[SessionResult]],
) -> None:
    path, results = report
    html = path.read_text(encoding="utf-8")
    # identical W across the sessions: no correlation, said so
    assert "Study correlations" in html
    assert "r(0) = n/a" in html
    assert html.count(str(results[0].sliding_r).replace("<", "&lt;")) >= 2
    tracking = f"{100 * results[0].tracking:.1f}"
    assert tracking == "80.0"  # 20 of 100 ticks unknown
    assert f'<td class="num">{tracking}</td>' in html
    for phrase in ("0.1 s ticks", "Gaze-shift filter", "shorter than 0.5 s",
                   "runs of 1 to 4 ticks", "Algorithm 1", "d<sub>e</sub>", "ignoring Other",
                   "window centre"):
        assert phrase.lower() in html.lower(), phrase


def test_report_embeds_figures_and_writes_png_and_svg(
    report: tuple[Path, list[SessionResult]],
) -> None:
    path, results = report
    html = path.read_text(encoding="utf-8")
    inline = re.findall(r"<svg role=\"img\".*?</svg>", html, flags=re.S)
    assert len(inline) == 3  # Fig. 7 and 8 on one time axis, for each of three sessions
    for svg, r in zip(inline, results, strict=True):
        root = ElementTree.fromstring(svg)  # well-formed XML inside the HTML
        texts = [t.text for t in root.iter("{http://www.w3.org/2000/svg}text")]
        assert any(r.name in (t or "") for t in texts)  # the title names the session
    figures = path.parent / "figures"
    stems = ["s1", "b", "uncoded"]
    for stem, svg in zip(stems, inline, strict=True):
        png = figures / f"{stem}.png"
        assert png.read_bytes()[:8] == PNG_SIGNATURE
        text = (figures / f"{stem}.svg").read_text(encoding="utf-8")
        # the file holds the figure the page shows
        assert text == ('<?xml version="1.0" encoding="utf-8"?>\n'
                        + re.sub(r' role="img" aria-label="[^"]*"', "", svg, count=1) + "\n")
    assert sorted(p.name for p in figures.iterdir()) == sorted(
        f"{s}.{e}" for s in stems for e in ("png", "svg")
    )


def test_report_escapes_user_strings(report: tuple[Path, list[SessionResult]]) -> None:
    html = report[0].read_text(encoding="utf-8")
    assert "<b>&" not in html
    assert "<summary>&lt;b&gt;&amp;</summary>" in html
    assert 'aria-label="&lt;b&gt;&amp;: focus and with-me-ness"' in html
    assert "&lt;b&gt;&amp;: robot vs coding" in html  # the figure's title, escaped too
    assert "<i>" not in html.split("<body>")[0]  # title escaped in <head>


def test_script_in_session_target_phase_and_person_names_comes_out_escaped(
    tmp_path: Path,
) -> None:
    """A ``<script>`` in any name the data carries is text in the report, never markup: in
    the tables, the contents, the figure's label and text, the settings and the phases."""
    from withme.data.timeline import FocusTimeline, PhaseTimeline
    from withme.evaluation.study import SessionData, analyze_session

    bad = "<script>alert('x')</script>"
    shown = "&lt;script&gt;alert(&#x27;x&#x27;)&lt;/script&gt;"
    targets = (bad, "B")
    config = dataclasses.replace(CONFIG, targets=targets,
                                 phases={bad: (bad,), "q": ("B",)})
    robot = FocusTimeline.from_intervals([(0, 6, [bad]), (6, 10, ["B"])], targets, 100)
    coding = FocusTimeline.from_intervals([(0, 5, [bad]), (5, 10, ["B"])], targets, 100)
    phases = PhaseTimeline.from_intervals([(0, 6, bad), (6, 10, "q")], 100)
    results = [dataclasses.replace(analyze_session(SessionData(bad, robot, phases, coding),
                                                   config), person=person)
               for person in ("p1", bad)]
    path = write_report(results, summarize(results), tmp_path, title=bad, config_name=bad,
                        config=config)
    html = path.read_text(encoding="utf-8")
    assert "<script" not in html and "</script" not in html
    assert f"<title>{shown}</title>" in html and f"<h1>{shown}</h1>" in html
    assert f"<summary>{shown} — {shown}</summary>" in html  # session and person
    assert f'aria-label="{shown} — p1: focus and with-me-ness"' in html
    assert f"<tr><td>{shown}</td><td>p1</td>" in html  # summary and share tables
    assert f"<th>{shown}</th>" in html  # a target's column of the time shares
    assert f"<tr><td>{shown}</td><td>{shown}</td></tr>" in html  # phase expecting it
    assert f"<tr><th>{shown} (" in html  # a row of the confusion table
    assert f"configuration <code>{shown}</code>" in html
    # the figure's own text (SVG, quotes left as they are outside attributes)
    assert "&lt;script&gt;alert('x')&lt;/script&gt;</text>" in html


def test_figure_stems_are_safe_and_unique() -> None:
    used: set[str] = set()
    assert figure_stem("subject 1", used) == "subject_1"
    assert figure_stem("subject/1", used) == "subject_1_2"
    assert figure_stem("../..", used) == "session"
    assert figure_stem("ok-1.a") == "ok-1.a"


def test_format_value() -> None:
    assert format_value("agreement_pct", 67.0488) == "67.0"
    assert format_value("kappa", 0.5627) == "0.56"
    assert format_value("sliding_r", -0.123) == "-0.12"
    assert format_value("kappa", math.nan) == "n/a"


def test_report_on_the_shared_hri2016_session(tmp_path: Path) -> None:
    folder = shared_path("hri2016", "subject_2")
    from withme.data.config import load_preset
    from withme.evaluation.study import analyze_session
    from withme.io.session import load_session

    cfg = load_preset("hri2016")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = analyze_session(load_session(folder, cfg), cfg)
    path = write_report([result], summarize([result]), tmp_path, config_name=cfg.name)
    html = path.read_text(encoding="utf-8")
    assert "subject_2" in html
    assert "r(973) = 0.58, p &lt; .001" in html  # the paper's sliding-window correlation
    assert "<td class=\"num\">81.6 <span class=\"ci\">" in html  # W coding, the paper's 81.6 %
    assert "N_eff = 22 of 975 windows, p = 0.004" in html  # the same r, overlap respected
    assert external_references(html) == []
    assert (tmp_path / "figures" / "subject_2.svg").stat().st_size > 0


def test_one_session_without_coding_does_not_fill_the_page_with_na(tmp_path: Path) -> None:
    result = make_result("alone", coded=False)
    html = write_report([result], summarize([result]), tmp_path, config=CONFIG).read_text(
        encoding="utf-8")
    before, after = html.split('<h2 id="how">How it is computed</h2>')
    assert "n/a" not in before and "n/a" not in after.split('<h2 id="sessions">Sessions</h2>')[1]
    assert "W coding" not in before
    assert "Study correlations" not in html
    assert "No manual coding" in html


def test_report_header_says_where_the_numbers_come_from(tmp_path: Path) -> None:
    import hashlib

    from withme import __version__

    data = tmp_path / "log.csv"
    data.write_bytes(b"0:robot\n")
    result = make_result("s1")
    html = write_report([result], summarize([result]), tmp_path / "out", config=CONFIG,
                        inputs=[data]).read_text(encoding="utf-8")
    head = html.split('<h2 id="summary">Summary</h2>')[0]
    assert f"withme {__version__}" in head
    assert hashlib.sha256(b"0:robot\n").hexdigest() in head
    assert f"<code>{data}</code></td><td class=\"num\">8</td>" in head
    assert "before the first line unknown" in head and "tolerance 10 s" in head


def test_a_person_is_shown_by_role_and_key_and_files_are_named_by_both(tmp_path: Path) -> None:
    """Three people of one session's tables: person_1 seated as Child from the start,
    person_2 without a role and then as Facilitator (a role from mid-way: two rows of one
    key). The report shows the role first with the key, the key alone without a role; the
    figures are named by key and role, made safe (a ``/`` in a role) and unique."""
    base = make_result("s1")
    who = [("Child/1", "person_1", "Child/1"), ("person_2", "person_2", None),
           ("Facilitator", "person_2", "Facilitator")]
    results = [dataclasses.replace(base, person=name, key=key, role=role)
               for name, key, role in who]
    summary = summarize(results)
    assert list(summary.people.values()) == [("s1", "person_1", "Child/1"),
                                             ("s1", "person_2", "-"),
                                             ("s1", "person_2", "Facilitator")]
    html = write_report(results, summary, tmp_path, config=CONFIG).read_text(encoding="utf-8")
    for shown in ("Child/1 (person_1)", "person_2", "Facilitator (person_2)"):
        assert f"<tr><td>s1</td><td>{shown}</td>" in html, shown  # summary and shares
        assert f"<summary>s1 — {shown}</summary>" in html, shown
    assert sorted(p.name for p in (tmp_path / "figures").glob("*.svg")) == [
        "s1_person_1_Child_1.svg", "s1_person_2.svg", "s1_person_2_Facilitator.svg"]
