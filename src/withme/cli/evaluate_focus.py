"""``withme evaluate-focus``: a focus table against a manual per-frame coding (the comparison
itself is :func:`withme.pipeline.evaluate_focus.evaluate`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from withme._moved import renamed
from withme.errors import ConfigurationError


def add_parser(sub: argparse._SubParsersAction) -> None:
    from withme.defaults import DEFAULT_TIME_TOLERANCE

    p = sub.add_parser(
        "evaluate-focus",
        help="agreement, Cohen's kappa and confusion of a focus table against a coding",
        description=(
            "Compare FOCUS (a focus table t,person,targets as withme attend/track write it, "
            "or t,targets) with CODING, a manual coding: a frame,t,person,vfoa CSV or an "
            "ELAN .eaf file (one tier). Labels on both sides map to targets through the "
            "configuration (labels may be patterns such as 'person_*'). Prints, per person, "
            "the frames compared, the agreement, Cohen's kappa and the confusion matrix."
        ),
    )
    p.add_argument("focus", type=Path, metavar="FOCUS.csv", help="the focus table")
    p.add_argument("coding", type=Path, metavar="CODING", help="frame,t,person,vfoa CSV or .eaf")
    group = p.add_mutually_exclusive_group(required=True)
    group.add_argument("--preset", help="built-in study configuration (e.g. hri2016)")
    group.add_argument("--config", type=Path, help="study configuration TOML file")
    p.add_argument("--tier", help="ELAN tier of the coding (default: the configuration's)")
    p.add_argument("--person", help="the person of the focus table an ELAN coding codes "
                                    "(needed when the table has several)")
    p.add_argument("--time-tolerance", type=float, default=DEFAULT_TIME_TOLERANCE,
                   metavar="S", help="largest time difference between a coded frame and its "
                                     "focus row, seconds (default %(default)s)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from withme.evaluation.frames import format_comparison
    from withme.io.configfile import check_config
    from withme.pipeline.evaluate_focus import evaluate

    config = check_config(args.preset if args.preset else args.config)
    if not args.time_tolerance >= 0:
        raise ConfigurationError(
            f"Expected --time-tolerance >= 0 seconds, got {args.time_tolerance}."
        )
    results = evaluate(args.focus, args.coding, config, args.time_tolerance, args.tier,
                       args.person)
    for r in results:
        print(format_comparison(r))
    return 0

# withme 0.1's names that moved to another module (withme._moved)
__getattr__ = renamed(__name__, {
    "evaluate": "withme.pipeline.evaluate_focus:evaluate",
})
