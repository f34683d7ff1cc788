"""What every command shares: the help layout, the progress options, the closing summary.

* :class:`HelpFormatter` (set on every sub-command by :func:`withme.cli.build_parser`):
  descriptions keep their line breaks, reStructuredText markup is shown as plain text
  (````code```` -> ``code``, ``:mod:`x``` -> ``x``), and every option with a default
  other than None/False says ``(default: ...)`` unless its help already does;
* :func:`add_progress_options`: ``--progress``, ``--no-progress`` and ``--quiet``, and
  :func:`progress_choice` what they ask of :func:`withme.progress.bar` (a bar only on a
  terminal unless ``--progress``);
* :func:`summary`: the closing line, ``N things, M others -> OUT`` with singulars right.
"""

from __future__ import annotations

import argparse
import re
from collections.abc import Sequence
from pathlib import Path

_ROLE = re.compile(r":[a-z]+:`~?([^`]+)`")
_LITERAL = re.compile(r"``([^`]+)``")


def plain(text: str) -> str:
    """reStructuredText roles and literals as plain text."""
    text = _ROLE.sub(lambda m: m.group(1).rsplit(".", 1)[-1] if "~" in m.group(0) else m.group(1),
                     text)
    return _LITERAL.sub(r"\1", text)


_LIST_ITEM = re.compile(r"^\s*([-*]|\d+\.)\s")


class HelpFormatter(argparse.HelpFormatter):
    """Paragraphs of descriptions wrapped to the terminal, lists and indented lines kept as
    written, markup shown plain, defaults shown."""

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        import textwrap

        out = []
        for para in plain(text).strip("\n").split("\n\n"):
            lines = para.splitlines()
            if any(_LIST_ITEM.match(ln) or ln.startswith(" ") for ln in lines):
                out.append("\n".join(indent + ln for ln in lines))
            else:
                out.append(
                    textwrap.fill(" ".join(para.split()), width, initial_indent=indent,
                                  subsequent_indent=indent)
                )
        return "\n\n".join(out)

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help
        if text is None:
            return None
        text = plain(text)
        default = action.default
        if (
            "default" not in text
            and default not in (None, False, argparse.SUPPRESS)
            and not isinstance(action, argparse._HelpAction | argparse._VersionAction)
            and action.option_strings
        ):
            shown = default if not isinstance(default, Path) else str(default)
            text += f" (default: {shown})"
        return text


def count(n: int, noun: str, plural: str | None = None) -> str:
    """``1 frame``, ``2 frames`` (``plural`` for irregular nouns)."""
    return f"{n} {noun}" if n == 1 else f"{n} {plural or noun + 's'}"


def summary(parts: Sequence[tuple[int, str]], out: str | Path | None = None) -> str:
    """The closing line of a command: ``120 frames, 118 head poses -> out.csv``."""
    line = ", ".join(count(n, noun) for n, noun in parts)
    return f"{line} -> {out}" if out is not None else line


def add_mesh_mirror_option(parser: argparse.ArgumentParser, default: bool | None = True) -> None:
    """``--no-mesh-mirror`` (and ``--mesh-mirror``): the face mesh without the mirror image
    of each face's crop (``withme.pose.mesh.MeshEstimator(mirror=False)``)."""
    parser.add_argument(
        "--mesh-mirror", action=argparse.BooleanOptionalAction, default=default,
        help="mesh: run the face mesh also on the mirror image of each face's crop and "
        "average (the default); --no-mesh-mirror runs it once per face: less CPU on "
        "video, a pose less consistent under mirroring (see the head-pose accuracy page)")


def add_progress_options(parser: argparse.ArgumentParser, quiet: str) -> None:
    """``--progress`` / ``--no-progress`` (a bar on stderr: by default only when it is a
    terminal) and ``--quiet`` (helped by ``quiet``: what else it silences)."""
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--progress", dest="progress", action="store_true", default=None,
                       help="a progress bar on stderr even when it is not a terminal (default: "
                       "a bar only on a terminal)")
    group.add_argument("--no-progress", dest="progress", action="store_false", default=None,
                       help="no progress bar")
    parser.add_argument("--quiet", action="store_true", help=quiet)


def progress_choice(args: argparse.Namespace) -> bool | None:
    """The ``show`` of :func:`withme.progress.bar` for the options of
    :func:`add_progress_options`: False with ``--quiet``, else True, False or None (on a
    terminal only)."""
    return False if args.quiet else args.progress
