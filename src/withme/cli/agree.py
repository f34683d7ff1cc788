"""``withme agree CODING_A CODING_B --out DIR``: the reliability of two manual codings.

Two codings of one session (two ELAN files, two tiers of one file, or BORIS exports) are
put on the grid of ``withme analyze`` (ticks of the configuration, labels read with its
targets; unannotated time is unknown) and compared per tick where both are known: Cohen's
kappa and Krippendorff's alpha (nominal), overall, per target (in focus or not) and per
phase (phases from coder A's ELAN phase tier, when it has one). Writes
``DIR/agreement.csv`` and a figure of where the coders differ (``DIR/agreement.png`` and
``.svg``).
"""

from __future__ import annotations

import argparse
import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from withme.errors import WithmeError, require_module

if TYPE_CHECKING:
    import numpy as np

    from withme.data.config import StudyConfig
    from withme.data.timeline import FocusTimeline, PhaseTimeline
    from withme.io.elan import Annotation


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "agree",
        help="Cohen's kappa and Krippendorff's alpha of two manual codings",
        description=__doc__.split("\n\n", 1)[1] if __doc__ else None,
    )
    p.add_argument("coding_a", type=Path, metavar="CODING_A", help="ELAN file or BORIS export")
    p.add_argument("coding_b", type=Path, metavar="CODING_B", help="ELAN file or BORIS export")
    group = p.add_mutually_exclusive_group(required=True)
    group.add_argument("--preset", help="built-in study configuration (e.g. hri2016)")
    group.add_argument("--config", type=Path, help="study configuration TOML file")
    p.add_argument("--tier-a", help="ELAN tier of coder A (default: the configuration's focus "
                   "tier) or BORIS subject")
    p.add_argument("--tier-b", help="ELAN tier of coder B (default: as --tier-a)")
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    p.add_argument("--quiet", action="store_true", help="no table on stdout")
    p.set_defaults(run=run)


@dataclass(frozen=True)
class AgreementRow:
    """Two coders over one scope (``all``, a target, or a phase): compared ticks,
    raw agreement (fraction), Cohen's kappa, Krippendorff's alpha."""

    scope: str
    name: str
    ticks: int
    agreement: float
    kappa: float
    alpha: float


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
        raise WithmeError(f"{path}: no subject {tier!r}; the export has "
                          f"{', '.join(repr(s) for s in subjects)}.")
    from withme.io.elan import elan_tier_names, read_elan

    names = elan_tier_names(path) if with_phases else []
    tiers = [tier] + ([config.phase_tier] if config.phase_tier in names else [])
    data = read_elan(path, tiers)
    return data[tier], data.get(config.phase_tier), f"{path} tier {tier!r}"


def compare(a: FocusTimeline, b: FocusTimeline, phases: PhaseTimeline | None) -> list[AgreementRow]:
    """Agreement of two codings of one grid: overall, per target, per phase."""
    import numpy as np  # here, not at parser time: `withme --help` imports this module

    from withme.evaluation.agreement import compared_ticks
    from withme.evaluation.statistics import cohen_kappa_labels, krippendorff_alpha_nominal

    both = compared_ticks(a, b)

    def row(scope: str, name: str, x: np.ndarray, y: np.ndarray) -> AgreementRow:
        n = int(x.size)
        agree = float(np.mean(x == y)) if n else math.nan
        return AgreementRow(scope, name, n, agree, cohen_kappa_labels(x, y),
                            krippendorff_alpha_nominal(x, y))

    rows = [row("all", "all", a.codes[both], b.codes[both])]
    for target in a.targets:
        rows.append(row("target", target, a.in_focus(target)[both], b.in_focus(target)[both]))
    if phases is not None:
        for k, phase in enumerate(phases.phases):
            m = both & (phases.codes == k)
            if m.any():
                rows.append(row("phase", phase, a.codes[m], b.codes[m]))
    return rows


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
        raise WithmeError(f"{coding_a}: coder A and coder B are the same tier {ta!r}; name two "
                          "tiers with --tier-a and --tier-b.")
    ann_a, phase_ann, src_a = _read_coding(Path(coding_a), ta, config, with_phases=True)
    ann_b, _, src_b = _read_coding(Path(coding_b), tb, config, with_phases=False)
    for ann, src in ((ann_a, src_a), (ann_b, src_b)):
        if not ann:
            raise WithmeError(f"{src}: no annotation to compare.")
    spans = [(src_a, min(x[0] for x in ann_a), max(x[1] for x in ann_a)),
             (src_b, min(x[0] for x in ann_b), max(x[1] for x in ann_b))]
    notes = coverage(spans, config.coverage_tolerance)
    if notes and not config.allow_partial:
        raise WithmeError("The two codings do not cover the same time (tolerance "
                          f"{config.coverage_tolerance:g} s; [coverage] allow_partial = true "
                          "compares the overlap):\n  " + "\n  ".join(notes))
    end = max(s[2] for s in spans)
    n = math.floor(end / config.tick + 1e-6) + 1
    a = coding_from_annotations(ann_a, config, n, src_a, strict=False)
    b = coding_from_annotations(ann_b, config, n, src_b, strict=False)
    phases: PhaseTimeline | None = None
    if phase_ann:
        phases = phases_from_annotations(phase_ann, config, n, f"{coding_a} phases", False)
    rows = compare(a, b, phases)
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


def run(args: argparse.Namespace) -> int:
    from withme.io.configfile import check_config
    from withme.io.files import refuse_overwriting_inputs

    config = check_config(args.preset if args.preset else args.config)
    refuse_overwriting_inputs([args.coding_a, args.coding_b, args.config],
                              [(args.out, "output folder"),
                               (args.out / "agreement.csv", "agreement table")])
    rows, written = agree(args.coding_a, args.coding_b, config, args.out, args.tier_a,
                          args.tier_b)
    if not args.quiet:
        print(f"{'scope':8} {'name':28} {'ticks':>7} {'agree %':>8} {'kappa':>6} {'alpha':>6}")
        for r in rows:
            cells = [f"{100 * r.agreement:.1f}", f"{r.kappa:.2f}", f"{r.alpha:.2f}"]
            cells = ["n/a" if c == "nan" else c for c in cells]
            print(f"{r.scope:8} {r.name[:28]:28} {r.ticks:>7} {cells[0]:>8} {cells[1]:>6} "
                  f"{cells[2]:>6}")
        print("wrote " + ", ".join(str(p) for p in written))
    return 0
