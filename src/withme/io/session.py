"""A session folder: the robot's focus log, and a coding (ELAN or BORIS) and/or phases.

Files are found with the globs of the configuration (``[files]``): the robot log
(``capturedFoA.csv`` in the HRI 2016 preset, or ``focus.csv`` as ``withme track`` writes
it, with one or several persons), the ELAN file, or a BORIS tabular export
(``*.boris.csv``/``*.boris.tsv``, see :mod:`withme.io.boris`). Phases come from
``phases.csv`` when the folder has one, otherwise from the ELAN phase tier; a folder
without phases is analysed too (with-me-ness undefined, focus measures given).
Everything is sampled on one grid: ticks of ``config.tick`` from time 0 to the end of the
robot log.

Coverage: the robot log, the coding and the phases must cover the same span of time (a
``phases.csv`` row with an empty phase covers its time: known to have no phase),
within ``config.coverage_tolerance`` seconds at either end (:func:`coverage`); a shorter
one is an error naming each file's span, unless ``config.allow_partial``, when the session
carries notes saying what was left out.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

from withme.analysis import ONE_PERSON, Session, SessionData
from withme.config import StudyConfig
from withme.errors import WithmeError, WithmeWarning
from withme.io.elan import Annotation, read_elan
from withme.io.focuslog import read_person_focus_span
from withme.io.phases import read_phase_rows
from withme.io.robotlog import read_robot_log, report_unknown_labels
from withme.timeline import FocusTimeline, PhaseTimeline

FOCUS_LOG = "focus.csv"
PHASES_CSV = "phases.csv"
BORIS_GLOB = "*.boris.[ct]sv"

#: A span of time a file covers: ``(what, start_s, end_s)``.
Span = tuple[str, float, float]


def _one(folder: Path, pattern: str, what: str, required: bool) -> Path | None:
    try:
        found = sorted(p for p in folder.glob(pattern) if p.is_file())
    except (OSError, RecursionError, ValueError) as exc:
        raise WithmeError(f"{folder}: cannot look for {what} files {pattern!r} "
                          f"({type(exc).__name__}: {exc}).") from None
    if len(found) > 1:
        names = ", ".join(p.name for p in found)
        raise WithmeError(f"{folder}: several files match {what} pattern {pattern!r}: {names}.")
    if not found:
        if required:
            raise WithmeError(f"{folder}: no {what} (looked for {pattern!r}).")
        return None
    return found[0]


def _is_focus_csv(path: Path) -> bool:
    try:
        with path.open(encoding="utf-8-sig") as f:
            first = f.readline().strip()
    except (OSError, UnicodeDecodeError) as exc:
        raise WithmeError(f"Cannot read focus log {path}: {exc}") from None
    return first.replace(" ", "").startswith(("t,targets", "t,person,targets"))


def one_person_name(config: StudyConfig) -> str:
    """The person of a one-person log: the configuration's only role, else ``person``."""
    return next(iter(config.coding_tiers)) if len(config.coding_tiers) == 1 else ONE_PERSON


def read_robot_people(
    path: Path, config: StudyConfig, strict: bool = False
) -> tuple[dict[str, FocusTimeline], float]:
    """Either log format, told apart by its first line; per person, and the time the log
    begins (seconds: its first line; in a focus table, its first row, ``?`` included)."""
    if _is_focus_csv(path):
        people, first = read_person_focus_span(path, config, strict=strict,
                                               one_person=one_person_name(config))
        return people, max(0.0, first)
    focus = read_robot_log(path, config, strict=strict)
    first = _first_robot_line(path) * config.tick
    if config.robot_log_stamp == "end":
        first += config.tick
    return {one_person_name(config): focus}, first


def read_robot_focus(path: Path, config: StudyConfig, strict: bool = False) -> FocusTimeline:
    """A one-person log of either format (``t,targets`` or ``TICK:LABEL``)."""
    people, _ = read_robot_people(path, config, strict)
    if len(people) > 1:
        raise WithmeError(f"{path}: the focus log holds {len(people)} persons.")
    return next(iter(people.values()))


def _first_robot_line(path: Path) -> int:
    with path.open(encoding="utf-8-sig") as f:
        for line in f:
            if line.strip():
                return int(line.partition(":")[0])
    return 0  # pragma: no cover - the reader refuses an empty log


