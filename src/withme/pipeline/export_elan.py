"""The robot's estimate as ELAN tiers (``withme export-elan``).

Writes the robot's focus (after the gaze-shift filter, one tier per person when the log has
several), the phases and the robot's sliding with-me-ness as tiers of an ELAN 3.0 file
linked to the video, so that a coder sees them beside it. The focus tier takes the name of
the configuration's coding tier (the tier of the person's role with ``[tiers.roles]``), so
that the file, put into the session folder, reads as a coding that agrees 100 % with the
robot's log: ``withme analyze`` then gives the same with-me-ness as on the source session.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

from withme.data.cells import TARGET_SEPARATOR
from withme.errors import InputFileError, OutputError

if TYPE_CHECKING:
    from withme.data.config import StudyConfig
    from withme.evaluation.study import SessionResult
    from withme.io.elan import Annotation

#: Name of the with-me-ness tier (followed by the person when there are several).
W_TIER = "With-me-ness (robot)"


def focus_tier_name(config: StudyConfig, person: str, several: bool) -> str:
    """The coding tier of ``person``: their role's tier, else the focus tier (with the
    person's name appended when the session has several persons)."""
    if person in config.coding_tiers:
        return config.coding_tiers[person]
    return f"{config.focus_tier} {person}" if several else config.focus_tier


def focus_annotations(result: SessionResult, config: StudyConfig) -> list[Annotation]:
    """Runs of the filtered robot focus as annotations; unknown stretches are left out
    (uncoded = unknown), *other* is the configuration's first other label."""
    other = config.other_labels[0] if config.other_labels else "other"
    out = []
    for t0, t1, names in result.robot.to_intervals():
        if names is None:
            continue
        out.append((t0, t1, TARGET_SEPARATOR.join(names) if names else other))
    return out


def withmeness_annotations(result: SessionResult) -> list[Annotation]:
    """The sliding W (percent, rounded) on ``step``-long intervals at the window centres."""
    s = result.sliding_robot
    half = s.window / 2
    out = []
    for t, w in zip(s.t, s.w, strict=True):
        if math.isfinite(w):
            c = float(t) + half
            out.append((c - s.step / 2, c + s.step / 2, f"{100 * w:.0f}"))
    return out


def export_elan(
    folder: Path, config: StudyConfig, video: Path, out: Path, force: bool = False
) -> Path:
    """Write the ELAN file ``out`` for the session in ``folder``; returns its path."""
    from withme.evaluation.study import analyze_session
    from withme.io.elan import write_elan
    from withme.io.session import load_people

    out = Path(out)
    if out.exists() and not force:
        raise OutputError(f"{out} exists; pass --force to overwrite it.")
    if out.exists() and not out.is_file():
        raise OutputError(f"{out} exists and is not a file.")
    from withme.io.files import check_output_file

    check_output_file(out, "ELAN file")  # its folder is made when it does not exist
    if not Path(video).is_file():
        raise InputFileError(f"Video not found: {video}")
    session = load_people(folder, config)
    several = len(session.persons) > 1
    tiers: dict[str, list[Annotation]] = {}
    results = [analyze_session(d, config, resamples=0) for d in session.people()]
    for r in results:
        tiers[focus_tier_name(config, r.person, several)] = focus_annotations(r, config)
    tiers[config.phase_tier] = [(a, b, p) for a, b, p in session.phases.to_intervals()
                                if p is not None]
    for r in results:
        tiers[f"{W_TIER} {r.person}" if several else W_TIER] = withmeness_annotations(r)
    from withme.io.files import make_folder

    make_folder(out.parent, "folder of the ELAN file")
    return write_elan(out, tiers, media=video)
