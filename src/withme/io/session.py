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

import itertools
import math
import warnings
from dataclasses import replace
from pathlib import Path

from withme.data.config import StudyConfig
from withme.data.session import ONE_PERSON, Session, SessionData
from withme.data.timeline import FocusTimeline, PhaseTimeline
from withme.errors import InputFileError, WithmeWarning
from withme.io.elan import Annotation, read_elan
from withme.io.focuslog import read_person_focus_span
from withme.io.phases import read_phase_rows
from withme.io.robotlog import read_robot_log, report_unknown_labels

FOCUS_LOG = "focus.csv"
PHASES_CSV = "phases.csv"
BORIS_GLOB = "*.boris.[ct]sv"

#: A span of time a file covers: ``(what, start_s, end_s)``.
Span = tuple[str, float, float]


def _one(folder: Path, pattern: str, what: str, required: bool) -> Path | None:
    try:
        found = sorted(p for p in folder.glob(pattern) if p.is_file())
    except (OSError, RecursionError, ValueError) as exc:
        raise InputFileError(
            f"{folder}: cannot look for {what} files {pattern!r} ({type(exc).__name__}: {exc})."
        ) from None
    if len(found) > 1:
        names = ", ".join(p.name for p in found)
        raise InputFileError(f"{folder}: several files match {what} pattern {pattern!r}: {names}.")
    if not found:
        if required:
            raise InputFileError(f"{folder}: no {what} (looked for {pattern!r}).")
        return None
    return found[0]


def _is_focus_csv(path: Path) -> bool:
    from withme.io.files import decode_text

    try:
        with path.open("rb") as f:  # the first line only: a bad byte further down is
            head = f.readline(1 << 16)  # the reader's to report, with its line
    except OSError as exc:
        raise InputFileError(f"Cannot read focus log {path}: {exc.strerror or exc}") from None
    first = decode_text(head, path).strip()
    return first.replace(" ", "").startswith(("t,targets", "t,person,targets",
                                              "t,person,role,targets"))


def one_person_name(config: StudyConfig) -> str:
    """The person of a one-person log: the configuration's only role, else ``person``."""
    return next(iter(config.coding_tiers)) if len(config.coding_tiers) == 1 else ONE_PERSON


def read_robot_people(
    path: Path, config: StudyConfig, strict: bool = False,
    keys: dict[str, tuple[str, str | None]] | None = None,
) -> tuple[dict[str, FocusTimeline], float]:
    """Either log format, told apart by its first line; per person, and the time the log
    begins (seconds: its first line; in a focus table, its first row, ``?`` included).
    ``keys``, when given, receives the key and role of each person of a focus table with a
    person column (see :func:`withme.io.focuslog.read_person_focus_span`; the names of the
    record of the log's folder give the keys of the form before the ``role`` column)."""
    if _is_focus_csv(path):
        from withme.io.record import keys_of_names, read_record

        key_of = keys_of_names(read_record(path.parent)) if keys is not None else {}
        people, first = read_person_focus_span(path, config, strict=strict,
                                               one_person=one_person_name(config),
                                               keys=keys, key_of=key_of)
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
        raise InputFileError(f"{path}: the focus log holds {len(people)} persons.")
    return next(iter(people.values()))