def coding_from_annotations(
    annotations: list[Annotation], config: StudyConfig, n: int, source: str, strict: bool
) -> FocusTimeline:
    """Manual coding on ``n`` ticks: unannotated time and unknown labels are unknown focus."""
    unknown: dict[str, int] = {}
    intervals = []
    for start, end, label in annotations:
        if config.knows(label):
            intervals.append((start, end, config.resolve(label)))
        elif "|" in label and all(config.knows(x) for x in label.split("|")):
            # several targets at once, as withme export-elan writes them
            meanings = [config.resolve(x) for x in label.split("|")]
            names = None if any(m is None for m in meanings) else tuple(
                t for m in meanings for t in (m or ()))
            intervals.append((start, end, names))
        else:
            unknown[label] = unknown.get(label, 0) + 1
    if unknown:
        report_unknown_labels(unknown, source, strict)
    return FocusTimeline.from_intervals(intervals, config.targets, n, config.tick, 0.0)


def phases_from_annotations(
    annotations: list[tuple[float, float, str]],
    config: StudyConfig,
    n: int,
    source: str,
    strict: bool,
) -> PhaseTimeline:
    """Phases on ``n`` ticks; phases missing from the configuration warn and expect nothing."""
    unknown: dict[str, int] = {}
    for _, _, phase in annotations:
        if phase not in config.phases:
            unknown[phase] = unknown.get(phase, 0) + 1
    if unknown:
        report_unknown_labels(unknown, source, strict)
    return PhaseTimeline.from_intervals(
        annotations, n, config.tick, 0.0, phases=tuple(config.phases)
    )


def _check_overlap(name: str, end: float, annotations: list[Annotation], what: str) -> None:
    if annotations and min(a[0] for a in annotations) >= end:
        raise WithmeError(
            f"{name}: the {what} starts at {min(a[0] for a in annotations):.1f} s, after the end "
            f"of the robot log ({end:.1f} s): the two do not overlap in time."
        )


def _span(what: str, annotations: list[Annotation]) -> Span | None:
    if not annotations:
        return None
    return what, min(a[0] for a in annotations), max(a[1] for a in annotations)


def coverage(spans: list[Span], tolerance: float) -> list[str]:
    """What each file leaves out of the session's span (the union of ``spans``), when that
    is more than ``tolerance`` seconds at its start or end; empty when all agree."""
    if len(spans) < 2:
        return []
    lo = min(s[1] for s in spans)
    hi = max(s[2] for s in spans)
    total = hi - lo
    short = [s for s in spans if s[1] - lo > tolerance or hi - s[2] > tolerance]
    if not short:
        return []

    def pct(a: float, b: float) -> float:
        return 100.0 * (b - a) / total if total > 0 else 100.0

    out = []
    for what, a, b in short:
        parts = []
        if a - lo > tolerance:
            parts.append(f"{lo:.1f}-{a:.1f} s")
        if hi - b > tolerance:
            parts.append(f"{b:.1f}-{hi:.1f} s")
        out.append(f"{what} covers {a:.1f}-{b:.1f} s ({pct(a, b):.1f} % of the session's "
                   f"{lo:.1f}-{hi:.1f} s); left out: {' and '.join(parts)}")
    others = [f"{w} covers {a:.1f}-{b:.1f} s ({pct(a, b):.1f} %)" for w, a, b in spans
              if (w, a, b) not in short]
    return out + others


def _check_duplicate_tier(path: Path, tier: str) -> None:
    from xml.sax.saxutils import quoteattr

    data = path.read_bytes()
    needle = ("TIER_ID=" + quoteattr(tier)).encode("utf-8")
    count = data.count(needle)
    if count == 0 and '"' in tier:
        count = data.count(needle.replace(b'"', b"'"))
    if count > 1:
        raise WithmeError(f"{path}: {count} tiers are named {tier!r}; the coding tier must be "
                          "one tier (rename or delete the others in ELAN).")


def _record_start(root: Path) -> float:
    """The time of the run's first frame in the folder's ``session.json`` (``inf`` without
    one): a log whose first person came into view later covers the run from there."""
    from withme.outputs.record import read_record

    record = read_record(root) or {}
    t = record.get("t_first")
    return float(t) if isinstance(t, (int, float)) and not isinstance(t, bool) else math.inf


