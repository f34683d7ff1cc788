"""A focus table against a manual coding, from their files (``withme evaluate-focus``).

:func:`evaluate` reads a focus table (``t,person,targets`` as ``withme attend``/``track``
write it, or ``t,targets``) and a coding (a ``frame,t,person,vfoa`` CSV, or one tier of an
ELAN file), maps the labels of both to the configuration's targets (labels may be patterns
such as ``person_*``, see :func:`withme.evaluation.frames.resolve`), pairs each coded frame
with the focus row of its person nearest in time (within a tolerance, seconds) and compares
them per person (:func:`withme.evaluation.frames.compare_codes`: agreement, Cohen's kappa,
confusion).
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path
from typing import TYPE_CHECKING

from withme.errors import ConfigurationError, InputFileError, collect

if TYPE_CHECKING:
    from withme.data.config import StudyConfig
    from withme.evaluation.frames import FocusComparison
    from withme.io.focustable import FocusRow


def _estimates(path: Path, config: StudyConfig) -> dict[str, tuple[list[float], list[int]]]:
    """Per person of the focus table: times and focus codes (unknown names: one error)."""
    from withme.evaluation.frames import code_of
    from withme.io.focustable import read_focus_table

    rows: list[FocusRow] = read_focus_table(path)
    out: dict[str, tuple[list[float], list[int]]] = defaultdict(lambda: ([], []))
    problems: list[str] = []
    for row in rows:
        try:
            code = code_of(config, row.targets)
        except KeyError as exc:
            problems.append(f"{path}:{row.line}: unknown target or label {exc.args[0]!r} "
                            f"(configuration {config.source})")
            continue
        times, codes = out[row.subject]  # a person with a role is coded under the role
        if times and row.t < times[-1]:
            problems.append(f"{path}:{row.line}: time {row.t} s goes back (person "
                            f"{row.subject or '-'})")
            continue
        times.append(row.t)
        codes.append(code)
    if problems:
        raise collect(problems, f"Focus table {path}", kind=InputFileError)
    if not out:
        raise InputFileError(f"{path}: the focus table has no rows.")
    return dict(out)


def _person_of(coded: str, persons: list[str]) -> str | None:
    if persons == [""]:
        return ""
    for name in (coded, f"person_{coded}"):
        if name in persons:
            return name
    return None


def evaluate(
    focus: Path,
    coding: Path,
    config: StudyConfig,
    tolerance: float,
    tier: str | None = None,
    person: str | None = None,
) -> list[FocusComparison]:
    """The comparison of every coded person, in the order of their names (see the module's
    description). An ELAN coding codes one ``person`` of the table (needed when it has
    several) on tier ``tier`` (default: the configuration's focus tier); ``tolerance``
    (seconds) bounds the time between a coded frame of a CSV coding and its focus row."""
    import numpy as np

    from withme.evaluation.frames import code_of, compare_codes, match_times

    estimates = _estimates(focus, config)
    persons = sorted(estimates)
    problems: list[str] = []
    pairs: dict[str, tuple[list[int], list[int]]] = {}
    if coding.suffix.lower() == ".eaf":
        from withme.io.elan import read_elan

        if person is None:
            if len(persons) != 1:
                raise ConfigurationError(
                    f"{focus}: the table has persons {', '.join(persons)}: "
                    "say which one the ELAN coding codes with --person."
                )
            person = persons[0]
        if person not in estimates:
            raise InputFileError(f"{focus}: no person {person!r} (persons: {', '.join(persons)}).")
        name = tier or config.focus_tier
        intervals = read_elan(coding, [name])[name]
        times, est = estimates[person]
        ref: list[int] = []
        for start, _end, label in intervals:
            try:
                code_of(config, [label])
            except KeyError:
                problems.append(f"{coding}: tier {name!r} at {start:.3f} s: unknown label "
                                f"{label!r}")
        if problems:
            raise collect(problems, f"Coding {coding}", kind=InputFileError)
        starts = np.array([a for a, _, _ in intervals])
        for t in times:
            k = int(np.searchsorted(starts, t, side="right")) - 1
            inside = k >= 0 and t < intervals[k][1]
            ref.append(code_of(config, [intervals[k][2]]) if inside else -1)
        pairs[person] = (ref, est)
    else:
        from withme.io.focustable import read_frame_coding

        rows = read_frame_coding(coding)
        if not rows:
            raise InputFileError(
                f"{coding}: the coding has a header but no coded frame: nothing to compare."
            )
        grouped: dict[str, list[tuple[int, float, str]]] = defaultdict(list)
        first_line: dict[tuple[str, int], int] = {}
        for row in rows:
            seen = first_line.setdefault((row.person, row.frame), row.line)
            if seen != row.line:  # counted twice, the comparison would count it twice
                problems.append(f"{coding}:{row.line}: frame {row.frame} of person "
                                f"{row.person or '-'} is coded again (first at line {seen})")
                continue
            grouped[row.person].append((row.line, row.t, row.label))
        for coded, items in grouped.items():
            who = _person_of(coded, persons)
            if who is None:
                problems.append(f"{coding}: person {coded!r} is not in the focus table "
                                f"(persons: {', '.join(persons)})")
                continue
            times, est = estimates[who]
            index = match_times([t for _, t, _ in items], times, tolerance)
            ref_codes: list[int] = []
            est_codes: list[int] = []
            matched: dict[int, int] = {}
            for (line, t, label), k in zip(items, index.tolist(), strict=True):
                try:
                    code = code_of(config, [label])
                except KeyError:
                    problems.append(f"{coding}:{line}: unknown label {label!r} "
                                    f"(configuration {config.source})")
                    continue
                if k < 0:
                    problems.append(f"{coding}:{line}: no row of person {who or '-'} in "
                                    f"{focus.name} at t={t} s (within {tolerance} s)")
                    continue
                if k in matched:
                    problems.append(f"{coding}:{line}: t={t} s matches the same row of "
                                    f"{focus.name} (t={times[k]} s) as line {matched[k]}: a "
                                    "frame would be compared twice")
                    continue
                matched[k] = line
                ref_codes.append(code)
                est_codes.append(est[k])
            pairs[who or coded] = (ref_codes, est_codes)
        if problems:
            raise collect(problems, f"Coding {coding} against {focus}", kind=InputFileError)
    return [compare_codes(p, r, e, config.targets) for p, (r, e) in sorted(pairs.items())]
