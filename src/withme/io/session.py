"""A session folder: the robot's focus log, and an ELAN coding (and/or a phase CSV).

Files are found with the globs of the configuration (``[files]``): the robot log
(``capturedFoA.csv`` in the HRI 2016 preset, or ``focus.csv`` as ``withme track`` writes
it) and the ELAN file. Phases come from ``phases.csv`` when the folder has one, otherwise
from the ELAN phase tier. Everything is sampled on one grid: ticks of ``config.tick`` from
time 0 to the end of the robot log.
"""

from __future__ import annotations

import warnings
from pathlib import Path

from withme.analysis import SessionData
from withme.config import StudyConfig
from withme.errors import WithmeError, WithmeWarning
from withme.io.elan import Annotation, read_elan
from withme.io.focuslog import read_focus_log
from withme.io.phases import read_phases_csv
from withme.io.robotlog import read_robot_log, report_unknown_labels
from withme.timeline import FocusTimeline, PhaseTimeline

FOCUS_LOG = "focus.csv"
PHASES_CSV = "phases.csv"


def _one(folder: Path, pattern: str, what: str, required: bool) -> Path | None:
    found = sorted(p for p in folder.glob(pattern) if p.is_file())
    if len(found) > 1:
        names = ", ".join(p.name for p in found)
        raise WithmeError(f"{folder}: several files match {what} pattern {pattern!r}: {names}.")
    if not found:
        if required:
            raise WithmeError(f"{folder}: no {what} (looked for {pattern!r}).")
        return None
    return found[0]


def read_robot_focus(path: Path, config: StudyConfig, strict: bool = False) -> FocusTimeline:
    """Either log format, told apart by its first line (``t,targets`` or ``TICK:LABEL``)."""
    try:
        with path.open(encoding="utf-8-sig") as f:
            first = f.readline().strip()
    except (OSError, UnicodeDecodeError) as exc:
        raise WithmeError(f"Cannot read focus log {path}: {exc}") from None
    if first.replace(" ", "").startswith("t,targets"):
        return read_focus_log(path, config, strict=strict)
    return read_robot_log(path, config, strict=strict)


def coding_from_annotations(
    annotations: list[Annotation], config: StudyConfig, n: int, source: str, strict: bool
) -> FocusTimeline:
    """Manual coding on ``n`` ticks: unannotated time and unknown labels are unknown focus."""
    unknown: dict[str, int] = {}
    intervals = []
    for start, end, label in annotations:
        if config.knows(label):
            intervals.append((start, end, config.resolve(label)))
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


def load_session(folder: str | Path, config: StudyConfig, strict: bool = False) -> SessionData:
    """Read one session folder onto the grid of the robot log."""
    root = Path(folder)
    if not root.is_dir():
        raise WithmeError(f"Session folder not found: {root}")
    log = _one(root, config.robot_log, "robot focus log", required=False)
    log = log or _one(root, FOCUS_LOG, "focus log", required=False)
    if log is None:
        raise WithmeError(f"{root}: no robot focus log (looked for {config.robot_log!r} and "
                          f"{FOCUS_LOG!r}).")
    robot = read_robot_focus(log, config, strict)
    n, end = len(robot), robot.end
    eaf = _one(root, config.elan, "ELAN coding", required=False)
    phases_csv = _one(root, PHASES_CSV, "phase file", required=False)
    coding = None
    phase_annotations: list[tuple[float, float, str]] | None = None
    phase_source = ""
    if phases_csv is not None:
        phase_annotations, phase_source = read_phases_csv(phases_csv), str(phases_csv)
    if eaf is not None:
        tiers = [config.focus_tier] + ([config.phase_tier] if phase_annotations is None else [])
        data = read_elan(eaf, tiers)
        _check_overlap(str(eaf), end, data[config.focus_tier], f"coding tier {config.focus_tier!r}")
        coding = coding_from_annotations(
            data[config.focus_tier], config, n, f"{eaf} tier {config.focus_tier!r}", strict
        )
        if phase_annotations is None:
            phase_annotations = data[config.phase_tier]
            phase_source = f"{eaf} tier {config.phase_tier!r}"
    if phase_annotations is None:
        raise WithmeError(
            f"{root}: no phases: expected an ELAN file ({config.elan!r}) with the tier "
            f"{config.phase_tier!r}, or {PHASES_CSV!r}."
        )
    _check_overlap(phase_source, end, phase_annotations, "phase annotation")
    phases = phases_from_annotations(phase_annotations, config, n, phase_source, strict)
    if not (phases.codes >= 0).any():
        warnings.warn(
            f"{phase_source}: no phase overlaps the robot log.", WithmeWarning, stacklevel=2
        )
    return SessionData(root.resolve().name, robot, phases, coding)