def load_people(folder: str | Path, config: StudyConfig, strict: bool = False) -> Session:
    """Read one session folder, every person of its log, onto the grid of the robot log.

    The coding of a person is the ELAN tier of their role (``[tiers.roles]``); without
    roles, the focus tier codes the one person of a one-person log.
    """
    from withme.io.boris import read_boris

    root = Path(folder)
    if not root.is_dir():
        raise WithmeError(f"Session folder not found: {root}")
    log = _one(root, config.robot_log, "robot focus log", required=False)
    log = log or _one(root, FOCUS_LOG, "focus log", required=False)
    if log is None:
        raise WithmeError(f"{root}: no robot focus log (looked for {config.robot_log!r} and "
                          f"{FOCUS_LOG!r}).")
    robot, first = read_robot_people(log, config, strict)
    first = min(first, _record_start(root))
    any_focus = next(iter(robot.values()))
    n, end = len(any_focus), any_focus.end
    spans: list[Span] = [(log.name, first, end)]
    eaf = _one(root, config.elan, "ELAN coding", required=False)
    boris = _one(root, BORIS_GLOB, "BORIS export", required=False)
    if eaf is not None and boris is not None:
        raise WithmeError(f"{root}: both an ELAN coding ({eaf.name}) and a BORIS export "
                          f"({boris.name}): keep one.")
    phases_csv = _one(root, PHASES_CSV, "phase file", required=False)
    coding: dict[str, FocusTimeline] = {}
    phase_annotations: list[tuple[float, float, str]] | None = None
    phase_source = ""
    if phases_csv is not None:
        # rows without a phase are known time without a phase: covered, nothing expected
        rows = read_phase_rows(phases_csv)
        phase_annotations = [r for r in rows if r[2]]
        phase_source = str(phases_csv)
        spans.append(_span(phases_csv.name, rows) or (phases_csv.name, 0, 0))
    tier_of = dict(config.coding_tiers)
    if not tier_of:
        if len(robot) == 1:
            tier_of = {next(iter(robot)): config.focus_tier}
        elif eaf is not None or boris is not None:
            warnings.warn(
                f"{root}: the log holds {len(robot)} persons ({', '.join(robot)}) and the "
                "configuration maps no coding tier to a person ([tiers.roles]): no coding "
                "is compared.", WithmeWarning, stacklevel=2)
    if eaf is not None:
        tiers = sorted(set(tier_of.values())) if tier_of else []
        if phase_annotations is None:
            tiers.append(config.phase_tier)
        data = read_elan(eaf, tiers) if tiers else {}
        for person, tier in tier_of.items():
            if person not in robot:
                continue
            _check_duplicate_tier(eaf, tier)
            _check_overlap(str(eaf), end, data[tier], f"coding tier {tier!r}")
            coding[person] = coding_from_annotations(
                data[tier], config, n, f"{eaf} tier {tier!r}", strict
            )
            span = _span(f"{eaf.name} tier {tier!r}", data[tier])
            if span:
                spans.append(span)
        if phase_annotations is None:
            phase_annotations = data[config.phase_tier]
            phase_source = f"{eaf} tier {config.phase_tier!r}"
            span = _span(f"{eaf.name} tier {config.phase_tier!r}", phase_annotations)
            if span:
                spans.append(span)
    if boris is not None:
        by_subject = read_boris(boris)
        for person, tier in tier_of.items():
            subject = tier if tier in by_subject else (
                next(iter(by_subject)) if len(by_subject) == 1 and len(tier_of) == 1 else None)
            if person not in robot or subject is None:
                continue
            events = by_subject[subject]
            coding[person] = coding_from_annotations(
                events, config, n, f"{boris} subject {subject!r}", strict)
            span = _span(f"{boris.name} subject {subject!r}", events)
            if span:
                spans.append(span)
    notes = coverage(spans, config.coverage_tolerance)
    if notes and not config.allow_partial:
        lines = "\n  ".join(notes)
        raise WithmeError(
            f"{root}: the files do not cover the same time (tolerance "
            f"{config.coverage_tolerance:g} s; set [coverage] allow_partial = true to analyse "
            f"the overlap):\n  {lines}"
        )
    if phase_annotations is None:
        warnings.warn(
            f"{root}: no phases (no {PHASES_CSV!r}, no ELAN tier {config.phase_tier!r}): "
            "with-me-ness is undefined, the focus measures are given.",
            WithmeWarning, stacklevel=2)
        phase_annotations, phase_source = [], str(root)
    _check_overlap(phase_source, end, phase_annotations, "phase annotation")
    phases = phases_from_annotations(phase_annotations, config, n, phase_source, strict)
    if phase_annotations and not (phases.codes >= 0).any():
        warnings.warn(
            f"{phase_source}: no phase overlaps the robot log.", WithmeWarning, stacklevel=2
        )
    return Session(root.resolve().name, robot, phases, coding, tuple(notes))


def load_session(folder: str | Path, config: StudyConfig, strict: bool = False) -> SessionData:
    """Read a one-person session folder (see :func:`load_people` for several persons)."""
    session = load_people(folder, config, strict)
    if len(session.persons) > 1:
        raise WithmeError(f"{folder}: the focus log holds {len(session.persons)} persons "
                          f"({', '.join(session.persons)}); read it with load_people.")
    return session.people()[0]
