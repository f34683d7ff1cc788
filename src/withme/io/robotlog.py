"""The robot focus log of the HRI 2016 study: one ``TICK:LABEL`` line per tick.

Ticks are 0.1 s by default and tick 0 is time 0 of the annotation file. A tick missing
from the file is a tick where the robot found no target in its field of attention: it
counts as *other*.

When a line is stamped (``config.robot_log_stamp``): ``"start"`` means line ``k`` is the
focus on grid tick ``k``, the interval ``[k dt, (k+1) dt)``; ``"end"`` means the robot
published at the end of tick ``k`` what it measured during it, so the estimate holds from
time ``(k+1) dt`` and lands on grid tick ``k + 1`` (the HRI 2016 logs; tick 0 is then
*other* like any tick the log does not cover). Labels are resolved with the study
configuration (``lost_track`` means no estimate in the ``hri2016`` preset).

A stretch without a line longer than ``config.max_gap`` s (``[coverage] max_gap``, 60 s by
default) is not a stretch of *other* but a hole in the log: an error naming its two lines,
or, with ``[coverage] allow_partial``, a warning, and its ticks are unknown (left out).

The time before the log's first line (``config.before_first_line``) is not a gap between
two estimates: the robot had not seen the person yet. ``"unknown"`` (the default) counts it
as no estimate, as the paper's text does (it logs successful head detections and leaves
time without an estimate out of both measures); ``"other"`` counts it as an estimate with
no target (withme 0.1); ``"first"`` lets the first logged estimate hold from time 0, as the
paper's own analysis script did (the ``hri2016`` preset).
"""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import numpy as np

from withme.data.config import StudyConfig
from withme.data.timeline import MAX_SESSION, OTHER, UNKNOWN, FocusTimeline
from withme.errors import InputFileError, WithmeWarning, collect, shorten
from withme.io.files import check_grid, read_text


def _read_lines(path: Path) -> list[str]:
    lines = read_text(path, "Robot focus log").splitlines()
    if not any(line.strip() for line in lines):
        raise InputFileError(f"{path}: the robot focus log is empty.")
    return lines


#: A tick as the log writes it: ASCII digits only (``int()`` would also take ``1_000``,
#: ``+5`` and digits of other scripts), at most 18 of them (an int64).
_TICK = re.compile(r"[0-9]{1,18}", re.ASCII)


def _tick(text: str) -> int:
    """The tick of a line, or -1 when it is not ASCII digits."""
    text = text.strip()
    return int(text) if _TICK.fullmatch(text) else -1


def _parse_checked(
    p: Path, lines: list[str], tick_s: float
) -> tuple[list[int], list[str], list[int]]:
    """Line by line, with a message for every malformed line: ticks, labels, line numbers.
    Ticks beyond :data:`MAX_SESSION` (``tick_s`` s each) are errors too."""
    max_tick = MAX_SESSION / tick_s
    ticks: list[int] = []
    labels: list[str] = []
    linenos: list[int] = []
    problems: list[str] = []
    for lineno, line in enumerate(lines, start=1):
        text = line.strip()
        if not text:
            continue
        tick_text, sep, label = text.partition(":")
        tick = _tick(tick_text)
        if not sep or tick < 0 or not label.strip():
            problems.append(
                f"{p}:{lineno}: expected 'TICK:LABEL' with TICK a whole number >= 0 in ASCII "
                f"digits, got {shorten(text)}"
            )
            continue
        if tick > max_tick:
            problems.append(
                f"{p}:{lineno}: tick {tick} is {tick * tick_s:.0f} s, beyond "
                f"{MAX_SESSION:.0f} s (7 days): ticks of {tick_s} s from the start of the "
                "session are expected"
            )
            continue
        if ticks and tick <= ticks[-1]:
            if tick == ticks[-1] and label.strip() == labels[-1]:
                continue  # the study's logs repeat some lines: the same tick, the same label
            problems.append(
                f"{p}:{lineno}: tick {tick} does not come after tick {ticks[-1]} (line "
                f"{linenos[-1]}, {labels[-1]!r})"
            )
            continue
        ticks.append(tick)
        labels.append(label.strip())
        linenos.append(lineno)
    if problems:
        raise collect(problems, f"Malformed robot focus log {p}", kind=InputFileError)
    return ticks, labels, linenos


