"""The report's session figure drawn from the arrays (SVG and PNG), on the hand-made
session of test_plots: what each panel shows, in seconds and percent read back from the
pixels."""

from __future__ import annotations

import itertools
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pytest

from sessions import CONFIG, make_result
from withme.data.session import SessionData
from withme.data.timeline import FocusTimeline, PhaseTimeline
from withme.evaluation.study import analyze_session
from withme.report.sessionfigure import (
    AGREE_COLOR,
    CODING_COLOR,
    DISAGREE_COLOR,
    EXPECTED_COLOR,
    LEFT,
    NOT_COMPARED_COLOR,
    RIGHT,
    ROBOT_COLOR,
    WIDTH,
    Canvas,
    session_canvas,
    write_session_figure,
)

SVG = "{http://www.w3.org/2000/svg}"
X0, X1 = LEFT * WIDTH, RIGHT * WIDTH


def seconds(x: np.ndarray, duration: float = 10.0) -> np.ndarray:
    """Pixels back to seconds on a session of ``duration`` s starting at 0."""
    return (np.asarray(x) - X0) / (X1 - X0) * duration


def spans_of(canvas: Canvas, label: str) -> list[tuple[float, float]]:
    """``(t0, t1)`` seconds of every rectangle of the group ``label``, rounded."""
    out = []
    for item in canvas.group(label):
        _, _, x, _, w, _, _ = item
        out += [(round(float(a), 6), round(float(b), 6))
                for a, b in zip(seconds(x), seconds(x + w), strict=True)]
    return sorted(out)


def y_middle(canvas: Canvas, label: str) -> float:
    (_, _, _, y, _, h, _), = canvas.group(label)
    return float(y[0] + h[0] / 2)


def texts(canvas: Canvas) -> list[str]:
    return [i[3] for i in canvas.items if i[0] == "text"]


def test_focus_rows_hold_the_robot_and_the_coding_at_the_right_times() -> None:
    c = session_canvas(make_result())
    # robot: A [0,3), B [3,5), other [5,6), unknown [6,8), A [8,10) (gaze-shift filter: no
    # run of Other between two targets here)
    assert spans_of(c, "robot:A") == [(0.0, 3.0), (8.0, 10.0)]
    assert spans_of(c, "robot:B") == [(3.0, 5.0)]
    assert spans_of(c, "robot:Other") == [(5.0, 6.0)]
    assert spans_of(c, "robot:Unknown") == [(6.0, 8.0)]
    assert spans_of(c, "coding:A") == [(0.0, 4.0), (6.0, 10.0)]
    assert spans_of(c, "coding:B") == [(4.0, 6.0)]
    assert c.group("coding:Other") == c.group("coding:Unknown") == []
    # rows top to bottom A, B, Other, Unknown; in each, the robot above the coding
    assert y_middle(c, "robot:A") < y_middle(c, "coding:A") < y_middle(c, "robot:B") \
        < y_middle(c, "coding:B") < y_middle(c, "robot:Other") < y_middle(c, "robot:Unknown")
    # Fig. 8's shading: A expected in phase p [0,6), B in q [6,10)
    assert spans_of(c, "expected:A") == [(0.0, 6.0)]
    assert spans_of(c, "expected:B") == [(6.0, 10.0)]
    assert spans_of(c, "phase:p") == [(0.0, 6.0)] and spans_of(c, "phase:q") == [(6.0, 10.0)]
    names = texts(c)
    for row in ("A", "B", "Other", "Unknown", "phase", "agreement"):
        assert row in names
    assert names.index("A") < names.index("B") < names.index("Other") < names.index("Unknown")


def test_agreement_strip_follows_the_ticks() -> None:
    c = session_canvas(make_result())
    # agree [0,3), disagree [3,4), agree [4,5), disagree [5,6), not compared [6,8), agree
    assert spans_of(c, "strip:agree") == [(0.0, 3.0), (4.0, 5.0), (8.0, 10.0)]
    assert spans_of(c, "strip:disagree") == [(3.0, 4.0), (5.0, 6.0)]
    assert spans_of(c, "strip:not compared") == [(6.0, 8.0)]
    colours = {label: c.group(label)[0][1] for label in
               ("strip:agree", "strip:disagree", "strip:not compared", "robot:A", "coding:A",
                "expected:A")}
    assert colours == {"strip:agree": AGREE_COLOR, "strip:disagree": DISAGREE_COLOR,
                       "strip:not compared": NOT_COMPARED_COLOR, "robot:A": ROBOT_COLOR,
                       "coding:A": CODING_COLOR, "expected:A": EXPECTED_COLOR}


def test_sliding_w_lines_are_the_series_at_the_window_centres() -> None:
    r = make_result()
    c = session_canvas(r)
    assert r.sliding_truth is not None
    assert np.isnan(r.sliding_robot.w).tolist() == [False] * 6 + [True] + [False] * 2  # [6, 8)
    for colour, series in ((CODING_COLOR, r.sliding_truth), (ROBOT_COLOR, r.sliding_robot)):
        # the pieces of the line (minus the 2-point legend sample), broken where W is NaN
        pieces = [i for i in c.items if i[0] == "line" and i[1] == colour
                  and i[3][0] < X1 - 1]
        xs = np.concatenate([p[3] for p in pieces])
        ys = np.concatenate([p[4] for p in pieces])
        ok = np.isfinite(series.w)
        assert len(pieces) == (1 if ok.all() else 2)
        np.testing.assert_allclose(seconds(xs), (series.t + series.window / 2)[ok])
        # y back to percent: the panel maps 103 % to its top and -3 % to its bottom, so
        # the relative positions of the points are those of the values
        w = 100 * series.w[ok]
        k = np.argsort(w)
        assert np.all(np.diff(ys[k]) <= 1e-9)  # larger W higher up (smaller y)
        slope = np.polyfit(w, ys, 1)[0]
        np.testing.assert_allclose(ys, ys[0] + slope * (w - w[0]), atol=1e-6)
    names = texts(c)
    assert "coding (W = 40.0 %)" in names and "robot (W = 37.5 %)" in names
    assert [f"0:{s:02d}" for s in range(11)] == [t for t in names if t.startswith("0:")]
    title = names[0]
    assert "s1" in title and "agreement 75.0 %" in title and str(r.sliding_r) in title


