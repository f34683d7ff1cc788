"""Two manual codings of one session, compared from their files (``withme agree``).

:func:`agree` reads two codings (two ELAN files, two tiers of one file, or BORIS exports),
puts them on the grid of ``withme analyze`` (ticks of the configuration, labels read with its
targets; unannotated time is unknown), compares them
(:func:`withme.evaluation.agreement.compare_codings`: Cohen's kappa and Krippendorff's
alpha, overall, per target and per phase of coder A's ELAN phase tier) and writes
``DIR/agreement.csv`` and a figure of where the coders differ (``DIR/agreement.png`` and
``.svg``).
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import TYPE_CHECKING

from withme.errors import ConfigurationError, InputFileError, require_module

if TYPE_CHECKING:
    from withme.data.config import StudyConfig
    from withme.data.timeline import FocusTimeline, PhaseTimeline
    from withme.evaluation.agreement import AgreementRow
    from withme.io.elan import Annotation


def _read_coding(
    path: Path, tier: str, config: StudyConfig, with_phases: bool
) -> tuple[list[Annotation], list[Annotation] | None, str]:
    if path.suffix.lower() in (".csv", ".tsv"):
        from withme.io.boris import read_boris

        subjects = read_boris(path)
        if tier in subjects:
            return subjects[tier], None, f"{path} subject {tier!r}"
        if len(subjects) == 1:
            name = next(iter(subjects))
            return subjects[name], None, f"{path} subject {name!r}"
        raise InputFileError(
            f"{path}: no subject {tier!r}; the export has {', '.join(repr(s) for s in subjects)}."
        )
    from withme.io.elan import elan_tier_names, read_elan

    names = elan_tier_names(path) if with_phases else []
    tiers = [tier] + ([config.phase_tier] if config.phase_tier in names else [])
    data = read_elan(path, tiers)
    return data[tier], data.get(config.phase_tier), f"{path} tier {tier!r}"


def agree(
    coding_a: Path,
    coding_b: Path,
    config: StudyConfig,
    out: Path,
    tier_a: str | None = None,
    tier_b: str | None = None,
) -> tuple[list[AgreementRow], list[Path]]:
    """Compare two codings into ``out``; the rows and the files written."""
    require_module("matplotlib", "plots")  # the figure, checked before anything is written
    from withme.io.files import atomic_open, make_folder
    from withme.io.session import coding_from_annotations, coverage, phases_from_annotations

    ta = tier_a or config.focus_tier
    tb = tier_b or tier_a or config.focus_tier
    if Path(coding_a).resolve() == Path(coding_b).resolve() and ta == tb:
        raise ConfigurationError(
            f"{coding_a}: coder A and coder B are the same tier {ta!r}; name two "
            "tiers with --tier-a and --tier-b."
        )
    ann_a, phase_ann, src_a = _read_coding(Path(coding_a), ta, config, with_phases=True)
    ann_b, _, src_b = _read_coding(Path(coding_b), tb, config, with_phases=False)
    for ann, src in ((ann_a, src_a), (ann_b, src_b)):
        if not ann:
            raise InputFileError(f"{src}: no annotation to compare.")
    spans = [(src_a, min(x[0] for x in ann_a), max(x[1] for x in ann_a)),
             (src_b, min(x[0] for x in ann_b), max(x[1] for x in ann_b))]
    notes = coverage(spans, config.coverage_tolerance)
    if notes and not config.allow_partial:
        raise InputFileError(
            "The two codings do not cover the same time (tolerance "
            f"{config.coverage_tolerance:g} s; [coverage] allow_partial = true "
            "compares the overlap):\n  " + "\n  ".join(notes)
        )
    end = max(s[2] for s in spans)
    n = math.floor(end / config.tick + 1e-6) + 1
    a = coding_from_annotations(ann_a, config, n, src_a, strict=False)
    b = coding_from_annotations(ann_b, config, n, src_b, strict=False)
    phases: PhaseTimeline | None = None
    if phase_ann:
        phases = phases_from_annotations(phase_ann, config, n, f"{coding_a} phases", False)
    from withme.evaluation.agreement import compare_codings

    rows = compare_codings(a, b, phases)
    make_folder(out)
    table = out / "agreement.csv"
    with atomic_open(table, "agreement table") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(("scope", "name", "ticks", "agreement_pct", "kappa", "alpha"))
        for r in rows:
            w.writerow((r.scope, r.name, r.ticks, _fmt(100 * r.agreement), _fmt(r.kappa),
                        _fmt(r.alpha)))
    png, svg = _figure(a, b, rows[0], out / "agreement", src_a, src_b)
    return rows, [table, png, svg]


def _fmt(v: float) -> str:
    return "" if math.isnan(v) else f"{v:.6g}"


def _figure(a: FocusTimeline, b: FocusTimeline, overall: AgreementRow, base: Path,
            label_a: str, label_b: str) -> tuple[Path, Path]:
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    from withme.report.plots import (
        CODING_COLOR,
        MARGINS,
        ROBOT_COLOR,
        _time_axis,
        draw_agreement_strip,
        draw_focus_rows,
        save_figure,
    )

    fig = Figure(figsize=(12.0, 4.5), dpi=100)
    grid = fig.add_gridspec(2, 1, height_ratios=[len(a.targets) + 2, 0.7], **MARGINS)
    ax = fig.add_subplot(grid[0])
    strip = fig.add_subplot(grid[1], sharex=ax)
    draw_focus_rows(ax, a, b)
    ax.legend(handles=[Patch(color=ROBOT_COLOR, label="coder A"),
                       Patch(color=CODING_COLOR, label="coder B")],
              loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=9, frameon=False)
    ax.tick_params(axis="x", labelbottom=False)
    draw_agreement_strip(strip, a, b)
    _time_axis(strip, a.start, a.end)
    fig.suptitle(f"Where the coders differ: A = {label_a}, B = {label_b}\n"
                 f"agreement {100 * overall.agreement:.1f} %, κ = {overall.kappa:.2f}, "
                 f"α = {overall.alpha:.2f} over {overall.ticks} ticks", fontsize=10)
    return save_figure(fig, base)
