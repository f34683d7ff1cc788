"""``withme batch MANIFEST --out DIR``: every session of a study, resumable, in parallel."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

DESCRIPTION = """\
Track every session of a manifest (CSV: session,video,scene[,preset,config,phases,coding,
camera,fps] plus free columns; paths relative to the manifest) into DIR/sessions/<session>/,
exactly as `withme track` does, then analyse the study: DIR/summary.csv (with the free
columns), DIR/failures.csv, DIR/report.html.

A session that is complete with unchanged inputs and settings (content hashes in its folder)
is skipped; one cut off midway is redone; --force redoes all. A corrupt video or a bad scene
fails that session only. Exit status: 0 when every session succeeded, 1 when some failed,
2 for a problem found before any work (the manifest, DIR, the Dask scheduler).
"""


def add_parser(subparsers: Any) -> None:
    from withme.cli.attentionargs import add_field_arguments

    parser = subparsers.add_parser(
        "batch",
        help="track and analyse every session of a study manifest, in parallel",
        description=DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("manifest", type=Path, metavar="MANIFEST",
                        help="the study's manifest (.csv, or .toml with [[session]] tables)")
    parser.add_argument("--out", required=True, type=Path, metavar="DIR",
                        help="the study's output folder (sessions/, analysis/, failures.csv)")
    parser.add_argument("--workers", type=int, default=None, metavar="N",
                        help="worker processes (default: one per core; with --dask local: "
                        "the cluster's size)")
    parser.add_argument("--dask", metavar="ADDRESS|local",
                        help="run on the Dask scheduler at ADDRESS (tcp://host:8786), or on a "
                        "LocalCluster started here ('local')")
    parser.add_argument("--session-timeout", type=float, default=None, metavar="SECONDS",
                        help="a session whose worker makes no progress for this long fails, "
                             "its worker process is ended and the batch goes on (default: 600)")
    parser.add_argument("--rate", type=float, default=None, metavar="HZ",
                        help="process at most HZ frames per second (e.g. 10 for 0.1 s ticks)")
    parser.add_argument("--force", action="store_true", help="redo every session")
    parser.add_argument("--method", default=None, metavar="NAME",
                        help="head-pose method: mesh or paper (default: mesh)")
    add_field_arguments(parser)
    parser.add_argument("--strict", action="store_true",
                        help="unknown labels are errors in the analysis")
    parser.add_argument("--no-report", action="store_true", help="no report.html")
    from withme.cli.common import add_progress_options

    add_progress_options(parser, "no progress bar, no events on stderr (they stay in "
                         "OUT/batch.log) and no closing summary; failures are still printed")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from withme.attention.cone import check_fov
    from withme.batch import BatchSettings, run_batch
    from withme.cli.common import progress_choice
    from withme.errors import ConfigurationError
    from withme.pose import METHODS

    check_fov(args.fov)
    problems = []
    if args.method is not None and args.method not in METHODS:
        problems.append(f"unknown head-pose method {args.method!r}; expected one of "
                        f"{', '.join(METHODS)}")
    if args.rate is not None and not (math.isfinite(args.rate) and args.rate > 0):
        problems.append(f"--rate must be above 0 frames per second, but got {args.rate}")
    timeout = args.session_timeout
    if timeout is not None and not (math.isfinite(timeout) and timeout > 0):
        problems.append(f"--session-timeout must be above 0 seconds, but got {timeout}")
    if args.workers is not None and args.workers < 1:
        problems.append(f"--workers must be at least 1, but got {args.workers}")
    if problems:
        raise ConfigurationError("; ".join(problems) + ".")
    settings = BatchSettings(rate=args.rate, method=args.method, fov=args.fov,
                             use_size=not args.points, occlusion=args.occlusion,
                             strict=args.strict)
    result = run_batch(args.manifest, args.out, settings, workers=args.workers, dask=args.dask,
                       force=args.force, report=not args.no_report,
                       progress=progress_choice(args),
                       console=None if args.quiet else "stderr",
                       **({} if timeout is None else {"session_timeout": timeout}))
    n = len(set(result.done) | set(result.skipped) | {f.session for f in result.failures})
    if not args.quiet:
        print(
            f"{n} session(s): {len(result.done)} done, {len(result.skipped)} skipped "
            f"(complete), {len(result.failures)} failed, in {result.seconds:.1f} s -> "
            f"{args.out}",
            file=sys.stderr,
        )
    for f in result.failures:
        print(f"failed {f.session} ({f.stage}): {f.error.splitlines()[0]}", file=sys.stderr)
    return 0 if result.ok else 1