def test_a_nan_in_a_series_breaks_its_line() -> None:
    c = Canvas(100, 100)
    c.line("#000000", 1.0, np.arange(6.0), np.array([1, 2, np.nan, 4, 5, 6.0]))
    assert [len(i[3]) for i in c.items] == [2, 3]


def test_without_coding_short_and_without_phases_it_says_so() -> None:
    c = session_canvas(make_result(coded=False))
    assert not [i for i in c.items if i[0] == "rects" and i[-1].startswith(("coding", "strip"))]
    names = texts(c)
    assert "robot (W = 37.5 %)" in names and "agreement" not in names
    assert "no coding" in names[0]
    robot = FocusTimeline.from_intervals([(0, 1, ["A"])], CONFIG.targets, 10)
    phases = PhaseTimeline((), np.full(10, -1, dtype=np.int64))
    r = analyze_session(SessionData("short", robot, phases, robot), CONFIG)
    names = texts(session_canvas(r))
    assert "no phase" in names and "session shorter than one 2 s window" in names
    assert "coding (W = n/a)" in names


def test_svg_is_valid_xml_with_one_path_per_bar_group_and_escaped_text(tmp_path: Path) -> None:
    r = make_result("s<2>&")
    canvas, files = write_session_figure(r, tmp_path / "sub" / "fig")
    assert files == [tmp_path / "sub" / "fig.png", tmp_path / "sub" / "fig.svg"]
    root = ElementTree.parse(files[1]).getroot()
    assert root.tag == f"{SVG}svg"
    assert (root.get("width"), root.get("height")) == (str(WIDTH), str(canvas.height))
    paths = root.findall(f"{SVG}path")
    assert len(paths) == sum(1 for i in canvas.items if i[0] == "rects")
    robot_a = paths[[i for i in canvas.items if i[0] == "rects"].index(
        canvas.group("robot:A")[0])]
    assert robot_a.get("fill") == ROBOT_COLOR and robot_a.get("d", "").count("z") == 2
    title = next(t.text for t in root.iter(f"{SVG}text"))
    assert title is not None and title.startswith("s<2>&: robot vs coding")
    assert "s&lt;2&gt;&amp;" in files[1].read_text(encoding="utf-8")


def test_png_shows_the_bars_in_their_colours(tmp_path: Path) -> None:
    from PIL import Image

    r = make_result()
    canvas, files = write_session_figure(r, tmp_path / "fig")
    img = Image.open(files[0]).convert("RGB")
    assert img.size == (WIDTH, canvas.height)

    def pixel(t: float, y: float) -> str:
        x = X0 + t / 10.0 * (X1 - X0)
        red, green, blue = img.getpixel((round(x), round(y)))
        return f"#{red:02x}{green:02x}{blue:02x}"

    robot_a, coding_a = y_middle(canvas, "robot:A"), y_middle(canvas, "coding:A")
    strip = y_middle(canvas, "strip:disagree")
    assert pixel(1.5, robot_a) == ROBOT_COLOR  # robot on A [0,3)
    assert pixel(3.5, robot_a) == EXPECTED_COLOR  # robot on B, A still expected (phase p)
    assert pixel(3.5, coding_a) == CODING_COLOR  # coding on A [0,4)
    assert pixel(7.0, robot_a) == "#ffffff"  # robot unknown, A not expected (phase q)
    assert pixel(1.5, strip) == AGREE_COLOR and pixel(3.5, strip) == DISAGREE_COLOR
    assert pixel(7.0, strip) == NOT_COMPARED_COLOR


def test_figure_of_a_long_session_is_one_path_per_row() -> None:
    """1200 runs of 5 ticks in a row: one path per row, a few characters per rectangle."""
    targets = ("A", "B")
    codes = np.repeat(np.tile([1, 2, 0], 400), 5)
    robot = FocusTimeline(targets, codes)
    phases = PhaseTimeline(("p",), np.zeros(codes.size, dtype=np.int64))
    r = analyze_session(SessionData("long", robot, phases, robot), CONFIG, resamples=0)
    c = session_canvas(r)
    (group,) = c.group("robot:A")
    assert group[2].size == 400
    svg = c.svg()
    assert svg.count("<path") == sum(1 for i in c.items if i[0] == "rects")
    assert len(svg) < 50 * 1200 * 3  # at most 50 characters per rectangle


@pytest.mark.parametrize("coded", [True, False])
def test_panels_share_one_time_axis(coded: bool) -> None:
    c = session_canvas(make_result(coded=coded))
    frames = [i for i in c.items if i[0] == "frame"]
    assert len(frames) == (4 if coded else 3)
    assert {(round(f[1], 6), round(f[3], 6)) for f in frames} == {(X0, X1 - X0)}
    tops = [f[2] for f in frames]
    assert tops == sorted(tops)  # top to bottom, not overlapping
    assert all(a[2] + a[4] < b[2] for a, b in itertools.pairwise(frames))