def _first_robot_line(path: Path) -> int:
    with path.open(encoding="utf-8-sig", errors="replace") as f:  # read whole already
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
        raise InputFileError(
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


def _phase_holes(name: str, rows: list[tuple[float, float, str]], tolerance: float) -> list[str]:
    """Stretches between two rows of a ``phases.csv`` longer than ``tolerance`` s: time
    the file says nothing about (a row with an empty phase says "no phase")."""
    holes = []
    for (_, a, _), (b, _, _) in itertools.pairwise(rows):
        if b - a > tolerance:
            holes.append(f"{name} has no row from {a:.1f} to {b:.1f} s ({b - a:.1f} s; a row "
                         "with an empty phase says the time had no phase)")
    return holes


def _record_start(root: Path) -> float:
    """The time of the run's first frame in the folder's ``session.json`` (``inf`` without
    one): a log whose first person came into view later covers the run from there."""
    from withme.io.record import read_record

    record = read_record(root) or {}
    t = record.get("t_first")
    return float(t) if isinstance(t, (int, float)) and not isinstance(t, bool) else math.inf


def _warn_cut_off(root: Path) -> None:
    """A warning when the folder's ``session.json`` says the run that wrote it did not end
    (killed: :func:`withme.io.record.write_running`): its logs stop where it was cut off."""
    from withme.io.record import read_record
    from withme.io.tracklogs import run_ended

    if run_ended(root) is not False:
        return
    record = read_record(root) or {}
    status = record.get("status")
    how = "was killed" if status == "killed" else "did not end (killed?)"
    warnings.warn(f"{root}: session.json says the run that wrote this folder (pid "
                  f"{record.get('pid', '?')}) {how}: its logs stop where it was cut off.",
                  WithmeWarning, stacklevel=3)


def load_people(folder: str | Path, config: StudyConfig, strict: bool = False) -> Session:
    """Read one session folder, every person of its log, onto the grid of the robot log.

    The coding of a person is the ELAN tier of their role (``[tiers.roles]``); without
    roles, the focus tier codes the one person of a one-person log. Every warning given
    while reading (a coding left uncompared, unknown labels, ...) is shown and also kept in
    the session's notes (``"warning: ..."``), which the report repeats.
    """
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", WithmeWarning)
        session = _load_people(folder, config, strict)
    said = []
    for w in caught:
        warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
        if issubclass(w.category, WithmeWarning):
            said.append(f"warning: {w.message}")
    if not said:
        return session
    return replace(session, notes=(*session.notes, *dict.fromkeys(said)))


def _load_people(folder: str | Path, config: StudyConfig, strict: bool) -> Session:
    from withme.io.boris import read_boris

    root = Path(folder)
    if not root.is_dir():
        raise InputFileError(f"Session folder not found: {root}")
    log = _one(root, config.robot_log, "robot focus log", required=False)
    log = log or _one(root, FOCUS_LOG, "focus log", required=False)
    if log is None:
        raise InputFileError(
            f"{root}: no robot focus log (looked for {config.robot_log!r} and {FOCUS_LOG!r})."
        )
    keys: dict[str, tuple[str, str | None]] = {}
    robot, first = read_robot_people(log, config, strict, keys)
    first = min(first, _record_start(root))
    _warn_cut_off(root)
    any_focus = next(iter(robot.values()))
    n, end = len(any_focus), any_focus.end
    spans: list[Span] = [(log.name, first, end)]
    eaf = _one(root, config.elan, "ELAN coding", required=False)
    boris = _one(root, BORIS_GLOB, "BORIS export", required=False)
    if eaf is not None and boris is not None:
        raise InputFileError(
            f"{root}: both an ELAN coding ({eaf.name}) and a BORIS export ({boris.name}): keep one."
        )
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
        holes = _phase_holes(str(phases_csv), rows, config.coverage_tolerance)
    else:
        holes = []
    tier_of = dict(config.coding_tiers)
    absent = [person for person in tier_of if person not in robot]
    if absent and (eaf is not None or boris is not None):
        warnings.warn(
            f"{root}: {', '.join(map(repr, absent))} of [tiers.roles] "
            f"{'is' if len(absent) == 1 else 'are'} not a person of the robot log "
            f"({', '.join(robot)}): {'its' if len(absent) == 1 else 'their'} coding is not "
            "compared.", WithmeWarning, stacklevel=2)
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
            if not data[tier]:
                warnings.warn(f"{eaf}: the coding tier {tier!r} has no annotation: the "
                              f"coding of {person!r} is not compared.", WithmeWarning,
                              stacklevel=2)
                continue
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
            if not phase_annotations:
                warnings.warn(f"{eaf}: the phase tier {config.phase_tier!r} has no "
                              "annotation: with-me-ness is undefined.", WithmeWarning,
                              stacklevel=2)
            span = _span(f"{eaf.name} tier {config.phase_tier!r}", phase_annotations)
            if span:
                spans.append(span)
    if boris is not None:
        by_subject = read_boris(boris)
        used: set[str] = set()
        for person, tier in tier_of.items():
            if person not in robot:
                continue
            subject = boris_subject(by_subject, person, tier, len(tier_of) == 1)
            if subject is None:
                raise InputFileError(
                    f"{boris}: no subject for {person!r} (the subject is the person's role "
                    "in [tiers.roles], or the only subject); the export has "
                    f"{', '.join(map(repr, by_subject))}."
                )
            used.add(subject)
            events = by_subject[subject]
            coding[person] = coding_from_annotations(
                events, config, n, f"{boris} subject {subject!r}", strict)
            span = _span(f"{boris.name} subject {subject!r}", events)
            if span:
                spans.append(span)
        unused = [s for s in by_subject if s not in used]
        if unused and tier_of:
            warnings.warn(f"{boris}: subject {', '.join(map(repr, unused))} is no person of "
                          "the session ([tiers.roles]): its events are not compared.",
                          WithmeWarning, stacklevel=2)
    notes = coverage(spans, config.coverage_tolerance) + holes
    if notes and not config.allow_partial:
        lines = "\n  ".join(notes)
        raise InputFileError(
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
    return Session(root.resolve().name, robot, phases, coding, tuple(notes), keys)


def boris_subject(by_subject: dict[str, list[Annotation]], person: str, tier: str,
                  alone: bool) -> str | None:
    """The BORIS subject coding ``person``: their role (the person's name), else the tier
    name (withme 0.x matched that), else the only subject when ``person`` is the only
    person coded (``alone``); None when none fits."""
    if person in by_subject:
        return person
    if tier in by_subject:
        return tier
    if alone and len(by_subject) == 1:
        return next(iter(by_subject))
    return None


def load_session(folder: str | Path, config: StudyConfig, strict: bool = False) -> SessionData:
    """Read a one-person session folder (see :func:`load_people` for several persons)."""
    session = load_people(folder, config, strict)
    if len(session.persons) > 1:
        raise InputFileError(
            f"{folder}: the focus log holds {len(session.persons)} persons "
            f"({', '.join(session.persons)}); read it with load_people."
        )
    return session.people()[0]
