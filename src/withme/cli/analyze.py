"""``withme analyze``: the paper's measures for sessions, as CSV tables and an HTML report
(the analysis itself is :func:`withme.pipeline.analyze.analyze_folders`)."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

from withme._moved import renamed

if TYPE_CHECKING:
    from withme.evaluation.study import StudySummary


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "analyze",
        help="with-me-ness, agreement and kappa for recorded sessions, with a report",
        description=(
            "Analyse session folders (each with a robot focus log and an ELAN coding, or "
            "withme's focus.csv and phases.csv) and write DIR/summary.csv, per-session tick "
            "tables, figures and DIR/report.html."
        ),
    )
    p.add_argument("sessions", nargs="+", metavar="SESSION_DIR", help="session folders")
    group = p.add_mutually_exclusive_group(required=True)
    group.add_argument("--preset", help="built-in study configuration (e.g. hri2016)")
    group.add_argument("--config", type=Path, help="study configuration TOML file")
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    p.add_argument("--strict", action="store_true", help="unknown labels are errors, not warnings")
    p.add_argument("--no-report", action="store_true", help="write the CSV tables only")
    from withme.cli.common import add_progress_options

    add_progress_options(p, "no progress bar, no table on stdout")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from withme.cli.common import progress_choice
    from withme.io.configfile import check_config
    from withme.io.files import refuse_overwriting_inputs
    from withme.pipeline.analyze import analyze_folders

    config = check_config(args.preset if args.preset else args.config)
    said: list[Any] = []
    refuse_overwriting_inputs([*args.sessions, args.config], [(args.out, "output folder")])
    summary, written = analyze_folders(
        [Path(s) for s in args.sessions],
        config,
        args.out,
        strict=args.strict,
        report=not args.no_report,
        progress=progress_choice(args),
        results_out=said,
    )
    if not args.quiet:
        print(format_table(summary))
        print(f"\nwith-me-ness, coding vs robot, across sessions: {summary.truth_vs_robot}")
        for line in session_warnings(said):
            print(line)
        print("wrote " + ", ".join(str(p) for p in written))
    return 0


def session_warnings(results: list[Any]) -> list[str]:
    """The warnings given while reading the sessions, once more, per session (they were
    shown as they came, among the progress; this is the closing list)."""
    lines = []
    for result in results:
        for note in result.notes:
            if note.startswith("warning: "):
                lines.append(f"warning ({result.name}): {note.removeprefix('warning: ')}")
    return list(dict.fromkeys(lines))


def format_table(summary: StudySummary) -> str:
    """The summary as a plain-text table."""
    rows = [*summary.rows.items(), ("mean", summary.mean), ("sd", summary.sd)]
    head = ["session", "agree %", "kappa", "W coding %", "W robot %", "W no other %", "sliding r"]
    cols = ["agreement_pct", "kappa", "withmeness_truth_pct", "withmeness_robot_pct",
            "withmeness_robot_no_other_pct", "sliding_r"]
    lines = [head]
    for name, row in rows:
        cells = [name]
        for col in cols:
            v = row[col]
            digits = 2 if col in ("kappa", "sliding_r") else 1
            cells.append("" if math.isnan(v) else f"{v:.{digits}f}")
        lines.append(cells)
    widths = [max(len(r[i]) for r in lines) for i in range(len(head))]
    return "\n".join("  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)) for r in lines)

# withme 0.1's names that moved to another module (withme._moved)
__getattr__ = renamed(__name__, {
    "analyze_folders": "withme.pipeline.analyze:analyze_folders",
    "check_outputs": "withme.pipeline.analyze:check_outputs",
})
