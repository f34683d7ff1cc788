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
from pathlib import Path

from withme._moved import renamed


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


def run(args: argparse.Namespace) -> int:
    from withme.io.configfile import check_config
    from withme.io.files import refuse_overwriting_inputs
    from withme.pipeline.agree import agree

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

# withme 0.1's names that moved to another module (withme._moved)
__getattr__ = renamed(__name__, {
    "agree": "withme.pipeline.agree:agree",
    "compare": "withme.evaluation.agreement:compare_codings",
})
