"""The session figures (Fig. 7 and Fig. 8) on a small hand-made session."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from matplotlib.collections import PathCollection
from matplotlib.colors import to_hex
from matplotlib.figure import Figure

from sessions import CONFIG, N, make_result
from withme.data.session import SessionData
from withme.data.timeline import FocusTimeline, PhaseTimeline
from withme.evaluation.agreement import tick_agreement
from withme.evaluation.study import analyze_session
from withme.report.plots import (
    AGREE_COLOR,
    DISAGREE_COLOR,
    NOT_COMPARED_COLOR,
    plot_focus_comparison,
    plot_withmeness_timeline,
    save_figure,
    spans,
    time_step,
)


def rectangles(collection: PathCollection) -> list[np.ndarray]:
    """The vertices (4 x 2) of every rectangle of a bar collection (each path may hold many
    rectangles as sub-paths of five vertices: four corners and the closing one)."""
    out = []
    for path in collection.get_paths():
        v = path.vertices.reshape(-1, 5, 2)
        out += [r[:4] for r in v]
    return out


def bars(collection: PathCollection) -> list[tuple[float, float]]:
    """``(x0, x1)`` of every rectangle of a bar collection, rounded."""
    out = []
    for r in rectangles(collection):
        x = r[:, 0]
        out.append((round(float(x.min()), 6), round(float(x.max()), 6)))
    return sorted(out)


def y_center(collection: PathCollection) -> float:
    y = rectangles(collection)[0][:, 1]
    return float((y.min() + y.max()) / 2)


def labelled(ax: object, label: str) -> list[PathCollection]:
    return [c for c in ax.collections if c.get_label() == label]  # type: ignore[attr-defined]


def ytick_names(ax: object) -> list[str]:
    return [t.get_text() for t in ax.get_yticklabels()]  # type: ignore[attr-defined]


def test_result_is_what_the_figures_should_show() -> None:
    r = make_result()
    assert r.agreement == pytest.approx(0.75)  # 60 of 80 compared ticks
    assert r.withmeness_truth == pytest.approx(0.40)
    assert r.withmeness_robot == pytest.approx(0.375)


def test_focus_comparison_has_one_row_per_target_plus_other_and_unknown() -> None:
    fig, axes = plot_focus_comparison(make_result("session-x"))
    assert isinstance(fig, Figure)
    assert len(axes) == 2
    assert ytick_names(axes[0]) == ["A", "B", "Other", "Unknown"]
    assert ytick_names(axes[1]) == ["agreement"]
    assert "session-x" in fig.get_suptitle()
    legend = axes[0].get_legend()
    assert [t.get_text() for t in legend.get_texts()] == ["robot (filtered)", "coding"]


def test_focus_rows_are_run_length_bars_at_the_right_times() -> None:
    _, axes = plot_focus_comparison(make_result())
    robot = labelled(axes[0], "_robot")
    coding = labelled(axes[0], "_coding")
    assert len(robot) == len(coding) == 4  # one collection per row, not one per tick
    # rows top to bottom: A, B, Other, Unknown (row k is centred on y = k)
    assert bars(robot[0]) == [(0.0, 3.0), (8.0, 10.0)]
    assert bars(robot[1]) == [(3.0, 5.0)]
    assert bars(robot[2]) == [(5.0, 6.0)]
    assert bars(robot[3]) == [(6.0, 8.0)]
    assert bars(coding[0]) == [(0.0, 4.0), (6.0, 10.0)]
    assert bars(coding[1]) == [(4.0, 6.0)]
    assert bars(coding[2]) == bars(coding[3]) == []
    # the robot bar lies above the coding bar within its row (y axis inverted: smaller y)
    for k in range(2):
        assert k - 0.5 < y_center(robot[k]) < k < y_center(coding[k]) < k + 0.5
    assert axes[0].get_ylim()[0] > axes[0].get_ylim()[1]  # first row on top


def test_agreement_strip_colours_follow_the_ticks() -> None:
    r = make_result()
    assert r.coding is not None
    states = tick_agreement(r.robot, r.coding)
    expected = np.array([1] * 30 + [0] * 10 + [1] * 10 + [0] * 10 + [-1] * 20 + [1] * 20)
    np.testing.assert_array_equal(states, expected)
    _, axes = plot_focus_comparison(r)
    colour_of_tick = np.full(N, "", dtype=object)
    for coll in axes[1].collections:
        colours = {to_hex(c) for c in coll.get_facecolors()}
        if not rectangles(coll):
            continue
        assert len(colours) == 1
        (colour,) = colours
        for x0, x1 in bars(coll):
            colour_of_tick[round(x0 * 10) : round(x1 * 10)] = colour
    want = {1: AGREE_COLOR, 0: DISAGREE_COLOR, -1: NOT_COMPARED_COLOR}
    assert list(colour_of_tick) == [want[int(s)] for s in expected]


def test_long_alternating_session_draws_one_rectangle_per_run() -> None:
    targets = ("A", "B")
    codes = np.repeat(np.tile([1, 2, 0], 400), 5)  # 1200 runs of 5 ticks
    robot = FocusTimeline(targets, codes)
    phases = PhaseTimeline(("p",), np.zeros(codes.size, dtype=np.int64))
    r = analyze_session(SessionData("long", robot, phases, robot), CONFIG)
    _, axes = plot_focus_comparison(r)
    a_row = labelled(axes[0], "_robot")[0]
    assert len(rectangles(a_row)) == 400 and len(a_row.get_paths()) == 1  # one path per row
    assert sum(len(rectangles(c)) for c in axes[1].collections) == 1  # all agree: one bar


def test_session_without_coding_draws_the_robot_only() -> None:
    r = make_result(coded=False)
    fig, axes = plot_focus_comparison(r)
    assert len(axes) == 1
    assert labelled(axes[0], "_coding") == []
    assert len(labelled(axes[0], "_robot")) == 4
    assert "no coding" in fig.get_suptitle()
    fig, axes = plot_withmeness_timeline(r)
    lines = axes[2].get_lines()
    assert len(lines) == 1
    assert [t.get_text() for t in axes[2].get_legend().get_texts()] == ["robot (W = 37.5 %)"]


def test_withmeness_timeline_shades_expected_targets_and_plots_sliding_w() -> None:
    r = make_result("s<2>")
    fig, axes = plot_withmeness_timeline(r)
    assert len(axes) == 3
    ax_phase, ax_focus, ax_w = axes
    assert ytick_names(ax_focus) == ["A", "B", "Other", "Unknown"]
    shaded = {round(y_center(c)): bars(c) for c in labelled(ax_focus, "_expected")}
    assert shaded == {0: [(0.0, 6.0)], 1: [(6.0, 10.0)]}  # A in phase p, B in phase q
    legend = [t.get_text() for t in ax_phase.get_legend().get_texts()]
    assert legend == ["p", "q"]
    coding_line, robot_line = ax_w.get_lines()
    assert r.sliding_truth is not None
    half = r.sliding_robot.window / 2
    np.testing.assert_allclose(coding_line.get_xdata(), r.sliding_truth.t + half)
    np.testing.assert_allclose(robot_line.get_ydata(), 100 * r.sliding_robot.w)
    texts = [t.get_text() for t in ax_w.get_legend().get_texts()]
    assert texts == ["coding (W = 40.0 %)", "robot (W = 37.5 %)"]
    assert "window centre" in ax_w.get_xlabel()
    assert "s<2>" in fig.get_suptitle()
    assert str(r.sliding_r) in fig.get_suptitle()


def test_phase_that_expects_nothing_is_said_so_in_the_legend() -> None:
    cfg = dataclasses.replace(CONFIG, phases={"p": ("A",), "idle": ()})
    robot = FocusTimeline.from_intervals([(0, 10, ["A"])], cfg.targets, N)
    phases = PhaseTimeline.from_intervals([(0, 5, "p"), (5, 10, "idle")], N)
    r = analyze_session(SessionData("s", robot, phases, robot), cfg)
    _, axes = plot_withmeness_timeline(r)
    legend = [t.get_text() for t in axes[0].get_legend().get_texts()]
    assert legend == ["p", "idle (nothing expected)"]


def test_figures_draw_into_given_axes() -> None:
    fig = Figure()
    given = list(fig.subplots(2, 1))
    out_fig, axes = plot_focus_comparison(make_result(), axes=given)
    assert out_fig is fig
    assert axes == given
    with pytest.raises(ValueError, match="Expected 3 Axes"):
        plot_withmeness_timeline(make_result(), axes=given)


def test_save_figure_writes_png_and_svg(tmp_path: Path) -> None:
    fig, _ = plot_withmeness_timeline(make_result())
    png, svg = save_figure(fig, tmp_path / "sub" / "s1_withmeness")
    assert png == tmp_path / "sub" / "s1_withmeness.png"
    assert svg == tmp_path / "sub" / "s1_withmeness.svg"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    text = svg.read_text(encoding="utf-8")
    assert "<svg" in text and text.rstrip().endswith("</svg>")


def test_time_axis_uses_round_steps_and_min_s_labels() -> None:
    assert time_step(10) == 1
    assert time_step(1004.5) == 120
    assert time_step(7200) == 600  # 12 ticks
    assert time_step(7300) == 900
    fig, axes = plot_focus_comparison(make_result())
    fig.canvas.draw()
    lo, hi = axes[1].get_xlim()
    assert (lo, hi) == (0.0, 10.0)
    labels = [t.get_text() for t in axes[1].get_xticklabels() if lo <= t.get_position()[0] <= hi]
    assert labels == [f"0:{s:02d}" for s in range(11)]


def test_spans_of_a_mask() -> None:
    assert spans([], 0.0, 0.1) == []
    got = spans([True, True, False, True], 5.0, 0.5)
    assert got == [(5.0, 1.0), (6.5, 0.5)]


def test_short_session_without_phases_says_so() -> None:
    robot = FocusTimeline.from_intervals([(0, 1, ["A"])], CONFIG.targets, 10)
    phases = PhaseTimeline((), np.full(10, -1, dtype=np.int64))
    r = analyze_session(SessionData("short", robot, phases, robot), CONFIG)
    assert len(r.sliding_robot) == 0
    _, axes = plot_withmeness_timeline(r)
    assert [t.get_text() for t in axes[0].texts] == ["no phase"]
    assert [t.get_text() for t in axes[2].texts] == ["session shorter than one 2 s window"]
    texts = [t.get_text() for t in axes[2].get_legend().get_texts()]
    assert texts == ["coding (W = n/a)", "robot (W = n/a)"]


def test_session_figure_puts_fig7_and_fig8_on_one_time_axis() -> None:
    from withme.report.plots import plot_session

    r = make_result("s1")
    fig, axes = plot_session(r)
    assert len(axes) == 4
    _, ax_focus, ax_strip, ax_w = axes
    assert ytick_names(ax_focus) == ["A", "B", "Other", "Unknown"]
    assert ytick_names(ax_strip) == ["agreement"]
    assert len(labelled(ax_focus, "_expected")) == 2  # Fig. 8's shading
    assert len(labelled(ax_focus, "_coding")) == 4  # Fig. 7's coding bars
    assert len(ax_w.get_lines()) == 2
    # one time axis: every panel spans the same x range and the same width on the page
    boxes = [ax.get_position() for ax in axes]
    assert len({(round(b.x0, 6), round(b.x1, 6)) for b in boxes}) == 1
    assert len({ax.get_xlim() for ax in axes}) == 1
    assert ax_w.xaxis.get_visible() and not ax_focus.xaxis.get_visible()
    fig, axes = plot_session(make_result(coded=False))
    assert len(axes) == 3 and "no coding" in fig.get_suptitle()


def test_fig7_and_fig8_have_plot_areas_of_one_width() -> None:
    r = make_result("s1")
    _, a7 = plot_focus_comparison(r)
    _, a8 = plot_withmeness_timeline(r)
    widths = {(round(ax.get_position().x0, 6), round(ax.get_position().x1, 6))
              for ax in [*a7, *a8]}
    assert len(widths) == 1
