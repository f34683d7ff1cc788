"""``withme demo``: the main job on a built-in input whose answer is known.

Generates an HRI 2016-style session (:mod:`withme.synthetic`), analyses it as
``withme analyze --preset hri2016`` would, writes the report, and checks every measure
against the value known by construction (a non-zero exit if one differs).
"""

from __future__ import annotations

import argparse
from pathlib import Path


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "demo",
        help="run the analysis on a generated session whose answer is known",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--out", type=Path, default=Path("demo-out"), metavar="DIR")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from withme.cli.analyze import analyze_folders, format_table
    from withme.config import load_preset
    from withme.synthetic import make_session

    out: Path = args.out
    session, known = make_session(out / "input")
    print(f"generated session: {session} (robot log + ELAN coding, hri2016 preset)")
    summary, written = analyze_folders([session], load_preset("hri2016"), out / "analysis")
    print(format_table(summary))
    row = summary.rows[session.name]
    checks = [
        ("agreement_pct", known.agreement_pct),
        ("withmeness_truth_pct", known.withmeness_truth_pct),
        ("withmeness_robot_pct", known.withmeness_robot_pct),
        ("withmeness_robot_no_other_pct", known.withmeness_robot_no_other_pct),
    ]
    print("\nmeasure                          known   measured")
    ok = True
    for name, value in checks:
        good = abs(row[name] - value) < 1e-6
        ok &= good
        print(f"{name:<30} {value:7.2f}   {row[name]:7.2f}  {'ok' if good else 'DIFFERS'}")
    print("\nwrote " + ", ".join(str(p) for p in written))
    return 0 if ok else 1