def _parse_fast(lines: list[str]) -> tuple[np.ndarray, list[str]] | None:
    """Vectorised parse of a well-formed log; ``None`` when the careful path is needed."""
    parts = [line.partition(":") for line in lines if line and not line.isspace()]
    if not parts or any(not sep for _, sep, _ in parts):
        return None
    if not all(_TICK.fullmatch(t.strip()) for t, _, _ in parts):
        return None
    ticks = np.fromiter(map(int, (t for t, _, _ in parts)), dtype=np.int64, count=len(parts))
    labels = [label.strip() for _, _, label in parts]
    if ticks.min() < 0 or not all(labels):
        return None
    step = np.diff(ticks)
    if np.any(step < 0):
        return None
    repeated = np.flatnonzero(step == 0) + 1
    if repeated.size:
        if any(labels[i] != labels[i - 1] for i in repeated):
            return None
        keep = np.ones(ticks.size, dtype=bool)
        keep[repeated] = False
        ticks = ticks[keep]
        labels = [label for label, k in zip(labels, keep, strict=True) if k]
    return ticks, labels


def read_robot_log(path: str | Path, config: StudyConfig, strict: bool = False) -> FocusTimeline:
    """Read a ``TICK:LABEL`` log onto the grid from 0 to its last tick (``config.tick`` s).

    Malformed lines, and ticks that go back or repeat with another label, are errors
    (``file:line``); a line repeated verbatim is read once. Unknown labels warn with
    their counts and count as unknown focus, or are errors when ``strict``.
    """
    p = Path(path)
    lines = _read_lines(p)
    fast = _parse_fast(lines)
    if fast is None or fast[0][-1] * config.tick > MAX_SESSION:
        ticks_list, labels, _ = _parse_checked(p, lines, config.tick)
        ticks = np.asarray(ticks_list, dtype=np.int64)
    else:
        ticks, labels = fast
    codes_of = {lab: config.code(lab) if config.knows(lab) else UNKNOWN for lab in set(labels)}
    unknown = {label: 0 for label in codes_of if not config.knows(label)}
    if unknown:
        _, all_labels, linenos = _parse_checked(p, lines, config.tick)
        first_line: dict[str, int] = {}
        for label, lineno in zip(all_labels, linenos, strict=True):
            if label in unknown:
                unknown[label] += 1
                first_line.setdefault(label, lineno)
        report_unknown_labels(unknown, f"{p}", strict, first_line)
    offset = 1 if config.robot_log_stamp == "end" else 0
    n = int(ticks[-1]) + 1 + offset
    check_grid(n, config.tick, str(p))
    codes = np.full(n, OTHER, dtype=np.int64)
    codes[ticks + offset] = [codes_of[label] for label in labels]
    _check_gaps(p, lines, ticks, offset, codes, config)
    fill_before_first(codes, int(ticks[0]) + offset, config.before_first_line)
    return FocusTimeline(config.targets, codes, config.tick, 0.0)


