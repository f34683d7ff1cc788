"""Every command's help: each option explained, defaults and choices shown, no markup; the
shared closing-summary wording and progress bar."""

from __future__ import annotations

import argparse

import pytest

from withme.cli import build_parser, main
from withme.cli.common import count, plain, summary
from withme.progress import NoBar, bar


def _commands() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


def test_every_option_has_help_and_shows_its_default() -> None:
    commands = _commands()
    assert {"analyze", "demo", "pose", "track"} <= set(commands)
    for name, p in commands.items():
        text = p.format_help()
        assert "``" not in text and ":mod:" not in text and ":class:" not in text, name
        for action in p._actions:
            if isinstance(action, argparse._HelpAction):
                continue
            assert action.help, f"withme {name} {action.option_strings or action.dest}: no help"
            if action.option_strings and action.default not in (None, False):
                assert "default" in (action.help or "") or (
                    f"(default: {action.default})" in " ".join(text.split())
                ), f"withme {name} {action.option_strings}: default not shown"


def test_method_choices_are_listed() -> None:
    commands = _commands()
    for name in ("pose", "track", "demo"):
        text = " ".join(commands[name].format_help().split())
        assert "mesh" in text and "paper" in text, name


def test_markup_shown_plain() -> None:
    assert plain("see :mod:`withme.synthetic.session` and ``withme analyze``") == (
        "see withme.synthetic.session and withme analyze"
    )
    assert plain(":class:`~withme.pose.HeadPose`") == "HeadPose"


def test_one_wording_for_counts() -> None:
    assert count(1, "frame") == "1 frame" and count(2, "frame") == "2 frames"
    assert summary([(1, "frame"), (3, "head pose")], "o.csv") == "1 frame, 3 head poses -> o.csv"
    assert summary([(0, "session")]) == "0 sessions"


def test_progress_bar_is_named(capsys: pytest.CaptureFixture[str]) -> None:
    named = bar(range(3), 3, "/some/dir/clip.mp4", show=True)
    assert named.desc == "clip.mp4"
    assert list(named) == [0, 1, 2]
    assert bar(None, 2, "", show=True).desc == "frames"


def test_no_bar_off_a_terminal_unless_asked(capsys: pytest.CaptureFixture[str]) -> None:
    """stderr is not a terminal under pytest: by default no bar, and no tqdm output."""
    quiet = bar(range(3), 3, "clip.mp4")
    assert isinstance(quiet, NoBar) and list(quiet) == [0, 1, 2]
    quiet.update(3)
    quiet.close()
    forced = bar(range(3), 3, "clip.mp4", show=True)
    assert not isinstance(forced, NoBar)
    assert list(forced) == [0, 1, 2]
    forced.close()
    assert "clip.mp4" in capsys.readouterr().err


def test_unknown_preset_lists_the_built_in_ones(
    tmp_path: pytest.TempPathFactory, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["analyze", str(tmp_path), "--preset", "nope", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "nope" in err and "built-in presets: hri2016" in err


def test_quiet_everywhere_a_bar_or_a_summary_is_printed() -> None:
    """One switch for silence: every command with a progress bar or a closing summary
    takes --quiet (--no-progress only drops the bar)."""
    commands = _commands()
    for name in ("pose", "track", "attend", "batch", "analyze", "agree", "demo"):
        options = {o for a in commands[name]._actions for o in a.option_strings}
        assert "--quiet" in options, name
    for name, parser in commands.items():
        options = {o for a in parser._actions for o in a.option_strings}
        assert "--no-progress" not in options or "--quiet" in options, name


def test_quiet_track_and_attend_print_nothing(tmp_path, capfd) -> None:  # type: ignore[no-untyped-def]
    cv2 = pytest.importorskip("cv2")
    pytest.importorskip("skimage")
    from withme.synthetic.session import demo_frames

    video = tmp_path / "clip.mp4"
    writer = None
    for _, _, image in demo_frames(8):
        if writer is None:
            h, w = image.shape[:2]
            writer = cv2.VideoWriter(str(video), cv2.VideoWriter.fourcc(*"mp4v"), 10.0, (w, h))
        writer.write(image)
    assert writer is not None
    writer.release()
    capfd.readouterr()
    assert main(["pose", str(video), "--out", str(tmp_path / "p.csv"), "--quiet"]) == 0
    assert main(["track", str(video), "--scene", "hri2016", "--out", str(tmp_path / "t"),
                 "--quiet"]) == 0
    assert main(["attend", str(tmp_path / "p.csv"), "--scene", "hri2016", "--out",
                 str(tmp_path / "a"), "--quiet"]) == 0
    out, err = capfd.readouterr()
    assert (out, err) == ("", "")
    assert (tmp_path / "t" / "focus.csv").stat().st_size > 20
    assert (tmp_path / "a" / "focus.csv").stat().st_size > 20