def _check_gaps(p: Path, lines: list[str], ticks: np.ndarray, offset: int, codes: np.ndarray,
                config: StudyConfig) -> None:
    """Stretches of more than ``config.max_gap`` s between two lines: an error naming the
    lines, or with ``allow_partial`` a warning and unknown ticks (in place)."""
    longest = int(config.max_gap / config.tick + 1e-9)
    step = np.diff(ticks)
    at = np.flatnonzero(step - 1 > longest)
    if not at.size:
        return
    _, _, linenos = _parse_checked(p, lines, config.tick)
    holes = []
    for i in at.tolist():
        a, b = int(ticks[i]), int(ticks[i + 1])
        holes.append(f"{p}:{linenos[i]}-{linenos[i + 1]}: no line from tick {a} to tick {b} "
                     f"({(b - a - 1) * config.tick:.1f} s)")
        if config.allow_partial:
            codes[a + 1 + offset : b + offset] = UNKNOWN
    shown = "\n  ".join(holes[:10]) + (f"\n  ... and {len(holes) - 10} more"
                                        if len(holes) > 10 else "")
    if not config.allow_partial:
        raise InputFileError(
            f"{p}: the robot log has {len(holes)} hole(s) longer than [coverage] max_gap = "
            f"{config.max_gap:g} s, which would count as time on no target (a logging "
            f"outage?); raise max_gap, or set allow_partial = true to leave them out:\n  " + shown
        )
    warnings.warn(f"{p}: {len(holes)} hole(s) longer than max_gap = {config.max_gap:g} s "
                  f"left out as unknown:\n  {shown}", WithmeWarning, stacklevel=3)


def fill_before_first(codes: np.ndarray, first: int, rule: str) -> None:
    """Set the ticks before grid tick ``first`` (the first logged estimate) by ``rule``.

    ``"unknown"``: no estimate; ``"other"``: an estimate with no target; ``"first"``: the
    first logged estimate (``codes[first]``) holds from tick 0. In place.
    """
    if first <= 0:
        return
    if rule == "unknown":
        codes[:first] = UNKNOWN
    elif rule == "other":
        codes[:first] = OTHER
    elif rule == "first":
        codes[:first] = codes[first]
    else:
        raise InputFileError(
            f"Expected before_first_line 'unknown', 'other' or 'first', got {rule!r}."
        )


#: Unknown labels named in one warning or error (the most frequent; the rest are counted).
MAX_LABELS_SHOWN = 10


def report_unknown_labels(
    counts: dict[str, int], where: str, strict: bool, first_line: dict[str, int] | None = None
) -> None:
    """Warn (or, if ``strict``, raise) about labels the configuration does not know."""
    def one(label: str) -> str:
        at = f", first at line {first_line[label]}" if first_line and label in first_line else ""
        return f"{shorten(label)} x{counts[label]}{at}"

    # the most frequent ones, by name; a bounded message however many and long they are
    ranked = sorted(counts, key=lambda label: (-counts[label], label))
    items = ", ".join(one(label) for label in sorted(ranked[:MAX_LABELS_SHOWN]))
    if len(ranked) > MAX_LABELS_SHOWN:
        rest = sum(counts[label] for label in ranked[MAX_LABELS_SHOWN:])
        items += f", and {len(ranked) - MAX_LABELS_SHOWN} more labels (x{rest})"
    message = f"{where}: unknown labels (counted as unknown focus): {items}"
    if strict:
        raise InputFileError(message.replace(" (counted as unknown focus)", ""))
    warnings.warn(message, WithmeWarning, stacklevel=3)


def write_robot_log(
    path: str | Path, focus: FocusTimeline, labels: dict[int, str] | None = None
) -> Path:
    """Write a timeline as a ``TICK:LABEL`` log (ticks of ``focus.dt`` from ``focus.start``).

    Ticks of *other* are left out, as the robot did. ``labels`` maps codes to labels;
    by default a target's own name, and ``lost_track`` for unknown. Each tick must hold
    at most one target.
    """
    table = dict(labels or {})
    table.setdefault(UNKNOWN, "lost_track")
    lines = []
    for i, code in enumerate(focus.codes):
        c = int(code)
        if c == OTHER:
            continue
        if c not in table:
            names = focus.names(c) or ()
            if len(names) != 1:
                raise InputFileError(
                    f"Tick {i}: the robot log holds one target per tick, but got {names}."
                )
            table[c] = names[0]
        lines.append(f"{i}:{table[c]}\n")
    from withme.io.files import write_text_atomic

    return write_text_atomic(path, "".join(lines), "robot log")

